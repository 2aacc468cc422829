"""Automatic exposure (render/passes/auto_exposure.py) against references computed here:
the lighting model's luminance of walls in code (imgcheck.shade) and the HDR image's pixels in
numpy; clamping; the exponential adaptation after a step change, brightening and darkening
with their own time constants; reproducible stills; the viewer rendering while it adapts."""

from __future__ import annotations

import math

import numpy as np
import pytest

import imgcheck
from imgcheck import quad, scene_of
from archwalk.camera import Camera
from archwalk.render.frame import sun_direction
from archwalk.render.options import RenderOptions
from archwalk.render.renderer import Renderer
from archwalk.scene import Material

W, H = 256, 128          # a multiple of the 64x64 grid: the 4x4 taps sample every pixel evenly
REC709 = np.array([0.2126, 0.7152, 0.0722])
EPS = 1e-4               # log(L + eps), as specified for the pass
SKY_WEIGHT = 1e-3
SUN = dict(sun_azimuth_deg=180.0, sun_elevation_deg=30.0)     # from the south (+Z)
BRIGHT, DARK = 0.8, 0.05
EV_TOL = 0.01


def two_tone_scene():
    """A bright wall (x < 0) and a dark one (x > 0) at z = -5, facing +Z, filling the view; a
    second all-dark wall behind the camera (z = +5, facing -Z) for step changes."""
    left = quad((-50, 1.7, -5), (50, 0, 0), (0, 50, 0), 0, uv=False)
    right = quad((50, 1.7, -5), (50, 0, 0), (0, 50, 0), 1, uv=False)
    behind = quad((0, 1.7, 5), (-100, 0, 0), (0, 50, 0), 1, uv=False)
    return scene_of([("bright", [left]), ("dark", [right, behind])],
                    [Material("bright", (BRIGHT,) * 3 + (1.0,)),
                     Material("dark", (DARK,) * 3 + (1.0,))])


def options(**kw):
    base = dict(ssao=False, shadows=False, fxaa=False, auto_exposure="on",
                auto_exposure_min_ev=-10.0, auto_exposure_max_ev=10.0, **SUN)
    base.update(kw)
    return RenderOptions(**base)


def wall_luminance(albedo, normal) -> float:
    hdr = imgcheck.shade(imgcheck.gbuffer_albedo(np.array([albedo] * 3)), np.array(normal),
                         sun_direction(SUN["sun_azimuth_deg"], SUN["sun_elevation_deg"]))
    return float(hdr @ REC709)


def reference_target_ev(renderer, key, lo=-10.0, hi=10.0) -> float:
    """The target EV from the last frame's HDR pixels (numpy): key / the centre-weighted
    log-average luminance, the sky weighted 1/1000, clamped."""
    w, h = renderer.graph.size
    hdr = np.frombuffer(renderer.graph.texture("hdr").read(), np.float16).reshape(h, w, 4)
    hdr = hdr[::-1, :, :3].astype(np.float64)
    sky = ~np.isfinite(renderer.read_aov("depth"))
    lum = np.maximum(hdr @ REC709, 0.0)
    x = (np.arange(w) + 0.5) / w * 2 - 1
    y = (np.arange(h) + 0.5) / h * 2 - 1
    weight = np.exp(-(x[None, :] ** 2 + y[:, None] ** 2)) * np.where(sky, SKY_WEIGHT, 1.0)
    log_average = (weight * np.log(lum + EPS)).sum() / weight.sum()
    return float(np.clip(math.log2(key) - log_average / math.log(2.0), lo, hi))


@pytest.fixture(scope="module")
def scene():
    return two_tone_scene()


def still(ctx, scene, camera, **kw):
    r = Renderer(ctx, options(**kw))
    r.set_scene(scene)
    r.render(camera, (W, H))
    return r


def test_two_tone_wall_is_exposed_for_the_geometric_mean(ctx, scene):
    key = 0.5
    r = still(ctx, scene, Camera(position_m=[0, 1.7, 0]), auto_exposure_key=key)
    try:
        adapted, target = r.pass_named("auto_exposure").state_ev()
        l_bright = wall_luminance(BRIGHT, (0, 0, 1))
        l_dark = wall_luminance(DARK, (0, 0, 1))
        # centre weights are symmetric about the split: the log-average is the geometric mean
        analytic = math.log2(key / math.sqrt((l_bright + EPS) * (l_dark + EPS)))
        arithmetic = math.log2(key / (0.5 * (l_bright + l_dark)))
        assert abs(analytic - arithmetic) > 1.0      # the test tells a log-average apart
        assert abs(target - analytic) < EV_TOL, (target, analytic)
        assert abs(target - reference_target_ev(r, key)) < EV_TOL
        assert adapted == target                     # a still: converged at once
        # the tone map applies 2^EV to the HDR image
        hdr = np.frombuffer(r.graph.texture("hdr").read(), np.float16).reshape(H, W, 4)
        expected = imgcheck.to_display(hdr[::-1, :, :3].astype(np.float64), 2.0 ** analytic)
        imgcheck.assert_close(r.read_aov("beauty"), expected, 1.5, "auto_exposure_two_tone")
    finally:
        r.release()


def test_sky_counts_a_thousandth(ctx):
    key = 0.5
    # a 3 m high wall seen pitched up: the top of the frame is sky (nothing drawn there)
    low_wall = scene_of([("wall", [quad((0, 0, -5), (50, 0, 0), (0, 3, 0), 0, uv=False)])],
                        [Material("bright", (BRIGHT,) * 3 + (1.0,))])
    r = still(ctx, low_wall, Camera(position_m=[0, 1.7, 0], pitch_deg=20), auto_exposure_key=key)
    try:
        sky = ~np.isfinite(r.read_aov("depth"))
        assert 0.2 < sky.mean() < 0.8
        target = r.pass_named("auto_exposure").state_ev()[1]
        assert abs(target - reference_target_ev(r, key)) < EV_TOL
        wall_only = math.log2(key / (wall_luminance(BRIGHT, (0, 0, 1)) + EPS))
        assert abs(target - wall_only) < 0.05      # the sky hardly moves it
    finally:
        r.release()


@pytest.mark.parametrize("side", ["max", "min"])
def test_clamped_to_the_ev_range(ctx, scene, side):
    cam = Camera(position_m=[0, 1.7, 0])
    free = math.log2(0.5 / math.sqrt((wall_luminance(BRIGHT, (0, 0, 1)) + EPS)
                                     * (wall_luminance(DARK, (0, 0, 1)) + EPS)))
    limits = ({"auto_exposure_max_ev": free - 1.0} if side == "max"
              else {"auto_exposure_min_ev": free + 1.5, "auto_exposure_max_ev": free + 3.0})
    r = still(ctx, scene, cam, **limits)
    try:
        adapted, target = r.pass_named("auto_exposure").state_ev()
        want = free - 1.0 if side == "max" else free + 1.5
        assert abs(target - want) < 1e-4 and adapted == target
    finally:
        r.release()


def test_adaptation_follows_the_exponential_with_its_time_constants(ctx, scene):
    brighten_s, darken_s, dt = 1.0, 0.3, 0.05
    r = Renderer(ctx, options(auto_exposure="window", auto_exposure_brighten_s=brighten_s,
                              auto_exposure_darken_s=darken_s))
    r.set_scene(scene)
    ae = r.pass_named("auto_exposure")
    front, back = Camera(position_m=[-20, 1.7, 0]), Camera(position_m=[0, 1.7, 0], yaw_deg=180)
    try:
        r.advance_time(dt)
        r.render(front, (W, H))                     # first frame: converged
        ev_front = reference_target_ev(r, 0.5)
        assert abs(ae.state_ev()[0] - ev_front) < EV_TOL
        r.render(back, (W, H))                      # the dark wall: the exposure rises
        ev_back = reference_target_ev(r, 0.5)
        assert ev_back - ev_front > 2.0
        for _ in range(9):
            r.render(back, (W, H))
        t = 10 * dt
        want = ev_back + (ev_front - ev_back) * math.exp(-t / brighten_s)
        adapted = ae.state_ev()[0]
        assert abs(adapted - want) < EV_TOL, (adapted, want)
        assert r.needs_another_frame()
        # the same frame rendered again (an AOV read later) does not adapt twice
        r.read_aov("id")
        assert abs(ae.state_ev()[0] - adapted) < 1e-6
        for _ in range(6):                          # back to the bright wall: it falls
            r.render(front, (W, H))
        want = ev_front + (adapted - ev_front) * math.exp(-6 * dt / darken_s)
        assert abs(ae.state_ev()[0] - want) < EV_TOL, (ae.state_ev()[0], want)
        for _ in range(200):                        # 10 s: converged, no more frames wanted
            r.render(front, (W, H))
            if not r.needs_another_frame():
                break
        assert not r.needs_another_frame()
        assert ae.state_ev()[0] == ae.state_ev()[1]
    finally:
        r.release()


@pytest.mark.parametrize("size", [(1, 1), (37, 23), (1000, 3)])
def test_odd_and_tiny_frames_under_gl_debug(ctx, scene, monkeypatch, size):
    monkeypatch.setenv("ARCHWALK_DEBUG", "1")      # GL errors raised after every pass
    r = Renderer(ctx, options(auto_exposure="window"))
    r.set_scene(scene)
    try:
        r.advance_time(0.02)
        for yaw in (0.0, 180.0, 180.0):
            stats = r.render(Camera(position_m=[0, 1.7, 0], yaw_deg=yaw), size)
        assert "auto_exposure" in stats.passes_run and "tonemap" in stats.passes_run
        adapted, target = r.pass_named("auto_exposure").state_ev()
        assert math.isfinite(adapted) and -10.0 <= target <= 10.0
    finally:
        r.release()


def test_a_still_renders_the_same_image_every_time(ctx, tmp_path, repo_root):
    from PIL import Image

    from archwalk.cli import main

    house = str(repo_root / "assets" / "house.glb")
    paths = {}
    for name, flags in (("fixed", []), ("off", ["--auto-exposure", "off"]),
                        ("on1", ["--auto-exposure", "on"]), ("on2", ["--auto-exposure", "on"])):
        paths[name] = tmp_path / f"{name}.png"
        assert main(["render", house, "-o", str(paths[name]), "--size", "160x90", *flags]) == 0
    img = {k: np.asarray(Image.open(p)) for k, p in paths.items()}
    assert np.array_equal(img["on1"], img["on2"])
    assert np.array_equal(img["fixed"], img["off"])     # `render`'s default: fixed exposure
    assert np.abs(img["on1"].astype(int) - img["fixed"]).max() > 0


@pytest.mark.window
def test_viewer_keeps_rendering_while_adapting_then_goes_still(xvfb_display, monkeypatch,
                                                               tmp_path, repo_root):
    from archwalk.app.viewer import RunOptions, Viewer
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions
    from archwalk.settings import Settings

    monkeypatch.setenv("DISPLAY", xvfb_display)
    scene = load_scene(repo_root / "assets" / "house.glb", LoadOptions(use_cache=False))
    settings = Settings()
    settings.viewer.width, settings.viewer.height, settings.viewer.vsync = 160, 120, False
    settings.render.auto_exposure_brighten_s = settings.render.auto_exposure_darken_s = 0.3
    assert settings.render.auto_exposure == "window"      # on in the window by default
    with Viewer(scene, settings, RunOptions(gamepad=False, ui=False)) as v:
        for _ in range(400):                               # the first frames settle
            v.step()
            if not v._last_rendered and not v.renderer.needs_another_frame():
                break
        assert "auto_exposure" in v.last_frame_stats.passes_run
        v.push("set:render.sun_elevation_deg=8")           # a lower sun: a darker picture
        rendered, adapting = [], []
        ae = v.renderer.pass_named("auto_exposure")
        for _ in range(400):
            v.step()
            rendered.append(v._last_rendered)
            adapted, target = ae.state_ev()
            adapting.append(adapted != target)
            if len(rendered) > 3 and not any(rendered[-3:]):
                break
        # frames after the one the change asked for, while still adapting (nothing else moved)
        assert adapting[0] and sum(rendered) >= 3, (rendered, adapting)
        assert all(rendered[:adapting.index(False) + 1])
        assert not any(rendered[-3:]) and not adapting[-1]      # then still again

"""Resizing through 200 random frame sizes (1x1, odd sizes, extreme aspect ratios, 0 sides)
and toggling every effect on and off in random order render without GL errors; offscreen with
the per-pass debug checks on (ARCHWALK_DEBUG=1), and a shorter run in a real window under Xvfb.

Effects are every bool field of `RenderOptions`, read when the test runs, so a new effect is
covered without editing this file."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from archwalk.camera import Camera
from archwalk.render import gldebug
from archwalk.render.options import RenderOptions
from archwalk.render.renderer import Renderer

SEED = 20261215
N_SIZES = 200
N_TOGGLES = 100
N_WINDOW_SIZES = 30


def bool_options() -> list[str]:
    return [f.name for f in dataclasses.fields(RenderOptions) if f.type in (bool, "bool")]


def random_sizes(rng, n):
    """``n`` (width, height) pairs: mostly 1..400 random (odd and even), plus fixed corner
    cases — 1x1, 1xN, Nx1, primes — and sizes with a 0 side (refused)."""
    fixed = [(1, 1), (1, 97), (97, 1), (2, 3), (3, 2), (641, 3), (0, 0), (0, 120), (160, 0),
             (127, 61), (1, 1), (401, 299)]
    sizes = fixed + [tuple(int(v) for v in rng.integers(1, 401, 2)) for _ in range(n - len(fixed))]
    order = rng.permutation(len(sizes))
    return [sizes[i] for i in order]



@pytest.fixture(scope="module")
def house(repo_root):
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions

    return load_scene(repo_root / "assets" / "house.glb", LoadOptions(use_cache=False))


@pytest.fixture
def debug_renderer(ctx, house, monkeypatch):
    monkeypatch.setenv("ARCHWALK_DEBUG", "1")        # every pass checked (read at construction)
    r = Renderer(ctx, RenderOptions(motion_blur=True, shadow_map_size=512))
    assert r.graph.debug
    r.set_scene(house)
    yield r
    r.release()


def test_200_random_sizes_render_or_are_refused(ctx, debug_renderer):
    r = debug_renderer
    rng = np.random.default_rng(SEED)
    camera = Camera(position_m=[0.0, 1.7, 7.5])
    r.render(camera, (160, 120))
    names_at_160 = gldebug.live_gl_names(ctx)
    refused = rendered = 0
    for i, (w, h) in enumerate(random_sizes(rng, N_SIZES)):
        camera = Camera(position_m=[0.02 * i, 1.7, 7.5], yaw_deg=float(i % 7))
        if w == 0 or h == 0:
            # a minimised window's 0-size frame: refused in one clear line, nothing drawn
            with pytest.raises(ValueError, match=rf"frame size {w}x{h} outside 1\.\.\d+"):
                r.render(camera, (w, h))
            refused += 1
        else:
            stats = r.render(camera, (w, h))
            assert stats.size == (w, h)
            rendered += 1
            if i % 10 == 0:
                assert r.read_aov("beauty").shape == (h, w, 3)
                assert r.read_aov("depth").shape == (h, w)
        assert ctx.error == "GL_NO_ERROR", f"size {w}x{h}"
    assert refused == 3 and rendered == N_SIZES - 3
    # the frame graph freed the textures of every size it left
    r.render(Camera(position_m=[0.0, 1.7, 7.5]), (160, 120))
    now = gldebug.live_gl_names(ctx)
    # programs (and their shaders and vertex arrays) are compiled on first use and kept — the
    # lighting pass's variants, motion blur with FXAA folded in — so they may only have grown
    # by that bounded set; every other kind of object is back to its count at 160x120
    cached = ("program", "shader", "vertex_array")
    assert {k: v for k, v in now.items() if k not in cached} == \
        {k: v for k, v in names_at_160.items() if k not in cached}
    assert names_at_160["program"] <= now["program"] <= names_at_160["program"] + 8
    assert r.read_aov("beauty").astype(float).std() > 5.0


def expected_passes(options) -> dict[str, bool]:
    """Which optional passes must run with these options (camera moving, SSAO read by the
    lighting); passes named like their option follow it, SSAO's blur runs with its option
    (at half size without it the lighting pass upsamples the raw AO itself)."""
    want = {"ssao": options.ssao, "fxaa": options.fxaa, "motion_blur": options.motion_blur}
    want["ssao_blur"] = options.ssao and options.ssao_blur
    return want


def test_toggling_every_effect_in_random_order(ctx, debug_renderer):
    r = debug_renderer
    names = bool_options()
    assert {"ssao", "fxaa", "motion_blur", "shadows", "reversed_z"} <= set(names)
    rng = np.random.default_rng(SEED + 1)
    sizes = [(160, 120), (97, 61)]
    seen = {n: set() for n in names}
    for i in range(N_TOGGLES):
        name = names[int(rng.integers(len(names)))]
        setattr(r.options, name, not getattr(r.options, name))
        seen[name].add(getattr(r.options, name))
        camera = Camera(position_m=[0.03 * i, 1.7, 7.5], yaw_deg=float(i % 5))
        stats = r.render(camera, sizes[(i // 10) % 2])       # a resize every 10 frames
        assert ctx.error == "GL_NO_ERROR", f"toggle {i}: {name}"
        for pass_name, on in expected_passes(r.options).items():
            if pass_name == "motion_blur" and i % 10 == 0:
                continue       # no previous frame at this size: motion blur rightly skips
            if pass_name == "fxaa" and "motion_blur" in stats.passes_run:
                # motion blur does FXAA on its still pixels: the FXAA pass is folded into it
                assert (stats.passes_skipped.get("fxaa") == "folded into motion_blur") == on
                continue
            assert (pass_name in stats.passes_run) == on, (i, name, pass_name, stats.passes_run)
        assert (stats.passes_skipped.get("shadow_map") == "disabled") == (not r.options.shadows)
        assert stats.reversed_z == (r.options.reversed_z and r.reversed_z_available)
    assert all(s == {True, False} for s in seen.values()), seen   # each one went both ways
    img = r.read_aov("beauty")
    assert img.shape == (61, 97, 3) or img.shape == (120, 160, 3)


# -- in a window ---------------------------------------------------------------------------
@pytest.mark.window
def test_window_random_sizes_minimised_and_effects(xvfb_display, monkeypatch, tmp_path, house):
    """A real glfw window on Xvfb: 30 random sizes, a 0x0 (minimised) spell at random points
    (emulated: X11 refuses a 0x0 window) and an effect toggled before each resize; the window's
    GL context stays error-free."""
    from archwalk.app.viewer import RunOptions, Viewer
    from archwalk.app.window import GlfwWindow
    from archwalk.settings import Settings

    monkeypatch.setenv("DISPLAY", xvfb_display)
    monkeypatch.setenv("ARCHWALK_SCREENSHOT_DIR", str(tmp_path))
    monkeypatch.setenv("ARCHWALK_DEBUG", "1")
    settings = Settings()
    settings.viewer.width, settings.viewer.height = 160, 120
    settings.viewer.vsync = False
    settings.render.shadow_map_size = 512
    rng = np.random.default_rng(SEED + 2)
    names = bool_options()
    real_size = GlfwWindow.framebuffer_size
    with Viewer(house, settings, RunOptions(), title_name="house.glb") as v:
        assert v.step()
        wctx = v.surface.ctx
        for i in range(N_WINDOW_SIZES):
            name = names[int(rng.integers(len(names)))]
            setattr(v.renderer.options, name, not getattr(v.renderer.options, name))
            size = tuple(int(s) for s in rng.integers(1, 321, 2))
            v.window.set_size(*size)
            for _ in range(100):          # the X server applies the resize asynchronously
                assert v.step()
                if v.surface.size() == size:
                    break
            assert v.surface.size() == size
            assert wctx.error == "GL_NO_ERROR", f"size {size} after toggling {name}"
            if rng.random() < 0.2:
                monkeypatch.setattr(GlfwWindow, "framebuffer_size", lambda self: (0, 0))
                skipped = v.stats.skipped
                for _ in range(3):
                    assert v.step()
                assert v.stats.skipped == skipped + 3
                monkeypatch.setattr(GlfwWindow, "framebuffer_size", real_size)
        w, h = v.surface.size()
        assert v.step()
        assert v.renderer.read_aov("beauty").shape == (h, w, 3)
        assert wctx.error == "GL_NO_ERROR"

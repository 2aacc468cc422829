"""Temporal reprojection of the half-size baked irradiance (gi_irradiance pass,
inc_gi_reproject.glsl): after camera moves, the reprojected irradiance against a fresh
evaluation of the same view by a renderer with no previous frame (the path
tests/test_render_gi.py checks against numpy's `probes.sample`), on plane interiors; which
texels ran the probe lookup (the pass's mark), read back: disocclusions and the refresh tiles
do, a sun or grid change makes every texel do.  Tolerances are relative to the irradiance."""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np
import pytest

import imgcheck
from archwalk.camera import Camera
from archwalk.render.options import RenderOptions
from archwalk.render.passes.gi_irradiance import REFRESH_BAYER, REFRESH_FRAMES, REFRESH_TILE
from archwalk.render.renderer import Renderer
from archwalk.walk.shapes import box_triangles
from test_render_gi import OPTIONS, SUN_EL_DEG, _room_triangles, baked_room, flat_scene, half_res_interior

W, H = 192, 144
# plane interiors after four turns and steps (half-size texels, `_interior_texels`): the
# reprojected irradiance within REL_TOL of the fresh one (largest channel, relative) but for a
# share REL_OVER_SHARE, all within REL_MAX.  Why not 0: a reused value is the bilinear blend of
# the previous texels around the point, ~7 cm apart here (5x coarser than 1280 x 720), blended
# again each frame; measured when written: 0.17 % of the texels over 5 %, the largest 6.3 %.
# The previous camera told 1 deg off gives 5.2 % over 5 % (largest 29 %), 3 deg 32 %.
REL_TOL, REL_OVER_SHARE, REL_MAX = 0.05, 0.01, 0.15
# a disoccluded texel looked up afresh: the fresh renderer's value up to RGB9E5 rounding
FRESH_TOL = 0.002
PILLAR = ((2.0, 0.0, 1.7), (2.4, 3.0, 2.1))    # between the camera and the east wall


def _scene_with_pillar():
    return flat_scene(np.concatenate([_room_triangles(), box_triangles(*PILLAR)]),
                      (0.8, 0.7, 0.6, 1.0))


@pytest.fixture(scope="module")
def room():
    return baked_room(_scene_with_pillar())


def _camera(yaw_deg=60.0, position_m=(0.6, 1.5, 3.4)):
    return Camera(position_m=list(position_m), yaw_deg=yaw_deg, pitch_deg=-10.0, fov_y_deg=80.0)


def _walked(camera, turn_deg, forward_m):
    moved = copy.deepcopy(camera)
    moved.yaw_deg += turn_deg
    moved.position_m = np.asarray(camera.position_m, np.float64) + forward_m * camera.forward()
    return moved


def _renderer(ctx, scene, grid, **options):
    r = Renderer(ctx, RenderOptions(**{**OPTIONS, **options}))
    r.set_scene(scene)
    r.set_irradiance(grid)
    return r


def _gi_pass(r):
    return r.pass_named("gi_irradiance")


def decode_rgb9e5(words: np.ndarray) -> np.ndarray:
    """(..., 3) float of uint32 RGB9E5 words (the GL_RGB9_E5 layout: red in bits 0-8, green
    9-17, blue 18-26, the exponent biased by 15 in 27-31; value = mantissa x 2^(e - 15 - 9))."""
    words = np.asarray(words, np.uint32)
    mantissas = np.stack([(words >> s) & 511 for s in (0, 9, 18)], axis=-1).astype(np.float64)
    return mantissas * np.exp2((words >> 27).astype(np.float64) - 24.0)[..., None]


def _half_irradiance(r) -> np.ndarray:
    """(h, w, 3) float, GL rows (bottom first): the half-size irradiance drawn last (texel q:
    the surface of full-size pixel 2q), which the lighting pass upsamples."""
    tex = _gi_pass(r).half_textures[1]
    raw = np.frombuffer(tex.read(), np.uint32).reshape(tex.height, tex.width)
    return decode_rgb9e5(raw)


def _looked_up(r) -> np.ndarray:
    """(h, w) bool, GL rows (bottom first), half size: the texels whose probe lookup ran in the
    last draw (the mark of the pass's depth target: 1 = look up)."""
    mask = _gi_pass(r).targets.mask
    return np.frombuffer(mask.read(), np.float32).reshape(mask.height, mask.width) > 0.5


def _surface_texels(out) -> np.ndarray:
    """(h, w) bool, GL rows: half-size texels whose pixel 2q sees a surface."""
    ids = out["id"][::-1]            # GL rows
    h, w = (ids.shape[0] + 1) // 2, (ids.shape[1] + 1) // 2
    return ids[: 2 * h: 2, : 2 * w: 2] > 0


def _aovs(r):
    return {name: r.read_aov(name) for name in ("normal", "depth", "id")}


def _points(camera, depth):
    t = math.tan(math.radians(camera.fov_y_deg) / 2.0)
    xs = (2.0 * (np.arange(W) + 0.5) / W - 1.0) * t * W / H
    ys = (1.0 - 2.0 * (np.arange(H) + 0.5) / H) * t
    view = np.stack(np.broadcast_arrays(xs[None, :], ys[:, None], -np.ones((H, W))), axis=-1)
    view = view * np.where(np.isfinite(depth), depth, 0.0)[..., None]
    return view @ camera.rotation_matrix()[:3, :3] + np.asarray(camera.position_m, np.float64)


def _fresh(ctx, scene, grid, camera):
    r = _renderer(ctx, scene, grid)
    try:
        r.render(camera, (W, H))
        return _half_irradiance(r), _aovs(r)
    finally:
        r.release()


def _relative_error(actual, expected, mask):
    err = np.abs(actual - expected).max(axis=-1) / np.maximum(expected.max(axis=-1), 1e-3)
    return err, float((err[mask] > REL_TOL).mean()), float(err[mask].max())


def _walk(ctx, scene, grid, views, tamper=None):
    """The irradiance of a renderer drawn along ``views`` (after each but the last,
    ``tamper(pass)`` if given), with whether the last draw reprojected."""
    r = _renderer(ctx, scene, grid)
    try:
        for k, view in enumerate(views):
            r.render(view, (W, H))
            if tamper is not None and k < len(views) - 1:
                tamper(_gi_pass(r))
        return _half_irradiance(r), _gi_pass(r).reprojected, _looked_up(r)
    finally:
        r.release()


def _interior_texels(out, camera) -> np.ndarray:
    """(h, w) bool, GL rows: texels whose full-size pixels within 2 of pixel 2q all blend
    texels of their own plane only (test_render_gi.half_res_interior): the texels around q
    stand for the same plane, so a reused value there has no edge to lose."""
    interior = half_res_interior(out, _points(camera, out["depth"].astype(np.float64)))[::-1]
    h, w = (H + 1) // 2, (W + 1) // 2
    ok = np.zeros((h, w), bool)
    padded = np.pad(interior, 2, constant_values=False)
    for qy in range(h):
        for qx in range(w):
            y, x = 2 * qy, 2 * qx
            ok[qy, qx] = padded[y: y + 5, x: x + 5].all()
    return ok


def _check_interior(name, actual, fresh, out, camera):
    interior = _interior_texels(out, camera)
    err, over, worst = _relative_error(actual, fresh, interior)
    problems = []
    if interior.sum() < 0.6 * _surface_texels(out).sum():
        problems.append(f"only {int(interior.sum())} interior texels")
    if over > REL_OVER_SHARE or worst > REL_MAX:
        problems.append(f"{over:.4f} of {int(interior.sum())} interior texels over {REL_TOL} "
                        f"relative, largest {worst:.3f}")
    if problems:
        scale = 255.0 / max(float(fresh.max()), 1e-6)
        paths = imgcheck.write_failure_images(name, np.clip(actual[::-1] * scale, 0, 255),
                                              np.clip(fresh[::-1] * scale, 0, 255))
        raise AssertionError(f"{name}: {'; '.join(problems)}; images: "
                             f"{', '.join(str(p) for p in paths)}")


VIEWS = [_camera()]
for _ in range(4):       # 2.5 deg a frame and 1.4 m/s at 30 fps
    VIEWS.append(_walked(VIEWS[-1], 2.5, 1.4 / 30.0))


def test_after_turns_and_steps_the_reprojected_irradiance_is_the_fresh_one(ctx, room):
    scene, grid = room
    actual, reprojected, looked_up = _walk(ctx, scene, grid, VIEWS)
    assert reprojected
    fresh, out = _fresh(ctx, scene, grid, VIEWS[-1])
    surface = _surface_texels(out)
    # most texels were reused (else the test would compare the fresh path with itself)
    assert (looked_up & surface).sum() < 0.3 * surface.sum()
    _check_interior("gi_reprojected_vs_fresh", actual, fresh, out, VIEWS[-1])


def test_a_wrong_previous_camera_fails_the_comparison(ctx, room):
    # the previous frame's camera told 1 deg off: reused values come from other points of the
    # same planes, and the comparison above must see it
    scene, grid = room

    def wrong(gi_pass):
        off = _walked(VIEWS[0], 1.0, 0.0)
        gi_pass.history.rotation = np.array(off.rotation_matrix(), np.float64)

    actual, reprojected, _ = _walk(ctx, scene, grid, VIEWS[:2], tamper=wrong)
    assert reprojected
    fresh, out = _fresh(ctx, scene, grid, VIEWS[1])
    with pytest.raises(AssertionError, match="interior texels over"):
        _check_interior("gi_wrong_previous_camera", actual, fresh, out, VIEWS[1])


def _disoccluded_texels(before, out_before, after, out_after) -> np.ndarray:
    """(h, w) bool, GL rows: texels of ``after`` whose surface point ``before`` did not see:
    projected into ``before``, no pixel within 4 of it lies on the point's plane (5 cm)."""
    pts_b = _points(before, out_before["depth"].astype(np.float64))
    pts_a = _points(after, out_after["depth"].astype(np.float64))
    surface = _surface_texels(out_after)
    h, w = surface.shape
    result = np.zeros_like(surface)
    rot = before.rotation_matrix()[:3, :3]
    t = math.tan(math.radians(before.fov_y_deg) / 2.0)
    for qy, qx in zip(*np.nonzero(surface)):
        row = (H - 1) - min(2 * qy, H - 1)           # image row of GL row 2qy
        col = min(2 * qx, W - 1)
        x, n = pts_a[row, col], out_after["normal"][row, col].astype(np.float64)
        v = rot @ (x - np.asarray(before.position_m, np.float64))
        if v[2] >= 0:
            continue
        u = (v[0] / -v[2] / (t * W / H) + 1.0) * 0.5 * W
        vv = (1.0 - v[1] / -v[2] / t) * 0.5 * H
        c, r = int(u), int(vv)
        if not (4 <= c < W - 4 and 4 <= r < H - 4):
            continue                                 # near or beyond the edge: not asked
        window = pts_b[r - 4: r + 5, c - 4: c + 5]
        ids = out_before["id"][r - 4: r + 5, c - 4: c + 5]
        on_plane = (np.abs((window - x) @ n) < 0.05) & (ids > 0)
        result[qy, qx] = not on_plane.any()
    return result


def test_a_disoccluded_region_is_looked_up_afresh(ctx, room):
    # a step of 0.3 m to the left uncovers the east wall behind the pillar
    scene, grid = room
    before = _camera()
    after = copy.deepcopy(before)
    after.position_m = np.asarray(before.position_m, np.float64) - 0.3 * before.right()
    r = _renderer(ctx, scene, grid)
    try:
        r.render(before, (W, H))
        out_before = _aovs(r)
        stale = _half_irradiance(r)
        r.render(after, (W, H))
        assert _gi_pass(r).reprojected
        out_after = _aovs(r)
        actual = _half_irradiance(r)
        looked_up = _looked_up(r)
    finally:
        r.release()
    fresh, _ = _fresh(ctx, scene, grid, after)
    uncovered = _disoccluded_texels(before, out_before, after, out_after)
    assert uncovered.sum() > 30
    assert looked_up[uncovered].all(), f"{int((~looked_up[uncovered]).sum())} texels reused"
    got, want = actual[uncovered], fresh[uncovered]
    rel = np.abs(got - want).max(axis=-1) / np.maximum(want.max(axis=-1), 1e-3)
    assert rel.max() < FRESH_TOL, f"disoccluded texels off by up to {rel.max():.4f} relative"
    # and the stale value there (what the pillar's texels held) is far from it: reuse would show
    was = stale[uncovered]
    assert np.median(np.abs(was - want).max(axis=-1) / want.max(axis=-1)) > 0.1


def test_a_sun_grid_or_size_change_looks_every_texel_up_afresh(ctx, room):
    scene, grid = room
    turned = _walked(_camera(), 2.0, 0.0)
    r = _renderer(ctx, scene, grid)
    try:
        r.render(_camera(), (W, H))
        r.render(turned, (W, H))
        assert _gi_pass(r).reprojected          # the control: a plain turn reprojects
        surface = _surface_texels(_aovs(r))
        assert (_looked_up(r) & surface).sum() < 0.3 * surface.sum()
        changes = [
            ("sun", lambda: setattr(r, "options", dataclasses.replace(
                r.options, sun_elevation_deg=SUN_EL_DEG + 10.0))),
            ("grid", lambda: r.set_irradiance(grid)),          # a new upload
        ]
        view = turned
        for name, change in changes:
            change()
            view = _walked(view, 2.0, 0.0)
            r.render(view, (W, H))
            assert not _gi_pass(r).reprojected, name
            surface = _surface_texels(_aovs(r))
            assert _looked_up(r)[surface].all(), name
        r.render(_walked(view, 2.0, 0.0), (W + 2, H))
        assert not _gi_pass(r).reprojected, "size"
    finally:
        r.release()


def _refresh_tiles(shape, frame_number) -> np.ndarray:
    """(h, w) bool: the texels of frame ``frame_number``'s refresh tiles (GL rows)."""
    h, w = shape
    ty = (np.arange(h) // REFRESH_TILE) % 4
    tx = (np.arange(w) // REFRESH_TILE) % 4
    bayer = np.array(REFRESH_BAYER)
    return bayer[ty[:, None], tx[None, :]] == frame_number % REFRESH_FRAMES


def test_the_refresh_tiles_cover_every_texel_within_16_frames(ctx, room):
    # the view sways by 0.02 deg: nearly every texel is reused, so what is looked up is the
    # refresh tiles (and the few texels at silhouettes and edges)
    scene, grid = room
    r = _renderer(ctx, scene, grid)
    try:
        r.render(_camera(), (W, H))
        covered = None
        for k in range(REFRESH_FRAMES):
            number = _gi_pass(r).frame_number
            r.render(_camera(yaw_deg=60.0 + (0.02 if k % 2 == 0 else 0.0)), (W, H))
            assert _gi_pass(r).reprojected
            looked_up = _looked_up(r)
            surface = _surface_texels(_aovs(r))
            tiles = _refresh_tiles(surface.shape, number)
            assert looked_up[tiles & surface].all(), k
            assert (looked_up & surface & ~tiles).sum() < 0.05 * surface.sum(), k
            covered = looked_up if covered is None else covered | looked_up
        assert covered[surface].all()
        # a tile stands for a whole number of llvmpipe's 4 x 4 blocks
        assert REFRESH_TILE % 4 == 0
    finally:
        r.release()

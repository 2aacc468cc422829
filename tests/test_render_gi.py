"""The lighting pass with baked bounce light against `archwalk.gi.probes.sample` evaluated in
numpy at each pixel's surface, through the lighting model of tests/imgcheck.py.  The probes are
looked up at half resolution and upsampled by the gi_irradiance pass (inc_gi.glsl,
inc_gi_upsample.glsl), so the comparison has separate tolerances (`assert_half_res_close`)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import imgcheck
from archwalk.camera import Camera
from archwalk.gi.bake import BakeSettings, bake
from archwalk.gi.lights import SunSky
from archwalk.gi.probes import sample
from archwalk.gi.surfaces import LightScene
from archwalk.render.frame import sun_direction
from archwalk.render.options import RenderOptions
from archwalk.render.renderer import Renderer
from archwalk.scene import Material, Primitive, Scene
from archwalk.walk.shapes import box_triangles

# 192 x 144 at 80 deg: one pixel is ~3.5 cm of wall 3 m away (5x coarser than 1280 x 720); at
# 96 x 72 the bilinear blend's error on the grazing ceiling reaches 4 levels at 1 % of the pixels
W, H = 192, 144
# Where the upsample's texels all stand for the pixel's own plane (half_res_interior): the
# blend along the surface against numpy's value at the pixel, 8-bit rounding included.
INTERIOR_TOL, INTERIOR_OVER_SHARE, INTERIOR_MAX = 1.5, 0.005, 3.0
# Elsewhere (surface edges, the image's last row and column): a pixel takes the light of the
# texels on its surface, or of the best-matching texel when none is (a one-pixel sliver:
# another surface's light), so only the mean and a bound are asserted.
EDGE_MEAN, EDGE_MAX = 2.5, 60.0
ALBEDO = np.array([0.8, 0.7, 0.6])
WALL_M = 0.2
SUN_AZ_DEG, SUN_EL_DEG = 90.0, 30.0     # from +x, through the window in the east wall
# shadows off: the sun term is then the analytic sun * cos everywhere; SSAO and FXAA off: the
# pixel is exactly albedo * (sun + baked) of its own G-buffer texel
OPTIONS = dict(sun_azimuth_deg=SUN_AZ_DEG, sun_elevation_deg=SUN_EL_DEG, shadows=False,
               ssao=False, fxaa=False)


def _room_triangles():
    """Solid 0.2 m slabs (outward faces) around the room [0, 4] x [0, 3] x [0, 4], with a
    1.6 m x 1.4 m window in the east (+x) wall."""
    t, x1 = WALL_M, 4.0
    parts = [box_triangles((-t, -t, -t), (x1 + t, 0, 4 + t)),
             box_triangles((-t, 3, -t), (x1 + t, 3 + t, 4 + t)),
             box_triangles((-t, 0, -t), (0, 3, 4 + t)),
             box_triangles((0, 0, -t), (x1, 3, 0)), box_triangles((0, 0, 4), (x1, 3, 4 + t)),
             box_triangles((x1, 0, -t), (x1 + t, 0.8, 4 + t)),
             box_triangles((x1, 2.2, -t), (x1 + t, 3, 4 + t)),
             box_triangles((x1, 0.8, -t), (x1 + t, 2.2, 1.2)),
             box_triangles((x1, 0.8, 2.8), (x1 + t, 2.2, 4 + t))]
    return np.concatenate(parts)


def flat_scene(tris: np.ndarray, rgba) -> Scene:
    """One object "room" of the (T, 3, 3) triangles (scene frame, m), flat-shaded, one material."""
    tris = tris.astype(np.float32)
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    prim = Primitive(tris.reshape(-1, 3), np.repeat(n, 3, axis=0).astype(np.float32), None,
                     np.arange(tris.shape[0] * 3, dtype=np.uint32).reshape(-1, 3), 0)
    return imgcheck.scene_of([("room", [prim])], [Material("plaster", tuple(rgba))])


def baked_room(scene):
    """(scene, the test bake of its 4 x 3 x 4 m room under the test sun)."""
    light = SunSky.from_sun(sun_direction(SUN_AZ_DEG, SUN_EL_DEG))
    grid = bake(LightScene.from_scene(scene), light,
                BakeSettings(rays_per_probe=64, bounces=3), bounds=((0, 0, 0), (4, 3, 4))).grid
    return scene, grid


@pytest.fixture(scope="module")
def room():
    return baked_room(flat_scene(_room_triangles(), (*ALBEDO, 1.0)))


def _camera():
    # inside, near the west wall, looking east-north-east at the window wall, floor and ceiling
    return Camera(position_m=[0.6, 1.5, 3.4], yaw_deg=60.0, pitch_deg=-10.0, fov_y_deg=80.0)


def _render(ctx, scene, grid, camera, *, reset: bool = False):
    r = Renderer(ctx, RenderOptions(**OPTIONS))
    try:
        r.set_scene(scene)
        r.set_irradiance(grid)
        if reset:
            r.set_irradiance(None)
        r.render(camera, (W, H))
        return {name: r.read_aov(name) for name in ("beauty", "normal", "depth", "id")}
    finally:
        r.release()


def _surface_points(camera, depth):
    """(H, W, 3) scene-frame points of the pixels from the depth AOV (view-axis metres)."""
    t = math.tan(math.radians(camera.fov_y_deg) / 2.0)
    xs = (2.0 * (np.arange(W) + 0.5) / W - 1.0) * t * W / H
    ys = (1.0 - 2.0 * (np.arange(H) + 0.5) / H) * t
    view = np.stack(np.broadcast_arrays(xs[None, :], ys[:, None], -np.ones((H, W))), axis=-1)
    view = view * np.where(np.isfinite(depth), depth, 0.0)[..., None]
    view_to_world = camera.rotation_matrix()[:3, :3].T
    return view @ view_to_world.T + np.asarray(camera.position_m, np.float64)


def _rendered_surface(ctx, scene, grid):
    """Render ``grid`` from `_camera`; (outputs, surface mask, the pixels' (H, W, 3) points,
    flat indices of the surface pixels, their points and normals; scene frame)."""
    cam = _camera()
    out = _render(ctx, scene, grid, cam)
    surface = out["id"] > 0
    points = _surface_points(cam, out["depth"].astype(np.float64))
    sel = np.flatnonzero(surface.ravel())
    return (out, surface, points, sel, points.reshape(-1, 3)[sel],
            out["normal"].astype(np.float64).reshape(-1, 3)[sel])


def test_baked_light_matches_numpy_sample_at_the_pixels(ctx, room):
    scene, grid = room
    cam = _camera()
    out = _render(ctx, scene, grid, cam)
    surface = out["id"] > 0
    assert surface.mean() > 0.8        # the view is mostly walls, floor and ceiling
    normals = out["normal"].astype(np.float64)
    points = _surface_points(cam, out["depth"].astype(np.float64))
    sel = np.flatnonzero(surface.ravel())
    n_flat = normals.reshape(-1, 3)[sel]
    baked = sample(grid, points.reshape(-1, 3)[sel], n_flat)
    baked = np.maximum(baked, imgcheck.AMBIENT_FLOOR)
    sun = sun_direction(SUN_AZ_DEG, SUN_EL_DEG)
    cos = np.maximum(n_flat @ sun, 0.0)[:, None]
    albedo = imgcheck.gbuffer_albedo(ALBEDO)
    hdr = albedo * (imgcheck.sun_radiance(sun[1]) * cos + baked)
    expected = np.zeros((H, W, 3))
    expected.reshape(-1, 3)[sel] = imgcheck.to_display(hdr)
    actual = np.where(surface[..., None], out["beauty"].astype(np.float64), 0.0)
    assert_half_res_close(actual, expected, out, points, "gi_baked_vs_sample")
    # and the baked term is not the hemisphere ambient it replaces: the room is darker
    ambient = np.array([imgcheck.ambient(n, sun[1]) for n in n_flat])
    hdr_ambient = albedo * (imgcheck.sun_radiance(sun[1]) * cos + ambient)
    assert float(np.mean(imgcheck.to_display(hdr_ambient) - imgcheck.to_display(hdr))) > 10.0


def _smooth_visibility_field(grid):
    """A visibility field (`archwalk.gi.visfield` layout) on ``grid`` that the shader must read
    node for node: cells west of x = 2 m have no brick (all seen); east of it each node sees
    probes with an odd index sum fully and the others less the farther east it is (1 - 0.95 s,
    s rising smoothly from 0 at x = 2 m to 1 at 3.5 m): the probes' relative weights change a
    lot."""
    from archwalk.gi.visfield import NODE_STEPS, NODES, _cell_probes, cell_counts

    probes, base = _cell_probes(grid.counts)
    counts = np.asarray(grid.counts)
    parity = (np.arange(probes.max() + 1) % counts[0] + np.arange(probes.max() + 1) // counts[0]
              % counts[1] + np.arange(probes.max() + 1) // (counts[0] * counts[1])) % 2
    k = np.arange(NODES)
    kz, ky, kx = np.meshgrid(k, k, k, indexing="ij")
    node_x = grid.origin_m[0] + (base[:, 0, None, None, None] + kx / NODE_STEPS) * grid.spacing_m
    s = np.clip((node_x - 2.0) / 1.5, 0.0, 1.0)
    s = s * s * (3.0 - 2.0 * s)                                        # (cells, kz, ky, kx)
    dim = 1.0 - 0.95 * s[..., None] * (parity[probes] == 0)[:, None, None, None, :]
    east = node_x.reshape(len(base), -1).max(axis=1) > 2.0
    cells = np.full(int(np.prod(cell_counts(counts))), -1, np.int32)
    cells[east] = np.arange(int(east.sum()))
    return cells, np.round(255.0 * dim[east]).astype(np.uint8)


def test_the_visibility_field_weighs_the_probes_on_the_gpu_as_numpy(ctx, room):
    # The field a bake traces (archwalk/gi/visfield.py) is 1 for nearly every tap in this lit
    # room, so a synthetic one checks the shader's brick layout and trilinear blend against
    # `sample`: at the pixels the upsample hands their own lookup unchanged
    # (`own_lookup_pixels`, a quarter of the image) within INTERIOR_TOL levels of 255.  (The
    # upsample between them is the other tests' subject: this field's steep ramp is no
    # irradiance a bake gives.)
    import dataclasses

    scene, grid = room
    cells, bricks = _smooth_visibility_field(grid)
    assert (cells < 0).sum() > 20 and (cells >= 0).sum() > 20
    field = dataclasses.replace(grid, vis_cells=cells, vis_bricks=bricks)
    out, surface, _, sel, p_flat, n_flat = _rendered_surface(ctx, scene, field)
    baked = sample(field, p_flat, n_flat)
    without = sample(dataclasses.replace(grid, vis_cells=None, vis_bricks=None), p_flat, n_flat)
    # the field changes the light by more than the tolerance on many pixels
    sun = sun_direction(SUN_AZ_DEG, SUN_EL_DEG)
    cos = np.maximum(n_flat @ sun, 0.0)[:, None]
    albedo = imgcheck.gbuffer_albedo(ALBEDO)

    def display(e):
        return imgcheck.to_display(albedo * (imgcheck.sun_radiance(sun[1]) * cos
                                             + np.maximum(e, imgcheck.AMBIENT_FLOOR)))

    changed = np.abs(display(baked) - display(without)).max(axis=1)
    assert (changed > 4.0).sum() > 1000, (changed > 4.0).sum()
    own = surface & own_lookup_pixels(H, W)
    expected = np.zeros((H, W, 3))
    expected.reshape(-1, 3)[sel] = display(baked)
    actual = np.where(own[..., None], out["beauty"].astype(np.float64), 0.0)
    expected = np.where(own[..., None], expected, 0.0)
    assert own.sum() > 5000
    imgcheck.assert_close(actual, expected, INTERIOR_TOL, "gi_visibility_field_vs_sample",
                          mask=own)


def test_outside_and_at_the_margin_of_the_grid_the_gpu_blends_to_the_ambient_as_numpy(ctx):
    # A grid over the west strip of the room only (x 0..1.5, the blend to the ambient up to
    # x 2.25): the view east sees pixels inside the grid, in its margin and beyond it.
    from archwalk.gi.probes import cage

    scene = flat_scene(_room_triangles(), (*ALBEDO, 1.0))
    light = SunSky.from_sun(sun_direction(SUN_AZ_DEG, SUN_EL_DEG))
    grid = bake(LightScene.from_scene(scene), light, BakeSettings(rays_per_probe=32, bounces=2),
                bounds=((0, 0, 0), (1.5, 3, 4))).grid
    out, surface, points, sel, p_flat, n_flat = _rendered_surface(ctx, scene, grid)
    share = cage(grid, p_flat, n_flat)[2]
    assert (share == 0).sum() > 1000 and ((share > 0.05) & (share < 0.95)).sum() > 100
    assert (share == 1).sum() > 100
    baked = np.maximum(sample(grid, p_flat, n_flat), imgcheck.AMBIENT_FLOOR)
    sun = sun_direction(SUN_AZ_DEG, SUN_EL_DEG)
    cos = np.maximum(n_flat @ sun, 0.0)[:, None]
    albedo = imgcheck.gbuffer_albedo(ALBEDO)
    expected = np.zeros((H, W, 3))
    expected.reshape(-1, 3)[sel] = imgcheck.to_display(
        albedo * (imgcheck.sun_radiance(sun[1]) * cos + baked))
    actual = np.where(surface[..., None], out["beauty"].astype(np.float64), 0.0)
    assert_half_res_close(actual, expected, out, points, "gi_outside_grid_vs_sample")
    # beyond the margin the pixel is the renderer's own hemisphere ambient (its sky model)
    outside = np.zeros(H * W, bool)
    outside[sel[share == 0]] = True
    ambient = np.array([imgcheck.ambient(n, sun[1]) for n in n_flat[share == 0]])
    hdr = albedo * (imgcheck.sun_radiance(sun[1]) * cos[share == 0] + ambient)
    want = np.zeros((H, W, 3))
    want.reshape(-1, 3)[outside] = imgcheck.to_display(hdr)
    outside = outside.reshape(H, W) & half_res_interior(out, points)
    imgcheck.assert_close(np.where(outside[..., None], actual, 0.0), want, 1.5,
                          "gi_outside_grid_is_ambient", mask=outside)


def test_without_a_grid_the_image_is_the_ambient_one_bit_for_bit(ctx, room):
    scene, grid = room
    cam = _camera()
    r = Renderer(ctx, RenderOptions(**OPTIONS))
    try:
        r.set_scene(scene)
        r.render(cam, (W, H))
        plain = r.read_aov("beauty")
    finally:
        r.release()
    reset = _render(ctx, scene, grid, cam, reset=True)["beauty"]
    imgcheck.assert_close(reset, plain, 0.0, "gi_reset_bit_identical")
    with_gi = _render(ctx, scene, grid, cam)["beauty"]
    assert np.abs(with_gi.astype(int) - plain.astype(int)).max() > 10


# -- archwalk render --gi ---------------------------------------------------------------------
def _write_room_obj(path):
    tris = _room_triangles()
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in tris.reshape(-1, 3)]
    lines += [f"f {3 * i + 1} {3 * i + 2} {3 * i + 3}" for i in range(tris.shape[0])]
    path.write_text("\n".join(lines) + "\n")


def _cli(args, env):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "archwalk", "render", *args], env=env,
                          capture_output=True, text=True, timeout=240)


def _read_pages(path):
    from PIL import Image

    with Image.open(path) as im:
        pages = []
        for i in range(3):
            im.seek(i)
            assert im.mode == "F"
            pages.append(np.array(im, np.float32))
    return np.stack(pages, axis=-1)


def test_render_cli_gi_irradiance_aov_relights_the_beauty_image(tmp_path, subprocess_env):
    import json

    from PIL import Image

    model = tmp_path / "room.obj"
    _write_room_obj(model)
    view = ["--size", "64x48", "--eye", "0.6,1.5,3.4", "--target", "4,1.0,1.2", "--fov", "80",
            "--sun-azimuth", str(SUN_AZ_DEG), "--sun-elevation", str(SUN_EL_DEG),
            "--no-shadows", "--no-ssao", "--no-fxaa", "--gi", "--gi-quality", "low"]
    run = _cli([str(model), "-o", str(tmp_path / "irr.tif"), "--aov", "irradiance", "--stats",
                *view], subprocess_env)
    assert run.returncode == 0, run.stderr
    gi = json.loads(run.stdout)["gi"]
    assert gi["cached"] is False and gi["probes"] > 0 and gi["rays"] > 0 and gi["mrays_per_s"] > 0
    assert gi["visibility_bricks"] > 0 and gi["visibility_mb"] > 0
    for name in ("beauty", "normal", "albedo"):
        run = _cli([str(model), "-o", str(tmp_path / f"{name}.png"), "--aov", name, *view],
                   subprocess_env)
        assert run.returncode == 0, run.stderr
    irradiance = _read_pages(tmp_path / "irr.tif")
    beauty = np.array(Image.open(tmp_path / "beauty.png"), np.float64)
    normal = np.array(Image.open(tmp_path / "normal.png"), np.float64) / 127.5 - 1.0
    albedo = imgcheck.gbuffer_albedo(
        imgcheck.srgb_decode(np.array(Image.open(tmp_path / "albedo.png"), np.float64) / 255.0))
    surface = irradiance.max(axis=-1) > 0
    assert surface.mean() > 0.8
    # where the surface faces away from the sun the GPU's pixel is albedo * baked alone: the CPU
    # AOV must be the GPU's baked term (sunlit pixels add the 8-bit normal PNG's rounding) at
    # the pixels whose GL coordinates are both even, where the half-size lookup is the pixel's
    # own (the blend between them is test_baked_light_matches_numpy_sample_at_the_pixels')
    sun = sun_direction(SUN_AZ_DEG, SUN_EL_DEG)
    away = surface & (normal @ sun < -0.05) & own_lookup_pixels(*surface.shape)
    assert away.sum() > 75
    hdr = albedo[away] * irradiance[away]
    imgcheck.assert_close(beauty[away], imgcheck.to_display(hdr), 1.0, "gi_cli_irradiance_relit")


def test_render_cli_bad_gi_quality_is_one_line(tmp_path, subprocess_env):
    model = tmp_path / "room.obj"
    _write_room_obj(model)
    run = _cli([str(model), "-o", str(tmp_path / "x.png"), "--gi-quality", "ultra"], subprocess_env)
    assert run.returncode == 2
    assert "--gi-quality" in run.stderr and "Traceback" not in run.stderr
    assert len(run.stderr.strip().splitlines()) == 1


def half_res_interior(out, points):
    """(H, W) bool: surface pixels whose every half-size texel of the upsample
    (inc_gi_upsample.glsl: texel t stands for full-size pixel 2t in GL's bottom-up rows; an odd
    coordinate blends texels q and q + 1, an even one takes q) stands for a pixel on the same
    plane: same object, same stored normal, within 1 mm per metre of depth of the pixel's
    plane.  The image's last odd row and column are left out: their texel q + 1 does not exist,
    so the upsample takes q alone, one pixel away."""
    ids, stored = out["id"], out["normal"]        # the normal AOV: the G-buffer's 8-bit decoded
    normals = stored.astype(np.float64)
    h, w = ids.shape
    rows_gl = (h - 1) - np.arange(h)              # GL row of each image row
    depth = out["depth"].astype(np.float64)
    ok = ids > 0
    for axis_taps in ((0, 0), (0, 1), (1, 0), (1, 1)):
        dy, dx = axis_taps
        # the texel's source pixel on each axis: 2 * (p // 2 + d), clamped as the shader does
        qx = np.arange(w) // 2
        qy = rows_gl // 2
        used_x = (np.arange(w) % 2 == 1) | (dx == 0)
        used_y = (rows_gl % 2 == 1) | (dy == 0)
        sx = np.minimum(2 * np.minimum(qx + dx, (w + 1) // 2 - 1), w - 1)
        sy_gl = np.minimum(2 * np.minimum(qy + dy, (h + 1) // 2 - 1), h - 1)
        sy = (h - 1) - sy_gl
        used = used_y[:, None] & used_x[None, :]
        clamped = ((qy + dy) > (h + 1) // 2 - 1)[:, None] | ((qx + dx) > (w + 1) // 2 - 1)[None, :]
        ok &= ~(used & clamped)
        tid = ids[sy][:, sx]
        t_stored = stored[sy][:, sx]
        tp = points[sy][:, sx]
        plane = np.abs(np.sum((tp - points) * normals, axis=-1))
        same = ((tid == ids) & np.all(t_stored == stored, axis=-1)
                & (plane < 1e-3 * np.where(np.isfinite(depth), depth, 0.0)))
        ok &= same | ~used
    return ok


def own_lookup_pixels(h: int, w: int) -> np.ndarray:
    """(h, w) bool, rows top-first: the pixels whose GL column and row are both even, which the
    upsample gives the half-size texel of their own surface unchanged."""
    rows_gl = (h - 1) - np.arange(h)
    return (rows_gl % 2 == 0)[:, None] & (np.arange(w) % 2 == 0)[None, :]


def assert_half_res_close(actual, expected, out, points, name):
    """The half-resolution baked light's tolerances (levels of 255, largest channel): the
    pixels of `own_lookup_pixels` within INTERIOR_TOL, edges included; interior pixels
    (`half_res_interior`) within INTERIOR_TOL but for a share of at most INTERIOR_OVER_SHARE,
    all within INTERIOR_MAX; the other surface pixels EDGE_MEAN on average, all within
    EDGE_MAX."""
    surface = out["id"] > 0
    interior = half_res_interior(out, points)
    edge = surface & ~interior
    err = np.abs(np.asarray(actual, np.float64) - expected).max(axis=-1)
    over = float((err[interior] > INTERIOR_TOL).mean())
    problems = []
    own = surface & own_lookup_pixels(*surface.shape)
    if err[own].max() > INTERIOR_TOL:
        problems.append(f"{int((err[own] > INTERIOR_TOL).sum())} pixels with their own lookup "
                        f"over {INTERIOR_TOL} (largest {err[own].max():.2f})")
    if interior.sum() < 0.8 * surface.sum():
        problems.append(f"only {int(interior.sum())} of {int(surface.sum())} pixels interior")
    if over > INTERIOR_OVER_SHARE or err[interior].max() > INTERIOR_MAX:
        problems.append(f"interior: {over:.4f} of the pixels over {INTERIOR_TOL}, largest "
                        f"{err[interior].max():.2f}")
    if edge.any() and (err[edge].mean() > EDGE_MEAN or err[edge].max() > EDGE_MAX):
        problems.append(f"edges: mean {err[edge].mean():.2f}, largest {err[edge].max():.2f}")
    if problems:
        paths = imgcheck.write_failure_images(name, np.asarray(actual), expected)
        raise AssertionError(f"{name}: {'; '.join(problems)}; images: "
                             f"{', '.join(str(p) for p in paths)}")


def test_the_half_size_lookup_is_cached_while_the_view_stands_still(ctx, room):
    scene, grid = room
    cam = _camera()
    turned = Camera(position_m=cam.position_m, yaw_deg=cam.yaw_deg + 5.0,
                    pitch_deg=cam.pitch_deg, fov_y_deg=cam.fov_y_deg)
    r = Renderer(ctx, RenderOptions(**OPTIONS))
    try:
        r.set_scene(scene)
        r.set_irradiance(grid)
        first = r.render(cam, (W, H))
        image = r.read_aov("beauty")
        # the second frame of a view only upsamples into the full-size texture (the first
        # upsampled in the lighting pass): the same image; from the third the pass is cached
        again = r.render(cam, (W, H))
        assert "gi_irradiance" in first.passes_run and "gi_irradiance" in again.passes_run
        imgcheck.assert_close(r.read_aov("beauty"), image, 0.0, "gi_upsampled_same")
        third = r.render(cam, (W, H))
        assert third.passes_skipped["gi_irradiance"] == "cached: view and grid unchanged"
        imgcheck.assert_close(r.read_aov("beauty"), image, 0.0, "gi_cached_same")
        moved = r.render(turned, (W, H))
        assert "gi_irradiance" in moved.passes_run
        turned_image = r.read_aov("beauty")
        assert np.abs(turned_image.astype(int) - image.astype(int)).max() > 10
        # drawn again for the view it had: reprojected from the turned view (the reused values
        # blended from texels ~7 cm apart: tests/test_render_gi_reprojection.py), so close ...
        back = r.render(cam, (W, H))
        assert "gi_irradiance" in back.passes_run
        assert r.pass_named("gi_irradiance").reprojected
        diff = np.abs(r.read_aov("beauty").astype(int) - image.astype(int)).max(axis=-1)
        assert np.mean(diff > 2) < 0.01 and diff.max() <= 12
        # ... and without the previous frame the same image
        r.render(turned, (W, H))
        r.pass_named("gi_irradiance").reset_history()
        r.render(cam, (W, H))
        imgcheck.assert_close(r.read_aov("beauty"), image, 0.0, "gi_redrawn_same")
        r.set_irradiance(grid)             # a new upload is a new grid: drawn again
        assert "gi_irradiance" in r.render(cam, (W, H)).passes_run
        r.set_irradiance(None)
        assert r.render(cam, (W, H)).passes_skipped["gi_irradiance"] == "no baked grid"
    finally:
        r.release()


def test_render_cli_bakes_no_bounce_light_by_default(tmp_path, subprocess_env):
    """The default mode, window, is the viewer's: a still is drawn with the hemisphere
    ambient (no ``gi`` entry in its stats) unless ``--gi`` asks."""
    import json

    model = tmp_path / "room.obj"
    _write_room_obj(model)
    run = _cli([str(model), "-o", str(tmp_path / "x.png"), "--size", "32x24", "--stats",
                "--no-ssao", "--no-shadows"], subprocess_env)
    assert run.returncode == 0, run.stderr
    assert "gi" not in json.loads(run.stdout)

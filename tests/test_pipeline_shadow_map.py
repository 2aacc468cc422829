"""Sun shadows: a wall's shadow, a window's sunlit patch against an analytic projection of the
hole along the sun direction, no acne on lit planes, and the shadow map cache."""

from __future__ import annotations

import numpy as np
import pytest

import imgcheck
from imgcheck import quad, scene_of
from archwalk.camera import Camera, perspective
from archwalk.render.frame import sun_direction
from archwalk.render.options import RenderOptions
from archwalk.render.renderer import Renderer
from archwalk.scene import AlphaMode, Material

W, H = 320, 240
FLOOR_ALBEDO = np.array([0.7, 0.7, 0.7])



def project(cam, size, p):
    """Pixel (x right, y down from the top, continuous; pixel i covers [i, i + 1)) of point p."""
    w, h = size
    clip = perspective(cam.fov_y_deg, w / h, 0.05, 1000.0) @ cam.rotation_matrix() @ np.r_[
        np.asarray(p, float) - cam.position_m, 1.0]
    ndc = clip[:3] / clip[3]
    return np.array([(ndc[0] * 0.5 + 0.5) * w, (0.5 - ndc[1] * 0.5) * h])


def wall_with_window(z, half_width, height, hole_x, hole_y, material, glass_material=None):
    """A wall in the plane z (normal +Z) from x = -half_width..half_width, y = 0..height, with a
    rectangular hole hole_x = (x0, x1), hole_y = (y0, y1); optionally glass filling the hole."""
    (x0, x1), (y0, y1) = hole_x, hole_y
    def box(xa, xb, ya, yb, m):
        return quad(((xa + xb) / 2, (ya + yb) / 2, z), ((xb - xa) / 2, 0, 0), (0, (yb - ya) / 2, 0), m,
                    uv=False)
    prims = [box(-half_width, x0, 0, height, material), box(x1, half_width, 0, height, material),
             box(x0, x1, 0, y0, material), box(x0, x1, y1, height, material)]
    glass = [box(x0, x1, y0, y1, glass_material)] if glass_material is not None else []
    return prims, glass


def materials():
    return [Material("floor", (*FLOOR_ALBEDO, 1.0), double_sided=True),
            Material("wall", (0.8, 0.8, 0.8, 1.0), double_sided=True),
            Material("glass", (0.6, 0.8, 0.9, 0.3), alpha_mode=AlphaMode.BLEND, double_sided=True)]


def expected_floor(sun_dir, lit: bool):
    n = np.array([0.0, 1.0, 0.0])
    albedo = imgcheck.gbuffer_albedo(FLOOR_ALBEDO)
    if lit:
        return imgcheck.to_display(imgcheck.shade(albedo, n, sun_dir))[1]
    return imgcheck.to_display(albedo * imgcheck.ambient(n, sun_dir[1]))[1]


def inside_patch_px(cam, patch):
    """(H, W): how far (pixels) each pixel centre lies inside the floor quadrilateral ``patch``
    (4 points, file frame, in the order 0, 1, 3, 2 around it) as ``cam`` sees it: > 0 inside,
    < 0 outside (convex: the nearest of the four edges)."""
    quad_px = np.array([project(cam, (W, H), p) for p in patch[[0, 1, 3, 2]]])
    yy, xx = np.mgrid[0:H, 0:W] + 0.5
    pts = np.stack([xx, yy], axis=-1)
    signed = []
    for i in range(4):
        a, b = quad_px[i], quad_px[(i + 1) % 4]
        edge = b - a
        normal = np.array([-edge[1], edge[0]]) / np.linalg.norm(edge)
        signed.append((pts - a) @ normal)
    signed = np.stack(signed)
    signed *= np.sign(np.median(signed[:, H // 2, W // 2]))  # inside positive
    return signed.min(axis=0)


def render_beauty(ctx, scene, cam, **opts):
    opts.setdefault("fxaa", False)
    opts.setdefault("ssao", False)    # AO darkens contacts: not what these tests look at
    r = Renderer(ctx, RenderOptions(**opts))
    try:
        r.set_scene(scene)
        stats = r.render(cam, (W, H))
        return r.read_aov("beauty").astype(np.float64), r.read_aov("id"), stats
    finally:
        r.release()


AZ, EL = 20.0, 50.0
HOLE_X, HOLE_Y = (-0.6, 0.4), (1.0, 1.8)


def window_scene():
    floor = quad((0, 0, 0), (6, 0, 0), (0, 0, -6), 0, uv=False)
    wall, glass = wall_with_window(-2.0, 6.0, 3.0, HOLE_X, HOLE_Y, 1, glass_material=2)
    return scene_of([("floor", [floor]), ("wall", wall), ("glass", glass)], materials())


def test_wall_shadows_the_floor_behind_it_and_not_the_floor_in_the_sun(ctx):
    sun = sun_direction(AZ, EL)
    cam = Camera.look_at([0.5, 5.0, 5.0], [0.0, 0.0, 0.0])
    img, ids, stats = render_beauty(ctx, window_scene(), cam, sun_azimuth_deg=AZ, sun_elevation_deg=EL)
    assert "shadow_map" in stats.passes_run
    # the wall (y 0..3 at z = -2) shades the floor up to 3 / tan(EL) metres from its foot, along
    # the sun's horizontal direction; far from the window:
    reach = 3.0 / np.tan(np.radians(EL))
    horizontal = -sun[[0, 2]] / np.linalg.norm(sun[[0, 2]])
    foot = np.array([3.0, 0.0, -2.0])
    shadowed = foot + np.r_[horizontal[0], 0, horizontal[1]] * 0.5 * reach
    lit = foot + np.r_[horizontal[0], 0, horizontal[1]] * 1.5 * reach
    at_foot = foot + np.r_[horizontal[0], 0, horizontal[1]] * 0.03   # no peter-panning: 3 cm
    for point, is_lit in ((shadowed, False), (lit, True), (at_foot, False)):
        x, y = project(cam, (W, H), point).astype(int)
        assert ids[y, x] == 1, f"pixel {x},{y} is not the floor"
        imgcheck.assert_close(img[y, x, 1], expected_floor(sun, is_lit), 1.5,
                              f"floor_{'lit' if is_lit else 'shadowed'}")


def test_window_casts_a_patch_of_the_predicted_shape(ctx):
    sun = sun_direction(AZ, EL)
    # look almost straight down on the predicted patch: ~1.3 cm per pixel
    corners = np.array([[x, y, -2.0] for x in HOLE_X for y in HOLE_Y])
    patch = corners - sun[None, :] * (corners[:, 1:2] / sun[1])       # along -sun to y = 0
    centre = patch.mean(axis=0)
    cam = Camera(position_m=centre + [0, 3.0, 0.05], yaw_deg=0.0, pitch_deg=-89.0, fov_y_deg=60)
    img, ids, _ = render_beauty(ctx, window_scene(), cam, sun_azimuth_deg=AZ, sun_elevation_deg=EL)
    lit_value, dark_value = expected_floor(sun, True), expected_floor(sun, False)
    floor = ids == 1
    lit = floor & (img[..., 1] > 0.5 * (lit_value + dark_value))
    inside_depth = inside_patch_px(cam, patch)
    predicted = inside_depth > 0
    assert predicted.sum() > 2000, "the patch should cover thousands of pixels"
    # compare near the patch only (beyond the wall's shadow the floor is lit too), and away
    # from the boundary (> 2 px) the image must agree with the prediction exactly
    region = floor & (inside_depth > -15.0)
    lit &= region
    sure = np.abs(inside_depth) > 2.0
    wrong = (lit != predicted) & sure & region
    imgcheck.assert_true(int(wrong.sum()) == 0, f"{int(wrong.sum())} pixels disagree with the "
                         "ray-cast patch more than 2 px from its edge", "window_patch", img.astype(np.uint8))
    # and its area and centroid match within a pixel's worth
    area_ratio = lit.sum() / predicted.sum()
    assert abs(area_ratio - 1.0) < 0.03, area_ratio
    cy, cx = np.argwhere(lit).mean(axis=0) + 0.5
    py, px = np.argwhere(predicted).mean(axis=0) + 0.5
    assert np.hypot(cx - px, cy - py) < 1.0, ((cx, cy), (px, py))


@pytest.mark.parametrize("elevation", [12.0, 45.0, 80.0])
def test_no_acne_on_a_lit_floor_ramp_and_wall(ctx, elevation):
    # a big floor (texels ~2 cm), a 20-degree ramp and a wall facing the sun; nothing occludes
    floor = quad((0, 0, 0), (20, 0, 0), (0, 0, -20), 0, uv=False)
    c, s = np.cos(np.radians(20)), np.sin(np.radians(20))
    ramp = quad((-3, 0.6, -4), (1.5, 0, 0), (0, 1.5 * s, -1.5 * c), 0, uv=False)
    wall = quad((3, 1.5, -6), (1.5, 0, 0), (0, 1.5, 0), 0, uv=False)     # normal +Z
    scene = scene_of([("floor", [floor]), ("ramp", [ramp]), ("wall", [wall])], materials())
    sun = sun_direction(180.0, elevation)       # from the south (+Z): everything faces it
    cam = Camera.look_at([0, 4, 6], [0, 0, -4])
    img, ids, stats = render_beauty(ctx, scene, cam, sun_azimuth_deg=180, sun_elevation_deg=elevation)
    assert "shadow_map" in stats.passes_run
    for object_id, normal in ((1, [0, 1, 0]), (2, [0, c, s]), (3, [0, 0, 1])):
        mask = ids == object_id
        if object_id == 1:
            # the floor south of the ramp and the wall (their shadows fall north, to -Z)
            near_rows = int(np.ceil(project(cam, (W, H), [0.0, 0.0, -2.4])[1]))
            mask[:near_rows] = False
        # stay 2 px inside the object: its silhouette edges are not the question here
        inner = mask.copy()
        for axis in (0, 1):
            for shift in (-2, 2):
                inner &= np.roll(mask, shift, axis=axis)
        values = img[inner][:, 1]
        assert len(values) > 200
        expected = imgcheck.to_display(imgcheck.shade(imgcheck.gbuffer_albedo(FLOOR_ALBEDO),
                                                      np.array(normal, float), sun))[1]
        assert values.std() < 0.6, f"object {object_id}: brightness std {values.std():.2f} (acne)"
        imgcheck.assert_close(values, expected, 1.5, f"acne_{object_id}_el{elevation:g}")


BALL_CENTRE_M, BALL_RADIUS_M = np.array([0.0, 0.8, -2.5]), 0.6


def dense_ball_scene():
    """A smooth dense sphere (subdivided icosahedron, 20480 triangles, smoothed normals) like a
    rounded bush from a foliage export, over a 40 m floor (so the map's texels are ~2.8 cm)."""
    import trimesh
    from archwalk.loaders.normals import compute_normals
    from archwalk.scene import Primitive

    ico = trimesh.creation.icosphere(subdivisions=5, radius=BALL_RADIUS_M)
    pos, nrm, _, idx = compute_normals(ico.vertices + BALL_CENTRE_M, ico.faces.astype(np.int64), 60.0)
    ball = Primitive(positions=pos.astype(np.float32), normals=nrm.astype(np.float32), uvs=None,
                     indices=idx.astype(np.uint32).reshape(-1, 3), material=1)
    floor = quad((0, 0, 0), (20, 0, 0), (0, 0, -20), 0, uv=False)
    return scene_of([("floor", [floor]), ("ball", [ball])], materials())


def sphere_normals_per_pixel(cam, size):
    """Analytic outward unit normal of the ideal sphere seen in each pixel centre, and a mask of
    the pixels whose ray hits it (ray-sphere intersection; the mesh's facets deviate < 0.1 mm)."""
    w, h = size
    f = 1.0 / np.tan(np.radians(cam.fov_y_deg) / 2.0)
    x = ((np.arange(w) + 0.5) / w * 2.0 - 1.0) * (w / h) / f
    y = (1.0 - (np.arange(h) + 0.5) / h * 2.0) / f
    gx, gy = np.meshgrid(x, y)
    view_dirs = np.stack([gx, gy, -np.ones_like(gx)], axis=-1)
    dirs = view_dirs @ cam.rotation_matrix()[:3, :3]        # view -> scene (orthonormal)
    dirs /= np.linalg.norm(dirs, axis=-1, keepdims=True)
    oc = cam.position_m - BALL_CENTRE_M
    b = dirs @ oc
    disc = b * b - (oc @ oc - BALL_RADIUS_M ** 2)
    t = -b - np.sqrt(np.maximum(disc, 0.0))
    normals = (cam.position_m + dirs * t[..., None] - BALL_CENTRE_M) / BALL_RADIUS_M
    return normals, disc > 0.0


@pytest.mark.parametrize("azimuth, elevation", [(200.0, 8.0), (135.0, 40.0), (90.0, 60.0),
                                                (60.0, 75.0)])
def test_no_acne_on_the_lit_side_of_a_dense_smooth_ball(ctx, azimuth, elevation):
    # a convex object cannot shadow its own sunlit side: every pixel of the ball whose normal
    # faces the sun (by more than the terminator margin) must look as it does without shadows
    scene = dense_ball_scene()
    cam = Camera.look_at([0.0, 1.2, 0.0], BALL_CENTRE_M)
    opts = dict(sun_azimuth_deg=azimuth, sun_elevation_deg=elevation)
    shadowed, ids, stats = render_beauty(ctx, scene, cam, **opts)
    unshadowed, _, _ = render_beauty(ctx, scene, cam, shadows=False, **opts)
    assert "shadow_map" in stats.passes_run
    normals, on_sphere = sphere_normals_per_pixel(cam, (W, H))
    ball = ids == 2
    inner = ball & on_sphere                 # 2 px inside the silhouette: edges are not the question
    for axis in (0, 1):
        for shift in (-2, 2):
            inner &= np.roll(ball, shift, axis=axis)
    lit_side = inner & (normals @ sun_direction(azimuth, elevation) > 0.05)
    assert lit_side.sum() > 2000
    imgcheck.assert_close(shadowed[..., :3], unshadowed[..., :3], 1.5,
                          f"ball_acne_az{azimuth:g}_el{elevation:g}", mask=lit_side)


def test_shadow_map_is_cached_until_the_sun_or_the_scene_changes(ctx):
    r = Renderer(ctx, RenderOptions(sun_azimuth_deg=AZ, sun_elevation_deg=EL, ssao=False))
    try:
        r.set_scene(window_scene())
        cam = Camera.look_at([0.5, 5.0, 5.0], [0.0, 0.0, 0.0])
        first = r.render(cam, (W, H))
        assert "shadow_map" in first.passes_run
        again = r.render(cam, (W, H))
        assert again.passes_skipped.get("shadow_map", "").startswith("cached"), again.passes_skipped
        moved = r.render(Camera.look_at([1.5, 4.0, 5.0], [0.0, 0.0, 0.0]), (W // 2, H // 2))
        assert "shadow_map" in moved.passes_skipped, "camera and size must not redraw the map"
        assert r.shadow_pass.renders == 1
        r.options.sun_elevation_deg = EL + 1.0
        assert "shadow_map" in r.render(cam, (W, H)).passes_run
        r.set_scene(window_scene())
        assert "shadow_map" in r.render(cam, (W, H)).passes_run
        assert r.shadow_pass.renders == 3
    finally:
        r.release()


def test_no_shadows_lights_the_shadowed_floor(ctx):
    sun = sun_direction(AZ, EL)
    cam = Camera.look_at([0.5, 5.0, 5.0], [0.0, 0.0, 0.0])
    img, ids, stats = render_beauty(ctx, window_scene(), cam, sun_azimuth_deg=AZ,
                                    sun_elevation_deg=EL, shadows=False)
    assert stats.passes_skipped.get("shadow_map") == "disabled"
    reach = 3.0 / np.tan(np.radians(EL))
    horizontal = -sun[[0, 2]] / np.linalg.norm(sun[[0, 2]])
    point = np.array([3.0, 0.0, -2.0]) + np.r_[horizontal[0], 0, horizontal[1]] * 0.5 * reach
    x, y = project(cam, (W, H), point).astype(int)
    imgcheck.assert_close(img[y, x, 1], expected_floor(sun, True), 1.5, "floor_no_shadows")


def test_fit_is_tight_texel_snapped_and_camera_independent():
    from archwalk.render.projection import box_corners
    from archwalk.render.shadow_fit import fit_shadow_box

    rng = np.random.default_rng(3)
    lo = rng.uniform(-10, 10, (20, 3))
    hi = lo + rng.uniform(0.1, 3.0, (20, 3))
    sun = sun_direction(37.0, 28.0)
    fit = fit_shadow_box(lo, hi, sun, 1024)
    clip = box_corners(lo, hi).reshape(-1, 3)
    clip = np.c_[clip, np.ones(len(clip))] @ fit.scene_to_clip().T
    assert np.all(np.abs(clip[:, :3]) <= 1.0)                    # every caster inside the box
    # tight: the casters span the window's larger side up to the margins (1 % + 2 texels)
    span = clip[:, :2].max(axis=0) - clip[:, :2].min(axis=0)
    assert span.max() > 2.0 * (1 - 0.012 - 4.0 / 1024)
    # the window centre sits on whole texels of light space
    k = fit.offset_xy_m / fit.texel_m
    assert np.allclose(k, np.round(k), atol=1e-6)


def test_bad_sizes_from_a_settings_file_are_coerced(ctx):
    cam = Camera.look_at([0.5, 5.0, 5.0], [0.0, 0.0, 0.0])
    r = Renderer(ctx, RenderOptions(shadow_map_size=3, motion_blur=True, motion_blur_samples=10**6,
                                    motion_blur_shutter=float("nan"), ssao=False))
    try:
        r.set_scene(window_scene())
        stats = r.render(cam, (W // 4, H // 4))
        assert "shadow_map" in stats.passes_run and r.shadow_pass.size_px == 512
        r.render(Camera.look_at([0.6, 5.0, 5.0], [0.0, 0.0, 0.0]), (W // 4, H // 4))
        assert r.pass_named("motion_blur").samples == 64
    finally:
        r.release()

"""While the sun moves, the whole-site shadow map draws only the casters that can shade what the
frame sees beyond the near map (render/shadow_receivers.py): the test never leaves out a caster
that a ray from a visible receiver towards the sun hits, a tower behind the camera still shades
the ground in view while the sun moves (against a ray-cast reference), a caster whose shadow
falls out of view is left out, and the still frame after the move is the same bit for bit."""

from __future__ import annotations

import numpy as np

import imgcheck
from imgcheck import quad, scene_of
from archwalk.camera import Camera, perspective
from archwalk.render.frame import sun_direction
from archwalk.render.options import RenderOptions
from archwalk.render.renderer import Renderer
from archwalk.render.shadow_fit import fit_near_window, fit_shadow_box
from archwalk.render.shadow_receivers import (NEAR_REACH_TEXELS, WHOLE_REACH_TEXELS,
                                              ReceiverRegion, frustum_corners)
from archwalk.scene import Material

W, H = 128, 96
TOWER = ((0.0, 0.0, 20.0), (4.0, 40.0, 24.0))      # behind the camera, its shadow in view
SHED = ((150.0, 0.0, 150.0), (160.0, 10.0, 160.0))  # its shadow falls out of view
SUN_AZ, SUN_EL = 180.0, 35.0                         # the sun in the south (+Z): shadows to -Z


def ray_hits_boxes(points, direction, lo, hi):
    """(N, K) bool: the ray from each of ``points`` ((N, 3)) along ``direction`` meets box k
    (slab test, t > 0)."""
    d = np.where(np.abs(direction) < 1e-12, 1e-12, direction)
    t0 = (lo[None] - points[:, None]) / d
    t1 = (hi[None] - points[:, None]) / d
    near = np.minimum(t0, t1).max(axis=2)
    far = np.maximum(t0, t1).min(axis=2)
    return (far >= np.maximum(near, 0.0)) & (far > 0.0)


def test_no_caster_that_shades_a_visible_receiver_is_left_out():
    rng = np.random.default_rng(7)
    left_out = 0
    for case in range(16):
        bounds_lo, bounds_hi = np.array([-100.0, 0.0, -100.0]), np.array([100.0, 30.0, 100.0])
        centre = rng.uniform(-60.0, 60.0, 3) * [1.0, 0.0, 1.0]
        lo = centre + rng.uniform(-40.0, 40.0, (150, 3)) * [1.0, 0.0, 1.0]
        lo[:, 1] = rng.uniform(0.0, 10.0, 150)
        hi = lo + rng.uniform(0.5, 12.0, (150, 3))
        sun = sun_direction(rng.uniform(0.0, 360.0), rng.uniform(10.0, 80.0))
        whole = fit_shadow_box(np.vstack([lo, [bounds_lo]]), np.vstack([hi, [bounds_hi]]), sun,
                               512)
        eye = np.array([rng.uniform(-50, 50), rng.uniform(1.5, 20.0), rng.uniform(-50, 50)])
        near = fit_near_window(whole, eye, 10.0) if case % 2 else None
        cam = Camera(position_m=eye, yaw_deg=rng.uniform(0, 360), pitch_deg=rng.uniform(-40, 10),
                     fov_y_deg=60.0)
        view = cam.view_matrix_relative(np.zeros(3))
        corners = frustum_corners(view, 60.0, 4.0 / 3.0, 0.1, 150.0)
        region = ReceiverRegion(whole, near, corners, bounds_lo, bounds_hi)
        keep = region.casts(lo, hi)
        # receivers: points of the frustum inside the bounds (NDC sampled, depth uniform)
        ndc = rng.uniform(-1.0, 1.0, (3000, 3))
        inv = np.linalg.inv(perspective(60.0, 4.0 / 3.0, 0.1, 150.0) @ view)
        h = np.column_stack([ndc, np.ones(len(ndc))]) @ inv.T
        p = h[:, :3] / h[:, 3:]
        p = p[np.all((p >= bounds_lo) & (p <= bounds_hi), axis=1)]
        if near is not None:        # those the near map serves: well inside its window
            q = (p - near.centre_m) @ near.rotation.T
            inner = near.half_side_m - (WHOLE_REACH_TEXELS * whole.texel_m
                                        + NEAR_REACH_TEXELS * near.texel_m)
            p = p[~np.all(np.abs(q[:, :2] - near.offset_xy_m) <= inner, axis=1)]
        shades = ray_hits_boxes(p, sun, lo, hi).any(axis=0)
        assert not np.any(shades & ~keep), f"case {case}: a caster shading a receiver left out"
        # every receiver's lookup lies in the part of the map that is drawn
        x, y, w, h_px = region.texel_rect()
        q = (p - whole.centre_m) @ whole.rotation.T
        t = (q[:, :2] - whole.offset_xy_m) / whole.texel_m + 0.5 * whole.size_px
        assert np.all((t[:, 0] >= x) & (t[:, 0] <= x + w) & (t[:, 1] >= y) & (t[:, 1] <= y + h_px))
        left_out += int((~keep).sum())
    assert left_out > 500, "the test leaves (almost) nothing out: it would prove nothing"


def box_prims(box, material):
    (x0, y0, z0), (x1, y1, z1) = box
    c = ((x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2)
    h = ((x1 - x0) / 2, (y1 - y0) / 2, (z1 - z0) / 2)
    prims = [quad((c[0], c[1], c[2] + s * h[2]), (h[0], 0, 0), (0, h[1], 0), material, uv=False)
             for s in (-1, 1)]
    prims += [quad((c[0] + s * h[0], c[1], c[2]), (0, 0, h[2]), (0, h[1], 0), material, uv=False)
              for s in (-1, 1)]
    return prims + [quad((c[0], y1, c[2]), (h[0], 0, 0), (0, 0, -h[2]), material, uv=False)]


def site():
    ground = quad((0, 0, 0), (200.0, 0, 0), (0, 0, -200.0), 0, uv=False)
    return scene_of([("ground", [ground]), ("tower", box_prims(TOWER, 1)),
                     ("shed", box_prims(SHED, 1))],
                    [Material("ground", (0.7, 0.7, 0.7, 1.0), double_sided=True),
                     Material("tower", (0.8, 0.8, 0.8, 1.0), double_sided=True)])


def ground_points(cam):
    """(H, W, 3) where each pixel centre's ray meets y = 0 (file frame) and (H, W) whether it
    does in front of the camera."""
    inv = np.linalg.inv(perspective(cam.fov_y_deg, W / H, 0.05, 1000.0) @ cam.rotation_matrix())
    x = (np.arange(W) + 0.5) / W * 2.0 - 1.0
    y = 1.0 - (np.arange(H) + 0.5) / H * 2.0
    nx, ny = np.meshgrid(x, y)
    far = np.stack([nx, ny, np.ones_like(nx), np.ones_like(nx)], -1) @ inv.T
    d = far[..., :3] / far[..., 3:]
    t = -cam.position_m[1] / d[..., 1]
    return cam.position_m + t[..., None] * d, t > 0


def test_a_caster_out_of_view_still_shades_the_view_while_the_sun_moves(ctx):
    cam = Camera(position_m=np.array([2.0, 30.0, 0.0]), yaw_deg=0.0, pitch_deg=-45.0,
                 fov_y_deg=60.0)
    opts = dict(ssao=False, fxaa=False, lod_pixel_error=0.0, shadow_distance_m=5.0,
                sun_azimuth_deg=SUN_AZ, sun_elevation_deg=SUN_EL)
    r = Renderer(ctx, RenderOptions(**opts))
    try:
        r.set_scene(site())
        shadow = r.shadow_pass
        r.render(cam, (W, H))                               # the sun at rest: the full map
        r.options.sun_azimuth_deg = SUN_AZ + 0.5            # the sun moved since the last frame
        r.render(cam, (W, H))
        assert shadow.whole.key[5] and shadow.near.fit is not None
        assert shadow.moving_culled >= 5, "the shed (5 quads) casts out of view: left out"
        band_m = 4.0 * shadow.whole.fit.texel_m             # PCF and normal offset: 3 texels
        moving = r.read_aov("beauty").astype(np.float64)
        ids = r.read_aov("id")
        r.render(cam, (W, H))                               # at rest again: the full map
        assert not shadow.whole.key[5]
        still = r.read_aov("beauty").astype(np.float64)
    finally:
        r.release()
    fresh = Renderer(ctx, RenderOptions(**dict(opts, sun_azimuth_deg=SUN_AZ + 0.5)))
    try:
        fresh.set_scene(site())
        fresh.render(cam, (W, H))
        imgcheck.assert_close(still, fresh.read_aov("beauty").astype(np.float64), 0.0,
                              "still frame after the sun moved")
    finally:
        fresh.release()
    # ray-cast reference: ground pixels certainly in the tower's shadow, or certainly lit
    # (the same answer within 4 texels of the moving map all around)
    sun = sun_direction(SUN_AZ + 0.5, SUN_EL)
    g, ahead = ground_points(cam)
    ground = (ids == 1) & ahead
    lo, hi = np.array([TOWER[0]]), np.array([TOWER[1]])
    votes = []
    for dx in (-band_m, 0.0, band_m):
        for dz in (-band_m, 0.0, band_m):
            pts = (g + [dx, 0.0, dz]).reshape(-1, 3)
            votes.append(ray_hits_boxes(pts, sun, lo, hi)[:, 0].reshape(H, W))
    votes = np.array(votes)
    dark, lit = ground & votes.all(axis=0), ground & ~votes.any(axis=0)
    assert dark.sum() > 30 and lit.sum() > 1000, "the view must show the tower's shadow"
    lit_value = np.median(still[lit][:, 1])
    for name, img in (("moving sun", moving), ("still", still)):
        wrong = (dark & (img[..., 1] > 0.6 * lit_value)) | (lit & (img[..., 1] < 0.9 * lit_value))
        imgcheck.assert_true(int(wrong.sum()) == 0,
                             f"{name}: {int(wrong.sum())} ground pixels against the ray-cast "
                             "shadow of a tower out of view", f"receivers {name}", img)

"""Sun shadows on a wide site: a second, near shadow map around the visitor keeps its texel at
``2 * shadow_distance_m / size`` whatever the site's width (the window's sunlit patch keeps its
ray-cast shape there), the whole-site map still shades what lies beyond, the near map is drawn
again only when the visitor has walked a step of it, and a single building keeps one map."""

from __future__ import annotations

from contextlib import contextmanager

import numpy as np
import pytest
from imgcheck import quad, scene_of
from test_pipeline_shadow_map import (AZ, EL, HOLE_X, HOLE_Y, H, W, expected_floor,
                                      inside_patch_px, materials, project, wall_with_window,
                                      window_scene)

import imgcheck
from archwalk.camera import Camera
from archwalk.render.frame import sun_direction
from archwalk.render.options import RenderOptions
from archwalk.render.renderer import Renderer

SITE_HALF_M = 200.0
FAR_BOX = ((140.0, 0.0, 140.0), (150.0, 10.0, 150.0))     # a tall shed at the site's far corner


def wide_site():
    """The window wall of test_pipeline_shadow_map on a 400 m square of ground, with a shed far
    away: the whole site's shadow map has 20 cm texels."""
    ground = quad((0, 0, 0), (SITE_HALF_M, 0, 0), (0, 0, -SITE_HALF_M), 0, uv=False)
    wall, glass = wall_with_window(-2.0, 6.0, 3.0, HOLE_X, HOLE_Y, 1, glass_material=2)
    (x0, y0, z0), (x1, y1, z1) = FAR_BOX
    c, h = ((x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2), ((x1 - x0) / 2, (y1 - y0) / 2, (z1 - z0) / 2)
    shed = [quad((c[0], c[1], c[2] + s * h[2]), (h[0], 0, 0), (0, h[1], 0), 1, uv=False)
            for s in (-1, 1)]
    shed += [quad((c[0] + s * h[0], c[1], c[2]), (0, 0, h[2]), (0, h[1], 0), 1, uv=False)
             for s in (-1, 1)]
    shed += [quad((c[0], y1, c[2]), (h[0], 0, 0), (0, 0, -h[2]), 1, uv=False)]
    return scene_of([("ground", [ground]), ("wall", wall), ("glass", glass), ("shed", shed)],
                    materials())


def patch_camera(sun):
    corners = np.array([[x, y, -2.0] for x in HOLE_X for y in HOLE_Y])
    patch = corners - sun[None, :] * (corners[:, 1:2] / sun[1])       # along -sun to y = 0
    cam = Camera(position_m=patch.mean(axis=0) + [0, 3.0, 0.05], yaw_deg=0.0, pitch_deg=-89.0,
                 fov_y_deg=60)
    return cam, patch


def patch_agreement(img, ids, cam, patch, sun, band_px=2.0):
    """(pixels wrong more than ``band_px`` from the predicted patch's edge, lit area /
    predicted)."""
    lit_value, dark_value = expected_floor(sun, True), expected_floor(sun, False)
    floor = ids == 1
    lit = floor & (img[..., 1] > 0.5 * (lit_value + dark_value))
    inside = inside_patch_px(cam, patch)
    predicted = inside > 0
    region = floor & (inside > -15.0)
    lit &= region
    wrong = (lit != predicted) & (np.abs(inside) > band_px) & region
    return int(wrong.sum()), lit.sum() / predicted.sum()


def render(ctx, scene, cam, **opts):
    r = Renderer(ctx, RenderOptions(sun_azimuth_deg=AZ, sun_elevation_deg=EL, ssao=False,
                                    fxaa=False, **opts))
    try:
        r.set_scene(scene)
        r.render(cam, (W, H))
        near = r.shadow_pass.near.fit
        return (r.read_aov("beauty").astype(np.float64), r.read_aov("id"),
                r.shadow_pass.fit.texel_m, None if near is None else near.texel_m)
    finally:
        r.release()


def test_the_near_map_keeps_the_windows_patch_sharp_on_a_wide_site(ctx):
    sun = sun_direction(AZ, EL)
    cam, patch = patch_camera(sun)
    img, ids, whole_texel_m, near_texel_m = render(ctx, wide_site(), cam)
    assert near_texel_m == pytest.approx(2 * 30.0 / 2048, rel=0.02)   # 3 cm
    assert whole_texel_m > 0.19                                      # the whole site: 20 cm
    # The PCF tent spans +-1.5 texels: an edge is sure that much (in pixels) from the patch's.
    pixel_m = 2.0 * 3.0 * np.tan(np.radians(30.0)) / H
    band_px = 1.5 * near_texel_m / pixel_m + 1.0
    wrong, area = patch_agreement(img, ids, cam, patch, sun, band_px)
    imgcheck.assert_true(wrong == 0 and abs(area - 1.0) < 0.12,
                         f"near map: {wrong} pixels wrong, area ratio {area:.3f}",
                         "near_shadow_patch", img.astype(np.uint8))
    # One map over the whole site (the distance as wide as the site): the patch blurs.
    img1, ids1, _, near1 = render(ctx, wide_site(), cam, shadow_distance_m=1000.0)
    assert near1 is None
    wrong1, area1 = patch_agreement(img1, ids1, cam, patch, sun, band_px)
    assert wrong1 > 500 and area1 > 1.3, (wrong1, area1)


def test_the_whole_map_shades_beyond_the_near_window(ctx):
    """The shed 200 m from the visitor's window still casts its shadow (from the site's map)."""
    sun = sun_direction(AZ, EL)
    (x0, _, z0), (x1, y1, z1) = FAR_BOX
    reach = y1 / np.tan(np.radians(EL))
    horizontal = -sun[[0, 2]] / np.linalg.norm(sun[[0, 2]])
    foot = np.array([(x0 + x1) / 2, 0.0, (z0 + z1) / 2])
    in_shadow = foot + np.r_[horizontal[0], 0, horizontal[1]] * (0.6 * reach + 5.0)
    cam = Camera(position_m=in_shadow + [0, 6.0, 0.05], yaw_deg=0.0, pitch_deg=-89.0)
    r = Renderer(ctx, RenderOptions(sun_azimuth_deg=AZ, sun_elevation_deg=EL, ssao=False,
                                    fxaa=False))
    try:
        r.set_scene(wide_site())
        r.render(Camera.look_at([0.5, 5.0, 5.0], [0.0, 0.0, 0.0]), (W, H))   # the near map here
        near_before = r.shadow_pass.near.fit
        r.render(cam, (W, H))
        img, ids = r.read_aov("beauty").astype(np.float64), r.read_aov("id")
        assert r.shadow_pass.near.fit is not near_before       # it followed the visitor
        x, y = project(cam, (W, H), in_shadow).astype(int)
        assert ids[y, x] == 1
        imgcheck.assert_close(img[y, x, 1], expected_floor(sun, False), 1.5, "far_shed_shadow")
    finally:
        r.release()


@contextmanager
def renderer(ctx, scene):
    r = Renderer(ctx, RenderOptions(sun_azimuth_deg=AZ, sun_elevation_deg=EL, ssao=False))
    try:
        r.set_scene(scene)
        yield r
    finally:
        r.release()


def test_the_near_map_is_drawn_again_only_after_a_step_of_it(ctx):
    with renderer(ctx, wide_site()) as r:
        cam = Camera.look_at([0.5, 5.0, 5.0], [0.0, 0.0, 0.0])
        r.render(cam, (W, H))
        shadow = r.shadow_pass
        assert (shadow.renders, shadow.near.renders) == (1, 1)
        r.render(Camera.look_at([1.0, 5.0, 5.3], [0.0, 0.0, 0.0]), (W, H))   # half a metre
        assert (shadow.renders, shadow.near.renders) == (1, 1)
        r.render(Camera.look_at([40.0, 5.0, 5.0], [40.0, 0.0, 0.0]), (W, H))  # 40 m on
        assert (shadow.renders, shadow.near.renders) == (1, 2)
        r.options.sun_elevation_deg = EL + 1.0
        r.render(cam, (W, H))
        assert (shadow.renders, shadow.near.renders) == (2, 3)


def test_a_single_building_keeps_one_map(ctx):
    with renderer(ctx, window_scene()) as r:
        r.render(Camera.look_at([0.5, 5.0, 5.0], [0.0, 0.0, 0.0]), (W, H))
        assert r.shadow_pass.fit is not None and r.shadow_pass.near.fit is None
        assert r.shadow_pass.near.renders == 0


def test_a_moving_part_redraws_the_near_map_and_the_whole_map_once_it_stops(ctx):
    # pose_version grows on every frame a door leaf moves (render.moving_parts)
    with renderer(ctx, wide_site()) as r:
        cam = Camera.look_at([0.5, 5.0, 5.0], [0.0, 0.0, 0.0])
        r.render(cam, (W, H))
        shadow = r.shadow_pass
        assert (shadow.renders, shadow.near.renders) == (1, 1)
        for frame in range(3):                        # a swing: three frames of motion
            r.gpu_scene.pose_version += 1
            r.render(cam, (W, H))
            assert (shadow.renders, shadow.near.renders) == (1, 2 + frame)
        r.render(cam, (W, H))                         # at rest: the whole map follows, once
        assert (shadow.renders, shadow.near.renders) == (2, 4)
        r.render(cam, (W, H))
        assert (shadow.renders, shadow.near.renders) == (2, 4)


def test_with_one_map_a_moving_part_redraws_it_every_frame(ctx):
    with renderer(ctx, window_scene()) as r:
        cam = Camera.look_at([0.5, 5.0, 5.0], [0.0, 0.0, 0.0])
        r.render(cam, (W, H))
        for frame in range(2):
            r.gpu_scene.pose_version += 1
            r.render(cam, (W, H))
        assert r.shadow_pass.renders == 3 and r.shadow_pass.near.renders == 0

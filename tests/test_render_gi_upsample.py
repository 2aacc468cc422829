"""The upsample of the low-resolution baked irradiance at a depth edge (inc_gi_upsample.glsl,
inc_gi_reproject.glsl), at both scales of `gi_irradiance.low_res_scale`: two planes outside the
grid's margin, where the baked light is exactly the hemisphere ambient of each pixel's normal
(docs/algorithms.md "Outside the grid"), a near one tilted up (more sky light) in front of a
far one tilted down (more ground light), with a horizontal edge between them.  Every pixel has a
texel of its own plane among the four it blends (the edge is a straight row boundary), so a
correct upsample gives every surface pixel its own plane's light, edge rows included; one that
blends across the edge (no surface test, or taps shifted) is off by up to the planes'
difference on the rows next to the edge.  The crease variant joins the two planes along the
edge with the same plane offset, so that only the facing test separates them there (with that
test removed, the variant fails by 12-24 levels)."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

import imgcheck
from archwalk.camera import Camera, perspective
from archwalk.gi.bake import BakeSettings, bake
from archwalk.gi.lights import SunSky
from archwalk.gi.surfaces import LightScene
from archwalk.render.frame import sun_direction
from archwalk.render.options import RenderOptions
from archwalk.render.passes.gi_irradiance import low_res_scale
from archwalk.render.renderer import Renderer
from test_render_gi import ALBEDO, OPTIONS, SUN_AZ_DEG, SUN_EL_DEG, flat_scene

W, H = 64, 48
EYE = np.array([0.0, 1.5, 0.0])
# levels of 255, largest channel: 8-bit output and RGB9E5 storage (1/512 of the light)
TOL = 1.5
# the edge's elevation in the view, as a share of the half height (row 16.8 from the top)
EDGE_SHARE = 0.3
# (vertical field of view, the scale low_res_scale picks for it at W x H)
VIEWS = ((60.0, 2), (6.0, 4))
NEAR_NORMAL = np.array([0.0, 0.6, 0.8])       # towards the camera (+z), tilted up: nearer below
FAR_NORMAL = np.array([0.0, -0.6, 0.8])       # tilted down: farther below, behind the near one


def _plane_quad(point, normal, half_width_m, below_m, above_m):
    """Two triangles (scene frame, m) of the plane through ``point`` with unit ``normal`` (no x
    part): x within +-half_width_m, from below_m under the point to above_m over it along the
    plane's up direction; counter-clockwise seen from the normal's side."""
    up = np.cross(normal, [1.0, 0.0, 0.0])
    up = up / np.linalg.norm(up) * np.sign(up[1])
    right = np.array([1.0, 0.0, 0.0])
    p = np.asarray(point, np.float64)
    a, b = p - half_width_m * right - below_m * up, p + half_width_m * right - below_m * up
    c, d = p + half_width_m * right + above_m * up, p - half_width_m * right + above_m * up
    return np.array([[a, b, c], [a, c, d]])


def _crease(edge, near_m, span_m):
    """The near plane below the edge line through ``edge`` and the far plane above it, their
    normals 0.8 v +- 0.6 u with v the unit vector from the edge to the eye and u its
    perpendicular in the y-z plane: both planes then have the same camera-relative offset
    dot(p, n) (their normals differ along u, which is perpendicular to the edge's offset from
    the eye), so the upsample's plane test accepts the other plane's texels everywhere."""
    v = (EYE - edge) / np.linalg.norm(EYE - edge)
    u = np.array([0.0, v[2], -v[1]])
    near_normal, far_normal = 0.8 * v + 0.6 * u, 0.8 * v - 0.6 * u
    near = _plane_quad(edge, near_normal, span_m, span_m, 0.0)
    up = np.cross(far_normal, [1.0, 0.0, 0.0])
    up = up / np.linalg.norm(up) * np.sign(up[1])
    # up the far plane goes towards the camera (+z): stop short of the camera's plane
    far = _plane_quad(edge, far_normal, span_m, 0.0, 0.8 * near_m / up[2])
    return near, far


def _scene_and_grid(fov_deg, crease: bool = False):
    """The two planes sized to fill the view at ``fov_deg``, and a grid baked 100 m away.
    ``crease``: the far plane starts at the near one's top edge and rises towards the camera (a
    concave fold, no depth step, `_crease`): only the upsample's facing test keeps the two
    planes' texels apart."""
    t = math.tan(math.radians(fov_deg) / 2.0)
    near_m = 6.0 / t * 0.25       # the near plane a quarter of the far one's width away ...
    far_m = 2.0 * near_m          # ... and the far one twice as far
    edge = EYE + near_m * np.array([0.0, EDGE_SHARE * t, -1.0])
    span_m = 3.0 * t * far_m
    if crease:
        near, far = _crease(edge, near_m, span_m)
    else:
        near = _plane_quad(edge, NEAR_NORMAL, span_m, span_m, 0.0)
        far = _plane_quad(EYE + far_m * np.array([0.0, 0.0, -1.0]), FAR_NORMAL, span_m, span_m,
                          span_m)
    scene = flat_scene(np.concatenate([near, far]), (*ALBEDO, 1.0))
    light = SunSky.from_sun(sun_direction(SUN_AZ_DEG, SUN_EL_DEG))
    grid = bake(LightScene.from_scene(scene), light, BakeSettings(rays_per_probe=16, bounces=1),
                bounds=((100.0, 0.0, 100.0), (101.0, 1.0, 101.0))).grid
    return scene, grid


def _expected(normals, surface):
    """(H, W, 3) levels: albedo x (sun x cos + the hemisphere ambient) of each pixel's normal."""
    sun = sun_direction(SUN_AZ_DEG, SUN_EL_DEG)
    albedo = imgcheck.gbuffer_albedo(ALBEDO)
    out = np.zeros((H, W, 3))
    for y, x in zip(*np.nonzero(surface)):
        n = normals[y, x]
        hdr = albedo * (imgcheck.sun_radiance(sun[1]) * max(float(n @ sun), 0.0)
                        + imgcheck.ambient(n, sun[1]))
        out[y, x] = imgcheck.to_display(hdr)
    return out


def _check(name, beauty, expected, surface):
    actual = np.where(surface[..., None], beauty.astype(np.float64), 0.0)
    err = np.abs(actual - expected).max(axis=-1)
    if err[surface].max() > TOL:
        rows = sorted({int(y) for y in np.nonzero(surface & (err > TOL))[0]})
        paths = imgcheck.write_failure_images(name, actual, expected)
        raise AssertionError(f"{name}: {int((surface & (err > TOL)).sum())} pixels over {TOL} "
                             f"(largest {err[surface].max():.2f}, rows {rows}); images: "
                             f"{', '.join(str(p) for p in paths)}")


@pytest.mark.parametrize("crease", [False, True], ids=["depth_step", "crease"])
@pytest.mark.parametrize("fov_deg, scale", VIEWS)
def test_the_upsample_keeps_each_plane_s_light_at_a_depth_edge(ctx, fov_deg, scale, crease):
    scene, grid = _scene_and_grid(fov_deg, crease)
    camera = Camera(position_m=list(EYE), yaw_deg=0.0, pitch_deg=0.0, fov_y_deg=fov_deg)
    assert np.allclose(camera.forward(), [0.0, 0.0, -1.0])
    r = Renderer(ctx, RenderOptions(**OPTIONS))
    try:
        r.set_scene(scene)
        r.set_irradiance(grid)
        # the frame before: a step back and up, so that this frame reprojects across the edge
        before = copy.deepcopy(camera)
        before.position_m = list(EYE + np.array([0.0, 0.05, 0.2]))
        r.render(before, (W, H))
        r.render(camera, (W, H))
        # read first: an AOV the frame did not keep renders the view again (a still frame)
        moving = r.read_aov("beauty")
        gi = r.pass_named("gi_irradiance")
        assert gi.scale == scale == low_res_scale((W, H), perspective(fov_deg, W / H, 0.1, 100.0))
        assert gi.reprojected and gi.full_key is None   # the lighting pass did the upsample
        normals = r.read_aov("normal").astype(np.float64)
        surface = r.read_aov("id") > 0
        assert surface.all()
        near = normals[..., 1] > 0.0
        # the edge: a straight row boundary, not on a texel row at this scale
        edge_rows = [y for y in range(H - 1) if near[y].all() != near[y + 1].all()]
        assert len(edge_rows) == 1
        assert near[edge_rows[0] + 1:].all() and not near[:edge_rows[0] + 1].any()
        assert ((H - 1 - edge_rows[0]) % scale) != 0
        expected = _expected(normals, surface)
        # the two planes' light differs by far more than the tolerance: a blend across fails
        assert np.abs(expected[0] - expected[-1]).max() > 10 * TOL
        kind = "crease" if crease else "edge"
        _check(f"gi_upsample_{kind}_moving_x{scale}", moving, expected, surface)  # lighting's
        r.render(camera, (W, H))        # the view again: the upsample pass's full-size image
        assert gi.full_key is not None and gi.full_key == gi.half_key
        _check(f"gi_upsample_{kind}_still_x{scale}", r.read_aov("beauty"), expected, surface)
    finally:
        r.release()

"""The bake limited to the building (archwalk/gi/extent.py) and the hand-over to the hemisphere
ambient outside the grid (archwalk/gi/probes.py `sample` / `cage` + `blend`, the bake's fused
bounce archwalk/gi/_bounce.py)."""

from __future__ import annotations

import numpy as np

import imgcheck
from archwalk.gi import _bounce
from archwalk.gi.bake import BakeSettings, _Rays, bake
from archwalk.gi.extent import PAD_M, bake_bounds
from archwalk.gi.lights import SunSky
from archwalk.gi.probes import SH_COSINE, ProbeGrid, blend, cage, sample, sh_basis
from archwalk.gi.surfaces import LightScene
from archwalk.render.frame import sun_direction
from archwalk.walk.shapes import box_triangles

SUN = sun_direction(135.0, 35.0)
GROUND_Y = -0.2


def _house():
    """A closed 0.2 m-walled box house [-0.2, 4.2] x [-0.2, 3.2] x [-0.2, 4.2] (outward faces)
    with a window in its east wall: the rooms of tests/test_gi_bake.py."""
    import test_gi_bake

    return test_gi_bake._room_walls(0.0, 4.0, window_in_east_wall=True)


def _ground(half_m: float):
    """A flat ground plane at GROUND_Y, 2 * half_m wide, facing up."""
    a, b = -half_m, half_m
    return np.array([[[a, GROUND_Y, a], [a, GROUND_Y, b], [b, GROUND_Y, b]],
                     [[a, GROUND_Y, a], [b, GROUND_Y, b], [b, GROUND_Y, a]]])


def _site(half_m: float = 15.0, tree_at_m: float = 11.0):
    """The house on a big ground plane with a tree (a 1 m x 5 m box) standing far away."""
    tree = box_triangles((tree_at_m, GROUND_Y, tree_at_m), (tree_at_m + 1, 5.0, tree_at_m + 1))
    tris = np.concatenate([_house(), _ground(half_m), tree])
    return LightScene(tris, np.full((len(tris), 3), 0.6))


def _ambient(light: SunSky, normals):
    """The renderer's hemisphere ambient mix(ground, sky, 0.5 + 0.5 n.y) (E / pi)."""
    k = (0.5 + 0.5 * np.clip(np.asarray(normals)[:, 1], -1.0, 1.0))[:, None]
    return light.ground_radiance * (1.0 - k) + light.sky_radiance * k


def _constant_grid(light: SunSky, value: float, counts=(4, 4, 4)):
    """A hand-made 1 m grid, origin at 0, whose every probe holds the constant irradiance
    ``value`` (SH DC only) and sees nothing near (no visibility cut-off)."""
    counts = np.array(counts)
    ii, jj, kk = np.meshgrid(*(np.arange(c) for c in counts), indexing="ij")
    positions = np.stack([a.ravel(order="F") for a in (ii, jj, kk)], axis=1).astype(float)
    sh = np.zeros((len(positions), 9, 3), np.float32)
    sh[:, 0, :] = value / 0.282095
    moments = np.zeros((len(positions), 8, 8, 2), np.float32)
    moments[..., 0], moments[..., 1] = 100.0, 100.0 ** 2
    return ProbeGrid(np.zeros(3), 1.0, counts, positions, np.ones(len(positions), bool), sh,
                     moments, 0.0, light.sky_radiance.copy(), light.ground_radiance.copy())


def test_bake_bounds_is_the_house_box_plus_the_margin_not_the_site():
    ls = _site()
    lo, hi = bake_bounds(ls)
    # the walls start at the floor's top (y 0); the floor slab below is flat, under the cut
    np.testing.assert_allclose(lo, np.array([-0.2, 0.0, -0.2]) - PAD_M, atol=1e-9)
    np.testing.assert_allclose(hi, np.array([4.2, 3.2, 4.2]) + PAD_M, atol=1e-9)
    whole_lo, whole_hi = ls.bounds()
    assert whole_hi[0] - whole_lo[0] == 30.0   # the site is far bigger than what is baked


def test_bake_bounds_of_a_flat_model_is_its_whole_bounds():
    ls = LightScene(_ground(5.0), np.full((2, 3), 0.5))
    lo, hi = bake_bounds(ls)
    np.testing.assert_array_equal(lo, [-5.0, GROUND_Y, -5.0])
    np.testing.assert_array_equal(hi, [5.0, GROUND_Y, 5.0])


def test_bake_over_the_building_has_far_fewer_probes_than_over_the_site():
    ls = _site()
    light = SunSky.from_sun(SUN)
    tiny = BakeSettings(spacing_m=1.0, rays_per_probe=8, bounces=1)
    building = bake(ls, light, tiny, bake_bounds(ls)).grid
    site = bake(ls, light, tiny).grid
    assert building.probe_count == int(np.prod(np.ceil(np.array([6.4, 5.2, 6.4]))))
    assert site.probe_count >= 10 * building.probe_count
    assert site.probe_count == 30 * 6 * 30      # the whole 30 m x 5.2 m x 30 m bounds


def test_sample_outside_the_grid_is_the_hemisphere_ambient_exactly():
    light = SunSky.from_sun(SUN)
    grid = _constant_grid(light, 0.05)
    rng = np.random.default_rng(1)
    normals = rng.normal(size=(40, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    # the probes span [0, 3]^3, the grid box [-0.5, 3.5]^3; 1 m beyond it (any axis) is outside
    points = rng.uniform(-1.0, 4.0, size=(40, 3))
    points[:20, 0] = rng.uniform(4.5, 9.0, size=20)
    points[20:, 1] = rng.uniform(-9.0, -1.5, size=20)
    got = sample(grid, points, normals)
    np.testing.assert_allclose(got, _ambient(light, normals), rtol=1e-12, atol=0)
    # and that is the renderer's ambient (tests/imgcheck.py's own sky model) by day
    for n, e in zip(normals, got):
        np.testing.assert_allclose(e, imgcheck.ambient(n, SUN[1]), rtol=1e-5)


def test_sample_inside_is_the_baked_light_and_the_margin_blends_smoothly_between():
    light = SunSky.from_sun(SUN)
    value = 0.05
    grid = _constant_grid(light, value)
    up = np.array([0.0, 1.0, 0.0])
    # along x through the middle of the grid, from its centre to well outside (probes x 0..3)
    xs = np.linspace(1.5, 5.5, 401)
    points = np.stack([xs, np.full_like(xs, 1.5), np.full_like(xs, 1.5)], axis=1)
    normals = np.tile(up, (len(xs), 1))
    got = sample(grid, points, normals)[:, 1]
    ambient = _ambient(light, up[None])[0, 1]
    assert ambient > 2 * value   # the two are far apart, so the blend is visible
    inside = xs <= 3.5       # the grid box: probes' cells
    outside = xs >= 4.5
    np.testing.assert_allclose(got[inside], value, rtol=1e-6)
    np.testing.assert_allclose(got[outside], ambient, rtol=1e-12)
    margin = ~inside & ~outside
    assert np.all((got[margin] >= value - 1e-9) & (got[margin] <= ambient + 1e-9))
    assert np.all(np.diff(got) >= -1e-12)          # monotone from the baked to the ambient
    # the documented rule: smoothstep over the spacing just outside the grid box
    t = np.clip(3.0 - xs + 1.5, 0.0, 1.0)
    f = t * t * (3.0 - 2.0 * t)
    np.testing.assert_allclose(got, ambient * (1 - f) + value * f, rtol=1e-6)


def test_fused_bounce_is_blend_at_the_hits_projected():
    # A grid over the west half of the room (x 0..2, the blend up to x 3): the rays' hits on
    # the east wall are outside it (the ambient), some in its margin, the rest inside.
    tris = _house()
    ls = LightScene(tris, np.full((len(tris), 3), 0.7))
    light = SunSky.from_sun(sun_direction(90.0, 30.0))
    settings = BakeSettings(spacing_m=1.0, rays_per_probe=32, bounces=2)
    previous = bake(ls, light, settings, bounds=((0, 0, 0), (2, 3, 4))).grid
    rng = np.random.default_rng(0)
    positions = np.array([[0.5, 1.5, 2.0], [1.5, 0.5, 0.5], [3.5, 2.5, 3.5]])
    from archwalk.gi._sampling import random_rotations, sphere_fibonacci

    dirs = sphere_fibonacci(32)
    rays = _Rays(ls, light, positions, random_rotations(3, rng), dirs, 4.0)
    share = cage(previous, rays.points, rays.normals)[2]
    assert (share == 0.0).any() and ((share > 0.0) & (share < 1.0)).any() and (share == 1).any()
    basis = sh_basis(rays.dirs)
    got = _bounce.bounce(rays, previous, 32, basis)
    radiance = np.zeros((rays.dirs.shape[0], 3))
    radiance[~rays.hit] = rays.sky
    # the bake's own lookup at its hits: `probes.cage` with visibility rays (gi/visibility.py)
    radiance[rays.hit] = rays.reflected_sun + rays.albedo * blend(
        previous, *rays.cage(previous), rays.normals)
    y = basis.reshape(3, 32, 9)
    want = np.matmul(y.transpose(0, 2, 1), radiance.reshape(3, 32, 3)) * (4 * np.pi / 32)
    want = want * SH_COSINE[None, :, None]
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)
    first = _bounce.bounce(rays, None, 32, basis)    # sun and sky only
    radiance[rays.hit] = rays.reflected_sun
    want = np.matmul(y.transpose(0, 2, 1), radiance.reshape(3, 32, 3)) * (4 * np.pi / 32)
    np.testing.assert_allclose(first, want * SH_COSINE[None, :, None], rtol=1e-9, atol=1e-12)

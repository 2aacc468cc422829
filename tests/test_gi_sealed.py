"""A sealed room (no opening at all) bakes to no light (issue 19: "no measurable leak through a
0.2 m wall"), built as exported models are: exterior walls that overlap at the corners and run
from below the floor to a parapet, floor and ceiling slabs that run into them, a ground plane
around, baked over `bake_bounds` as the viewer does (so probes stand outside, beside the walls);
and the rules of the bake's gather that keep it dark (archwalk/gi/visibility.py)."""

from __future__ import annotations

import numpy as np
import pytest

from archwalk.gi import pathtrace
from archwalk.gi.bake import BakeSettings, bake
from archwalk.gi.extent import bake_bounds
from archwalk.gi.lights import SunSky
from archwalk.gi.probes import sample, sh_basis
from archwalk.gi.surfaces import LightScene
from archwalk.render.frame import sun_direction
from archwalk.walk.shapes import box_triangles as box

WALL_M = 0.2
ROOM = ((0.0, 0.0, 0.0), (4.0, 3.0, 4.0))   # the sealed room's inside, metres
SUN = sun_direction(135.0, 35.0)
# The largest irradiance (E / pi) a probe in the sealed room may hold: under 1/2000 of what
# the open site gets (0.23-0.48 per channel).
SEALED_BOUND = 1e-4
# What the renderer's lookup (`probes.sample`, inc_gi.glsl) may read at the sealed room's inner
# faces, 1 cm off them: a mean of 1/300 and a largest of 1/20 of the site's lowest channel.
# Without the visibility field (archwalk/gi/visfield.py) the moments let the probes 5 cm
# outside the walls through: a mean 0.010 and up to 0.57 with this test's bake.
SURFACE_MEAN_BOUND, SURFACE_MAX_BOUND = 1e-3, 0.02


def _sealed_house():
    """Triangles of the room ROOM closed on every side by overlapping solids (outward faces)."""
    (x0, _, z0), (x1, h, z1) = ROOM
    t, top = WALL_M, h + WALL_M + 0.3
    return np.concatenate([
        box((x0 - t, -t, z0 - t), (x0, top, z1 + t)), box((x1, -t, z0 - t), (x1 + t, top, z1 + t)),
        box((x0 - t, -t, z0 - t), (x1 + t, top, z0)), box((x0 - t, -t, z1), (x1 + t, top, z1 + t)),
        # slabs running half-way into the walls
        box((x0 - t / 2, -t, z0 - t / 2), (x1 + t / 2, 0.0, z1 + t / 2)),
        box((x0 - t / 2, h, z0 - t / 2), (x1 + t / 2, h + t, z1 + t / 2))])


def _site():
    g = 12.0
    ground = np.array([[[-g, -WALL_M, -g], [-g, -WALL_M, g], [g, -WALL_M, g]],
                       [[-g, -WALL_M, -g], [g, -WALL_M, g], [g, -WALL_M, -g]]])
    tris = np.concatenate([_sealed_house(), ground])
    return LightScene(tris, np.full((len(tris), 3), 0.7))


def _axes():
    return np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)


def test_the_sealed_room_is_black_in_the_reference():
    ls, light = _site(), SunSky.from_sun(SUN)
    pts = np.array([[0.001, 1.5, 2.0], [2.0, 2.999, 0.3], [3.9, 0.001, 3.9], [2.0, 1.5, 2.0]])
    nrm = np.array([[1, 0, 0], [0, -1, 0], [0, 1, 0], [0, 0, 1]], float)
    est = pathtrace.irradiance(ls, light, pts, nrm, paths=64, max_bounces=8,
                               include_direct_sun=True)
    assert np.all(est.irradiance == 0.0)
    outside = pathtrace.irradiance(ls, light, np.array([[2.0, 0.0, -2.0]]),
                                   np.array([[0.0, 1.0, 0.0]]), paths=64, max_bounces=2)
    assert outside.irradiance.min() > 2000 * SEALED_BOUND   # the site is lit


@pytest.fixture(scope="module")
def sealed_grid():
    ls, light = _site(), SunSky.from_sun(SUN)
    return bake(ls, light, BakeSettings(spacing_m=0.75, rays_per_probe=128, bounces=4),
                bake_bounds(ls)).grid


def _inner_surface_points(per_face=40, off_m=0.01, seed=3):
    """(points, normals) (6 per_face, 3): uniform on each of the sealed room's six inner faces,
    ``off_m`` off them, normals into the room."""
    lo, hi = np.array(ROOM[0], float), np.array(ROOM[1], float)
    rng = np.random.default_rng(seed)
    pts, nrm = [], []
    for axis in range(3):
        for sign in (1.0, -1.0):
            p = rng.uniform(lo, hi, size=(per_face, 3))
            p[:, axis] = lo[axis] + off_m if sign > 0 else hi[axis] - off_m
            n = np.zeros((per_face, 3))
            n[:, axis] = sign
            pts.append(p)
            nrm.append(n)
    return np.concatenate(pts), np.concatenate(nrm)


def test_the_renderers_lookup_reads_no_light_at_the_sealed_rooms_walls(sealed_grid):
    pts, nrm = _inner_surface_points()
    got = sample(sealed_grid, pts, nrm)
    assert got.mean() <= SURFACE_MEAN_BOUND and got.max() <= SURFACE_MAX_BOUND, (
        got.mean(), got.max(), pts[np.argmax(got.max(axis=1))])
    # the same lookup outside, on the ground beside the house and on its outer walls, is lit
    out_pts = np.array([[2.0, -0.19, -1.5], [-1.0, 1.5, 2.0], [5.2, 1.5, 2.0]])
    out_nrm = np.array([[0, 1, 0], [-1, 0, 0], [1, 0, 0]], float)
    assert sample(sealed_grid, out_pts, out_nrm).min() > 0.1


def test_probes_in_a_sealed_room_hold_no_light_from_outside(sealed_grid):
    grid = sealed_grid
    lo, hi = np.array(ROOM[0]), np.array(ROOM[1])
    inside = np.all((grid.positions > lo) & (grid.positions < hi), axis=1) & grid.active
    outside = np.any((grid.positions < lo - WALL_M) | (grid.positions > hi + WALL_M),
                     axis=1) & grid.active
    assert inside.sum() >= 50 and outside.sum() >= 50
    y = sh_basis(_axes())                                # (6, 9)
    held = np.einsum("nk,pkc->pnc", y, grid.sh)          # (P, 6, 3) irradiance per axis
    assert np.median(held[outside].max(axis=(1, 2))) > 0.1   # outside: the sky's level
    worst = held[inside].max()
    assert worst <= SEALED_BOUND, (worst, grid.positions[inside][
        np.argmax(held[inside].max(axis=(1, 2)))])



def _caster(triangles):
    return LightScene(np.asarray(triangles, float), np.full((len(triangles), 3), 0.8)).caster


def _far_speck():
    """One tiny triangle far away: no visibility ray is ever blocked."""
    return [[[1e4, -1e4, 1e4], [1e4 + 1e-3, -1e4, 1e4], [1e4, -1e4, 1e4 + 1e-3]]]


def test_gather_keeps_sure_moment_weights_and_asks_a_ray_where_the_moments_are_unsure():
    from test_gi_extent import _constant_grid

    from archwalk.gi.probes import blend, cage
    from archwalk.gi.visibility import traced_cage

    light = SunSky.from_sun(SUN)
    grid = _constant_grid(light, 0.05)        # probes 1 m apart at 0..3, seeing 100 m around
    rng = np.random.default_rng(2)
    pts = rng.uniform(0.2, 2.8, size=(200, 3))
    pts[:, 0] = rng.uniform(1.05, 1.45, size=200)      # between the probes at x = 1 and 2
    nrm = rng.normal(size=(200, 3))
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    index, weight, inside, traced = traced_cage(grid, _caster(_far_speck()), pts, nrm)
    want = cage(grid, pts, nrm)
    assert traced == 0                          # all surely seen: the moments' own weights
    np.testing.assert_array_equal(index, want[0])
    np.testing.assert_allclose(weight, want[1], rtol=1e-12)

    # Every probe sees a surface 1 cm away (no spread): every point is surely behind it.  The
    # moment lookup floors and normalises the weights back to the probes' full light; the
    # gather gives the point none, without a ray.
    grid.moments[..., 0], grid.moments[..., 1] = 0.01, 0.01 ** 2
    assert np.all(blend(grid, *cage(grid, pts, nrm), nrm) > 0.04)
    taps = traced_cage(grid, _caster(_far_speck()), pts, nrm)
    assert taps[3] == 0 and np.all(taps[1] == 0.0)
    assert np.all(blend(grid, *taps[:3], nrm) == 0.0)

    # Moments that cannot tell (mean 0.5 m, spread 2 m): a wall at x = 1.6 decides by its rays.
    grid.moments[..., 0], grid.moments[..., 1] = 0.5, 0.5 ** 2 + 4.0
    wall = [[[1.6, -9, -9], [1.6, 9, -9], [1.6, 9, 9]], [[1.6, -9, -9], [1.6, 9, 9], [1.6, -9, 9]]]
    index, weight, inside, traced = traced_cage(grid, _caster(wall), pts, nrm)
    beyond = grid.positions[index][..., 0] > 1.6
    assert traced > 0
    assert np.all(weight[beyond] == 0.0) and np.all(weight[~beyond].sum() > 0.0)
    np.testing.assert_allclose(weight.sum(axis=1), 1.0, rtol=1e-12)
    free = traced_cage(grid, _caster(_far_speck()), pts, nrm)[1]
    # the same taps with nothing in between: the far probes get their share back (trilinear
    # 0.25 on average, less the light taps left out)
    assert free[beyond].sum() / len(pts) > 0.1, free[beyond].sum() / len(pts)

"""The baked probes (archwalk/gi/bake.py, probes.py) against the reference path tracer."""

from __future__ import annotations

import numpy as np

from archwalk.gi import pathtrace
from archwalk.gi.bake import BakeSettings, bake
from archwalk.gi.cache import baked_grid
from archwalk.gi.lights import SunSky
from archwalk.gi.probes import sample
from archwalk.gi.surfaces import LightScene
from archwalk.render.frame import sun_direction
from archwalk.walk.shapes import box_triangles

WALL_M = 0.2
EAST_SUN = sun_direction(90.0, 30.0)  # from +x, 30 degrees up: through a window in the +x wall


def _room_walls(x0, x1, window_in_east_wall: bool, east_wall: bool = True):
    """Solid 0.2 m slabs around the room [x0, x1] x [0, 3] x [0, 4] (outward faces)."""
    t = WALL_M
    parts = [box_triangles((x0 - t, -t, -t), (x1 + t, 0, 4 + t)),
             box_triangles((x0 - t, 3, -t), (x1 + t, 3 + t, 4 + t)),
             box_triangles((x0 - t, 0, -t), (x0, 3, 4 + t)),
             box_triangles((x0, 0, -t), (x1, 3, 0)), box_triangles((x0, 0, 4), (x1, 3, 4 + t))]
    if window_in_east_wall:  # a 1.6 m x 1.4 m window, sill at 0.8 m
        parts += [box_triangles((x1, 0, -t), (x1 + t, 0.8, 4 + t)),
                  box_triangles((x1, 2.2, -t), (x1 + t, 3, 4 + t)),
                  box_triangles((x1, 0.8, -t), (x1 + t, 2.2, 1.2)),
                  box_triangles((x1, 0.8, 2.8), (x1 + t, 2.2, 4 + t))]
    elif east_wall:
        parts.append(box_triangles((x1, 0, -t), (x1 + t, 3, 4 + t)))
    return np.concatenate(parts)


def _wall_points(x0, x1):
    """Points on the inner faces of the room [x0, x1] x [0, 3] x [0, 4] and their normals."""
    e = 1e-3
    xm = 0.5 * (x0 + x1)
    pts = [[x0 + e, 1.5, 2.0], [x0 + e, 0.7, 0.8], [xm, e, 2.0], [x0 + 0.8, e, 1.0],
           [xm, 3 - e, 2.0], [x0 + 1.0, 3 - e, 3.0], [xm, 1.5, e], [x1 - 1.0, 1.0, e],
           [xm, 1.5, 4 - e], [x0 + 1.0, 2.0, 4 - e]]
    nrm = [[1, 0, 0], [1, 0, 0], [0, 1, 0], [0, 1, 0], [0, -1, 0], [0, -1, 0], [0, 0, 1],
           [0, 0, 1], [0, 0, -1], [0, 0, -1]]
    return np.array(pts, float), np.array(nrm, float)


def _settings():
    return BakeSettings()  # the defaults: 0.75 m, 256 rays, 16 bounces


def test_white_room_lit_through_one_window_matches_the_path_tracer():
    tris = _room_walls(0.0, 4.0, window_in_east_wall=True)
    ls = LightScene(tris, np.full((len(tris), 3), 0.8))
    light = SunSky.from_sun(EAST_SUN)
    grid = bake(ls, light, _settings(), bounds=((0, 0, 0), (4, 3, 4))).grid
    pts, nrm = _wall_points(0.0, 4.0)
    ref = pathtrace.irradiance(ls, light, pts, nrm, paths=3000, seed=3)
    assert np.all(ref.stderr <= 0.05 * ref.irradiance)  # the reference's own noise is small
    got = sample(grid, pts, nrm)
    rel = np.abs(got - ref.irradiance) / ref.irradiance
    assert rel.mean() <= 0.15, rel[:, 1]


def test_no_light_leaks_through_a_0_2_m_wall_into_a_dark_room():
    # Sunlit room x in [0, 4] (window east), dark sealed room x in [-4.2, -0.2] to its west:
    # they share the 0.2 m slab x in [-0.2, 0].
    tris = np.concatenate([_room_walls(0.0, 4.0, window_in_east_wall=True),
                           _room_walls(-4.2, -0.2, window_in_east_wall=False, east_wall=False)])
    ls = LightScene(tris, np.full((len(tris), 3), 0.8))
    light = SunSky.from_sun(EAST_SUN)
    grid = bake(ls, light, _settings(), bounds=((-4.2, 0, 0), (4, 3, 4))).grid
    lit_pts, lit_nrm = _wall_points(0.0, 4.0)
    dark_pts, dark_nrm = _wall_points(-4.2, -0.2)
    # The dark room's face of the shared wall and the floor right beside it, too.
    dark_pts = np.vstack([dark_pts, [[-0.201, 1.5, 2.0], [-0.5, 0.001, 2.0], [-0.3, 2.999, 1.0]]])
    dark_nrm = np.vstack([dark_nrm, [[-1, 0, 0], [0, 1, 0], [0, -1, 0]]])
    lit = sample(grid, lit_pts, lit_nrm)
    dark = sample(grid, dark_pts, dark_nrm)
    assert lit.mean() > 0.05
    assert dark.max() <= 0.01 * lit.mean(), dark[:, 1]


def test_two_colour_box_bleeds_each_wall_colour_onto_the_floor_beside_it():
    tris = _room_walls(0.0, 4.0, window_in_east_wall=True)
    albedo = np.full((len(tris), 3), 0.8)
    # Slabs 3 (the z = 0 wall) and 4 (the z = 4 wall): 12 triangles each.
    albedo[36:48] = (0.8, 0.1, 0.1)
    albedo[48:60] = (0.1, 0.8, 0.1)
    ls = LightScene(tris, albedo)
    light = SunSky.from_sun(EAST_SUN)
    grid = bake(ls, light, _settings(), bounds=((0, 0, 0), (4, 3, 4))).grid
    pts = np.array([[1.5, 0.001, 0.3], [1.5, 0.001, 3.7]])
    nrm = np.array([[0.0, 1.0, 0.0], [0.0, 1.0, 0.0]])
    ref = pathtrace.irradiance(ls, light, pts, nrm, paths=3000, seed=4).irradiance
    got = sample(grid, pts, nrm)
    red_over_green = got[:, 0] / got[:, 1]
    ref_ratio = ref[:, 0] / ref[:, 1]
    assert ref_ratio[0] > 1.2 and ref_ratio[1] < 1 / 1.2  # the reference shows the bleeding
    assert red_over_green[0] > 1.2 and red_over_green[1] < 1 / 1.2, red_over_green
    np.testing.assert_allclose(red_over_green, ref_ratio, rtol=0.2)


def test_cache_rebakes_for_a_moved_sun_and_not_for_an_unchanged_reopen(tmp_path, monkeypatch):
    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(tmp_path))
    tris = _room_walls(0.0, 4.0, window_in_east_wall=True)
    small = BakeSettings(spacing_m=1.0, rays_per_probe=32, bounces=1)
    bounds = ((0, 0, 0), (4, 3, 4))

    def open_and_bake(sun):
        ls = LightScene(tris.copy(), np.full((len(tris), 3), 0.8))  # a fresh load each time
        return baked_grid(ls, SunSky.from_sun(sun), small, bounds)

    first, baked = open_and_bake(EAST_SUN)
    assert baked
    again, baked = open_and_bake(EAST_SUN)
    assert not baked
    np.testing.assert_array_equal(again.sh, first.sh)
    moved, baked = open_and_bake(sun_direction(100.0, 35.0))
    assert baked and not np.array_equal(moved.sh, first.sh)

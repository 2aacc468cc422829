"""Default exterior camera and far plane (CPU only)."""

from __future__ import annotations

import math

import numpy as np

from imgcheck import quad, scene_of
from archwalk.scene import Material
from archwalk.views import building_bounds_scene, default_exterior_camera, far_plane_for


def box(lo, hi, material=0):
    """Six quads of an axis-aligned box, outward normals."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    c, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
    ex, ey, ez = np.array([h[0], 0, 0]), np.array([0, h[1], 0]), np.array([0, 0, h[2]])
    return [quad(c + ez, ex, ey, material, uv=False), quad(c - ez, -ex, ey, material, uv=False),
            quad(c + ex, -ez, ey, material, uv=False), quad(c - ex, ez, ey, material, uv=False),
            quad(c + ey, ex, -ez, material, uv=False), quad(c - ey, ex, ez, material, uv=False)]


MATS = [Material("m")]


def house_with_garden(origin=(0, 0, 0), ground_half=5000.0):
    return scene_of([
        ("ground", [quad((0, 0, 0), (ground_half, 0, 0), (0, 0, -ground_half), 0, uv=False)]),
        ("house", box((-5, 0, -4), (5, 6, 4))),
        ("roof", box((-5.5, 6, -4.5), (5.5, 8, 4.5))),
        ("tree", box((-30, 0, 20), (-28, 9, 22))),            # free-standing: not the building
        ("shed far away", box((200, 0, 200), (203, 2.5, 203))),
    ], MATS, origin=origin)


def test_building_bounds_ignore_ground_and_free_standing_things():
    lo, hi, ground = building_bounds_scene(house_with_garden())
    assert ground == 0.0
    np.testing.assert_allclose(lo, [-5.5, 0, -4.5])
    np.testing.assert_allclose(hi, [5.5, 8, 4.5])


def test_default_camera_stands_south_at_eye_height_and_frames_the_house():
    scene = house_with_garden(origin=(4.0e5, 12.0, -6.0e6))
    cam = default_exterior_camera(scene, fov_y_deg=60, eye_height_m=1.7)
    eye = scene.to_scene_frame(cam.position_m)
    assert abs(eye[1] - 1.7) < 1e-9                      # on the ground, at eye height
    assert abs(eye[0]) < 1e-9 and eye[2] > 4.5           # south of the house (+Z), centred
    assert cam.yaw_deg == 0.0 and cam.pitch_deg == 0.0   # looking north, level
    assert eye[2] < 40.0                                 # not pushed away by ground / shed
    # every corner of the building lies inside the (square, vertical) field of view
    t = math.tan(math.radians(30))
    for x in (-5.5, 5.5):
        for y in (0.0, 8.0):
            for z in (-4.5, 4.5):
                d = np.array([x, y, z]) - eye
                assert abs(d[0]) / -d[2] <= t and abs(d[1]) / -d[2] <= t
    # and it is not needlessly far: the roof's top is near the top of the view
    assert (8.0 - 1.7) / (eye[2] - 4.5) > 0.8 * t
    assert cam.far_m >= far_plane_for(scene, cam) - 1e-9


def test_far_plane_covers_the_scene():
    scene = house_with_garden(ground_half=300.0)
    cam = default_exterior_camera(scene)
    far = far_plane_for(scene, cam)
    lo, hi = scene.bounds_file()
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    assert far > np.max(np.linalg.norm(corners - cam.position_m, axis=1))
    assert far < 2.0 * np.max(np.linalg.norm(corners - cam.position_m, axis=1)) + 10


def test_flat_scene_falls_back_to_everything():
    scene = scene_of([("plane", [quad((0, 0, 0), (10, 0, 0), (0, 0, -10), 0, uv=False)])], MATS)
    lo, hi, ground = building_bounds_scene(scene)
    np.testing.assert_allclose(lo, [-10, 0, -10])
    cam = default_exterior_camera(scene)
    assert np.all(np.isfinite(cam.position_m)) and cam.position_m[2] > 10

"""Spawn points: a marker node (at eye height or on the floor, facing its -Z), the sample
house's marker, and the entrance side of a model without one."""

from __future__ import annotations

import math

import numpy as np
import pytest

from archwalk.scene import SceneObject
from archwalk.walk.controller import Controller
from archwalk.walk.input import FrameInput
from archwalk.walk.options import WalkOptions
from archwalk.walk.raycast import RayCaster
from archwalk.walk.shapes import SceneBuilder
from archwalk.walk.spawn import spawn_pose


def marker(name, position, yaw_deg):
    """A node matrix: translation times a rotation about +Y by -yaw (local -Z -> the facing)."""
    t = math.radians(-yaw_deg)
    m = np.eye(4)
    m[:3, :3] = [[math.cos(t), 0, math.sin(t)], [0, 1, 0], [-math.sin(t), 0, math.cos(t)]]
    m[:3, 3] = position
    return SceneObject(name, [], m)


def little_house(door_side="+x"):
    """A 6 x 6 m room of 0.2 m walls with one 1 m door, standing on a big ground plane."""
    sb = SceneBuilder()
    sb.floor("ground", -30, 30, -30, 30)
    sb.box("wall_s", (-3, 0, 2.8), (3, 2.6, 3.0))
    sb.box("wall_n", (-3, 0, -3.0), (3, 2.6, -2.8))
    sb.box("wall_w", (-3.0, 0, -2.8), (-2.8, 2.6, 2.8))
    sb.box("wall_e_a", (2.8, 0, -2.8), (3.0, 2.6, -0.5))
    sb.box("wall_e_b", (2.8, 0, 0.5), (3.0, 2.6, 2.8))
    sb.box("lintel", (2.8, 2.1, -0.5), (3.0, 2.6, 0.5))
    sb.box("roof", (-3, 2.6, -3), (3, 2.8, 3))
    return sb


def test_marker_at_eye_height_is_the_eye():
    scene = little_house().build(origin_m=(10.0, 0.0, 0.0))
    scene.objects.append(marker("spawn", (1.0, 1.6, 1.0), 90.0))
    eye, yaw = spawn_pose(scene, WalkOptions())
    assert np.allclose(eye, [1.0, 1.6, 1.0]) and yaw == pytest.approx(90.0)


def test_marker_on_the_floor_gets_eye_height():
    scene = little_house().build()
    scene.objects.append(marker("Camera", (-1.0, 0.02, 0.5), -135.0))
    eye, yaw = spawn_pose(scene, WalkOptions(eye_height_m=1.6))
    assert np.allclose(eye, [-1.0, 1.6, 0.5], atol=1e-6) and yaw == pytest.approx(-135.0)


def test_entrance_side_without_marker_and_walk_in():
    scene = little_house().build()
    caster = RayCaster.from_scene(scene)
    eye, yaw = spawn_pose(scene, WalkOptions(), caster)
    assert eye[0] > 3.0 + 1.0 and abs(eye[2]) < 0.5  # outside the east door, in line with it
    assert eye[1] == pytest.approx(1.7, abs=1e-6)
    assert yaw == pytest.approx(-90.0)  # facing west, into the building
    c = Controller(WalkOptions(), caster, eye_m=eye, yaw_deg=yaw)
    for _ in range(6 * 30):
        c.update(FrameInput(frame_s=1 / 30, forward=1.0))
    assert -2.8 < c.eye_m[0] < 2.8  # walked through the door into the room


def test_sample_house_spawn(repo_root):
    import json

    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions

    desc = json.loads((repo_root / "assets" / "house.json").read_text())
    scene = load_scene(repo_root / "assets" / "house.glb", LoadOptions(use_cache=False))
    eye, yaw = spawn_pose(scene, WalkOptions())
    assert np.allclose(eye, desc["spawn"]["eye"], atol=1e-5)
    assert yaw == pytest.approx(desc["spawn"]["yaw_deg"], abs=1e-6)


def test_empty_scene_spawn():
    scene = SceneBuilder().build()
    eye, yaw = spawn_pose(scene, WalkOptions())
    assert np.allclose(eye, [0, 1.7, 0]) and yaw == 0.0

"""Walking through the sample house (assets/house.glb) against its description (house.json):
every wall stops the body with its surface within 2 cm, every door lets it through, the stairs
lead to the upper floor, the railings and the dining table block."""

from __future__ import annotations

import json

import numpy as np
import pytest

from archwalk.loaders import load_scene
from archwalk.loaders.options import LoadOptions
from archwalk.walk.controller import Controller
from archwalk.walk.input import FrameInput
from archwalk.walk.options import WalkOptions
from archwalk.walk.raycast import RayCaster

R = WalkOptions().body_radius_m
AXIS = {"x": 0, "z": 2}


@pytest.fixture(scope="module")
def house(repo_root):
    desc = json.loads((repo_root / "assets" / "house.json").read_text())
    scene = load_scene(repo_root / "assets" / "house.glb", LoadOptions(use_cache=False))
    return desc, scene, RayCaster.from_scene(scene)


def level_y(desc, level):
    return next(lv["y_top"] for lv in desc["levels"] if lv["level"] == level)


def run(scene, caster, eye, yaw, seconds, fps=30.0, forward=1.0):
    c = Controller(WalkOptions(), caster, eye_m=eye, yaw_deg=yaw, origin_m=scene.origin_m)
    for _ in range(int(round(seconds * fps))):
        c.update(FrameInput(frame_s=1.0 / fps, forward=forward))
    return c


def yaw_for(axis: str, sign: float) -> float:
    # yaw 0 looks along -Z; +90 along +X.
    return {("z", -1): 0.0, ("z", 1): 180.0, ("x", 1): 90.0, ("x", -1): -90.0}[(axis, int(sign))]


def clear_approach(scene, caster, start_file, direction, wall_objects, expect_m):
    """True when rays from the start at three heights first hit this wall, ``expect_m`` away."""
    names = [o.name for o in scene.objects]
    for h in (-1.2, -0.6, 0.0):  # knee, waist, eye relative to the eye
        o = scene.to_scene_frame(start_file + np.array([0.0, h, 0.0]))
        hit = caster.cast(o, direction, 5.0)
        if hit is None or names[hit.object_index] not in wall_objects:
            return False
        if abs(hit.distance_m - expect_m) > 1e-3:
            return False
    return True


def wall_cases(desc, scene, caster):
    """(wall name, side, eye, yaw, face coordinate, axis index, sign) of clear approaches."""
    cases = []
    for wall in desc["walls"]:
        axis = wall["normal_axis"]
        ai = AXIS[axis]
        li = 2 - ai  # the lateral axis
        for side, rooms, face, sign in (("neg", wall["rooms_neg"], wall["face_neg"], 1.0),
                                        ("pos", wall["rooms_pos"], wall["face_pos"], -1.0)):
            if rooms == ["Outside"] and wall["level"] != 0:
                continue  # no ground to stand on outside the upper floor
            floor = level_y(desc, wall["level"])
            lo, hi = wall["min"][li] + 0.6, wall["max"][li] - 0.6
            found = 0
            for lateral in np.arange(lo, hi, 0.3):
                start = np.zeros(3)
                start[ai] = face - sign * 0.8
                start[li] = lateral
                start[1] = floor + 1.7
                d = np.zeros(3)
                d[ai] = sign
                if clear_approach(scene, caster, start, d, wall["objects"], 0.8):
                    cases.append((wall["name"], side, start, yaw_for(axis, sign), face, ai, sign))
                    found += 1
                    if found == 2:
                        break
    return cases


def test_every_wall_stops_the_body_within_2cm(house):
    desc, scene, caster = house
    cases = wall_cases(desc, scene, caster)
    sides = {(c[0], c[1]) for c in cases}
    # Every wall is approached from at least one side (upper exterior walls from inside).
    assert {c[0] for c in cases} == {w["name"] for w in desc["walls"]}
    assert len(sides) >= 2 * len(desc["walls"]) - 4
    for name, side, eye, yaw, face, ai, sign in cases:
        c = run(scene, caster, eye, yaw, seconds=1.0)
        gap = sign * (face - c.eye_m[ai]) - R
        assert 0.0 <= gap <= 0.02, f"{name} ({side}): capsule surface {gap:.4f} m from the wall"
        assert c.eye_m[1] == pytest.approx(eye[1], abs=1e-6)


def test_every_door_lets_the_body_through(house):
    desc, scene, caster = house
    for door in desc["doors"]:
        ai = AXIS[door["axis"]]
        for sign in (1.0, -1.0):
            eye = np.array(door["centre"], dtype=float)
            eye[1] += 1.7
            eye[ai] -= sign * 1.0
            c = run(scene, caster, eye, yaw_for(door["axis"], sign), seconds=1.3)
            passed = sign * (c.eye_m[ai] - door["centre"][ai])
            assert passed > 0.8, f"{door['name']} ({sign:+.0f}): stopped {passed:.3f} m past the centre"
            assert c.stats["blocked_by"] is None, door["name"]


def test_stairs_lead_to_the_upper_floor(house):
    desc, scene, caster = house
    st = desc["stairs"]
    foot = np.array(st["bottom"]["foot"], float) + [0, 1.7, 0]
    arrival = np.array(st["top"]["arrival"], float)
    length = float(np.linalg.norm((arrival - foot)[[0, 2]]))
    c = run(scene, caster, foot, 0.0, seconds=length / 1.4 + 0.2)
    assert c.eye_m[1] == pytest.approx(st["top"]["y"] + 1.7, abs=1e-5)
    assert c.stats["floor_y_m"] == pytest.approx(st["top"]["y"], abs=1e-5)
    assert c.eye_m[2] < arrival[2] + 0.1
    # And back down to the ground floor.
    c2 = Controller(WalkOptions(), caster, eye_m=c.eye_m, yaw_deg=180.0, origin_m=scene.origin_m)
    for _ in range(int((length / 1.4 + 0.2) * 30)):
        c2.update(FrameInput(frame_s=1 / 30, forward=1.0))
    assert c2.eye_m[1] == pytest.approx(1.7, abs=1e-5)


def test_railing_and_table_block(house):
    desc, scene, caster = house
    names = [o.name for o in scene.objects]
    # The landing's well railing, walking south towards it from the landing.
    rail = next(r for r in desc["railings"] if r["name"] == "Railing_Well_South")
    eye = np.array([1.2, rail["min"][1] + 1.7, rail["max"][2] + 1.0])
    c = run(scene, caster, eye, 0.0, seconds=1.5)
    assert names[c.stats["blocked_by"]] == "Railing_Well_South"
    assert 0.0 <= c.eye_m[2] - rail["max"][2] - R <= 0.02
    table = desc["furniture"][0]
    eye = np.array([-3.3, 1.7, table["max"][2] + 1.0])
    c = run(scene, caster, eye, 0.0, seconds=1.5)
    assert names[c.stats["blocked_by"]] == table["name"]
    assert 0.0 <= c.eye_m[2] - table["max"][2] - R <= 0.02


def test_running_up_and_down_the_stairs(house):
    desc, scene, caster = house
    st = desc["stairs"]
    foot = np.array(st["bottom"]["foot"], float) + [0, 1.7, 0]
    c = Controller(WalkOptions(), caster, eye_m=foot, yaw_deg=0.0, origin_m=scene.origin_m)
    for _ in range(60):  # 2 s running at 3.5 m/s: 7 m, past the top of the flight
        c.update(FrameInput(frame_s=1 / 30, forward=1.0, run=True))
    assert c.eye_m[1] == pytest.approx(st["top"]["y"] + 1.7, abs=1e-5)
    c.update(FrameInput(frame_s=0.0, look_dx_px=180.0 / 0.12))  # turn round
    for _ in range(60):
        c.update(FrameInput(frame_s=1 / 30, forward=1.0, run=True))
    assert c.eye_m[1] == pytest.approx(1.7, abs=1e-5)

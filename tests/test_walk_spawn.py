"""Spawn points: a marker node (at eye height or on the floor, facing its -Z), the sample
house's marker, and on synthetic houses without one: outside the main exterior door (eaves, a
porch on posts, a veranda, a fence with a gate, front and back doors, a slope, a flat roof, a
turned house, several buildings), the longest facade of a house without a door, and the largest
room of an interior-only model.  Expectations are the authored doors' positions."""

from __future__ import annotations

import math

import numpy as np
import pytest
from spawn_houses import Door, House, add_house, door_centre, fence, ground, outward

from archwalk.scene import SceneObject
from archwalk.walk.controller import Controller
from archwalk.walk.input import FrameInput
from archwalk.walk.options import WalkOptions
from archwalk.walk.raycast import RayCaster
from archwalk.walk.shapes import SceneBuilder, box_triangles
from archwalk.walk.spawn import compass, find_spawn

EYE_H = WalkOptions().eye_height_m
WINDOWS = [Door("s", -3.0, 1.2, 2.1, 0.9), Door("e", 1.5, 1.0, 2.0, 1.0),
           Door("w", 0.0, 1.4, 2.1, 0.8)]


def marker(name, position, yaw_deg):
    """A node matrix: translation times a rotation about +Y by -yaw (local -Z -> the facing)."""
    t = math.radians(-yaw_deg)
    m = np.eye(4)
    m[:3, :3] = [[math.cos(t), 0, math.sin(t)], [0, 1, 0], [-math.sin(t), 0, math.cos(t)]]
    m[:3, 3] = position
    return SceneObject(name, [], m)


def little_house():
    """A 6 x 6 m room of 0.2 m walls with one 1 m door east, standing on a big ground plane."""
    sb = SceneBuilder()
    ground(sb)
    add_house(sb, House((6.0, 6.0), wall_h=2.6, openings=[Door("e", 0.0, 1.0, 2.1)]))
    return sb


def yaw_towards(direction) -> float:
    return math.degrees(math.atan2(direction[0], -direction[2]))


def angle_diff(a, b) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


def walk_in(scene, caster, spawn, seconds=6.0):
    c = Controller(WalkOptions(), caster, eye_m=spawn.eye_m, yaw_deg=spawn.yaw_deg,
                   origin_m=scene.origin_m)
    for _ in range(int(seconds * 30)):
        c.update(FrameInput(frame_s=1 / 30, forward=1.0))
    return c.eye_m


def check_outside_door(scene, spawn, door_at, out, ground_y=0.0, standoff=(2.9, 3.1)):
    """The spawn stands in front of the door (on its axis within 5 cm), ``standoff`` metres out
    along the outward normal ``out``, at eye height above ``ground_y``, facing the door."""
    rel = spawn.eye_m - door_at
    along = float(rel[[0, 2]] @ out[[0, 2]])
    lateral = float(np.linalg.norm(rel[[0, 2]] - along * out[[0, 2]]))
    assert standoff[0] <= along <= standoff[1], spawn
    assert lateral < 0.05, spawn
    assert spawn.eye_m[1] == pytest.approx(ground_y + EYE_H, abs=0.02), spawn
    assert angle_diff(spawn.yaw_deg, yaw_towards(-out)) < 2.0, spawn


def check_walked_in(scene, caster, spawn, door_at, out, seconds=6.0):
    end = walk_in(scene, caster, spawn, seconds)
    assert float((end - door_at)[[0, 2]] @ out[[0, 2]]) < -1.0, (end, spawn)


# -- markers -----------------------------------------------------------------------------------
def test_marker_at_eye_height_is_the_eye():
    scene = little_house().build(origin_m=(10.0, 0.0, 0.0))
    scene.objects.append(marker("spawn", (1.0, 1.6, 1.0), 90.0))
    spawn = find_spawn(scene, WalkOptions())
    assert np.allclose(spawn.eye_m, [1.0, 1.6, 1.0]) and spawn.yaw_deg == pytest.approx(90.0)
    assert spawn.rule == "marker" and "spawn" in spawn.reason
    assert len(spawn.entrances) == 1   # the door is listed even though the marker wins


def test_marker_on_the_floor_gets_eye_height():
    scene = little_house().build()
    scene.objects.append(marker("Camera", (-1.0, 0.02, 0.5), -135.0))
    spawn = find_spawn(scene, WalkOptions(eye_height_m=1.6))
    assert np.allclose(spawn.eye_m, [-1.0, 1.6, 0.5], atol=1e-6)
    assert spawn.yaw_deg == pytest.approx(-135.0)


def test_sample_house_spawn(repo_root):
    import json

    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions

    desc = json.loads((repo_root / "assets" / "house.json").read_text())
    scene = load_scene(repo_root / "assets" / "house.glb", LoadOptions(use_cache=False))
    spawn = find_spawn(scene, WalkOptions())
    assert np.allclose(spawn.eye_m, desc["spawn"]["eye"], atol=1e-5)
    assert spawn.yaw_deg == pytest.approx(desc["spawn"]["yaw_deg"], abs=1e-6)
    # Its one exterior door is found, on the south wall's outer face.
    front = next(d for d in desc["doors"] if "Outside" in d["rooms"])
    wall = next(w for w in desc["walls"] if w["name"] == front["wall"])
    [ent] = spawn.entrances
    assert ent.facade == "south" and ent.width_m == pytest.approx(front["width_m"], abs=0.03)
    assert ent.door_m[0] == pytest.approx(front["centre"][0], abs=0.03)
    assert ent.door_m[2] == pytest.approx(max(wall["face_neg"], wall["face_pos"]), abs=0.03)
    # Without its marker the house starts outside that door, where the marker stands.
    scene.objects = [o for o in scene.objects if o.name.lower() not in ("spawn", "camera")]
    bare = find_spawn(scene, WalkOptions())
    assert bare.rule == "entrance" and "south facade" in bare.reason
    assert np.allclose(bare.eye_m, desc["spawn"]["eye"], atol=0.03)
    assert angle_diff(bare.yaw_deg, desc["spawn"]["yaw_deg"]) < 1.0


def test_empty_scene_spawn():
    spawn = find_spawn(SceneBuilder().build(), WalkOptions())
    assert np.allclose(spawn.eye_m, [0, 1.7, 0]) and spawn.yaw_deg == 0.0
    assert spawn.rule == "empty"


# -- the main entrance -------------------------------------------------------------------------
def test_little_house_door_and_walk_in():
    scene = little_house().build(origin_m=(100.0, 5.0, -40.0))
    caster = RayCaster.from_scene(scene)
    spawn = find_spawn(scene, WalkOptions(), caster)
    door = np.array([3.0, 0.0, 0.0]) + scene.origin_m
    out = np.array([1.0, 0.0, 0.0])
    check_outside_door(scene, spawn, door, out, ground_y=scene.origin_m[1])
    assert spawn.rule == "entrance" and "east facade" in spawn.reason
    assert "facing west" in spawn.reason
    check_walked_in(scene, caster, spawn, door, out)


@pytest.mark.parametrize("eaves_m", [0.3, 0.5])
def test_eaves_do_not_pull_the_start_to_a_side_wall(eaves_m):
    house = House((10.0, 8.0), eaves_m=eaves_m, openings=[Door("s", 1.5, 1.0)] + WINDOWS)
    sb = SceneBuilder()
    ground(sb)
    add_house(sb, house)
    scene = sb.build()
    caster = RayCaster.from_scene(scene)
    spawn = find_spawn(scene, WalkOptions(), caster)
    door = door_centre(house, house.openings[0])
    check_outside_door(scene, spawn, door, outward("s"))
    [ent] = spawn.entrances          # windows are not doors
    assert ent.width_m == pytest.approx(1.0, abs=0.03) and ent.facade == "south"
    assert ent.height_m == pytest.approx(2.1, abs=0.06)
    check_walked_in(scene, caster, spawn, door, outward("s"))


def test_turned_house_with_eaves():
    house = House((9.0, 7.0), eaves_m=0.4, openings=[Door("s", -1.0, 1.0)] + WINDOWS)
    sb = SceneBuilder()
    ground(sb)
    add_house(sb, house, yaw_deg=33.0, at=(2.0, 0.0, -1.0))
    scene = sb.build()
    caster = RayCaster.from_scene(scene)
    spawn = find_spawn(scene, WalkOptions(), caster)
    door = door_centre(house, house.openings[0], 33.0, (2.0, 0.0, -1.0))
    check_outside_door(scene, spawn, door, outward("s", 33.0))
    check_walked_in(scene, caster, spawn, door, outward("s", 33.0))


def test_porch_roof_on_posts():
    house = House((10.0, 8.0), eaves_m=0.3, openings=[Door("s", 0.0, 1.0)] + WINDOWS)
    sb = SceneBuilder()
    ground(sb)
    add_house(sb, house)
    for x in (-2.0, -0.9, 0.9, 2.0):   # posts 2 m out from the facade, a roof over them
        sb.box(f"post_{x}", (x - 0.08, 0.0, 5.9), (x + 0.08, 2.4, 6.06))
    sb.box("porch_roof", (-2.2, 2.4, 3.9), (2.2, 2.55, 6.2))
    scene = sb.build()
    caster = RayCaster.from_scene(scene)
    spawn = find_spawn(scene, WalkOptions(), caster)
    door = door_centre(house, house.openings[0])
    check_outside_door(scene, spawn, door, outward("s"))
    assert len(spawn.entrances) == 1    # the porch between its posts is not a door
    check_walked_in(scene, caster, spawn, door, outward("s"))


def test_veranda_with_steps():
    house = House((10.0, 8.0), floor_y=0.3, eaves_m=0.3, openings=[Door("s", 1.0, 0.9)] + WINDOWS)
    sb = SceneBuilder()
    ground(sb)
    add_house(sb, house)
    sb.box("deck", (-5.0, 0.0, 4.0), (5.0, 0.3, 6.5))
    sb.box("step", (0.2, 0.0, 6.5), (1.8, 0.15, 6.9))
    sb.box("rail_a", (-5.0, 0.3, 6.4), (0.3, 1.2, 6.5))
    sb.box("rail_b", (1.7, 0.3, 6.4), (5.0, 1.2, 6.5))
    scene = sb.build()
    caster = RayCaster.from_scene(scene)
    spawn = find_spawn(scene, WalkOptions(), caster)
    door = door_centre(house, house.openings[0])
    assert door[1] == pytest.approx(0.3)
    rel = spawn.eye_m - door
    # Out in front of the door: on the deck (standing 0.3 m up) or on the ground past it.
    assert abs(rel[0]) < 0.05 and 1.0 <= rel[2] <= 3.1, spawn
    ground_y = 0.3 if rel[2] < 2.5 else (0.15 if rel[2] < 2.9 else 0.0)
    assert spawn.eye_m[1] == pytest.approx(ground_y + EYE_H, abs=0.02), spawn
    assert angle_diff(spawn.yaw_deg, 0.0) < 2.0
    check_walked_in(scene, caster, spawn, door, outward("s"))


def test_fence_with_a_gate():
    house = House((10.0, 8.0), eaves_m=0.5, openings=[Door("s", -1.0, 1.0)] + WINDOWS)
    sb = SceneBuilder()
    ground(sb)
    add_house(sb, house)
    fence(sb, 9.0, 8.0, gate_x=-1.0, gate_w=1.2)
    scene = sb.build()
    caster = RayCaster.from_scene(scene)
    spawn = find_spawn(scene, WalkOptions(), caster)
    door = door_centre(house, house.openings[0])
    check_outside_door(scene, spawn, door, outward("s"))
    assert len(spawn.entrances) == 1    # the gate is no door
    check_walked_in(scene, caster, spawn, door, outward("s"))


@pytest.mark.parametrize("back_w, main_side", [(1.6, "n"), (1.0, "s"), (1.05, "s")])
def test_front_and_back_doors(back_w, main_side):
    """The widest door wins; within 10 cm, the one facing south."""
    house = House((10.0, 8.0), eaves_m=0.4,
                  openings=[Door("s", 0.0, 1.0), Door("n", 2.0, back_w)] + WINDOWS)
    sb = SceneBuilder()
    ground(sb)
    add_house(sb, house)
    scene = sb.build()
    caster = RayCaster.from_scene(scene)
    spawn = find_spawn(scene, WalkOptions(), caster)
    main = house.openings[0] if main_side == "s" else house.openings[1]
    door = door_centre(house, main)
    check_outside_door(scene, spawn, door, outward(main_side))
    assert len(spawn.entrances) == 2
    other = spawn.entrances[1]
    assert other.facade == ("north" if main_side == "s" else "south")
    assert "widest of 2" in spawn.reason
    check_walked_in(scene, caster, spawn, door, outward(main_side))


def test_house_on_a_slope():
    """The ground rises 10 % to the north; the house's floor is level with the ground at its
    south door, and the visitor starts on the slope below it."""
    sb = SceneBuilder()
    rise = 0.1
    y = lambda z: -rise * z   # noqa: E731 - the terrain's height at z
    sb.add("terrain", np.array([
        [(-30, y(30), 30), (30, y(30), 30), (30, y(-30), -30)],
        [(-30, y(30), 30), (30, y(-30), -30), (-30, y(-30), -30)]], dtype=float))
    house = House((10.0, 8.0), floor_y=y(4.0), eaves_m=0.4, openings=[Door("s", 0.0, 1.0)]
                  + WINDOWS)
    add_house(sb, house)
    scene = sb.build()
    caster = RayCaster.from_scene(scene)
    spawn = find_spawn(scene, WalkOptions(), caster)
    door = door_centre(house, house.openings[0])
    check_outside_door(scene, spawn, door, outward("s"), ground_y=y(spawn.eye_m[2]))
    check_walked_in(scene, caster, spawn, door, outward("s"))


def test_flat_roof_door_on_the_east():
    house = House((8.0, 12.0), roof="flat", eaves_m=0.5, openings=[Door("e", -2.0, 1.2)] + WINDOWS)
    sb = SceneBuilder()
    ground(sb)
    add_house(sb, house)
    scene = sb.build()
    caster = RayCaster.from_scene(scene)
    spawn = find_spawn(scene, WalkOptions(), caster)
    door = door_centre(house, house.openings[0])
    check_outside_door(scene, spawn, door, outward("e"))
    assert "east facade" in spawn.reason and compass(spawn.yaw_deg) == "west"
    check_walked_in(scene, caster, spawn, door, outward("e"))


def test_several_buildings_start_at_the_main_one():
    house = House((10.0, 8.0), eaves_m=0.4, openings=[Door("w", 2.5, 1.0)] + WINDOWS)
    shed = House((3.0, 3.0), wall_h=2.2, openings=[Door("s", 0.0, 0.9, 2.0)])
    sb = SceneBuilder()
    ground(sb)
    add_house(sb, house)
    add_house(sb, shed, prefix="shed", at=(10.0, 0.0, 6.0))
    add_house(sb, House((4.0, 4.0), openings=[Door("s", 0.0, 2.5)]), prefix="garage",
              at=(-12.0, 0.0, -8.0))
    scene = sb.build()
    caster = RayCaster.from_scene(scene)
    spawn = find_spawn(scene, WalkOptions(), caster)
    door = door_centre(house, house.openings[0])
    check_outside_door(scene, spawn, door, outward("w"))
    assert len(spawn.entrances) == 1
    check_walked_in(scene, caster, spawn, door, outward("w"))


# -- without an exterior door ------------------------------------------------------------------
def test_no_exterior_door_faces_the_longest_facade():
    house = House((12.0, 6.0), eaves_m=0.4, openings=list(WINDOWS))
    sb = SceneBuilder()
    ground(sb)
    add_house(sb, house)
    scene = sb.build()
    spawn = find_spawn(scene, WalkOptions())
    assert spawn.rule == "facade" and spawn.entrances == ()
    assert "no exterior door" in spawn.reason and "12.0 m" in spawn.reason
    # In front of the middle of the south or the north facade (both 12 m), 3 m out, facing it.
    x, y, z = spawn.eye_m
    assert abs(x) < 0.3 and abs(abs(z) - 6.0) < 0.05 and y == pytest.approx(EYE_H, abs=0.02)
    assert angle_diff(spawn.yaw_deg, 0.0 if z > 0 else 180.0) < 2.0


def test_interior_only_model_starts_in_the_largest_room():
    """Two closed rooms (6 x 5 and 3 x 5 m inside) joined by an inner door, no ground, no way
    out: the visitor starts inside the larger one, on its floor."""
    house = House((9.6, 5.4), openings=[], inner_walls=[((1.2, 0.0, -2.5), (1.4, 2.7, -0.5)),
                                                         ((1.2, 0.0, 0.5), (1.4, 2.7, 2.5)),
                                                         ((1.2, 2.1, -0.5), (1.4, 2.7, 0.5))])
    sb = SceneBuilder()
    add_house(sb, house, at=(50.0, 3.0, 20.0))
    scene = sb.build()
    spawn = find_spawn(scene, WalkOptions())
    assert spawn.rule == "room" and "largest room" in spawn.reason, spawn.reason
    x, y, z = spawn.eye_m - np.array([50.0, 3.0, 20.0])
    # The larger room: x in (-4.6, 1.2), z in (-2.5, 2.5).  Eye height above its floor.
    assert -4.6 < x < 1.2 and -2.5 < z < 2.5 and y == pytest.approx(EYE_H, abs=0.02)


def test_search_time_is_small():
    """Well under a second on a 30k-triangle site (the speed is measured in benchmarks)."""
    import time

    house = House((10.0, 8.0), eaves_m=0.4, openings=[Door("s", 0.0, 1.0)] + WINDOWS)
    sb = SceneBuilder()
    ground(sb)
    add_house(sb, house)
    rng = np.random.default_rng(3)
    corners = rng.uniform([-4, 0.0, -3], [4, 2.0, 1.5], (2500, 3))
    clutter = [box_triangles(p, p + 0.3) for p in corners]
    sb.add("furniture", np.concatenate(clutter))
    scene = sb.build()
    caster = RayCaster.from_scene(scene)
    find_spawn(scene, WalkOptions(), caster)
    t0 = time.perf_counter()
    spawn = find_spawn(scene, WalkOptions(), caster)
    assert time.perf_counter() - t0 < 1.0
    assert spawn.rule == "entrance"

"""Doors that open (`archwalk.walk.doors`, `door_motion`, `door_caster`): detection of door
leaves and their hinge against the authored geometry, collision that follows the swinging leaf,
and a leaf that never traps the body.

The scene: a floor, a wall 0.2 m thick in the plane z = 0 with a doorway x in [0, 0.92], y in
[0, 2.05], and a leaf 0.9 x 2.0 x 0.04 m at x in [0.005, 0.905] (5 mm from the jamb at x = 0,
15 mm from the other one), z in [-0.02, 0.02].  So the leaf's thin axis is z, its width axis x,
its hinge the edge at x = 0.005 (the smaller frame gap), and for a visitor coming from +z it
swings towards -z about the axis x = 0.005, z = -0.02.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from archwalk.scene import Material
from archwalk.walk.controller import Controller
from archwalk.walk.door_caster import DoorCaster, walk_caster
from archwalk.walk.doors import find_leaves, is_door_name, parse_words
from archwalk.walk.input import FrameInput
from archwalk.walk.options import WalkOptions
from archwalk.walk.shapes import SceneBuilder, box_triangles

LEAF_LO, LEAF_HI = (0.005, 0.01, -0.02), (0.905, 2.01, 0.02)
DOORWAY_X = (0.0, 0.92)
WALL_Z = 0.1          # half the wall's thickness
CENTRE_X = 0.46


def door_scene(name="Door", frame=True):
    b = SceneBuilder()
    b.floor("Floor", -3.0, 3.0, -3.0, 3.0)
    if frame:
        b.box("Wall_left", (-3.0, 0.0, -WALL_Z), (DOORWAY_X[0], 2.5, WALL_Z))
        b.box("Wall_right", (DOORWAY_X[1], 0.0, -WALL_Z), (3.0, 2.5, WALL_Z))
        b.box("Lintel", (DOORWAY_X[0], 2.05, -WALL_Z), (DOORWAY_X[1], 2.5, WALL_Z))
    b.box(name, LEAF_LO, LEAF_HI)
    return b.build()


def options(mode="auto"):
    o = WalkOptions()
    o.door_opening = mode
    return o


def controller(scene, opts, eye=(CENTRE_X, 1.7, 2.0), yaw=0.0):
    return Controller(opts, walk_caster(scene, opts), eye_m=eye, yaw_deg=yaw)


def walk(ctrl, seconds, forward=1.0, right=0.0, each=None):
    for _ in range(int(round(seconds * 60))):
        ctrl.update(FrameInput(frame_s=1 / 60, forward=forward, right=right))
        if each is not None:
            each(ctrl)


# -- detection ---------------------------------------------------------------------------------
def test_the_leaf_is_found_with_the_authored_axes_size_and_hinge():
    scene = door_scene()
    caster = walk_caster(scene, options())
    assert isinstance(caster, DoorCaster)
    leaves = caster.doors.leaves
    assert [leaf.name for leaf in leaves] == ["Door"]
    leaf = leaves[0]
    assert abs(abs(leaf.thin_axis[2]) - 1.0) < 1e-9
    assert abs(abs(leaf.width_axis[0]) - 1.0) < 1e-9
    assert leaf.thickness_m == pytest.approx(0.04, abs=1e-6)
    assert leaf.width_m == pytest.approx(0.9, abs=1e-6)
    assert leaf.height_m == pytest.approx(2.0, abs=1e-6)
    assert leaf.hinge_rule == "frame gap"
    for side in (1, -1):
        hinge = leaf.hinge_point(side)
        z_face = side * 0.02 * np.sign(leaf.thin_axis[2])
        assert hinge == pytest.approx([0.005, 0.01, z_face], abs=1e-6)
        # Nothing stops it before 90 degrees on either side.
        assert leaf.max_open_deg[side] == 90.0


def test_a_handle_marks_the_free_edge():
    b = SceneBuilder()
    b.floor("Floor", -3.0, 3.0, -3.0, 3.0)
    leaf = box_triangles(LEAF_LO, LEAF_HI)
    handle = box_triangles((0.06, 1.0, 0.02), (0.18, 1.03, 0.07))  # near x = 0: free edge there
    b.add("Porte d'entrée", np.concatenate([leaf, handle]))
    leaves = find_leaves(b.build(), WalkOptions().door_words)
    assert len(leaves) == 1 and leaves[0].hinge_rule == "handle"
    assert len(leaves[0].rows) == 24  # the handle moves with the leaf
    hinge = leaves[0].hinge_point(1)
    assert hinge[0] == pytest.approx(0.905, abs=1e-6)


def test_names_are_matched_as_whole_words_in_several_languages():
    words = parse_words(WalkOptions().door_words)
    for name in ("Door", "Tür", "porte", "Front_Door.001", "IfcDoor D01", "dveře 2", "DoorLeaf",
                 "puerta"):
        assert is_door_name(name, words), name
    for name in ("Doorbell panel", "Outdoor lamp", "Wall_Ext_South", "Türkis", "Portal"):
        assert not is_door_name(name, words), name


def test_detection_by_material_name_and_not_by_a_doorbell():
    assert [leaf.name for leaf in find_leaves(door_scene("Tür"))] == ["Tür"]
    assert find_leaves(door_scene("Doorbell panel")) == []
    scene = door_scene("Mesh_12")
    scene.materials.append(Material("Puerta_roble"))
    scene.objects[-1].primitives[0].material = 1
    assert [leaf.name for leaf in find_leaves(scene)] == ["Mesh_12"]


def test_a_frame_is_not_a_leaf():
    b = SceneBuilder()
    b.floor("Floor", -3.0, 3.0, -3.0, 3.0)
    frame = np.concatenate([box_triangles((-0.05, 0.0, -0.05), (0.0, 2.05, 0.05)),
                            box_triangles((0.92, 0.0, -0.05), (0.97, 2.05, 0.05)),
                            box_triangles((-0.05, 2.05, -0.05), (0.97, 2.1, 0.05))])
    b.add("Door frame", frame)
    assert find_leaves(b.build()) == []


# -- walking through ---------------------------------------------------------------------------
def test_a_closed_door_blocks_when_opening_is_off():
    scene = door_scene()
    ctrl = controller(scene, options("off"))
    walk(ctrl, 4.0)
    # Stopped at the leaf: its face z = 0.02, plus radius and skin.
    expected = 0.02 + ctrl.options.body_radius_m + 0.01
    assert ctrl.feet_m[2] == pytest.approx(expected, abs=0.01)
    assert ctrl.stats["doors_opened"] == []


def test_walking_up_opens_the_door_away_and_it_closes_behind():
    scene = door_scene()
    ctrl = controller(scene, options("auto"))
    doors = ctrl.doors
    clearances = []
    walk(ctrl, 3.2, each=lambda c: clearances.append(c.doors.body_distance(0, c.body)))
    assert ctrl.feet_m[2] < -WALL_Z - 1.0, ctrl.feet_m
    assert ctrl.stats["doors_opened"] == ["Door"]
    assert doors.side[0] == -int(np.sign(doors.leaves[0].thin_axis[2]))  # away: towards -z
    assert min(clearances) >= ctrl.body.radius
    walk(ctrl, 1.5, forward=0.0)
    assert doors.state[0] == "closed" and doors.angle_deg[0] == 0.0


def test_the_open_leaf_collides_where_it_was_turned_to():
    scene = door_scene()
    caster = walk_caster(scene, options())
    doors = caster.doors
    doors.open(0, side=-int(np.sign(doors.leaves[0].thin_axis[2])))
    for _ in range(200):
        doors.step(None, np.zeros(3), 1 / 120, walking=False)
    assert doors.angle_deg[0] == 90.0
    # Open 90 degrees towards -z about (0.005, -0.02): the leaf's faces are now x = 0.005 and
    # x = 0.045, for z in [-0.92, -0.02].  A ray along -x at z = -0.5 meets x = 0.045.
    hit = caster.cast((0.5, 1.0, -0.5), (-1.0, 0.0, 0.0))
    assert hit is not None and hit.object_index == len(scene.objects) - 1
    assert hit.distance_m == pytest.approx(0.5 - 0.045, abs=1e-6)
    assert hit.normal == pytest.approx([1.0, 0.0, 0.0], abs=1e-9)
    # The doorway itself is free: a ray along -z through its middle meets nothing; closed, the
    # same ray met the leaf's face z = 0.02.
    ray = np.array([[CENTRE_X, 1.0, 1.0]]), np.array([[0.0, 0.0, -1.0]])
    assert not np.isfinite(caster.cast_batch(*ray)[0][0])
    assert walk_caster(scene, options("off")).cast_batch(*ray)[0][0] == pytest.approx(0.98)
    tri, q, s, d = caster.capsule_contacts((0.3, 1.0, -0.5), (0.3, 1.5, -0.5), 0.3)
    assert len(d) and d.min() == pytest.approx(0.3 - 0.045, abs=1e-6)


def test_a_door_swinging_into_the_body_never_traps_it():
    scene = door_scene()
    opts = options("key")
    ctrl = controller(scene, opts, eye=(0.6, 1.7, -0.5), yaw=90.0)
    doors = ctrl.doors
    doors.open(0, side=-int(np.sign(doors.leaves[0].thin_axis[2])))
    clearances = []

    def watch(c):
        clearances.append(c.doors.body_distance(0, c.body))

    walk(ctrl, 1.0, forward=0.0, each=watch)
    stopped = float(doors.angle_deg[0])
    assert 0.0 < stopped < 90.0  # it stopped at the body
    walk(ctrl, 0.4, forward=1.0, each=watch)   # facing +x: steps away along the wall
    assert ctrl.feet_m[0] > 1.0
    walk(ctrl, 1.0, forward=0.0, each=watch)
    assert doors.angle_deg[0] == 90.0          # and then it opened fully
    # Closing onto a body standing in the sweep stops too.
    ctrl.teleport((0.6, 1.7, -0.5), yaw_deg=0.0)
    doors.close(0)
    walk(ctrl, 1.0, forward=0.0, each=watch)
    assert 0.0 < doors.angle_deg[0] < 90.0
    walk(ctrl, 1.5, forward=1.0, each=watch)   # facing -z: away from the wall
    walk(ctrl, 1.0, forward=0.0, each=watch)
    assert ctrl.feet_m[2] < -2.0 and doors.angle_deg[0] == 0.0  # then it closed
    assert min(clearances) >= ctrl.body.radius


def test_e_opens_the_door_in_front_in_key_mode():
    scene = door_scene()
    ctrl = controller(scene, options("key"), eye=(CENTRE_X, 1.7, 0.8))
    walk(ctrl, 1.0)
    assert ctrl.doors.angle_deg[0] == 0.0       # walking up opens nothing in "key" mode
    ctrl.update(FrameInput(frame_s=1 / 60, events=["use_door"]))
    walk(ctrl, 1.0, forward=0.0)
    assert ctrl.doors.angle_deg[0] == 90.0
    walk(ctrl, 2.0)
    assert ctrl.feet_m[2] < -1.0
    assert ctrl.stats["doors_opened"] == ["Door"]


def test_no_leaves_gives_the_plain_caster():
    from archwalk.walk.raycast import RayCaster

    b = SceneBuilder()
    b.floor("Floor", -3.0, 3.0, -3.0, 3.0)
    assert isinstance(walk_caster(b.build(), options()), RayCaster)
    assert isinstance(walk_caster(door_scene(), options("off")), RayCaster)
    assert math.isfinite(WalkOptions().door_trigger_m)


# -- archwalk walk -----------------------------------------------------------------------------
def write_obj(scene, path):
    """The scene's objects as an OBJ file (metres, +Y up, one ``o`` per object)."""
    lines, base = [], 1
    for obj in scene.objects:
        lines.append(f"o {obj.name}")
        for prim in obj.primitives:
            lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in prim.positions]
            lines += [f"f {a + base} {b + base} {c + base}" for a, b, c in prim.indices]
            base += len(prim.positions)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


@pytest.mark.parametrize("doors", ["auto", "off"])
def test_walk_command_reports_the_doors_it_opened(doors, tmp_path, capsys):
    import json

    from archwalk.cli import main

    path = tmp_path / "door.obj"
    write_obj(door_scene(), path)
    argv = ["walk", str(path), "--units", "m", "--no-cache", f"--start={CENTRE_X},1.7,2",
            "--dir", "0,0,-1", "--distance", "4", "--doors", doors]
    assert main(argv + ["--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    if doors == "auto":
        assert report["doors_opened"] == ["Door"] and not report["blocked"]
        assert report["end_m"][2] == pytest.approx(-2.0, abs=1e-3)
    else:
        assert report["doors_opened"] == [] and report["blocked"]
        assert report["blocked_by"] == "Door"
        assert report["end_m"][2] == pytest.approx(0.28, abs=0.01)
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert ("doors       opened Door" in text) == (doors == "auto")


# -- rendering the swung leaf -------------------------------------------------------------------
def test_the_open_leaf_is_drawn_where_it_collides(ctx):
    """Depth and id of a 64 x 48 render looking along -x at the leaf opened 90 degrees towards
    -z: its face x = 0.045 (z in [-0.92, -0.02]) is a plane at view distance 2 - 0.045."""
    import imgcheck
    from archwalk.app.door_view import DoorView
    from archwalk.camera import Camera
    from archwalk.render.options import RenderOptions
    from archwalk.render.renderer import Renderer

    scene = door_scene()
    opts = options("key")
    ctrl = Controller(opts, walk_caster(scene, opts), eye_m=(1.2, 1.7, 0.8))  # near: stays open
    leaf_id = len(scene.objects)  # object index + 1
    r = Renderer(ctx, RenderOptions())
    view = DoorView()
    try:
        r.set_scene(scene)
        camera = Camera(position_m=[2.0, 1.0, -0.47], yaw_deg=-90.0)
        assert view.sync(ctrl, r)          # the first sync poses the leaves (closed)
        r.render(camera, (64, 48), output="depth")
        closed_ids = r.read_aov("id")
        assert not np.any(closed_ids[20:28, 24:40] == leaf_id)   # closed, it is not there
        ctrl.doors.open(0, side=-int(np.sign(ctrl.doors.leaves[0].thin_axis[2])))
        walk(ctrl, 1.0, forward=0.0)
        assert view.sync(ctrl, r) and not view.sync(ctrl, r)  # once per change
        r.render(camera, (64, 48), output="depth")
        depth, ids = r.read_aov("depth"), r.read_aov("id")
        leaf = ids == leaf_id
        assert leaf[20:28, 24:40].all()
        imgcheck.assert_close(depth, 2.0 - 0.045, 2e-3, "door_open_depth", mask=leaf)
        # The sun's shadow map is drawn again when a leaf moved, and only then.
        shadow = r.pass_named("shadow_map")
        r.render(camera, (64, 48))
        drawn = shadow.renders
        r.render(camera, (64, 48))
        assert shadow.renders == drawn
        ctrl.doors.close(0)
        walk(ctrl, 1.0, forward=0.0)
        assert view.sync(ctrl, r)
        r.render(camera, (64, 48))
        assert shadow.renders == drawn + 1
        r.render(camera, (64, 48), output="depth")
        assert not np.any(r.read_aov("id")[20:28, 24:40] == leaf_id)   # closed again
    finally:
        r.release()


# -- an IFC door with its lining ----------------------------------------------------------------
def write_ifc_door(path):
    """An IFC wall (y 0..0.2, 3 m high) with a doorway x 4.5..5.5, filled by an IfcDoor whose body
    is a lining (jambs 5 cm, head) and a closed panel x 4.553..5.44, y 0.08..0.12, z 0.01..2.04:
    3 mm from the jamb at x = 4.55, 10 mm from the other (IFC frame, metres)."""
    pytest.importorskip("ifcopenshell")
    import ifc_authoring

    b = ifc_authoring.HouseBuilder()
    b.element("IfcSlab", "ground slab", 0, [((0, -4, -0.2), (10, 6, 0))], b.plaster)
    wall = b.element("IfcWall", "south wall", 0, [((0, 0, 0), (10, 0.2, 3))], b.plaster)
    lining = [((4.5, 0, 0), (4.55, 0.2, 2.1)), ((5.45, 0, 0), (5.5, 0.2, 2.1)),
              ((4.55, 0, 2.05), (5.45, 0.2, 2.1))]
    panel = [((4.553, 0.08, 0.01), (5.44, 0.12, 2.04))]
    door = b.element("IfcDoor", "front door", 0, lining + panel)
    b.opening(wall, 0, (4.5, -0.1, 0.0), (5.5, 0.3, 2.1), door)
    b.f.write(str(path))
    return str(path)


def test_an_ifc_door_swings_its_panel_and_keeps_its_lining(tmp_path, capsys):
    import json

    from archwalk.cli import main
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions

    path = write_ifc_door(tmp_path / "door.ifc")
    scene = load_scene(path, LoadOptions(use_cache=False))
    leaves = find_leaves(scene)
    assert [leaf.name for leaf in leaves] == ["IfcDoor front door"]
    leaf = leaves[0]
    assert leaf.width_m == pytest.approx(0.887, abs=1e-3)
    assert leaf.thickness_m == pytest.approx(0.04, abs=1e-3)
    assert leaf.height_m == pytest.approx(2.03, abs=1e-3)
    caster = walk_caster(scene, options())
    leaf = caster.doors.leaves[0]
    assert leaf.hinge_rule == "frame gap"
    hinge_file = scene.to_file_frame(leaf.hinge_point(1))
    assert hinge_file[0] == pytest.approx(4.553, abs=1e-3)   # file x = IFC x
    total = sum(len(p.indices) for p in scene.objects[leaf.object_index].primitives)
    assert len(leaf.rows) == 12 < total                      # the lining stays put
    argv = ["walk", path, "--no-cache", "--start=5,1.7,2", "--dir", "0,0,-1", "--distance", "4",
            "--json"]
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["doors_opened"] == ["IfcDoor front door"] and not report["blocked"]
    assert main(argv + ["--doors", "off"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["blocked"] and report["blocked_by"] == "IfcDoor front door"


def test_a_snapshot_keeps_the_doors_for_an_exact_replay():
    scene = door_scene()
    opts = options("auto")
    first = controller(scene, opts)
    walk(first, 1.0)                      # mid-way: the door is swinging
    assert 0.0 < first.doors.angle_deg[0] < 90.0
    state = first.snapshot()
    second = controller(scene, opts)
    second.restore(state)
    assert second.doors.angle_deg[0] == first.doors.angle_deg[0]
    walk(first, 1.5)
    walk(second, 1.5)
    assert np.array_equal(first.feet_m, second.feet_m)
    assert np.array_equal(first.doors.angle_deg, second.doors.angle_deg)


def test_info_lists_the_door_leaves(tmp_path, capsys):
    import json

    from archwalk.cli import main

    path = tmp_path / "door.obj"
    write_obj(door_scene(), path)
    assert main(["info", str(path), "--units", "m", "--no-cache", "--json"]) == 0
    leaves = json.loads(capsys.readouterr().out)["door_leaves"]
    assert len(leaves) == 1 and leaves[0]["name"] == "Door"
    assert leaves[0]["hinge_m"] == pytest.approx([0.005, 0.01, 0.0], abs=1e-5)
    assert leaves[0]["hinge_rule"] == "frame gap" and leaves[0]["max_open_deg"] == [90.0, 90.0]
    assert main(["info", str(path), "--units", "m", "--no-cache"]) == 0
    assert "door leaves (1):\n  Door: 0.90 x 2.00 m, hinge at (0.005, 0.010, 0.000) m (frame gap)" \
        in capsys.readouterr().out


@pytest.mark.parametrize("kind", ["idbuffer", "both"])
def test_the_id_buffer_probe_sees_the_leaf_where_it_swung(ctx, kind):
    from archwalk.probe.factory import make_collider

    scene = door_scene()
    opts = options("auto")
    opts.physics_hz = 60.0   # half the probes of the default rate: a quicker test
    collider, resources = make_collider(kind, scene, walk_caster(scene, opts), opts, ctx,
                                        asynchronous=False)
    try:
        ctrl = Controller(opts, collider, eye_m=(CENTRE_X, 1.7, 1.3))
        walk(ctrl, 2.4)
        if kind == "both":
            collider.finish()
        assert ctrl.feet_m[2] < -1.0, ctrl.feet_m
        assert ctrl.stats["doors_opened"] == ["Door"]
        if kind == "both":
            assert ctrl.stats["compared"] > 100 and ctrl.stats["disagreements"] == 0
    finally:
        for res in resources:
            res.release()


def test_switching_door_opening_off_closes_the_open_leaves():
    scene = door_scene()
    opts = options("key")
    ctrl = controller(scene, opts, eye=(CENTRE_X, 1.7, 0.8))
    ctrl.update(FrameInput(frame_s=1 / 60, events=["use_door"]))
    walk(ctrl, 1.0, forward=0.0)
    assert ctrl.doors.angle_deg[0] == 90.0
    opts.door_opening = "off"           # the settings tree, changed at run time
    walk(ctrl, 1.0, forward=0.0)
    assert ctrl.doors.angle_deg[0] == 0.0
    ctrl.update(FrameInput(frame_s=1 / 60, events=["use_door"]))
    walk(ctrl, 1.0, forward=0.0)
    assert ctrl.doors.angle_deg[0] == 0.0


def test_the_start_is_found_outside_a_closed_front_door():
    """The spawn search looks through closed leaves: a house whose only doorway holds a closed
    door leaf still gets its start outside that door, facing it."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from spawn_houses import Door, House, add_house, ground

    from archwalk.settings import Settings
    from archwalk.app.walker import make_controller

    sb = SceneBuilder()
    ground(sb)
    add_house(sb, House((8.0, 6.0), openings=[Door("s", 0.0, 0.9)]))
    sb.box("Front door", (-0.45, 0.0, 2.86), (0.45, 2.05, 2.9))   # in the south doorway
    scene = sb.build()
    caster = walk_caster(scene, WalkOptions())
    assert isinstance(caster, DoorCaster) and len(caster.doors.leaves) == 1
    ctrl = make_controller(scene, Settings(), caster=caster)
    spawn = ctrl.spawn
    assert spawn.entrances and spawn.entrances[0].facade == "south"
    assert ctrl.eye_m[2] > 3.0 and abs(ctrl.eye_m[0]) < 0.5      # outside, before the door
    assert abs(math.remainder(ctrl.yaw_deg - 0.0, 360.0)) < 10.0  # facing north, at the door


def test_connected_pieces_by_edges():
    """`doors.components`: the smallest node of each connected part, for a chain given
    backwards, two loops, isolated nodes and a repeated edge."""
    from archwalk.walk.doors import components

    a = np.array([5, 4, 3, 2, 1, 10, 11, 12, 12, 3])
    b = np.array([6, 5, 4, 3, 2, 11, 12, 10, 10, 2])
    labels = components(14, a, b)
    assert labels.tolist() == [0, 1, 1, 1, 1, 1, 1, 7, 8, 9, 10, 10, 10, 13]

"""The IFC reader (archwalk.loaders.ifc) on a two-storey house authored with ifcopenshell.api
(tests/ifc_authoring.py), checked against what was authored: IFC (x, y, z) in metres is the
file frame's (x, z, -y)."""

from __future__ import annotations

import json
import math
import re
import sys
import zipfile

import numpy as np
import pytest

pytest.importorskip("ifcopenshell")

import ifc_authoring as house  # noqa: E402

from archwalk.cli import main  # noqa: E402
from archwalk.errors import InputError  # noqa: E402
from archwalk.loaders import load_scene  # noqa: E402
from archwalk.loaders.options import LoadOptions  # noqa: E402
from archwalk.scene import AlphaMode  # noqa: E402
from archwalk.walk.room_lookup import room_at, rooms_along  # noqa: E402

NO_CACHE = LoadOptions(use_cache=False)


def ifc_to_file(x, y, z):
    """IFC (x east, y north, z up) metres -> the file frame (metres, +Y up)."""
    return np.array([x, z, -y], dtype=np.float64)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("ifc")
    return {
        "m": house.write_house(folder / "house.ifc"),
        "mm": house.write_house(folder / "house_mm.ifc", unit_per_m=1000.0),
        "2x3": house.write_house(folder / "house2x3.ifc", schema="IFC2X3"),
        "nosite": house.write_house(folder / "nosite.ifc", site=False),
        "folder": folder,
    }


@pytest.fixture(scope="module")
def scene(files):
    return load_scene(files["m"], NO_CACHE)


def _classes(scene) -> dict[str, int]:
    counts: dict[str, int] = {}
    for obj in scene.objects:
        cls = obj.name.split()[0]
        counts[cls] = counts.get(cls, 0) + 1
    return counts


@pytest.mark.parametrize("key", ["m", "mm", "2x3"])
def test_counts_storeys_and_bounds_match_the_authored_house(files, key):
    s = load_scene(files[key], NO_CACHE)
    assert s.source_format == "ifc"
    assert _classes(s) == house.ELEMENT_COUNTS
    assert [(st.name, st.elevation_m) for st in s.storeys] == [
        ("Ground floor", pytest.approx(0.0, abs=1e-9)),
        ("Upper floor", pytest.approx(house.UPPER_M, abs=1e-9))]
    # Units from IfcUnitAssignment (the mm file says 10000 units: 10 m) and +Z up -> +Y up:
    # x 0..10, height -0.2 (ground slab) .. 6 (upper walls), IFC y -3 (terrace) .. 6 -> z.
    lo, hi = s.bounds_file()
    np.testing.assert_allclose(lo, [0.0, -0.2, -6.0], atol=1e-5)
    np.testing.assert_allclose(hi, [10.0, 6.0, 3.0], atol=1e-5)
    assert s.units == "m" and not s.units_guessed and s.up_axis == "z"
    assert s.warnings == []


def test_openings_are_cut_from_the_walls(scene):
    """Level rays north from the terrace (IFC y = -1): through the door opening the first thing
    hit is the stair's side (IFC y 4.6); beside it, the south wall's face (y 0); through the
    window opening, the glass pane (y 0.09)."""
    from archwalk.walk.raycast import RayCaster

    caster = RayCaster.from_scene(scene)
    for x, z, first, distance in ((5.0, 1.0, "IfcStair stair", 5.6),
                                  (4.0, 1.0, "IfcWall south wall 0", 1.0),
                                  (2.25, 1.5, "IfcWindow window 0 1.5", 1.09)):
        hit = caster.cast(scene.to_scene_frame(ifc_to_file(x, -1.0, z)), (0, 0, -1), 20.0)
        assert hit is not None and scene.objects[hit.object_index].name == first
        assert hit.distance_m == pytest.approx(distance, abs=1e-4)


def test_site_place_and_true_north(files, scene):
    assert scene.site.latitude_deg == pytest.approx(house.SITE_LAT_DEG, abs=1e-9)
    assert scene.site.longitude_deg == pytest.approx(house.SITE_LON_DEG, abs=1e-9)
    assert scene.site.north_deg == pytest.approx(house.NORTH_DEG, abs=1e-9)
    assert load_scene(files["nosite"], NO_CACHE).site is None


def test_the_sun_takes_the_site_unless_the_user_chose_a_place(scene, files):
    from archwalk.app.options import SunOptions
    from archwalk.app.sun_control import adopt_site, choose_place

    sun = SunOptions()
    assert adopt_site(sun, scene.site)
    assert (sun.latitude_deg, sun.longitude_deg, sun.north_deg) == pytest.approx(
        (house.SITE_LAT_DEG, house.SITE_LON_DEG, house.NORTH_DEG))
    chosen = SunOptions()
    choose_place(chosen, "Tokyo")
    assert not adopt_site(chosen, scene.site) and chosen.place == "Tokyo"
    untouched = SunOptions()
    assert not adopt_site(untouched, load_scene(files["nosite"], NO_CACHE).site)
    assert untouched == SunOptions()


@pytest.mark.parametrize("ifc_point, expected", [
    ((5.0, 3.0, 1.0), "Living room"), ((2.0, 3.0, 4.5), "Bedroom"),
    ((7.0, 3.0, 4.5), "Landing"), ((5.0, -1.0, 1.0), None), ((5.0, 3.0, 2.9), None)])
def test_room_name_at_a_point(scene, ifc_point, expected):
    index = room_at(scene.rooms, scene.to_scene_frame(ifc_to_file(*ifc_point)))
    assert (None if index is None else scene.rooms[index].label) == expected


def test_spaces_are_neither_drawn_nor_collided_with(scene):
    from archwalk.walk.raycast import RayCaster

    assert [r.name for r in scene.rooms] == ["G01", "101", "102"]
    assert [r.storey for r in scene.rooms] == ["Ground floor", "Upper floor", "Upper floor"]
    assert not any(o.name.startswith("IfcSpace") for o in scene.objects)
    # Bedroom and Landing meet at x = 5 with no wall: a ray along +x from x = 4 upstairs goes
    # on to the east wall's inner face at 9.8.
    caster = RayCaster.from_scene(scene)
    hit = caster.cast(scene.to_scene_frame(ifc_to_file(4.0, 2.0, 4.5)), (1, 0, 0), 20.0)
    assert hit is not None and hit.distance_m == pytest.approx(5.8, abs=1e-4)


def test_glazing_renders_as_glass(scene):
    mats = {}
    for obj in scene.objects:
        for prim in obj.primitives:
            mats.setdefault(obj.name.split()[0], []).append(scene.materials[prim.material])
    assert len(mats["IfcWindow"]) == 3
    for mat in mats["IfcWindow"]:
        assert mat.alpha_mode == AlphaMode.BLEND and mat.double_sided
        assert mat.base_color[3] < 1.0
    styled = [m for m in mats["IfcWindow"] if m.name == "Glass"]
    assert len(styled) == 2 and styled[0].base_color[3] == pytest.approx(1.0 - 0.7)
    assert all(m.alpha_mode == AlphaMode.OPAQUE for m in mats["IfcWall"] + mats["IfcStair"])


def _walk_to(ctrl, axis: int, target: float, path, max_frames: int = 2000):
    """Hold forward until the eye's coordinate ``axis`` passes ``target`` (file frame)."""
    from archwalk.walk.input import FrameInput

    sign = math.copysign(1.0, target - ctrl.eye_m[axis])
    for _ in range(max_frames):
        if sign * (ctrl.eye_m[axis] - target) >= 0.0:
            return
        ctrl.update(FrameInput(frame_s=1 / 60, forward=1.0))
        path.append(ctrl.feet_m + np.array([0.0, 0.5, 0.0]))
    raise AssertionError(f"stuck at {ctrl.eye_m} walking to {target} on axis {axis}")


def _turn(ctrl, yaw_deg: float):
    from archwalk.walk.input import FrameInput

    turn = (yaw_deg - ctrl.yaw_deg + 180.0) % 360.0 - 180.0
    ctrl.update(FrameInput(frame_s=1 / 60, look_dx_px=turn / 0.12))
    assert ctrl.yaw_deg == pytest.approx(yaw_deg, abs=1e-6)


def test_probe_walk_through_the_front_door_and_up_the_stair(scene):
    """Outside on the terrace -> north through the door -> west, north, then east up the
    15 risers to the upper floor; the rooms passed are the ones authored there."""
    from archwalk.walk.collide import RayCollider
    from archwalk.walk.controller import Controller
    from archwalk.walk.options import WalkOptions
    from archwalk.walk.raycast import RayCaster

    options = WalkOptions()
    collider = RayCollider(RayCaster.from_scene(scene), max_slope_deg=options.max_slope_deg)
    start = ifc_to_file(5.0, -2.0, 0.0) + [0.0, options.eye_height_m, 0.0]
    ctrl = Controller(options, collider, eye_m=start, yaw_deg=0.0, origin_m=scene.origin_m)
    path = [ctrl.feet_m + np.array([0.0, 0.5, 0.0])]
    _walk_to(ctrl, 2, -3.0, path)                       # north through the door (IFC y 3)
    _turn(ctrl, -90.0)
    _walk_to(ctrl, 0, 2.3, path)                        # west, past the stair's foot
    _turn(ctrl, 0.0)
    _walk_to(ctrl, 2, -5.2, path)                       # north, into the stair's lane
    _turn(ctrl, 90.0)
    _walk_to(ctrl, 0, 8.5, path)                        # east, up the stair
    assert ctrl.feet_m[1] == pytest.approx(house.UPPER_M, abs=0.02)
    assert rooms_along(scene, path) == ["Living room", "Landing"]


def test_walk_json_reports_the_rooms_passed(files, capsys):
    start = ifc_to_file(5.0, -2.0, 1.7)
    code = main(["walk", files["m"], "--no-cache", f"--start={start[0]},{start[1]},{start[2]}",
                 "--dir", "0,0,-1", "--distance", "5", "--json"])
    report = json.loads(capsys.readouterr().out)
    assert code == 0 and not report["blocked"]
    assert report["rooms"] == ["Living room"]
    assert report["end_m"][2] == pytest.approx(-3.0, abs=1e-3)


def test_info_lists_storeys_with_elevations(files, capsys):
    assert main(["info", files["m"], "--no-cache", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["storeys"] == [{"name": "Ground floor", "elevation_m": pytest.approx(0.0)},
                               {"name": "Upper floor", "elevation_m": pytest.approx(3.0)}]
    assert [r["long_name"] for r in info["rooms"]] == ["Living room", "Bedroom", "Landing"]
    assert info["site"]["north_deg"] == pytest.approx(house.NORTH_DEG)


def test_cached_reopen_restores_storeys_rooms_and_site(files, tmp_path, monkeypatch):
    import archwalk.loaders.ifc as ifc_reader

    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(tmp_path / "cache"))
    first = load_scene(files["m"])

    def must_not_read(*_args, **_kwargs):
        raise AssertionError("the second open read the IFC file again")

    monkeypatch.setattr(ifc_reader, "read", must_not_read)
    second = load_scene(files["m"])
    assert second.storeys == first.storeys and second.site == first.site
    assert [(r.name, r.long_name, r.storey) for r in second.rooms] == \
        [(r.name, r.long_name, r.storey) for r in first.rooms]
    for a, b in zip(first.rooms, second.rooms):
        np.testing.assert_array_equal(a.triangles, b.triangles)


def test_ifczip_opens(files):
    target = files["folder"] / "house.ifczip"
    with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.write(files["m"], "house.ifc")
    assert _classes(load_scene(target, NO_CACHE)) == house.ELEMENT_COUNTS


# -- bad input ---------------------------------------------------------------------------------

def _refusal(path) -> str:
    with pytest.raises(InputError) as info:
        load_scene(path, NO_CACHE)
    line = info.value.one_line()
    assert "\n" not in line and "Traceback" not in line
    return line


def _edited(files, name: str, edit) -> str:
    text = open(files["m"], encoding="ascii").read()
    target = files["folder"] / name
    target.write_text(edit(text), encoding="ascii")
    return str(target)


def _wall(files, wall_name: str):
    """(GlobalId, id of its extrusion) of the authored wall called ``wall_name``."""
    import ifcopenshell

    model = ifcopenshell.open(files["m"])
    wall = next(w for w in model.by_type("IfcWall") if w.Name == wall_name)
    return wall.GlobalId, wall.Representation.Representations[0].Items[0].id()


def test_truncated_file_is_refused(files):
    path = _edited(files, "truncated.ifc", lambda t: t[: len(t) // 2])
    assert "truncated" in _refusal(path)


def test_unknown_schema_is_refused(files):
    path = _edited(files, "ifc9.ifc", lambda t: t.replace("FILE_SCHEMA(('IFC4'))",
                                                          "FILE_SCHEMA(('IFC9'))"))
    assert "unknown IFC schema 'IFC9'" in _refusal(path)


def test_not_a_step_file_is_refused(files):
    path = files["folder"] / "text.ifc"
    path.write_text("hello\n")
    assert "not an IFC STEP file" in _refusal(path)


@pytest.mark.parametrize("damage", ["missing entity", "zero depth"])
def test_a_broken_element_is_skipped_with_one_warning(files, damage):
    guid, solid = _wall(files, "north wall 0")
    if damage == "missing entity":   # its representation points at an entity not in the file
        edit = lambda t: re.sub(rf"\(#{solid}\)\);", "(#999999));", t)  # noqa: E731
    else:                            # an extrusion of depth 0 has no solid
        edit = lambda t: re.sub(rf"(#{solid}=IFCEXTRUDEDAREASOLID\([^;]*),[0-9.]+\);",  # noqa: E731
                                r"\1,0.);", t)
    path = _edited(files, f"broken_{damage.replace(' ', '_')}.ifc", edit)
    s = load_scene(path, NO_CACHE)
    counts = dict(house.ELEMENT_COUNTS, IfcWall=house.ELEMENT_COUNTS["IfcWall"] - 1)
    assert _classes(s) == counts
    assert s.warnings == [f"skipped IfcWall {guid}: its geometry could not be built"]


def test_nothing_left_is_refused(files):
    path = _edited(files, "all_broken.ifc", lambda t: re.sub(
        r"(=IFCEXTRUDEDAREASOLID\([^;]*),[0-9.]+\);", r"\1,0.);", t))
    assert "no element's geometry could be built" in _refusal(path)


def test_an_absurd_placement_is_skipped(files):
    import ifcopenshell
    import ifcopenshell.api.geometry

    model = ifcopenshell.open(files["m"])
    stair = model.by_type("IfcStair")[0]
    matrix = np.eye(4)
    matrix[:3, 3] = (1e9, 0.0, 0.0)
    ifcopenshell.api.geometry.edit_object_placement(model, product=stair, matrix=matrix)
    target = files["folder"] / "far.ifc"
    model.write(str(target))
    s = load_scene(target, NO_CACHE)
    assert "IfcStair" not in _classes(s)
    assert len(s.warnings) == 1 and s.warnings[0].startswith(f"skipped IfcStair {stair.GlobalId}")
    assert "from the origin" in s.warnings[0]


def test_bad_file_exits_2_with_one_line(files, capsys):
    path = _edited(files, "truncated_cli.ifc", lambda t: t[:2000])
    assert main(["info", path, "--no-cache"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "truncated" in err[0]


def test_refusal_without_ifcopenshell_names_the_extra(files, monkeypatch):
    monkeypatch.setitem(sys.modules, "ifcopenshell", None)   # import raises ImportError
    line = _refusal(files["m"])
    assert 'pip install "archwalk[ifc]"' in line and "No module named" not in line


def test_progress_is_reported_while_building_geometry(files):
    calls = []
    load_scene(files["m"], NO_CACHE, progress=lambda f, m: calls.append((f, m)))
    fractions = [f for f, _ in calls]
    assert fractions == sorted(fractions) and fractions[-1] == 1.0
    assert any(m == "building IFC geometry" for _, m in calls)


def test_the_model_reads_the_same_whatever_order_the_iterator_threads_finish(files, monkeypatch):
    import archwalk.loaders.ifc as ifc_reader

    def summary(scene):
        return ([(o.name, [p.material for p in o.primitives]) for o in scene.objects],
                [m.name for m in scene.materials], [r.long_name for r in scene.rooms])

    monkeypatch.setattr(ifc_reader, "_THREADS_MAX", 1)
    one_thread = summary(load_scene(files["m"], NO_CACHE))
    real_iterator = ifc_reader._build_geometry

    def reversed_order(path, model, progress, warnings):
        # Hand the shapes over newest first, as a busy thread pool may.
        import ifcopenshell.geom

        shapes = []
        real_class = ifcopenshell.geom.iterator

        class Reversed:
            def __init__(self, *args, **kwargs):
                self._it = real_class(*args, **kwargs)

            def initialize(self):
                ok = self._it.initialize()
                while ok:
                    shapes.append(self._it.get())
                    ok = self._it.next()
                return bool(shapes)

            def get(self):
                return shapes[-1]

            def next(self):
                shapes.pop()
                return bool(shapes)

            def progress(self):
                return 100

        monkeypatch.setattr(ifcopenshell.geom, "iterator", Reversed)
        return real_iterator(path, model, progress, warnings)

    monkeypatch.setattr(ifc_reader, "_build_geometry", reversed_order)
    assert summary(load_scene(files["m"], NO_CACHE)) == one_thread

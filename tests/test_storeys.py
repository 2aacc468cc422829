"""Storeys and rooms for the visitor on the authored two-storey IFC house
(tests/ifc_authoring.py): the panel's "Go to <storey>" buttons stand the visitor on that
storey's floor (authored at 0 m and ``UPPER_M``), and the room line names the room under the
visitor ("Living room — Ground floor").  IFC (x, y, z) in metres is the file frame's (x, z, -y)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("ifcopenshell")

import ifc_authoring as house  # noqa: E402
from panel_fakes import commands_of, fake_viewer, state_of  # noqa: E402
from test_panel_doors import FakeImgui  # noqa: E402

from archwalk.app.actions import ViewerActions  # noqa: E402
from archwalk.app.events import parse_pose  # noqa: E402
from archwalk.app.panel_tools import Tools  # noqa: E402
from archwalk.loaders import load_scene  # noqa: E402
from archwalk.loaders.options import LoadOptions  # noqa: E402
from archwalk.walk.controller import Controller  # noqa: E402
from archwalk.walk.options import WalkOptions  # noqa: E402
from archwalk.walk.raycast import RayCaster  # noqa: E402
from archwalk.walk.storeys import RoomLine, room_text, storey_eye  # noqa: E402

EYE_M = WalkOptions().eye_height_m
ELEVATIONS_M = (0.0, house.UPPER_M)     # as authored: ground floor, upper floor


def ifc_to_file(x, y, z):
    """IFC (x east, y north, z up) metres -> the file frame (metres, +Y up)."""
    return np.array([x, z, -y], dtype=np.float64)


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    path = house.write_house(tmp_path_factory.mktemp("ifc") / "house.ifc")
    return load_scene(path, LoadOptions(use_cache=False))


@pytest.fixture(scope="module")
def caster(scene):
    return RayCaster.from_scene(scene)


def _floor_under(caster, scene, eye_file) -> float:
    """File-frame y of the first surface straight below ``eye_file``."""
    hit = caster.cast(scene.to_scene_frame(eye_file), (0.0, -1.0, 0.0))
    assert hit is not None
    return float(eye_file[1] - hit.distance_m)


def _inside_the_house(eye_file) -> bool:
    lx, ly = house.FOOTPRINT_M
    w = house.WALL_M
    return w < eye_file[0] < lx - w and w < -eye_file[2] < ly - w


def test_storey_pose_stands_on_each_storeys_floor_inside_the_house(scene, caster):
    assert [s.name for s in scene.storeys] == ["Ground floor", "Upper floor"]
    for storey, elevation in zip(scene.storeys, ELEVATIONS_M):
        eye = storey_eye(scene, caster, storey, WalkOptions())
        assert eye is not None
        assert _floor_under(caster, scene, eye) == pytest.approx(elevation, abs=0.1)
        assert eye[1] == pytest.approx(elevation + EYE_M, abs=0.1)
        assert _inside_the_house(eye)


def test_a_storey_with_no_floor_near_its_elevation_has_no_pose(scene, caster):
    from archwalk.scene import Storey

    assert storey_eye(scene, caster, Storey("Attic", 40.0), WalkOptions()) is None


def _app(scene, caster, events):
    ctrl = Controller(WalkOptions(), caster, eye_m=ifc_to_file(5.0, -2.0, 1.7), yaw_deg=30.0)
    return fake_viewer(scene, ctrl, caster, events=events)


def _walk_section(app, imgui) -> None:
    Tools(commands_of(app)).walk(imgui, state_of(app))


def test_panel_go_to_storey_buttons_send_a_start_at_pose_on_that_floor(scene, caster):
    events = []
    app = _app(scene, caster, events)
    fake = FakeImgui()
    _walk_section(app, fake)
    assert [b for b in fake.buttons if b.startswith("Go to")] == [
        "Go to Ground floor (0.00 m)##storey0", "Go to Upper floor (3.00 m)##storey1"]
    assert events == []

    _walk_section(app, FakeImgui(click="Go to Upper floor (3.00 m)##storey1"))
    assert len(events) == 1 and events[0].startswith("start_at:")
    x, y, z, yaw = parse_pose(events[0][len("start_at:"):])
    assert yaw == pytest.approx(30.0)         # facing as before

    class Handler(ViewerActions):
        controller = app.controller

    Handler()._app_event(events[0])
    feet = app.controller.feet_m
    assert feet[1] == pytest.approx(house.UPPER_M, abs=0.1)
    assert _inside_the_house(feet)
    assert app.controller.yaw_deg == pytest.approx(30.0)


def test_panel_go_to_storey_before_collision_is_ready_says_so(scene):
    events = []
    app = _app(scene, RayCaster.from_scene(scene), events)
    app.caster = None
    _walk_section(app, FakeImgui(click="Go to Ground floor (0.00 m)##storey0"))
    assert events == [] and "still being prepared" in app.pick_message


@pytest.mark.parametrize("ifc_feet, expected", [
    ((5.0, 3.0, 0.0), "Living room — Ground floor"),
    ((2.0, 3.0, 3.0), "Bedroom — Upper floor"),
    ((7.0, 3.0, 3.0), "Landing — Upper floor"),
    ((5.0, -2.0, 0.0), ""),                      # on the terrace, outside
])
def test_room_text_under_the_visitor(scene, ifc_feet, expected):
    eye = ifc_to_file(*ifc_feet) + np.array([0.0, EYE_M, 0.0])
    assert room_text(scene, eye, EYE_M) == expected


def test_room_line_is_looked_up_a_few_times_a_second(scene):
    line = RoomLine(every_s=0.25)
    living = ifc_to_file(5.0, 3.0, 0.0) + np.array([0.0, EYE_M, 0.0])
    bedroom = ifc_to_file(2.0, 3.0, 3.0) + np.array([0.0, EYE_M, 0.0])
    assert line.update(scene, living, EYE_M, 10.0) and line.text == "Living room — Ground floor"
    assert not line.update(scene, bedroom, EYE_M, 10.1)      # too soon: not looked up
    assert line.text == "Living room — Ground floor"
    assert line.update(scene, bedroom, EYE_M, 10.3) and line.text == "Bedroom — Upper floor"
    assert line.clear() and line.text == ""


def test_panel_shows_the_room_line(scene, caster):
    app = _app(scene, caster, [])
    app.room_line.text = "Living room — Ground floor"
    fake = FakeImgui()
    _walk_section(app, fake)
    assert "room: Living room — Ground floor" in fake.texts


@pytest.mark.window
def test_viewer_shows_the_room_and_goes_upstairs(scene, caster, xvfb_display, monkeypatch,
                                                 tmp_path):
    """In a real window: the room line follows the visitor, and the panel (Walk open) draws
    the storey buttons; going to the upper floor by its pose names the bedroom or landing."""
    import time

    from archwalk.app.events import start_at_event
    from archwalk.app.viewer import RunOptions, Viewer
    from archwalk.settings import Settings

    monkeypatch.setenv("DISPLAY", xvfb_display)
    monkeypatch.setenv("ARCHWALK_CONFIG_DIR", str(tmp_path / "config"))
    settings = Settings()
    settings.viewer.width, settings.viewer.height = 320, 240
    settings.viewer.vsync = False
    run = RunOptions(gamepad=False, panel_visible=True, panel_sections=frozenset({"walk"}),
                     wait_for_walking=True)
    with Viewer(scene, settings, run, title_name="house.ifc") as v:
        assert v.step()                      # walking ready (input before it is dropped)
        v.push(start_at_event(ifc_to_file(5.0, 3.0, EYE_M + 0.01), 0.0))
        time.sleep(0.3)                      # the first step looked up the spawn's (no) room
        for _ in range(3):
            assert v.step()
        assert v.room_line.text == "Living room — Ground floor"
        upper = storey_eye(scene, caster, scene.storeys[1], v.controller.options)
        v.push(start_at_event(upper, 0.0))
        time.sleep(0.3)                      # past the lookup interval
        for _ in range(2):
            assert v.step()
        assert v.controller.feet_m[1] == pytest.approx(house.UPPER_M, abs=0.1)
        assert v.room_line.text in ("Bedroom — Upper floor", "Landing — Upper floor")

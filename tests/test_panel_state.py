"""The panel reads a `PanelState` snapshot and acts only through `PanelCommands`; every option
change, from the panel, a recorded ``set:`` event or Reset, takes one path
(`ViewerActions.assign_options`) into the one settings tree that the renderer, the controller
and the body read by reference."""

from __future__ import annotations

import copy
import dataclasses
from types import SimpleNamespace

import imgui_bundle
import numpy as np
import pytest
from panel_fakes import fake_viewer, state_of

from archwalk import options_schema as schema
from archwalk.app import events as ev
from archwalk.app.actions import ViewerActions
from archwalk.app.panel import Panel
from archwalk.app.walker import make_controller, with_collider
from archwalk.settings import Settings
from archwalk.walk.input import FrameInput
from archwalk.walk.shapes import SceneBuilder


class _Anything:
    """Any attribute, call or enum member ImGui code touches and whose result is not used."""

    def __getattr__(self, name):
        return _Anything()

    def __call__(self, *args, **kwargs):
        return _Anything()

    def __or__(self, other):
        return self


class EveryWidgetTouched(_Anything):
    """A stand-in for ImGui where every widget is changed and every button clicked."""

    def begin(self, *args):
        return True, True

    def collapsing_header(self, label, flags=0):
        return True

    def tree_node(self, label):
        return True

    def selectable(self, label, selected):
        return True, True

    def button(self, label):
        return True

    def combo(self, label, index, items):
        return (True, (index + 1) % len(items)) if items else (False, index)

    def checkbox(self, label, value):
        return True, not value

    def slider_float(self, label, value, lo, hi, fmt="%.3f"):
        return True, hi

    def slider_int(self, label, value, lo, hi):
        return True, hi

    def input_float(self, label, value, *args):
        return True, value + 1.0

    def input_text(self, label, value, flags=0):
        return True, value


class CommandLog:
    """A `PanelCommands` stand-in that records each call as (method, args)."""

    def __init__(self):
        self.calls = []

    def __getattr__(self, name):
        return lambda *args: self.calls.append((name, args))


@pytest.fixture(scope="module")
def scene():
    sb = SceneBuilder()
    sb.floor("floor", -10.0, 10.0, -10.0, 10.0)
    sb.box("wall", (2.0, 0.0, -3.0), (2.2, 2.5, 3.0))
    return sb.build()


@pytest.fixture(scope="module")
def caster(scene):
    from archwalk.walk.raycast import RayCaster

    return RayCaster.from_scene(scene)


def test_the_panel_reads_its_state_and_acts_only_through_commands(scene, caster, monkeypatch):
    viewer = fake_viewer(scene, make_controller(scene, Settings(), caster=caster), caster)
    viewer.recent_files, viewer.current_path = ["/models/a.glb"], "/models/house.glb"
    monkeypatch.setattr("archwalk.app.panel.dialog_available", lambda: False)  # no dialog
    before = copy.deepcopy(viewer.settings)
    state = state_of(viewer)
    monkeypatch.setattr(imgui_bundle, "imgui", EveryWidgetTouched())
    monkeypatch.setattr(imgui_bundle, "implot", _Anything())
    log = CommandLog()
    Panel(log).draw(state, 600, frozenset())

    assert viewer.settings == before, "the panel changed a setting behind the viewer's back"
    assert viewer.events == [], "the panel pushed an event without a command"
    with pytest.raises(dataclasses.FrozenInstanceError):
        state.pick_mode = "tape"
    sets = [args for name, args in log.calls if name == "set_option"]
    assert {section for section, _, _ in sets} == {"render", "viewer", "walk", "sun"}
    sections = {name: getattr(Settings(), name) for name in ev.SECTIONS}
    for section, name, value in sets:          # each is a valid event by the declarations
        assert ev.parse_set(ev.set_event(section, name, value), sections)[:2] == (section, name)
    others = {name for name, _ in log.calls} - {"set_option"}
    assert others >= {"open_model", "reload", "reset_settings", "teleport_to_start",
                      "set_pick_mode", "set_profile", "set_inspect"}


class _Viewer(ViewerActions):
    """The option path of the viewer, without a window: ``invalidate`` counts renders asked."""

    def __init__(self, scene, caster):
        self.settings = Settings()
        self.sun = self.settings.sun
        self.scene, self.caster = scene, caster
        self.controller = make_controller(scene, self.settings, caster=caster)
        self.surface = SimpleNamespace(ctx=None)
        self.changed_options = set()
        self.collision_error = ""
        self.invalidated = 0

    def invalidate(self):
        self.invalidated += 1


def test_a_set_event_reaches_the_controller_without_a_copy(scene, caster):
    v = _Viewer(scene, caster)
    ctrl = v.controller
    assert ctrl.options is v.settings.walk and ctrl.look is v.settings.viewer
    feet = ctrl.feet_m
    v._app_events(FrameInput(events=["set:walk.eye_height_m=1.5",
                                     "set:viewer.mouse_sensitivity_deg_px=0.3",
                                     "set:viewer.invert_y=true", "set:walk.mode=fly"]))
    assert np.allclose(ctrl.eye_m, feet + [0.0, 1.5, 0.0])      # the eye over the same feet
    assert ctrl.look_deg_per_px == 0.3 and ctrl.invert_y is True and ctrl.mode == "fly"
    assert v.invalidated == 0                   # nothing of the picture's options changed
    ctrl.update(FrameInput(frame_s=1 / 60, look_dx_px=10.0, look_dy_px=10.0))
    assert ctrl.pitch_deg == pytest.approx(3.0)  # inverted, 0.3 deg per pixel
    v._app_events(FrameInput(events=["set:render.ssao=false"]))
    assert v.settings.render.ssao is False and v.invalidated == 1
    assert v.changed_options == {("walk", "eye_height_m"), ("viewer", "mouse_sensitivity_deg_px"),
                                 ("viewer", "invert_y"), ("walk", "mode"), ("render", "ssao")}


def test_a_new_collider_keeps_reading_the_same_settings(scene, caster):
    v = _Viewer(scene, caster)
    v._app_events(FrameInput(events=["set:walk.max_slope_deg=20"]))
    assert v.controller.collider.min_normal_y == pytest.approx(np.cos(np.radians(20.0)) - 1e-9)
    moved = with_collider(v.controller, v.controller.collider)
    assert moved.options is v.settings.walk and moved.look is v.settings.viewer


def test_reset_takes_the_same_path_to_every_default(scene, caster):
    v = _Viewer(scene, caster)
    v._app_events(FrameInput(events=["set:walk.eye_height_m=1.5", "set:render.exposure=2",
                                     "set:viewer.invert_y=true", "set:sun.north_deg=30",
                                     "set:load.crease_angle_deg=10", "set:walk.mode=fly"]))
    v.settings.viewer.width = 640
    v.changed_options.clear()
    v._app_events(FrameInput(events=["reset_settings"]))
    fresh = Settings()
    for section in ev.SECTIONS:
        for name, spec in schema.specs(type(getattr(fresh, section))):
            if (section, name) not in (("viewer", "width"), ("viewer", "height")):
                assert getattr(getattr(v.settings, section), name) == spec.default, name
                assert (section, name) in v.changed_options
    assert v.settings.viewer.width == 640                  # the window keeps its size
    assert v.controller.mode == "walk" and v.controller.invert_y is False
    assert v.controller.options is v.settings.walk and v.settings.walk.eye_height_m == 1.7


def test_a_refused_event_changes_nothing(scene, caster):
    v = _Viewer(scene, caster)
    before = copy.deepcopy(v.settings)
    v._app_events(FrameInput(events=["set:walk.eye_height_m=-3", "set:render.nope=1"]))
    assert v.settings == before and v.changed_options == set()


def test_a_replay_walks_with_the_recorded_settings(tmp_path, scene, caster):
    from archwalk.walk.recording import Recorder, Replayer

    recorded = Settings()
    recorded.walk.eye_height_m, recorded.viewer.mouse_sensitivity_deg_px = 1.55, 0.25
    ctrl = make_controller(scene, recorded, caster=caster)
    with Recorder(tmp_path / "r.jsonl", controller=ctrl) as rec:
        rec.write(FrameInput(frame_s=1 / 60))
    settings = Settings()
    replayer = Replayer(tmp_path / "r.jsonl")
    replayer.apply_settings(settings.walk, settings.viewer)
    assert settings.walk == recorded.walk
    assert settings.viewer.mouse_sensitivity_deg_px == 0.25
    replayed = make_controller(scene, settings, replayer, caster=caster)
    assert replayed.options is settings.walk and replayed.look is settings.viewer
    assert np.allclose(replayed.eye_m, ctrl.eye_m)


def test_doors_switched_on_at_run_time_get_a_caster_with_doors():
    """A model opened with door opening off walks with closed doors as walls; switching it on
    builds the caster with swinging leaves in the background, and the visitor keeps their pose."""
    from test_doors import door_scene

    from archwalk.walk.door_caster import DoorCaster, walk_caster

    scene = door_scene()
    v = _Viewer.__new__(_Viewer)
    v.settings = Settings()
    v.settings.walk.door_opening = "off"
    v.sun, v.scene = v.settings.sun, scene
    v.caster = walk_caster(scene, v.settings.walk)
    assert not isinstance(v.caster, DoorCaster)
    v.controller = make_controller(scene, v.settings, caster=v.caster)
    v.surface, v.changed_options, v.collision_error, v.invalidated = SimpleNamespace(ctx=None), set(), "", 0
    v.caster_job, v._collision_resources = None, []
    v.controller.teleport((0.3, 1.7, 1.5), 10.0)
    pose = (v.controller.eye_m, v.controller.yaw_deg)
    v._app_events(FrameInput(events=["set:walk.door_opening=auto"]))
    assert v.caster_job is not None and v.caster_job.wait(60.0)
    v._poll_caster()
    assert isinstance(v.caster, DoorCaster) and v.controller.doors is not None
    assert np.allclose(v.controller.eye_m, pose[0]) and v.controller.yaw_deg == pose[1]
    assert v.controller.options is v.settings.walk

"""The Walk section's "start at" buttons, one per exterior door the spawn search found, drawn
through a stand-in for ImGui (no window): a click sends a recordable ``start_at:`` event, and
the viewer's handler puts the visitor at that door's standing pose, facing it."""

from __future__ import annotations

import numpy as np
import pytest
from panel_fakes import commands_of, fake_viewer, state_of
from spawn_houses import Door, House, add_house, ground

from archwalk.app.actions import ViewerActions
from archwalk.app.events import parse_pose, start_at_event
from archwalk.app.panel_tools import Tools
from archwalk.app.walker import make_controller
from archwalk.errors import InputError
from archwalk.settings import Settings
from archwalk.walk.shapes import SceneBuilder


class FakeImgui:
    """Records what the panel draws; ``click`` is the label of the one button pressed."""

    class _Enum:
        def __getattr__(self, name):
            return 0

    TreeNodeFlags_ = Cond_ = _Enum()

    def __init__(self, click=None):
        self.click, self.buttons, self.texts = click, [], []

    def collapsing_header(self, label, flags=0):
        return True

    def combo(self, label, index, items):
        return False, index

    def slider_float(self, label, value, *args):
        return False, value

    def button(self, label):
        self.buttons.append(label)
        return label == self.click

    def text(self, text):
        self.texts.append(text)

    text_wrapped = text_disabled = text

    def text_colored(self, colour, text):
        self.texts.append(text)

    def __getattr__(self, name):   # same_line, set_next_item_open, ImVec4, ...
        return lambda *args, **kwargs: None


@pytest.fixture(scope="module")
def app():
    house = House((10.0, 8.0), eaves_m=0.4,
                  openings=[Door("s", 0.0, 1.0), Door("e", 1.0, 1.6)])
    sb = SceneBuilder()
    ground(sb)
    add_house(sb, house)
    scene = sb.build(origin_m=(1000.0, 0.0, -500.0))
    return fake_viewer(scene, make_controller(scene, Settings()))


def _walk_section(app, imgui) -> None:
    Tools(commands_of(app)).walk(imgui, state_of(app))


def test_a_button_per_door_and_the_reason(app):
    fake = FakeImgui()
    _walk_section(app, fake)
    spawn = app.controller.spawn
    assert [d.facade for d in spawn.entrances] == ["east", "south"]   # the wider door first
    assert [b for b in fake.buttons if b.startswith("Start at door")] == [
        "Start at door 1##door0", "Start at door 2##door1"]
    assert f"start: {spawn.reason}" in fake.texts
    assert "1.60 m wide, east facade" in fake.texts and "1.00 m wide, south facade" in fake.texts


def test_start_at_a_door_sends_and_applies_its_pose(app):
    door = app.controller.spawn.entrances[1]
    app.events.clear()
    _walk_section(app, FakeImgui(click="Start at door 2##door1"))
    assert app.events == [start_at_event(door.eye_m, door.yaw_deg)]

    class Handler(ViewerActions):
        controller = app.controller

    Handler()._app_event(app.events[0])
    assert np.allclose(app.controller.eye_m, door.eye_m, atol=1e-6)
    assert app.controller.yaw_deg == pytest.approx(door.yaw_deg)
    # Home still goes to the chosen spawn (the east door's pose), not to the last door.
    assert np.allclose(app.controller.spawn_eye_m, app.controller.spawn.eye_m)
    assert np.allclose(app.controller.spawn.eye_m, app.controller.spawn.entrances[0].eye_m)


def test_bad_start_at_event_is_one_line():
    with pytest.raises(InputError):
        parse_pose("1,2,3")
    with pytest.raises(InputError):
        parse_pose("1,2,3,nan")
    assert parse_pose("1,2,3,90") == (1.0, 2.0, 3.0, 90.0)

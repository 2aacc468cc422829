"""The app's parts that need no display: recordable events, the panel's sun, gamepad dead
zones, input routing, settings persistence rules, desktop integration files."""

from __future__ import annotations

import configparser
import math
import subprocess
import sys
from datetime import datetime, timezone

import glfw
import numpy as np
import pytest
from PIL import Image

from archwalk.app import events as ev
from archwalk.app.gamepad import dead_zone
from archwalk.app.input_state import InputCollector
from archwalk.app.options import SunOptions, ViewerOptions
from archwalk.app.routing import InputRouter
from archwalk.errors import InputError
from archwalk.render.options import RenderOptions
from archwalk.walk.options import WalkOptions


def sections():
    return {"render": RenderOptions(), "walk": WalkOptions(), "viewer": ViewerOptions(),
            "sun": SunOptions()}


def test_set_events_parse_by_field_type_and_round_trip():
    s = sections()
    assert ev.apply_set("set:render.exposure=1.25", s) == ("render", "exposure", 1.25)
    assert ev.apply_set("set:walk.mode=fly", s)[2] == "fly"
    assert ev.apply_set("set:viewer.invert_y=true", s)[2] is True
    assert ev.apply_set("set:walk.idprobe_resolution=48", s)[2] == 48
    assert ev.apply_set("set:sun.time_zone=Asia/Tokyo", s)[2] == "Asia/Tokyo"
    # What the panel writes is read back to the same value.
    for section, name, value in (("render", "fov_y_deg", 72.5), ("viewer", "invert_y", False),
                                 ("sun", "local_time", "06:30"), ("walk", "eye_height_m", 1.55)):
        assert ev.apply_set(ev.set_event(section, name, value), s)[2] == value
        assert getattr(s[section], name) == value
    for bad in ("set:render.nope=1", "set:nowhere.x=1", "set:render.exposure=abc",
                "set:render.exposure=nan", "set:viewer.invert_y=maybe", "set:render"):
        with pytest.raises(InputError):
            ev.apply_set(bad, s)
    assert ev.parse_point("1,2.5,-3") == (1.0, 2.5, -3.0)
    with pytest.raises(InputError):
        ev.parse_point("1,2")


def test_panel_sun_matches_the_solar_module_and_turns_with_north():
    from archwalk import sun as solar
    from archwalk.app import sun_control

    sun = SunOptions(latitude_deg=46.0569, longitude_deg=14.5058, time_zone="Europe/Ljubljana",
                     local_date="2024-03-20", local_time="12:00", north_deg=0.0, enabled=True)
    render = RenderOptions()
    state = sun_control.apply_to_render(sun, render)
    when = datetime(2024, 3, 20, 11, 0, tzinfo=timezone.utc)   # CET = UTC+1 in March
    ref = solar.solar_position(when, 46.0569, 14.5058)
    assert state.azimuth_deg == pytest.approx(ref.azimuth_deg, abs=1e-9)
    assert render.sun_elevation_deg == pytest.approx(ref.elevation_deg, abs=1e-9)
    # Near the equinox at noon the sun is close to due south, 90 - latitude high.
    assert 170 < state.azimuth_deg < 190 and abs(state.elevation_deg - (90 - 46.06)) < 2.0
    sun.north_deg = 90.0
    sun_control.apply_to_render(sun, render)
    assert render.sun_azimuth_deg == pytest.approx((ref.azimuth_deg + 90.0) % 360.0, abs=1e-9)
    # Disabled: the fixed sun stays; a bad zone is a message, not an exception.
    fixed = RenderOptions()
    sun.enabled = False
    sun_control.apply_to_render(sun, fixed)
    assert (fixed.sun_azimuth_deg, fixed.sun_elevation_deg) == (135.0, 40.0)
    sun.time_zone = "Mars/Olympus"
    assert "Mars/Olympus" in sun_control.compute(sun).error


def test_animation_sweeps_and_wraps_the_clock():
    from archwalk.app import sun_control

    sun = SunOptions(local_time="23:30", animate_hours_per_s=1.0)
    sun_control.advance(sun, 0.75)            # 45 minutes
    assert sun.local_time == "00:15"
    sun_control.advance(sun, 1.0 / 120)       # 30 seconds: seconds are kept
    assert sun.local_time == "00:15:30"
    assert sun_control.minutes_of("00:15:30") == pytest.approx(15.5)
    sun_control.choose_place(sun, "tokyo")
    assert (sun.place, sun.time_zone) == ("Tokyo", "Asia/Tokyo")


def test_gamepad_dead_zone_is_radial_and_continuous():
    assert dead_zone(0.1, 0.1) == (0.0, 0.0)            # |v| = 0.14 < 0.15
    x, y = dead_zone(0.0, 0.16)
    assert x == 0.0 and 0.0 < y < 0.02                   # starts smoothly at the edge
    x, y = dead_zone(1.0, 0.0)
    assert (x, y) == (1.0, 0.0)
    x, y = dead_zone(0.6, 0.8)                           # full tilt on a diagonal
    assert math.hypot(x, y) == pytest.approx(1.0) and y / x == pytest.approx(0.8 / 0.6)
    assert dead_zone(float("nan"), 0.5) == (0.0, 0.0)


class FakeUi:
    def __init__(self, over_panel=False, typing=False):
        self.wants_mouse, self.wants_text = over_panel, typing
        self.log = []

    def on_key(self, key, down):
        self.log.append(("key", key, down))

    def on_char(self, cp):
        self.log.append(("char", cp))

    def on_mouse_button(self, button, down):
        self.log.append(("button", button, down))

    def on_cursor_pos(self, x, y):
        self.log.append(("pos", x, y))

    def on_scroll(self, dx, dy):
        self.log.append(("scroll", dx, dy))

    def mouse_gone(self):
        self.log.append(("gone",))


def test_routing_keeps_the_panel_out_of_mouse_look():
    grabs = []
    collector = InputCollector(lambda on: grabs.append(on))
    ui = FakeUi(over_panel=True)
    router = InputRouter(collector, ui, visible=lambda: True)
    # A click over the panel is the panel's: no capture.
    router.on_mouse_button(glfw.MOUSE_BUTTON_LEFT, glfw.PRESS, 0)
    assert not collector.captured and ("button", 0, True) in ui.log
    # A click in the view captures the mouse, and ImGui is told the mouse is gone.
    ui.wants_mouse = False
    router.on_mouse_button(glfw.MOUSE_BUTTON_LEFT, glfw.PRESS, 0)
    assert collector.captured and grabs == [True] and ui.log[-1] == ("gone",)
    # While captured, motion and clicks never reach ImGui, even over where the panel is.
    ui.wants_mouse = True
    ui.log.clear()
    router.on_cursor_pos(10.0, 10.0)
    router.on_cursor_pos(30.0, 10.0)
    router.on_mouse_button(glfw.MOUSE_BUTTON_LEFT, glfw.PRESS, 0)
    router.on_scroll(0.0, 1.0)
    router.on_char(ord("a"))
    assert ui.log == []
    assert collector.take_frame(0.01).look_dx_px == 20.0
    # Esc frees it.
    router.on_key(glfw.KEY_ESCAPE, glfw.PRESS, 0)
    assert not collector.captured


def test_typing_in_a_panel_field_does_not_walk_and_picks_take_view_clicks():
    collector = InputCollector()
    ui = FakeUi(typing=True)
    picked = []
    router = InputRouter(collector, ui, visible=lambda: True,
                         pick=lambda x, y: picked.append((x, y)) or True)
    router.on_key(glfw.KEY_W, glfw.PRESS, 0)
    assert collector.take_frame(0.01).forward == 0.0 and ("key", glfw.KEY_W, True) in ui.log
    router.on_key(glfw.KEY_F1, glfw.PRESS, 0)              # F1 still toggles the panel
    assert collector.take_frame(0.01).events == ["toggle_panel"]
    ui.wants_text = False
    router.on_cursor_pos(200.0, 100.0)
    router.on_mouse_button(glfw.MOUSE_BUTTON_LEFT, glfw.PRESS, 0)
    assert picked == [(200.0, 100.0)] and not collector.captured
    dropped = []
    InputRouter(collector, drop=dropped.append).on_drop([b"/tmp/x.glb".decode()])
    assert dropped == [["/tmp/x.glb"]]


def test_only_options_the_session_changed_are_saved():
    from archwalk.commands.view import persistable
    from archwalk.settings import Settings

    loaded = Settings()
    loaded.render.exposure = 1.3
    current = Settings()
    current.render.exposure, current.render.fov_y_deg = 2.0, 90.0   # --fov 90; panel: exposure
    current.walk.walk_speed_m_s = 3.0
    changed = {("render", "exposure"), ("walk", "walk_speed_m_s")}
    saved = persistable(current, loaded, changed)
    assert saved.render.fov_y_deg == 60.0                  # flag only: not saved
    assert saved.render.exposure == 2.0 and saved.walk.walk_speed_m_s == 3.0
    current.render.fov_y_deg = 80.0                        # the panel moved it on: saved
    assert persistable(current, loaded, changed | {("render", "fov_y_deg")}).render.fov_y_deg == 80.0
    # Set back to the value a flag or a recording gave: still a change of the session.
    current.render.fov_y_deg = 90.0
    assert persistable(current, loaded, {("render", "fov_y_deg")}).render.fov_y_deg == 90.0


def test_install_and_uninstall_desktop(tmp_path, subprocess_env, repo_root):
    env = dict(subprocess_env, XDG_DATA_HOME=str(tmp_path / "share"))
    result = subprocess.run([sys.executable, "-m", "archwalk", "--install-desktop"], env=env,
                            cwd=repo_root, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    base = tmp_path / "share"
    entry = configparser.ConfigParser(interpolation=None)
    entry.read(base / "applications" / "archwalk.desktop")
    desk = entry["Desktop Entry"]
    assert desk["Type"] == "Application" and desk["Icon"] == "archwalk"
    assert desk["Exec"].endswith("-m archwalk --gui %f") and sys.executable in desk["Exec"]
    assert set(desk["MimeType"].strip(";").split(";")) == {
        "model/gltf-binary", "model/gltf+json", "model/obj"}
    xml = (base / "mime" / "packages" / "archwalk.xml").read_text()
    for glob in ("*.glb", "*.gltf", "*.obj"):
        assert f'<glob pattern="{glob}"/>' in xml
    for n in (48, 128, 256):
        with Image.open(base / "icons" / "hicolor" / f"{n}x{n}" / "apps" / "archwalk.png") as icon:
            assert icon.size == (n, n) and icon.mode == "RGBA"
            colours = np.unique(np.asarray(icon).reshape(-1, 4), axis=0)
            assert len(colours) > 5                  # a drawing, not a blank square
    result = subprocess.run([sys.executable, "-m", "archwalk", "--uninstall-desktop"], env=env,
                            cwd=repo_root, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert not any(p.is_file() for p in base.rglob("archwalk*"))


def test_open_without_a_dialog_program_is_a_panel_line(monkeypatch):
    from archwalk.app import panel as panel_mod

    monkeypatch.setattr(panel_mod.sys, "platform", "linux")
    monkeypatch.setattr(panel_mod.shutil, "which", lambda name: None)
    assert not panel_mod.dialog_available()
    p = panel_mod.Panel(commands=None)
    p.open_dialog()
    assert p.dialog is None and "no file dialog" in p.dialog_error
    assert "drop a file" in p.dialog_error


def test_gamepad_sticks_and_buttons_become_frame_input():
    from types import SimpleNamespace

    from archwalk.app.gamepad import LOOK_DEG_PER_S, Gamepads
    from archwalk.walk.input import FrameInput

    axes = [0.0] * 6
    buttons = [0] * 15
    fake = SimpleNamespace(**{k: getattr(glfw, k) for k in dir(glfw) if k.isupper()})
    fake.joystick_present = lambda jid: jid == glfw.JOYSTICK_3
    fake.joystick_is_gamepad = lambda jid: True
    fake.get_gamepad_state = lambda jid: SimpleNamespace(axes=list(axes), buttons=list(buttons))
    pads = Gamepads(fake)
    axes[glfw.GAMEPAD_AXIS_LEFT_Y] = -1.0          # stick pushed up: forward
    axes[glfw.GAMEPAD_AXIS_LEFT_X] = 0.05          # a little drift sideways
    axes[glfw.GAMEPAD_AXIS_RIGHT_X] = 1.0          # full right: turn at LOOK_DEG_PER_S
    buttons[glfw.GAMEPAD_BUTTON_A] = 1
    frame = FrameInput(frame_s=0.5)
    pads.apply(frame, look_deg_per_px=0.12)
    # Radial dead zone: full tilt stays full tilt (length 1), the direction is kept.
    assert math.hypot(frame.forward, frame.right) == pytest.approx(1.0)
    assert frame.right / frame.forward == pytest.approx(0.05) and frame.jump
    assert frame.look_dx_px * 0.12 == pytest.approx(LOOK_DEG_PER_S * 0.5)
    frame = FrameInput(frame_s=0.1, forward=1.0)   # keyboard W as well: still at most 1
    buttons[glfw.GAMEPAD_BUTTON_Y] = 1
    pads.apply(frame, 0.12)
    assert frame.forward == 1.0 and not frame.jump and frame.events == ["toggle_fly"]
    frame = FrameInput(frame_s=0.1)                # buttons still held: no repeats
    pads.apply(frame, 0.12)
    assert frame.events == [] and not frame.jump

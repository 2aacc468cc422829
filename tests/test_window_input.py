"""The viewer's input bookkeeping, screenshot naming and flag parsing (no display needed)."""

from __future__ import annotations

import argparse
import datetime as dt

import glfw
import numpy as np
import pytest

from archwalk.app.input_state import InputCollector, frame_has_input
from archwalk.app.screenshot import screenshot_dir, screenshot_path, take_screenshot
from archwalk.app.stats import LoopStats
from archwalk.commands.view import parse_frame_list, parse_size


def press(c, key, mods=0):
    c.on_key(key, glfw.PRESS, mods)


def release(c, key):
    c.on_key(key, glfw.RELEASE, 0)


def test_keys_map_to_axes_and_cancel():
    c = InputCollector()
    press(c, glfw.KEY_W)
    press(c, glfw.KEY_D)
    press(c, glfw.KEY_LEFT_SHIFT)
    f = c.take_frame(0.02)
    assert (f.frame_s, f.forward, f.right, f.up, f.run) == (0.02, 1.0, 1.0, 0.0, True)
    press(c, glfw.KEY_S)  # W and S together cancel
    press(c, glfw.KEY_C)
    f = c.take_frame(0.02)
    assert (f.forward, f.up) == (0.0, -1.0)
    release(c, glfw.KEY_W)
    f = c.take_frame(0.02)
    assert f.forward == -1.0
    press(c, glfw.KEY_UP)
    press(c, glfw.KEY_W)  # two keys for one direction do not double the speed
    release(c, glfw.KEY_S)
    assert c.take_frame(0.02).forward == 1.0


def test_space_jumps_once_and_events_are_one_shot():
    c = InputCollector()
    press(c, glfw.KEY_SPACE)
    press(c, glfw.KEY_TAB)
    c.on_key(glfw.KEY_TAB, glfw.REPEAT, 0)  # auto-repeat must not toggle again
    press(c, glfw.KEY_N)
    press(c, glfw.KEY_F12)
    f = c.take_frame(0.01)
    assert f.jump and f.up == 1.0
    assert f.events == ["toggle_fly", "toggle_noclip", "screenshot"]
    f = c.take_frame(0.01)
    assert not f.jump and f.up == 1.0 and f.events == []  # still held, pressed only once
    assert frame_has_input(f)
    release(c, glfw.KEY_SPACE)
    assert not frame_has_input(c.take_frame(0.01))


def test_mouse_look_only_while_captured_and_no_jump_on_capture():
    captures = []
    c = InputCollector(captures.append)
    c.on_cursor_pos(100.0, 100.0)
    c.on_cursor_pos(150.0, 120.0)
    f = c.take_frame(0.01)
    assert (f.look_dx_px, f.look_dy_px) == (0.0, 0.0)  # not captured: the cursor is free
    c.on_mouse_button(glfw.MOUSE_BUTTON_LEFT, glfw.PRESS, 0)
    assert c.captured and captures == [True]
    # With the cursor disabled glfw reports a virtual position far from the last one: the first
    # position after a capture is only a reference.
    c.on_cursor_pos(5000.0, -3000.0)
    c.on_cursor_pos(5010.0, -2995.0)
    c.on_cursor_pos(5013.0, -2996.0)
    f = c.take_frame(0.01)
    assert (f.look_dx_px, f.look_dy_px) == (13.0, 4.0)
    assert c.take_frame(0.01).look_dx_px == 0.0  # accumulators reset every frame
    c.on_mouse_button(glfw.MOUSE_BUTTON_LEFT, glfw.PRESS, 0)
    assert captures == [True]  # a second click while captured changes nothing


def test_escape_releases_but_never_quits_and_ctrl_q_quits():
    captures = []
    c = InputCollector(captures.append)
    press(c, glfw.KEY_ESCAPE)
    assert not c.quit_requested and captures == []
    c.capture(True)
    press(c, glfw.KEY_ESCAPE)
    assert not c.quit_requested and not c.captured and captures == [True, False]
    press(c, glfw.KEY_Q)
    assert not c.quit_requested  # plain Q is just a key
    press(c, glfw.KEY_Q, glfw.MOD_CONTROL)
    assert c.quit_requested
    c2 = InputCollector()
    press(c2, glfw.KEY_Q, glfw.MOD_SUPER)  # Cmd+Q on macOS
    assert c2.quit_requested


def test_focus_loss_forgets_held_keys_and_frees_the_mouse():
    c = InputCollector()
    c.capture(True)
    press(c, glfw.KEY_W)
    c.on_focus(False)
    f = c.take_frame(0.01)
    assert f.forward == 0.0 and not c.captured


def test_screenshot_names_never_collide(tmp_path, monkeypatch):
    when = dt.datetime(2024, 3, 5, 14, 7, 9)
    first = screenshot_path(tmp_path, when)
    assert first.name == "archwalk-20240305-140709.png"
    first.write_bytes(b"x")
    second = screenshot_path(tmp_path, when)
    assert second.name == "archwalk-20240305-140709-2.png"
    monkeypatch.setenv("ARCHWALK_SCREENSHOT_DIR", str(tmp_path / "shots"))
    assert screenshot_dir() == tmp_path / "shots" and (tmp_path / "shots").is_dir()
    img = np.zeros((3, 4, 3), np.uint8)
    img[0, :, 0] = 255  # top row red: row 0 must stay at the top
    path = take_screenshot(img)
    from PIL import Image

    back = np.asarray(Image.open(path).convert("RGB"))
    assert back.shape == (3, 4, 3) and np.array_equal(back, img)


def test_screenshot_dir_falls_back_to_cwd(tmp_path, monkeypatch):
    monkeypatch.delenv("ARCHWALK_SCREENSHOT_DIR", raising=False)
    monkeypatch.chdir(tmp_path)
    import platformdirs

    monkeypatch.setattr(platformdirs, "user_pictures_dir", lambda: str(tmp_path / "nope"))
    assert screenshot_dir() == tmp_path
    (tmp_path / "Pictures").mkdir()
    monkeypatch.setattr(platformdirs, "user_pictures_dir", lambda: str(tmp_path / "Pictures"))
    assert screenshot_dir() == tmp_path / "Pictures"


def test_flag_parsers():
    assert parse_size("320x240") == (320, 240)
    assert parse_size("1920X1080") == (1920, 1080)
    for bad in ("320", "0x240", "axb", "320x240x3", "-5x10"):
        with pytest.raises(argparse.ArgumentTypeError):
            parse_size(bad)
    assert parse_frame_list("10") == {10}
    assert parse_frame_list("3,1,3") == {1, 3}
    for bad in ("0", "x", "", "2,-1"):
        with pytest.raises(argparse.ArgumentTypeError):
            parse_frame_list(bad)


def test_fps_counter():
    s = LoopStats(_interval_start_s=0.0)
    for i in range(1, 10):
        assert not s.count_presented(now_s=i * 0.05)
    assert s.count_presented(now_s=0.5)
    assert s.fps == pytest.approx(20.0)
    assert s.presented == 10 and "_interval_frames" not in s.summary()
    assert s.rendered_fps == 0.0 and s.rate_text() == "idle"  # nothing was rendered


def test_title_rate_counts_rendered_frames_and_says_idle_when_still():
    s = LoopStats(_interval_start_s=0.0)
    for i in range(1, 11):          # 10 frames in 0.5 s, 4 of them rendered
        if i % 3 == 0 or i == 10:
            s.count_rendered()
        s.count_presented(now_s=i * 0.05)
    assert s.rendered == 4 and s.rendered_fps == pytest.approx(8.0)
    assert s.rate_text() == "8 fps"
    for i in range(11, 21):         # the next 0.5 s: kept frames only
        s.count_presented(now_s=i * 0.05)
    assert s.fps == pytest.approx(20.0) and s.rate_text() == "idle"


def test_sample_house_is_found_from_a_checkout(repo_root):
    from archwalk.app.assets import sample_house_path

    path = sample_house_path()
    assert path.name == "house.glb" and path.is_file()
    assert path.resolve() == (repo_root / "assets" / "house.glb").resolve()


def test_capture_reference_from_the_window_means_no_lost_motion():
    c = InputCollector(lambda on: (10.0, 20.0) if on else None)
    c.capture(True)
    c.on_cursor_pos(15.0, 18.0)  # the very first motion after the grab counts
    f = c.take_frame(0.01)
    assert (f.look_dx_px, f.look_dy_px) == (5.0, -2.0)

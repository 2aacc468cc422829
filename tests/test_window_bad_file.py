"""A double-clicked file that cannot be opened (``archwalk-gui broken.glb``): the window opens
on the sample house with the one-line error in a message box (and in the panel's File section);
from a terminal
(or with scripting flags) it stays a one-line error with exit code 2."""

from __future__ import annotations

import io
import json
import subprocess
import sys
from pathlib import Path

import imgcheck
import numpy as np
import pytest
from PIL import Image

pytestmark = pytest.mark.window

W, H = 480, 300
TIMEOUT_S = 240
ERROR_RGB = (255, 115, 102)      # archwalk.app.startup.ERROR_COLOUR in 8 bits
# main_gui exactly as the archwalk-gui launcher calls it (argv from the command line).
GUI = ["-c", "import sys; from archwalk.cli import main_gui; sys.exit(main_gui())"]


def run_gui(args, env, cwd, display=None):
    env = dict(env)
    if display is not None:
        env["DISPLAY"] = display
    return subprocess.run([sys.executable, *GUI, *map(str, args)], env=env, cwd=cwd,
                          capture_output=True, text=True, timeout=TIMEOUT_S,
                          stdin=subprocess.DEVNULL)


def error_pixels(img: np.ndarray) -> int:
    """Pixels of the error text's colour in the middle third of the picture (the box)."""
    mid = img[H // 3: 2 * H // 3, W // 4: 3 * W // 4].astype(int)
    return int((np.abs(mid - np.array(ERROR_RGB)).max(axis=2) <= 8).sum())


@pytest.fixture
def broken(repo_root, tmp_path) -> Path:
    path = tmp_path / "broken.glb"
    path.write_bytes((repo_root / "assets" / "house.glb").read_bytes()[:1000])  # truncated
    return path


def shot(result) -> np.ndarray:
    paths = [Path(ln) for ln in result.stdout.splitlines() if ln.endswith(".png")]
    assert len(paths) == 1, result.stdout
    with Image.open(paths[0]) as img:
        return np.asarray(img.convert("RGB"))


def test_gui_start_with_a_bad_file_shows_the_error_in_the_window(
        xvfb_display, subprocess_env, repo_root, broken, tmp_path):
    env = dict(subprocess_env, ARCHWALK_SCREENSHOT_DIR=str(tmp_path / "shots"))
    flags = ["--frames", "4", "--screenshot-at", "4", "--size", f"{W}x{H}", "--no-vsync",
             "--print-stats"]
    result = run_gui([broken, *flags], env, repo_root, xvfb_display)
    assert result.returncode == 2, result.stderr
    # The one line also goes to stderr (a log may keep it); no traceback, no exception text.
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"archwalk: error: {broken}: "), lines
    one_line = lines[0][len("archwalk: error: "):]
    stats = json.loads([ln for ln in result.stdout.splitlines() if ln.startswith("{")][-1])
    assert stats["startup_error"] == one_line and stats["load_error"] == one_line
    assert Path(stats["model"]).name == "house.glb" and stats["panel_visible"] is False
    img = shot(result)
    assert img.shape == (H, W, 3) and img.std() > 10   # the sample house behind, not black
    # The same window on the sample house itself: no message box there.
    clean = run_gui([repo_root / "assets" / "house.glb", *flags], env, repo_root,
                    xvfb_display)
    assert clean.returncode == 0, clean.stderr
    reference = shot(clean)
    if not (error_pixels(img) >= 40 and error_pixels(reference) <= 5):
        files = imgcheck.write_failure_images("gui_bad_file_message", img, reference)
        pytest.fail(f"error text pixels: {error_pixels(img)} with the bad file, "
                    f"{error_pixels(reference)} without; see {files}")
    box = (slice(H // 3, 2 * H // 3), slice(W // 4, 3 * W // 4))
    assert np.abs(img[box].astype(int) - reference[box]).mean() > 20


def test_gui_start_without_a_display_is_a_one_line_error(subprocess_env, repo_root, broken):
    result = run_gui([broken], subprocess_env, repo_root)
    assert result.returncode == 2
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("archwalk: error: no display found"), lines


def test_which_starts_show_errors_in_the_window():
    from archwalk.cli import build_parser
    from archwalk.commands.view import started_without_terminal

    class Stream(io.StringIO):
        def __init__(self, tty: bool):
            super().__init__()
            self.tty = tty

        def isatty(self) -> bool:
            return self.tty

    def gui(argv, stdin_tty=False, stderr_tty=False):
        args = build_parser(argv).parse_args(argv)
        return started_without_terminal(args, Stream(stdin_tty), Stream(stderr_tty))

    assert gui(["--gui", "x.glb"], stdin_tty=True, stderr_tty=True)
    assert gui(["--gui", "x.glb", "--frames", "3"])
    assert gui(["x.glb"])                                  # no terminal at all
    assert not gui(["x.glb"], stdin_tty=True)              # typed in a terminal
    assert not gui(["x.glb"], stderr_tty=True)
    for flags in (["--frames", "1"], ["--screenshot-at", "2"], ["--print-stats"],
                  ["--replay", "r.jsonl"], ["--record", "r.jsonl"], ["--quit-when-walkable"]):
        assert not gui(["x.glb", *flags]), flags           # scripts keep exit code 2


def test_the_message_box_open_button_opens_the_panel_and_its_file_dialog(
        xvfb_display, monkeypatch, repo_root, tmp_path):
    import shutil

    import glfw
    from imgui_bundle import imgui

    from archwalk.app import panel as panel_mod
    from archwalk.app.viewer import RunOptions, Viewer
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions
    from archwalk.settings import Settings

    if shutil.which("xdotool") is None:
        pytest.skip("xdotool is not installed (apt-get install xdotool) - needed to click")
    monkeypatch.setenv("DISPLAY", xvfb_display)
    monkeypatch.setenv("ARCHWALK_CONFIG_DIR", str(tmp_path / "config"))
    monkeypatch.setattr(panel_mod, "dialog_available", lambda: False)   # no dialog pops up
    settings = Settings()
    settings.viewer.width, settings.viewer.height = W, H
    settings.viewer.vsync = False
    scene = load_scene(repo_root / "assets" / "house.glb", LoadOptions(use_cache=False))
    run = RunOptions(gamepad=False, startup_error="broken.glb: truncated GLB")
    with Viewer(scene, settings, run, title_name="house.glb") as v:
        for _ in range(3):
            assert v.step()
        assert not v.panel_visible
        box = imgui.internal.find_window_by_name("Cannot open the model")
        pad = imgui.get_style().window_padding
        # The buttons sit on the box's last row: "Open..." first, at its left.
        x = box.pos.x + pad.x + 10
        y = box.pos.y + box.size.y - pad.y - imgui.get_frame_height() / 2
        wx, wy = glfw.get_window_pos(v.window.handle)
        glfw.focus_window(v.window.handle)
        subprocess.run(["xdotool", "mousemove", str(int(wx + x)), str(int(wy + y))],
                       check=True, timeout=10)
        for _ in range(3):
            assert v.step()
        subprocess.run(["xdotool", "click", "1"], check=True, timeout=10)
        for _ in range(10):
            assert v.step()
            if not v.startup_error:
                break
        assert v.startup_error == "" and v.panel_visible
        assert "no file dialog" in v.panel.dialog_error

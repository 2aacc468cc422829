"""Real X input events (sent with xdotool through XTEST) reach the viewer through glfw: click to
capture the mouse, look, walk with W, Esc to release, Ctrl+Q to quit."""

from __future__ import annotations

import math
import shutil
import subprocess

import glfw
import pytest

from archwalk.app.viewer import RunOptions, Viewer
from archwalk.settings import Settings

pytestmark = pytest.mark.window


def xdotool(*args: str) -> None:
    subprocess.run(["xdotool", *args], check=True, timeout=10)


@pytest.fixture
def viewer(xvfb_display, monkeypatch, repo_root):
    if shutil.which("xdotool") is None:
        pytest.skip("xdotool is not installed (apt-get install xdotool) - needed to send X events")
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions

    monkeypatch.setenv("DISPLAY", xvfb_display)
    scene = load_scene(repo_root / "assets" / "house.glb", LoadOptions(use_cache=False))
    settings = Settings()
    settings.viewer.width, settings.viewer.height = 160, 120
    settings.viewer.vsync = False
    with Viewer(scene, settings, RunOptions(), title_name="house.glb") as v:
        assert v.step()
        glfw.focus_window(v.window.handle)
        steps(v, 3)
        yield v


def steps(viewer, n: int) -> None:
    for _ in range(n):
        assert viewer.step()


def test_click_look_walk_release_quit(viewer):
    handle = viewer.window.handle
    x0, y0 = glfw.get_window_pos(handle)
    # Click away from the window centre: grabbing the cursor warps it to the centre, and that
    # warp must not turn the view.
    xdotool("mousemove", str(x0 + 20), str(y0 + 15))
    xdotool("click", "1")
    steps(viewer, 5)
    assert viewer.collector.captured
    assert glfw.get_input_mode(handle, glfw.CURSOR) == glfw.CURSOR_DISABLED
    start = viewer.pose()
    assert start["yaw_deg"] == viewer.camera_start["yaw_deg"]
    assert start["pitch_deg"] == viewer.camera_start["pitch_deg"]
    # 50 px to the right at 0.12 deg/px: exactly 6 degrees of turn, no pitch.
    xdotool("mousemove_relative", "--", "50", "0")
    steps(viewer, 5)
    turned = viewer.pose()
    assert turned["yaw_deg"] - start["yaw_deg"] == pytest.approx(6.0, abs=1e-9)
    assert turned["pitch_deg"] == start["pitch_deg"]
    # Hold W for a while: the visitor walks along the view direction.
    xdotool("keydown", "w")
    steps(viewer, 15)
    xdotool("keyup", "w")
    steps(viewer, 3)
    walked = viewer.pose()
    dx = walked["position_m"][0] - turned["position_m"][0]
    dz = walked["position_m"][2] - turned["position_m"][2]
    yaw = math.radians(turned["yaw_deg"])
    along = dx * math.sin(yaw) - dz * math.cos(yaw)
    across = dx * math.cos(yaw) + dz * math.sin(yaw)
    assert along > 0.05 and abs(across) < 1e-6, (turned, walked)
    assert not viewer.collector.held  # key release seen
    # Esc frees the mouse and does not quit; Ctrl+Q quits.
    xdotool("key", "Escape")
    steps(viewer, 3)
    assert not viewer.collector.captured
    assert glfw.get_input_mode(handle, glfw.CURSOR) == glfw.CURSOR_NORMAL
    xdotool("key", "ctrl+q")
    assert not viewer.step()

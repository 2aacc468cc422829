"""The real viewer window under Xvfb, run as ``python -m archwalk`` in a child process."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import imgcheck
import numpy as np
import pytest
from PIL import Image

pytestmark = pytest.mark.window

# First runs compile the BVH kernels (numba) and fill the scene cache: be generous.
TIMEOUT_S = 240
W, H = 320, 240


def run_viewer(args, env, cwd, display=None, timeout=TIMEOUT_S):
    env = dict(env)
    if display is not None:
        env["DISPLAY"] = display
    return subprocess.run([sys.executable, "-m", "archwalk", *args], env=env, cwd=cwd,
                          capture_output=True, text=True, timeout=timeout)


def screenshots_of(result) -> list[Path]:
    return [Path(line) for line in result.stdout.splitlines() if line.endswith(".png")]


def stats_of(result) -> dict:
    return json.loads([line for line in result.stdout.splitlines() if line.startswith("{")][-1])


def load_rgb(path: Path) -> np.ndarray:
    with Image.open(path) as img:
        assert img.format == "PNG"
        return np.asarray(img.convert("RGB")).astype(np.float64)


def offscreen_render(house: Path, pose: dict, size) -> np.ndarray:
    """Beauty image (H, W, 3) uint8 of the default renderer at ``pose`` (file frame), via EGL."""
    from archwalk.camera import Camera
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions
    from archwalk.render.context import create_offscreen_context
    from archwalk.render.options import RenderOptions
    from archwalk.render.renderer import Renderer

    scene = load_scene(house, LoadOptions(use_cache=False))
    ctx = create_offscreen_context()
    renderer = Renderer(ctx, RenderOptions())
    try:
        renderer.set_scene(scene)
        renderer.render(Camera(position_m=pose["position_m"], yaw_deg=pose["yaw_deg"],
                               pitch_deg=pose["pitch_deg"], fov_y_deg=60.0), size)
        return renderer.read_aov("beauty")
    finally:
        renderer.release()
        ctx.release()


@pytest.fixture
def house(repo_root) -> Path:
    path = repo_root / "assets" / "house.glb"
    if not path.is_file():
        pytest.fail(f"the sample house {path} is missing (run assets/make_house.py)")
    return path


def test_window_opens_renders_screenshots_and_closes(xvfb_display, subprocess_env, repo_root,
                                                     house, tmp_path):
    shots = tmp_path / "shots"
    env = dict(subprocess_env, ARCHWALK_SCREENSHOT_DIR=str(shots))
    # compared with an offscreen still, which has the fixed exposure: the same in the window
    result = run_viewer([str(house), "--frames", "20", "--screenshot-at", "10",
                         "--size", f"{W}x{H}", "--print-stats", "--auto-exposure", "off"],
                        env, repo_root, xvfb_display)
    assert result.returncode == 0, result.stderr
    paths = screenshots_of(result)
    assert len(paths) == 1 and paths[0].parent == shots and paths[0].is_file()
    assert paths[0].name.startswith("archwalk-") and sorted(shots.iterdir()) == paths
    stats = stats_of(result)
    assert stats["frames"] == 20 and stats["presented"] == 20 and stats["skipped"] == 0
    assert 1 <= stats["rendered"] <= 20
    img = load_rgb(paths[0])
    assert img.shape == (H, W, 3)
    # A real picture: many distinct colours and real contrast, not a cleared framebuffer.
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 100
    assert img.std() > 10.0
    # The window runs the same renderer as the offscreen path: the screenshot is what an EGL
    # render of the same camera gives (same Mesa rasteriser; allow a little for driver paths).
    reference = offscreen_render(house, stats["camera"], (W, H)).astype(np.float64)
    diff = np.abs(img - reference)
    if not (diff.mean() < 1.0 and (diff.max(axis=2) > 24).mean() < 0.01):
        files = imgcheck.write_failure_images("window_vs_offscreen", img.astype(np.uint8),
                                              reference.astype(np.uint8))
        pytest.fail(f"window and offscreen renders differ: mean {diff.mean():.2f}; see {files}")


def test_replay_moves_forward_and_record_round_trips(xvfb_display, subprocess_env, repo_root,
                                                     house, tmp_path):
    from archwalk.walk.input import FrameInput
    from archwalk.walk.recording import Recorder, Replayer

    still = [FrameInput(frame_s=1 / 30) for _ in range(5)]
    walk = [FrameInput(frame_s=1 / 30, forward=1.0) for _ in range(40)]
    walk[19].events = ["screenshot"]  # F12 pressed during the walk (frame 25)
    replay = tmp_path / "forward.jsonl"
    with Recorder(replay) as rec:
        for frame in still + walk:
            rec.write(frame)
    again = tmp_path / "again.jsonl"
    shots = tmp_path / "shots"
    env = dict(subprocess_env, ARCHWALK_SCREENSHOT_DIR=str(shots))
    result = run_viewer([str(house), "--replay", str(replay), "--record", str(again),
                         "--screenshot-at", f"5,{len(still) + len(walk)}", "--size", f"{W}x{H}",
                         "--print-stats"], env, repo_root, xvfb_display)
    assert result.returncode == 0, result.stderr
    stats = stats_of(result)
    assert stats["frames"] == len(still) + len(walk)  # the replay's end ends the viewer
    shots_taken = screenshots_of(result)
    assert len(shots_taken) == 3 and sorted(shots.iterdir()) == sorted(shots_taken)
    before, middle, after = (load_rgb(p) for p in shots_taken)
    for a, b in ((before, middle), (middle, after)):
        # Still frames give 0 here; ~0.9 m closer to the front door changes 10-30 % of pixels.
        diff = np.abs(a - b).mean(axis=2)
        assert (diff > 12).mean() > 0.05, "walking forward hardly changed the view"
    # The camera went forward along its view direction (yaw 0 = -Z, positive yaw towards +X).
    start, end = stats["camera_start"], stats["camera"]
    step = np.subtract(end["position_m"], start["position_m"])
    yaw = math.radians(start["yaw_deg"])
    along = step[0] * math.sin(yaw) - step[2] * math.cos(yaw)
    # 40 frames of 1/30 s at the walking speed (1.4 m/s): the way in through the front door
    # is open, so nothing stops the visitor short of that.
    assert along == pytest.approx(1.4 * len(walk) / 30, abs=0.05), (start, end)
    assert abs(step[1]) < 0.05, (start, end)
    assert end["yaw_deg"] == pytest.approx(start["yaw_deg"], abs=1e-6)
    # What was recorded during the replay is the replayed input, frame for frame.
    recorded = list(Replayer(again))
    assert [f.to_dict() for f in recorded] == [f.to_dict() for f in still + walk]


def test_replayed_mouse_look_turns_to_the_sky(xvfb_display, subprocess_env, repo_root, house,
                                              tmp_path):
    from archwalk.walk.input import FrameInput
    from archwalk.walk.recording import Recorder

    # 1500 px at the default 0.12 deg/px is a half turn: from the front door to the garden.
    replay = tmp_path / "turn.jsonl"
    with Recorder(replay) as rec:
        rec.write(FrameInput(frame_s=1 / 30))
        rec.write(FrameInput(frame_s=1 / 30, look_dx_px=1500.0))
    shots = tmp_path / "shots"
    env = dict(subprocess_env, ARCHWALK_SCREENSHOT_DIR=str(shots))
    result = run_viewer([str(house), "--replay", str(replay), "--screenshot-at", "2",
                         "--size", f"{W}x{H}", "--print-stats"], env, repo_root, xvfb_display)
    assert result.returncode == 0, result.stderr
    stats = stats_of(result)
    turned = stats["camera"]["yaw_deg"] - stats["camera_start"]["yaw_deg"]
    assert math.cos(math.radians(turned)) == pytest.approx(-1.0, abs=1e-9)
    img = load_rgb(screenshots_of(result)[0])
    # Looking away from the house, level: open sky above the horizon — bright and blue, in
    # every pixel of the top tenth — and grass below (green over red and blue).
    top = img[: H // 10].reshape(-1, 3)
    sky = (top[:, 2] > top[:, 0] + 10) & (top.mean(axis=1) > 100)
    assert sky.all(), f"top rows not sky-like: mean colour {top.mean(axis=0)}"
    bottom = img[-H // 10:].reshape(-1, 3).mean(axis=0)
    assert bottom[1] > bottom[0] + 20 and bottom[1] > bottom[2] + 20, bottom


def test_no_display_is_a_one_line_error(subprocess_env, repo_root, house):
    result = run_viewer([str(house), "--frames", "1"], subprocess_env, repo_root, timeout=60)
    assert result.returncode == 2
    assert result.stderr.splitlines() == [
        "archwalk: error: no display found (DISPLAY is not set): use 'archwalk render FILE "
        "-o out.png' to render without a window, or run the viewer on a virtual screen "
        "(apt-get install xvfb; xvfb-run archwalk FILE)"]
    assert result.stdout == ""


def test_unreachable_display_is_a_one_line_error(subprocess_env, repo_root, house):
    result = run_viewer([str(house), "--frames", "1"], subprocess_env, repo_root,
                        display=":4999", timeout=60)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("archwalk: error: cannot open a window")
    assert "archwalk render FILE -o out.png" in lines[0]


def test_no_gl33_is_a_one_line_error(xvfb_display, subprocess_env, repo_root, house):
    # Mesa (what Xvfb's GLX uses) then offers at most OpenGL 3.1: no 3.3 core context exists.
    env = dict(subprocess_env, MESA_GL_VERSION_OVERRIDE="3.1")
    result = run_viewer([str(house), "--frames", "1"], env, repo_root, xvfb_display, timeout=120)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith("archwalk: error: cannot create an OpenGL 3.3 core window")


def test_bad_file_fails_before_the_window_opens(xvfb_display, subprocess_env, repo_root,
                                                tmp_path):
    bad = tmp_path / "broken.glb"
    bad.write_bytes(b"glTF\x02\x00\x00\x00garbage")
    for path in (bad, tmp_path / "missing.glb"):
        result = run_viewer([str(path), "--frames", "1"], subprocess_env, repo_root,
                            xvfb_display, timeout=60)
        assert result.returncode == 2, result.stderr
        lines = result.stderr.splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"archwalk: error: {path}")


def test_help_documents_the_scripting_flags(subprocess_env, repo_root):
    result = run_viewer(["--help"], subprocess_env, repo_root, timeout=60)
    assert result.returncode == 0
    for flag in ("--record", "--replay", "--frames", "--screenshot-at", "--size", "F12",
                 "ARCHWALK_SCREENSHOT_DIR"):
        assert flag in result.stdout

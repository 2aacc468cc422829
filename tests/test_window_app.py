"""The desktop app under Xvfb: a recorded session with panel events, settings that persist,
a bad file dropped on the window."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

pytestmark = pytest.mark.window

TIMEOUT_S = 240
W, H = 480, 300          # wide enough for the panel (380 px) and some view beside it
PANEL_W = 380


def run_app(args, env, cwd, display, timeout=TIMEOUT_S):
    env = dict(env, DISPLAY=display)
    return subprocess.run([sys.executable, "-m", "archwalk", *args], env=env, cwd=cwd,
                          capture_output=True, text=True, timeout=timeout)


def stats_of(result) -> dict:
    return json.loads([ln for ln in result.stdout.splitlines() if ln.startswith("{")][-1])


def shots_of(result) -> list[Path]:
    return [Path(ln) for ln in result.stdout.splitlines() if ln.endswith(".png")]


def rgb(path: Path) -> np.ndarray:
    with Image.open(path) as img:
        return np.asarray(img.convert("RGB")).astype(np.float64)


def record(path: Path, frames) -> None:
    from archwalk.walk.recording import Recorder

    with Recorder(path) as rec:
        for frame in frames:
            rec.write(frame)


def rooms(repo_root) -> dict:
    data = json.loads((repo_root / "assets" / "house.json").read_text())
    return {r["name"]: r for r in data["rooms"]}


@pytest.fixture
def house(repo_root) -> Path:
    return repo_root / "assets" / "house.glb"


def test_recorded_session_walks_in_opens_panel_and_toggles_ssao(
        xvfb_display, subprocess_env, repo_root, house, tmp_path):
    from archwalk.walk.input import FrameInput

    dt = 1 / 30
    frames = [FrameInput(frame_s=dt) for _ in range(3)]
    # Run through the front door (z 4.35) from the spawn (z 7.5) into the hall: 45 frames at
    # 1.4 m/s x 2.5 are 5.25 m; then look 90 degrees left (750 px at 0.12 deg/px).
    frames += [FrameInput(frame_s=dt, forward=1.0, run=True) for _ in range(45)]
    frames += [FrameInput(frame_s=dt, look_dx_px=-750.0), FrameInput(frame_s=dt),
               FrameInput(frame_s=dt, events=["screenshot"])]                  # A: no panel
    frames += [FrameInput(frame_s=dt, events=["toggle_panel"]), FrameInput(frame_s=dt),
               FrameInput(frame_s=dt, events=["screenshot"])]                  # B: panel
    frames += [FrameInput(frame_s=dt, events=["set:render.ssao=false"]), FrameInput(frame_s=dt),
               FrameInput(frame_s=dt, events=["screenshot"])]                  # C: no SSAO
    frames += [FrameInput(frame_s=dt, events=["toggle_panel"]), FrameInput(frame_s=dt),
               FrameInput(frame_s=dt, events=["screenshot"])]                  # D: clean, no SSAO
    replay = tmp_path / "session.jsonl"
    record(replay, frames)
    shots = tmp_path / "shots"
    env = dict(subprocess_env, ARCHWALK_SCREENSHOT_DIR=str(shots))
    # fixed exposure: the screenshots compare panel and SSAO states, not an adapting exposure
    result = run_app([str(house), "--replay", str(replay), "--size", f"{W}x{H}", "--no-vsync",
                      "--print-stats", "--auto-exposure", "off"], env, repo_root, xvfb_display)
    assert result.returncode == 0, result.stderr
    stats = stats_of(result)
    assert stats["frames"] == len(frames)
    assert stats["panel_visible"] is False and stats["render"]["ssao"] is False
    assert stats["collision"] == "ray" and stats["collision_latency_frames"] == 0
    # The camera is in the hall (house.json's room box), having turned left by 90 degrees.
    hall = rooms(repo_root)["Hall"]
    eye = stats["camera"]["position_m"]
    assert hall["min"][0] < eye[0] < hall["max"][0], eye
    assert hall["min"][2] < eye[2] < hall["max"][2], eye
    turned = stats["camera"]["yaw_deg"] - stats["camera_start"]["yaw_deg"]
    assert math.cos(math.radians(turned + 90.0)) == pytest.approx(1.0, abs=1e-9)

    a, b, c, d = (rgb(p) for p in shots_of(result))
    assert a.shape == (H, W, 3)
    panel, view = np.s_[:, :PANEL_W - 20], np.s_[:, PANEL_W + 20:]
    # The panel (opened by the recorded F1) covers its region and leaves the view as it was.
    changed = np.abs(a[panel] - b[panel]).max(axis=2) > 30
    assert changed.mean() > 0.5, f"panel region hardly changed ({changed.mean():.2f})"
    assert np.abs(a[view] - b[view]).max() <= 2, "opening the panel changed the 3D view"
    # Turning SSAO off (a recorded panel action) changed the picture beside the panel: the
    # hall's corners lose their ambient darkening.
    ssao_diff = np.abs(b[view] - c[view]).mean(axis=2)
    assert (ssao_diff > 3).mean() > 0.02, "SSAO off did not change the image"
    assert c[view].mean() > b[view].mean(), "without SSAO the view should be lighter"
    # Closing the panel again gives the clean view of the SSAO-less frame.
    assert np.abs(d[view] - c[view]).max() <= 2
    assert np.abs(d[panel] - c[panel]).max(axis=2).mean() > 10


def test_settings_persist_between_runs_and_reset(xvfb_display, subprocess_env, repo_root,
                                                 house, tmp_path):
    from archwalk import settings as settings_mod
    from archwalk.walk.input import FrameInput

    set_events = ["set:render.ssao=false", "set:walk.walk_speed_m_s=2.0",
                  "set:viewer.invert_y=true", "set:render.exposure=1.5"]
    replay = tmp_path / "set.jsonl"
    record(replay, [FrameInput(frame_s=1 / 30, events=set_events), FrameInput(frame_s=1 / 30)])
    args = [str(house), "--replay", str(replay), "--size", "200x150", "--no-vsync",
            "--print-stats", "--fov", "75"]
    result = run_app(args, subprocess_env, repo_root, xvfb_display)
    assert result.returncode == 0, result.stderr
    saved_file = Path(subprocess_env["ARCHWALK_CONFIG_DIR"]) / "settings.json"
    saved = settings_mod.load(saved_file)
    assert saved.render.ssao is False and saved.render.exposure == 1.5
    assert saved.walk.walk_speed_m_s == 2.0 and saved.viewer.invert_y is True
    # One-off flags (--fov, --size) applied to that run only.
    assert stats_of(result)["render"]["fov_y_deg"] == 75.0
    assert saved.render.fov_y_deg == 60.0 and (saved.viewer.width, saved.viewer.height) == (1280, 720)
    # The next run starts from the saved settings; a recorded Reset restores the defaults.
    again = tmp_path / "reset.jsonl"
    record(again, [FrameInput(frame_s=1 / 30), FrameInput(frame_s=1 / 30, events=["reset_settings"])])
    result = run_app([str(house), "--replay", str(again), "--size", "200x150", "--no-vsync",
                      "--print-stats"], subprocess_env, repo_root, xvfb_display)
    assert result.returncode == 0, result.stderr
    assert stats_of(result)["render"]["ssao"] is True
    reset = settings_mod.load(saved_file)
    assert reset.render.ssao is True and reset.walk.walk_speed_m_s == 1.4
    assert reset.viewer.invert_y is False and reset.render.exposure == 1.0


def test_bad_file_dropped_keeps_the_scene_and_shows_the_error(xvfb_display, monkeypatch,
                                                              repo_root, house, tmp_path):
    from archwalk.app.viewer import RunOptions, Viewer
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions
    from archwalk.settings import Settings

    monkeypatch.setenv("DISPLAY", xvfb_display)
    monkeypatch.setenv("ARCHWALK_CONFIG_DIR", str(tmp_path / "config"))
    bad = tmp_path / "broken.glb"
    bad.write_bytes(b"glTF\x02\x00\x00\x00garbage")
    good = tmp_path / "copy.obj"
    good.write_text("v 0 0 0\nv 4 0 0\nv 0 0 4\nf 1 2 3\n")
    scene = load_scene(house, LoadOptions(use_cache=False))
    settings = Settings()
    settings.viewer.width, settings.viewer.height = 480, 300
    settings.viewer.vsync = False
    settings.load.use_cache = False
    with Viewer(scene, settings, RunOptions(panel_visible=True), title_name="house.glb") as v:
        assert v.step()
        v.router.on_drop([str(bad)])            # what glfw's drop callback calls

        def settle():
            for _ in range(200):
                assert v.step()
                if v.load_job is None and v.stats.frames > 3:
                    return
            pytest.fail("the background load never finished")

        settle()
        assert v.scene is scene                 # the previous scene stays loaded
        assert v.load_error.startswith(str(bad)), v.load_error
        assert v.renderer.gpu_scene is not None
        before = v._window_pixels()
        v.load_error = ""
        v.step()
        after = v._window_pixels()
        # The error line is drawn in the panel: its region differs once the line is gone.
        assert np.abs(before[:, :PANEL_W].astype(int) - after[:, :PANEL_W]).max() > 30
        # A good file dropped next replaces the scene (uploaded on the main thread).
        v.router.on_drop([str(good)])
        settle()
        assert v.scene is not scene and v.load_error == ""
        assert v.current_path == str(good) and len(v.scene.objects) == 1
        assert v.recent_files[0] == str(good.resolve())
    assert json.loads((tmp_path / "config" / "recent.json").read_text())[0] == str(good.resolve())


def test_no_file_opens_the_sample_house_with_the_panel(xvfb_display, subprocess_env, repo_root,
                                                      tmp_path):
    shots = tmp_path / "shots"
    env = dict(subprocess_env, ARCHWALK_SCREENSHOT_DIR=str(shots))
    result = run_app(["--frames", "4", "--screenshot-at", "4", "--size", f"{W}x{H}",
                      "--no-vsync", "--print-stats"], env, repo_root, xvfb_display)
    assert result.returncode == 0, result.stderr
    stats = stats_of(result)
    assert stats["panel_visible"] is True
    assert Path(stats["model"]).name == "house.glb"
    clean = run_app(["--frames", "4", "--screenshot-at", "4", "--size", f"{W}x{H}",
                     "--no-vsync", "--no-panel"], env, repo_root, xvfb_display)
    assert clean.returncode == 0, clean.stderr
    with_panel, without = rgb(shots_of(result)[0]), rgb(shots_of(clean)[0])
    assert np.abs(with_panel[:, :PANEL_W - 20] - without[:, :PANEL_W - 20]).mean() > 20
    assert np.abs(with_panel[:, PANEL_W + 20:] - without[:, PANEL_W + 20:]).max() <= 2

"""A first start: the window shows the model while collision is prepared (look only, with the
"preparing collision" line), then walking switches on; the collision kernels' warm-up."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import threading
import time

import imgcheck
import numpy as np
import pytest

pytestmark = pytest.mark.window

W, H = 320, 240
STATUS_RGB = (255, 237, 140)     # archwalk.app.startup.STATUS_COLOUR in 8 bits
TIMEOUT_S = 240                  # a cold numba cache compiles the kernels first


def status_pixels(img: np.ndarray) -> int:
    """Pixels of the status line's text colour in the bottom 50 rows."""
    strip = img[-50:].astype(int)
    return int((np.abs(strip - np.array(STATUS_RGB)).max(axis=2) <= 12).sum())


@pytest.fixture
def scene(repo_root):
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions

    return load_scene(repo_root / "assets" / "house.glb", LoadOptions(use_cache=False))


def _small_window_settings(monkeypatch, display, tmp_path):
    """Settings for a W x H window without vsync on ``display``, with its own config dir."""
    from archwalk.settings import Settings

    monkeypatch.setenv("DISPLAY", display)
    monkeypatch.setenv("ARCHWALK_CONFIG_DIR", str(tmp_path / "config"))
    settings = Settings()
    settings.viewer.width, settings.viewer.height = W, H
    settings.viewer.vsync = False
    return settings


def test_window_renders_and_looks_around_before_walking_is_ready(xvfb_display, monkeypatch,
                                                                 tmp_path, scene):
    from archwalk.app.viewer import RunOptions, Viewer
    from archwalk.views import default_exterior_camera
    from archwalk.walk.input import FrameInput

    settings = _small_window_settings(monkeypatch, xvfb_display, tmp_path)
    gate = threading.Event()          # holds the collision preparation: a slow first start
    run = RunOptions(gamepad=False, wait_for_walking=False, collision_gate=gate)
    wanted = {"frame": FrameInput(frame_s=1 / 30, forward=1.0, run=True, look_dx_px=50.0)}
    with Viewer(scene, settings, run, title_name="house.glb") as v:
        # What the keyboard and mouse give every frame (the real loop drops the movement).
        monkeypatch.setattr(v.collector, "take_frame",
                            lambda frame_s: FrameInput(**wanted["frame"].to_dict()))
        for _ in range(3):
            assert v.step()
        assert not v.walkable and v.caster is None
        assert v._status_line().startswith("preparing collision - first start only (")
        outside = default_exterior_camera(scene, settings.render.fov_y_deg)
        pose = v.pose()
        # Looked around (3 frames x 50 px x 0.12 deg/px), but walked nowhere.
        assert pose["position_m"] == pytest.approx(list(outside.position_m), abs=1e-9)
        assert pose["yaw_deg"] == pytest.approx(outside.yaw_deg + 18.0, abs=1e-9)
        before = v._window_pixels()
        assert before.shape == (H, W, 3)
        assert before.std() > 10 and len(np.unique(before.reshape(-1, 3), axis=0)) > 100
        if status_pixels(before) < 20:
            files = imgcheck.write_failure_images("first_start_status", before, before)
            pytest.fail(f"no status line at the bottom of the window; see {files}")

        wanted["frame"] = FrameInput(frame_s=1 / 30)
        gate.set()
        deadline = time.monotonic() + TIMEOUT_S
        while not v.walkable and time.monotonic() < deadline:
            assert v.step()
            time.sleep(0.01)
        assert v.walkable and v.collision_job is None and v.collision_error == ""
        start = v.pose()
        assert start == v.camera_start
        assert start["position_m"] != pytest.approx(list(outside.position_m), abs=0.1)
        wanted["frame"] = FrameInput(frame_s=1 / 30, forward=1.0)
        for _ in range(10):
            assert v.step()
        end = v.pose()
        after = v._window_pixels()
    # Walking: 10 frames of 1/30 s at 1.4 m/s along the view, from the spawn outside the door.
    step = np.subtract(end["position_m"], start["position_m"])
    yaw = math.radians(start["yaw_deg"])
    along = step[0] * math.sin(yaw) - step[2] * math.cos(yaw)
    assert along == pytest.approx(1.4 * 10 / 30, abs=0.02)
    assert status_pixels(after) < 5, "the status line stayed after walking switched on"


def test_live_run_reports_first_frame_and_walk_ready_times(xvfb_display, subprocess_env,
                                                          repo_root):
    env = dict(subprocess_env, DISPLAY=xvfb_display)
    house = repo_root / "assets" / "house.glb"
    result = subprocess.run([sys.executable, "-m", "archwalk", str(house),
                             "--quit-when-walkable", "--print-stats", "--size", f"{W}x{H}",
                             "--no-vsync"], env=env, cwd=repo_root, capture_output=True,
                            text=True, timeout=TIMEOUT_S)
    assert result.returncode == 0, result.stderr
    stats = json.loads([ln for ln in result.stdout.splitlines() if ln.startswith("{")][-1])
    assert 0.0 < stats["scene_read_s"] < stats["first_frame_s"]
    assert stats["first_frame_s"] <= stats["walk_ready_s"] < TIMEOUT_S
    assert stats["camera"]["mode"] == "walk" and stats["startup_error"] == ""


def test_cold_cache_is_detected_and_the_warm_up_fills_it(subprocess_env, repo_root, tmp_path):
    from archwalk.walk.warmup import compile_kernels, kernels_cached

    probe = "from archwalk.walk.warmup import kernels_cached; print(kernels_cached())"
    env = dict(subprocess_env, NUMBA_CACHE_DIR=str(tmp_path / "empty-numba-cache"))
    cold = subprocess.run([sys.executable, "-c", probe], env=env, cwd=repo_root,
                          capture_output=True, text=True, timeout=120)
    assert cold.returncode == 0 and cold.stdout.strip() == "False", cold.stderr
    # This process's cache (warm after the window tests; compiled here otherwise).
    steps = []
    compile_kernels(lambda k, n, what: steps.append((k, n)))
    assert [k for k, _ in steps] == list(range(steps[0][1]))
    assert kernels_cached()


def test_collision_is_prepared_only_once_the_first_frame_is_on_screen(xvfb_display, monkeypatch,
                                                                      tmp_path, scene):
    import archwalk.app.loading as loading
    from archwalk.app.viewer import RunOptions, Viewer

    settings = _small_window_settings(monkeypatch, xvfb_display, tmp_path)
    viewer, began = {}, []
    real_precompile = loading.precompile

    def precompile(progress=None):
        # when the preparation begins: whether the viewer's first frame was swapped by then
        began.append("v" in viewer and viewer["v"].first_frame_s is not None)
        return real_precompile(progress)

    monkeypatch.setattr(loading, "precompile", precompile)
    run = RunOptions(gamepad=False, wait_for_walking=False)
    with Viewer(scene, settings, run, title_name="house.glb") as v:
        viewer["v"] = v
        time.sleep(0.3)          # time enough for a job that started at once to begin
        assert began == [] and v.first_frame_s is None
        deadline = time.monotonic() + TIMEOUT_S
        while not v.walkable and time.monotonic() < deadline:
            assert v.step()
            time.sleep(0.01)
        assert v.walkable and began == [True]

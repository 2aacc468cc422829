"""The viewer's bounce light (`archwalk.app.bounce_light`): a bake in a background process that
is shown when ready, baked again once a moved sun holds still, dropped when switched off or when
another model opens, and a failed bake reported in one line and not retried; the process started
before any model and kept for the next bake; a still view not drawn again while a bake runs."""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import pytest

from archwalk.app.bounce_light import SETTLE_S, BounceLight, target_for
from archwalk.gi.bake import bake
from archwalk.gi.extent import bake_bounds
from archwalk.gi.lights import SunSky
from archwalk.gi.quality import settings_for
from archwalk.gi.surfaces import LightScene
from archwalk.render.frame import sun_direction
from archwalk.render.options import RenderOptions
from archwalk.walk.shapes import SceneBuilder, box_triangles

TIMEOUT_S = 240.0       # a cold numba cache compiles the bake kernels in the worker first


@pytest.fixture(scope="module")
def room():
    """A closed 4 x 3 x 4 m box room (walls 0.2 m) with one window opening to the south."""
    sb = SceneBuilder()
    sb.floor("floor", -2.2, 2.2, -2.2, 2.2)
    sb.box("ceiling", (-2.2, 3.0, -2.2), (2.2, 3.2, 2.2))
    sb.box("north", (-2.2, 0.0, -2.2), (2.2, 3.0, -2.0))
    sb.box("east", (2.0, 0.0, -2.0), (2.2, 3.0, 2.0))
    sb.box("west", (-2.2, 0.0, -2.0), (-2.0, 3.0, 2.0))
    sb.add("south", np.concatenate([box_triangles((-2.2, 0.0, 2.0), (-0.6, 3.0, 2.2)),
                                    box_triangles((0.6, 0.0, 2.0), (2.2, 3.0, 2.2)),
                                    box_triangles((-0.6, 0.0, 2.0), (0.6, 1.0, 2.2)),
                                    box_triangles((-0.6, 2.2, 2.0), (0.6, 3.0, 2.2))]))
    return sb.build()


def _options(**changes) -> RenderOptions:
    base = dict(gi="on", gi_quality="low", sun_azimuth_deg=180.0, sun_elevation_deg=35.0)
    return replace(RenderOptions(), **{**base, **changes})


def _until_changed(light: BounceLight, scene, options, animating=False):
    deadline = time.perf_counter() + TIMEOUT_S
    while time.perf_counter() < deadline:
        changed, grid = light.poll(scene, options, use_cache=False, animating=animating)
        if changed:
            return grid
        time.sleep(0.05)
    pytest.fail(f"no bake arrived in {TIMEOUT_S} s: {light.status()}")


def test_a_bake_arrives_in_the_background_and_equals_one_baked_here(room):
    light = BounceLight()
    options = _options()
    try:
        # A first target bakes at once (only a changed sun waits to settle: the next test).
        assert light.poll(room, options, use_cache=False) == (False, None)
        assert light.status().state == "baking" and light.baking
        grid = _until_changed(light, room, options)
        status = light.status()
        assert status.state == "ready" and light.shown == target_for(room, options)
        assert status.stats["probes"] == grid.probe_count and status.stats["rays"] > 0
        assert status.stats["cached"] is False and status.stats["mrays_per_s"] > 0
        # The process baked exactly what a bake in this process gives.
        ls = LightScene.from_scene(room)
        sun = target_for(room, options).sun_dir       # the sun the bake was asked for
        assert np.allclose(sun, sun_direction(180.0, 35.0), atol=1e-4)
        here = bake(ls, SunSky.from_sun(sun), settings_for("low"), bake_bounds(ls)).grid
        assert np.array_equal(grid.positions, here.positions)
        assert np.allclose(grid.sh, here.sh, rtol=1e-6, atol=1e-7)
        # Nothing changed: no new bake, nothing to show.
        assert light.poll(room, options, use_cache=False) == (False, None) and not light.baking
    finally:
        light.close()


def test_a_moved_sun_bakes_again_once_it_holds_still_and_off_drops_the_grid(room):
    light = BounceLight()
    try:
        first = _until_changed(light, room, _options())
        moved = _options(sun_azimuth_deg=150.0)
        t0 = time.perf_counter()
        assert light.poll(room, moved, use_cache=False, now_s=t0) == (False, None)
        assert light.status().state == "waiting" and not light.baking
        assert light.poll(room, moved, use_cache=False, now_s=t0 + SETTLE_S + 0.01) == (False, None)
        assert light.baking
        second = _until_changed(light, room, moved)
        assert light.shown == target_for(room, moved)
        assert not np.allclose(first.sh, second.sh)        # another sun, another light
        assert light.poll(room, replace(moved, gi="off"), use_cache=False) == (True, None)
        assert light.status().state == "off" and light.shown is None
    finally:
        light.close()


def test_another_model_stops_the_bake_and_a_failed_bake_is_one_line(room):
    import os
    import signal

    light = BounceLight()
    options = _options()
    try:
        light.poll(room, options, use_cache=False, animating=True)   # animating: no settling
        assert light.baking
        light.new_scene()
        assert not light.baking and light.shown is None
        # The bake process dies (as under the out-of-memory killer): one line, no retry.
        other = SceneBuilder()
        other.floor("floor", -3.0, 3.0, -3.0, 3.0)
        other = other.build()
        light.poll(other, options, use_cache=False, animating=True)
        deadline = time.perf_counter() + TIMEOUT_S
        os.kill(light._bake.worker.proc.pid, signal.SIGKILL)
        while light.baking and time.perf_counter() < deadline:
            light.poll(other, options, use_cache=False, animating=True)
            time.sleep(0.05)
        status = light.status()
        assert status.state == "failed", status
        assert status.error == ("bounce light could not be baked: its process was stopped "
                                "(signal 9; out of memory?)")
        assert light.poll(other, options, use_cache=False, animating=True) == (False, None)
        assert not light.baking                         # not tried again for the same target
    finally:
        light.close()


@pytest.mark.window
def test_the_viewer_shows_the_bake_when_ready_and_drops_it_when_switched_off(
        room, xvfb_display, monkeypatch, tmp_path):
    from archwalk.app.events import set_event, start_at_event
    from archwalk.app.viewer import RunOptions, Viewer
    from archwalk.settings import Settings

    monkeypatch.setenv("DISPLAY", xvfb_display)
    monkeypatch.setenv("ARCHWALK_CONFIG_DIR", str(tmp_path / "config"))
    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(tmp_path / "cache"))
    settings = Settings()
    settings.viewer.width, settings.viewer.height, settings.viewer.vsync = 160, 120, False
    # Off first, so that the picture without bounce light is taken whatever the bake's speed
    # (the tiny room bakes before the first frame when it starts with the model).
    settings.render = _options(gi="off", motion_blur=False, auto_exposure="off")
    run = RunOptions(gamepad=False, panel_visible=False, wait_for_walking=True)
    with Viewer(room, settings, run, title_name="room") as v:
        assert v.step()
        v.push(start_at_event((0.0, 1.7, -1.0), 180.0))   # inside, facing the window
        assert v.step()
        before = v._window_pixels().astype(np.float64)
        assert v.renderer.irradiance is None and v.panel_state().bounce.state == "off"
        v.push(set_event("render", "gi", "on"))
        assert v.step()
        deadline = time.perf_counter() + TIMEOUT_S
        while v.bounce.shown is None and time.perf_counter() < deadline:
            assert v.step()
            time.sleep(0.02)
        assert v.step()
        assert v.renderer.irradiance is not None
        baked = v._window_pixels().astype(np.float64)
        # The room lit by its window instead of the open sky's ambient: visibly another picture.
        assert np.abs(baked - before).mean() > 5.0
        assert v.panel_state().bounce.state == "ready"
        v.push(set_event("render", "gi", "off"))
        assert v.step() and v.step()
        assert v.renderer.irradiance is None and v.panel_state().bounce.state == "off"
        after = v._window_pixels().astype(np.float64)
        assert np.abs(after - before).mean() < 1.0          # the hemisphere ambient again


def test_a_worker_started_before_any_scene_bakes_the_first_job_and_the_next(room):
    """`prestart` starts the bake's process before a model exists; the first `BounceLight`
    bakes with that very process, and a moved sun's bake goes to it again (no new process)."""
    from archwalk.app import bounce_light

    bounce_light.prestart()
    pid = bounce_light._EARLY[0].proc.pid
    light = BounceLight()
    try:
        assert not bounce_light._EARLY and light._spare.proc.pid == pid
        light.poll(room, _options(), use_cache=False)    # a first target bakes at once
        assert light.baking and light._bake.worker.proc.pid == pid
        _until_changed(light, room, _options())
        moved = _options(sun_azimuth_deg=150.0)
        t0 = time.perf_counter()
        light.poll(room, moved, use_cache=False, now_s=t0)
        light.poll(room, moved, use_cache=False, now_s=t0 + SETTLE_S + 0.01)
        assert light.baking and light._bake.worker.proc.pid == pid
        _until_changed(light, room, moved)
        assert light.shown == target_for(room, moved)
        # Switched off: the waiting process ends.
        spare = light._spare
        light.poll(room, replace(moved, gi="off"), use_cache=False)
        assert light._spare is None and spare.proc.poll() is not None
    finally:
        light.close()


def test_the_serving_worker_answers_each_job_and_stops_at_a_bad_one(room, tmp_path):
    import json
    import subprocess
    import sys

    from archwalk.app.loading import _warmup_env
    from archwalk.gi.cache import read_grid
    from archwalk.gi.surfaces import scattering_triangles
    from archwalk.gi.worker import write_job

    triangles, albedo = scattering_triangles(room)
    jobs = []
    for i, azimuth in enumerate((180.0, 150.0)):
        job, out = tmp_path / f"job{i}.npz", tmp_path / f"grid{i}.npz"
        write_job(job, triangles, albedo, sun_direction(azimuth, 35.0), "low", False)
        jobs.append(json.dumps([str(job), str(out)]))
    proc = subprocess.run([sys.executable, "-m", "archwalk.gi.worker", "--serve"],
                          input="\n".join(jobs + ["not a job"]) + "\n", capture_output=True,
                          text=True, env=_warmup_env(), timeout=TIMEOUT_S)
    lines = proc.stdout.splitlines()
    assert lines[0] == "ready"
    assert [line.split(" ")[0] for line in lines if not line.startswith("progress")] == \
        ["ready", "done", "done"]
    assert proc.returncode == 1
    assert proc.stderr.strip().splitlines()[-1] == "the viewer sent a job that is not [JOB, OUT]"
    first, second = read_grid(str(tmp_path / "grid0.npz")), read_grid(str(tmp_path / "grid1.npz"))
    ls = LightScene.from_scene(room)
    here = bake(ls, SunSky.from_sun(sun_direction(180.0, 35.0)), settings_for("low"),
                bake_bounds(ls)).grid
    assert np.allclose(first.sh, here.sh, rtol=1e-6, atol=1e-7)
    assert not np.allclose(first.sh, second.sh)       # the second job's own sun


@pytest.mark.window
def test_a_still_view_is_not_drawn_again_while_a_bake_runs(room, xvfb_display, monkeypatch,
                                                           tmp_path):
    """The bake starts before the window opens; while it runs a still view with the panel
    shown is drawn again only when the panel could change (the bake's progress, an input
    event), not on every loop step (the old loop drew the panel every step)."""
    from archwalk.app import bounce_light
    from archwalk.app.viewer import RunOptions, Viewer
    from archwalk.settings import Settings

    monkeypatch.setenv("DISPLAY", xvfb_display)
    monkeypatch.setenv("ARCHWALK_CONFIG_DIR", str(tmp_path / "config"))
    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(tmp_path / "cache"))
    # The job is never sent: the bake stays running as long as the test needs.
    monkeypatch.setattr(bounce_light._Worker, "send", lambda self, job, out: None)
    baking_at_window = []
    open_window = Viewer._open_window
    monkeypatch.setattr(Viewer, "_open_window",
                        lambda self: (baking_at_window.append(self.bounce.baking),
                                      open_window(self)))
    settings = Settings()
    settings.viewer.width, settings.viewer.height, settings.viewer.vsync = 160, 120, False
    settings.render = _options(motion_blur=False, auto_exposure="off")
    run = RunOptions(gamepad=False, panel_visible=True, wait_for_walking=True)
    with Viewer(room, settings, run, title_name="room") as v:
        assert baking_at_window == [True]
        for _ in range(4):                 # the first frames, the panel settling
            assert v.step()
        assert v.bounce.baking and v.bounce.status().state == "baking"
        drawn = v.gl_frames
        for _ in range(8):
            assert v.step()
        assert v.gl_frames == drawn        # nothing changed: nothing drawn
        v.bounce._bake.fraction = 0.5      # the bake progressed: its bar is drawn again
        assert v.step()
        assert v.gl_frames == drawn + 1
        v.router.on_cursor_pos(20.0, 20.0)  # the mouse over the panel: drawn
        assert v.step()
        assert v.gl_frames == drawn + 2
        for _ in range(4):
            v.step()
        assert v.gl_frames <= drawn + 2 + 2     # then at most the settling frames


# -- the mode: window by default, a size limit, bake anyway -----------------------------------
ROOM_TRIANGLES = 9 * 12          # the room fixture: nine boxes (floor, ceiling, 3 walls, 4 parts)


def test_the_default_mode_bakes_in_the_viewer_and_not_in_render(room):
    """`window` (the default): the viewer's `BounceLight` bakes once the viewer has started
    (first frame, walking ready), ``archwalk render`` (not live) does not bake; ``--gi`` (on)
    bakes in both, and in the viewer at once; off in neither."""
    from archwalk.app.bounce_light import too_big_reason
    from archwalk.render.options import gi_bakes

    default = RenderOptions()
    assert default.gi == "window"
    assert (gi_bakes(default, live=True), gi_bakes(default, live=False)) == (True, False)
    for mode, expected in (("on", (True, True)), ("off", (False, False))):
        options = replace(default, gi=mode)
        assert (gi_bakes(options, live=True), gi_bakes(options, live=False)) == expected
    assert too_big_reason(room, default) == ""
    light = BounceLight()
    options = _options(gi=default.gi)
    try:
        assert light.poll(room, options, use_cache=False, starting=True) == (False, None)
        assert not light.baking and light._spare is None       # no process during start-up
        assert light.status().state == "queued"
        assert light.poll(room, options, use_cache=False) == (False, None)
        assert light.baking and light.status().state == "baking"   # (its arrival: above)
    finally:
        light.close()
    light = BounceLight()
    try:                                            # on (--gi): at once, start-up or not
        light.poll(room, _options(gi="on"), use_cache=False, starting=True)
        assert light.baking
    finally:
        light.close()


class _SectionImgui:
    """ImGui for the Bounce light section alone: its header open, what it writes kept, every
    button clicked."""

    def __init__(self):
        self.lines, self.buttons = [], []

    def collapsing_header(self, label, flags=0):
        return label == "Bounce light"

    def combo(self, label, index, items):
        self.lines.append(f"{label}: {items[index]}")
        return False, index

    def text_wrapped(self, text):
        self.lines.append(text)

    text_disabled = text_colored = text_wrapped

    def button(self, label):
        self.buttons.append(label)
        return True

    def progress_bar(self, *args):
        self.lines.append("progress bar")

    def ImVec2(self, *args):
        return args

    def push_id(self, name):
        pass

    def pop_id(self):
        pass


def test_a_model_too_big_is_not_baked_unasked_the_panel_says_why_and_bakes_it_anyway(
        room, monkeypatch):
    from panel_fakes import commands_of, fake_viewer, state_of

    from archwalk.app.bounce_light import too_big_reason
    from archwalk.app.panel import Panel
    from archwalk.gi.surfaces import scattering_triangle_count
    from archwalk.render import options as render_options
    from archwalk.settings import Settings

    assert scattering_triangle_count(room) == ROOM_TRIANGLES
    monkeypatch.setattr(render_options, "GI_WINDOW_MAX_TRIANGLES", ROOM_TRIANGLES - 1)
    settings = Settings()
    settings.render = _options(gi="window")
    reason = "too big to bake unasked: 108 light-scattering triangles (limit 107)"
    assert too_big_reason(room, settings.render) == reason
    from archwalk.app.walker import make_controller

    viewer = fake_viewer(room, make_controller(room, settings), settings=settings)
    light = viewer.bounce
    try:
        assert light.poll(room, settings.render, use_cache=False) == (False, None)
        assert not light.baking and light._spare is None
        status = light.status()
        assert (status.state, status.message) == ("skipped", reason)
        imgui = _SectionImgui()
        Panel(commands_of(viewer))._bounce_light(imgui, state_of(viewer), frozenset())
        assert "Bounce light: window" in imgui.lines and reason in imgui.lines
        assert imgui.buttons == ["Bake anyway"] and viewer.events == ["bake_anyway"]
        # the event, as the viewer applies it, starts the bake on the next poll
        from archwalk.app.actions import ViewerActions

        ViewerActions._app_event(viewer, "bake_anyway")
        assert light.poll(room, settings.render, use_cache=False) == (False, None)
        assert light.baking and light.status().state == "baking"
        # switched off and on again, this model stays asked for
        light.poll(room, replace(settings.render, gi="off"), use_cache=False)
        assert light.status().state == "off"
        light.poll(room, settings.render, use_cache=False)
        assert light.baking
        # another model: too big again until asked; mode on bakes whatever the size
        light.new_scene()
        light.poll(room, settings.render, use_cache=False)
        assert light.status().state == "skipped" and not light.baking
        light.poll(room, replace(settings.render, gi="on"), use_cache=False)
        assert light.baking
    finally:
        light.close()


@pytest.mark.window
def test_the_viewer_bakes_by_default_once_it_has_started(room, xvfb_display, monkeypatch,
                                                         tmp_path):
    """Default settings (mode window): no bake process while the window opens, the bake once
    the first frame is shown and walking is ready, then the grid on screen."""
    from archwalk.app.viewer import RunOptions, Viewer
    from archwalk.settings import Settings

    monkeypatch.setenv("DISPLAY", xvfb_display)
    monkeypatch.setenv("ARCHWALK_CONFIG_DIR", str(tmp_path / "config"))
    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(tmp_path / "cache"))
    at_window = []
    open_window = Viewer._open_window
    monkeypatch.setattr(Viewer, "_open_window",
                        lambda self: (at_window.append((self.bounce.baking, self.bounce._spare)),
                                      open_window(self)))
    settings = Settings()
    assert settings.render.gi == "window"
    settings.render.gi_quality = "low"
    settings.viewer.width, settings.viewer.height, settings.viewer.vsync = 160, 120, False
    run = RunOptions(gamepad=False, panel_visible=False, wait_for_walking=True)
    with Viewer(room, settings, run, title_name="room") as v:
        assert at_window == [(False, None)]
        deadline = time.perf_counter() + TIMEOUT_S
        while v.bounce.shown is None and time.perf_counter() < deadline:
            assert v.step()
            if v.bounce.baking:
                assert v.first_frame_s is not None and v.walk_ready_s is not None
            time.sleep(0.02)
        assert v.step()
        assert v.renderer.irradiance is not None and v.panel_state().bounce.state == "ready"

"""The viewer's bounce light (`archwalk.app.bounce_light`): a bake in a background process that
is shown when ready, baked again once a moved sun holds still, dropped when switched off or when
another model opens, and a failed bake reported in one line and not retried."""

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
    base = dict(gi=True, gi_quality="low", sun_azimuth_deg=180.0, sun_elevation_deg=35.0)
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
        assert light.poll(room, options, use_cache=False) == (False, None)   # the sun settles
        time.sleep(SETTLE_S + 0.05)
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
        assert light.poll(room, replace(moved, gi=False), use_cache=False) == (True, None)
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
        while light._bake._proc is None and time.perf_counter() < deadline:
            time.sleep(0.01)
        os.kill(light._bake._proc.pid, signal.SIGKILL)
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
    settings.render = _options(motion_blur=False, auto_exposure="off")   # a fixed exposure
    run = RunOptions(gamepad=False, panel_visible=False, wait_for_walking=True)
    with Viewer(room, settings, run, title_name="room") as v:
        assert v.step()
        v.push(start_at_event((0.0, 1.7, -1.0), 180.0))   # inside, facing the window
        assert v.step()
        before = v._window_pixels().astype(np.float64)
        assert v.renderer.irradiance is None and v.panel_state().bounce.state in ("waiting", "baking")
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
        v.push(set_event("render", "gi", False))
        assert v.step() and v.step()
        assert v.renderer.irradiance is None and v.panel_state().bounce.state == "off"
        after = v._window_pixels().astype(np.float64)
        assert np.abs(after - before).mean() < 1.0          # the hemisphere ambient again

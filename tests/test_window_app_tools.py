"""The panel's tools in a real window under Xvfb (in-process): inspect, measuring tape, teleport
to a clicked floor, collision switching, help overlay, full screen."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytestmark = pytest.mark.window

W, H = 400, 300


@pytest.fixture
def viewer(xvfb_display, monkeypatch, repo_root, tmp_path):
    from archwalk.app.viewer import RunOptions, Viewer
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions
    from archwalk.settings import Settings

    monkeypatch.setenv("DISPLAY", xvfb_display)
    monkeypatch.setenv("ARCHWALK_CONFIG_DIR", str(tmp_path / "config"))
    scene = load_scene(repo_root / "assets" / "house.glb", LoadOptions(use_cache=False))
    settings = Settings()
    settings.viewer.width, settings.viewer.height = W, H
    settings.viewer.vsync = False
    with Viewer(scene, settings, RunOptions(gamepad=False), title_name="house.glb") as v:
        assert v.step()
        yield v


def steps(v, n=1):
    for _ in range(n):
        assert v.step()


def test_inspect_names_what_the_ray_caster_sees_at_the_crosshair(viewer):
    v = viewer
    v.inspect_wanted = True
    v.invalidate()
    steps(v, 2)
    origin, direction = v.ray_through(W / 2 - 0.5, H / 2 - 0.5)
    hit = v.caster.cast(origin, direction)
    assert hit is not None and v.inspected is not None
    assert v.inspected["name"] == v.scene.objects[hit.object_index].name
    mats = {v.scene.materials[p.material].name for p in v.scene.objects[hit.object_index].primitives}
    assert set(v.inspected["material"].split(", ")) == mats


def test_tape_measures_between_two_clicked_points(viewer):
    v = viewer
    v.pick_mode = "tape"
    points = [(60.0, 250.0), (340.0, 280.0)]
    for x, y in points:
        assert v.pick_at(x, y)
    assert len(v.tape_points) == 2
    expected = []
    for x, y in points:
        origin, direction = v.ray_through(x, y)
        hit = v.caster.cast(origin, direction)
        expected.append(hit.point + v.scene.origin_m)
    got = np.linalg.norm(np.subtract(v.tape_points[1], v.tape_points[0]))
    assert got == pytest.approx(np.linalg.norm(expected[1] - expected[0]), abs=1e-9)
    assert got > 0.5


def test_teleport_to_a_clicked_floor_point(viewer):
    v = viewer
    start = v.controller.eye_m
    v.pick_mode = "teleport"
    # Low in the view from the spawn: the ground in front of the house, a few metres ahead.
    assert v.pick_at(W / 2, H - 10)
    assert v.pick_mode is None
    steps(v)                                  # the recorded teleport event is applied
    eye = v.controller.eye_m
    assert eye[2] < start[2] - 0.5, (start, eye)       # moved towards the house (-Z)
    assert eye[1] == pytest.approx(start[1], abs=0.05)  # still standing at eye height
    # A wall is not a floor.
    v.pick_mode = "teleport"
    before = v.controller.eye_m
    assert v.pick_at(W / 2 + 100, H / 2 - 40)
    steps(v)
    assert "not a floor" in v.pick_message or "sky" in v.pick_message
    assert np.allclose(v.controller.eye_m, before)


def test_collision_switch_keeps_the_pose_and_counts_comparisons(viewer):
    import glfw

    v = viewer
    pose = v.controller.eye_m
    v.push("set:walk.collision=both")
    steps(v)
    assert v.settings.walk.collision == "both", v.settings.walk.collision
    assert v.collision_error == "", v.collision_error
    assert np.allclose(v.controller.eye_m, pose), (v.controller.eye_m, pose)
    # W held: walk towards the front door for 12 physics steps (0.1 s) however long the
    # frames take; a fast machine needs more frames for that, and the ID buffer's answers come
    # back two probes after they were asked for.
    start = v.controller.steps
    frames = 0
    while v.controller.steps < start + 12 and frames < 1000:
        v.collector.held.add(glfw.KEY_W)
        steps(v)
        frames += 1
    v.collector.held.clear()
    assert v.controller.steps >= start + 12, frames
    assert v.controller.stats.get("compared", 0) > 0, v.controller.stats
    v.push("set:walk.collision=ray")
    steps(v)
    assert "compared" not in v.controller.stats, v.controller.stats


def test_idbuffer_collision_in_the_viewer_is_the_asynchronous_probe(viewer):
    import glfw

    from archwalk.probe.async_collider import AsyncIdProbeCollider

    v = viewer
    assert v.stats.collision == "ray" and v.stats.collision_latency_frames == 0
    v.push("set:walk.collision=idbuffer")
    steps(v)
    assert v.collision_error == "", v.collision_error
    assert isinstance(v.controller.collider, AsyncIdProbeCollider), v.controller.collider
    start = v.controller.eye_m
    for _ in range(10):           # W held: the first two frames hold still, then it walks
        v.collector.held.add(glfw.KEY_W)
        steps(v)
    v.collector.held.clear()
    assert np.linalg.norm((v.controller.eye_m - start)[[0, 2]]) > 0.0
    # 10 frames, one probe set each, read back 2 frames after submission.
    assert v.stats.collision == "idbuffer (async, 2-frame latency)", v.stats.collision
    assert v.stats.collision_latency_frames == 2
    assert v.stats.collision_text() == ("collision idbuffer (async, 2-frame latency), "
                                        "measured 2 frames late")
    v.push("set:walk.collision=ray")
    steps(v)
    assert v.stats.collision == "ray"


def test_help_overlay_and_fullscreen_toggle(viewer):
    v = viewer
    steps(v, 2)
    clean = v._window_pixels()
    v.push("toggle_help")
    steps(v, 2)     # ImGui sizes a new auto-resizing window on its first frame, shows it next
    helped = v._window_pixels()
    centre = np.s_[H // 2 - 40:H // 2 + 40, W // 2 - 80:W // 2 + 80]
    assert np.abs(clean[centre].astype(int) - helped[centre]).max(axis=2).mean() > 20
    v.push("toggle_help")
    v.push("toggle_fullscreen")
    steps(v, 3)
    assert v.window.is_fullscreen()
    v.push("toggle_fullscreen")
    steps(v, 3)
    assert not v.window.is_fullscreen()
    assert v.window.window_size() == (W, H)
    assert math.isfinite(v.stats.fps)


def test_panel_alone_never_re_renders_the_scene(viewer):
    v = viewer
    v.panel_visible = True
    steps(v, 3)                                   # settle (the first panel frames)
    rendered = v.stats.rendered
    presented = v.stats.presented
    v.router.on_cursor_pos(50.0, 50.0)            # hovering the panel
    v.push("set:viewer.invert_y=true")            # an option that does not change the picture
    v.push("set:walk.walk_speed_m_s=2.5")
    steps(v, 5)
    assert v.stats.rendered == rendered and v.stats.presented == presented + 5
    assert v.controller.invert_y is True and v.controller.options.walk_speed_m_s == 2.5
    v.push("set:render.exposure=1.4")             # one that does: exactly one new render
    steps(v, 4)
    assert v.stats.rendered == rendered + 1


def test_animate_day_moves_the_renderers_sun(viewer):
    from archwalk.app import sun_control

    v = viewer
    # The clock moves by each step's real duration: from 06:00 at half an hour a second the
    # sun climbs until London's solar noon (13:00 summer time) for 14 s of steps, which a
    # loaded machine needs (at 6 hours a second a CI run beside other work passed noon).
    for event in ("set:sun.local_time=06:00", "set:sun.enabled=true",
                  "set:sun.animate_hours_per_s=0.5", "set:sun.animate=true"):
        v.push(event)
    steps(v)
    start_clock = sun_control.minutes_of(v.sun.local_time)
    elevation0 = v.settings.render.sun_elevation_deg
    rendered = v.stats.rendered
    steps(v, 5)
    assert sun_control.minutes_of(v.sun.local_time) > start_clock
    assert v.settings.render.sun_elevation_deg > elevation0      # the morning sun climbs
    assert v.stats.rendered >= rendered + 5                     # each frame shows the new sun
    state = sun_control.compute(v.sun)
    assert v.settings.render.sun_elevation_deg == pytest.approx(state.elevation_deg, abs=1e-9)
    v.push("set:sun.animate=false")
    steps(v, 2)
    clock = v.sun.local_time
    steps(v, 3)
    assert v.sun.local_time == clock


def test_bad_recorded_events_are_reported_not_fatal(viewer, capsys):
    v = viewer
    for event in ("set:walk.mode=swim", "set:walk.collision=sonar", "set:render.nope=1",
                  "teleport:1,2", "set:render.exposure=-inf"):
        v.push(event)
    steps(v, 2)
    assert v.controller.mode == "walk" and v.settings.walk.mode == "walk"
    assert v.settings.walk.collision == "ray" and "sonar" in v.collision_error
    err = capsys.readouterr().err
    assert "swim" in err and "nope" in err and "X,Y,Z" in err and "finite" in err


def test_walk_section_starts_at_the_front_door(xvfb_display, monkeypatch, repo_root, tmp_path):
    """The Walk section, drawn by ImGui, with the sample house's one exterior door: its "start
    at" event puts the visitor outside the front door facing it; Home goes back to the marker."""
    from archwalk.app.events import start_at_event
    from archwalk.app.viewer import RunOptions, Viewer
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions
    from archwalk.settings import Settings

    monkeypatch.setenv("DISPLAY", xvfb_display)
    monkeypatch.setenv("ARCHWALK_CONFIG_DIR", str(tmp_path / "config"))
    scene = load_scene(repo_root / "assets" / "house.glb", LoadOptions(use_cache=False))
    settings = Settings()
    settings.viewer.width, settings.viewer.height = W, H
    settings.viewer.vsync = False
    run = RunOptions(gamepad=False, panel_visible=True, panel_sections=frozenset({"walk"}))
    with Viewer(scene, settings, run, title_name="house.glb") as v:
        steps(v, 2)                                 # the panel drawn with Walk open
        [door] = v.controller.spawn.entrances
        assert door.facade == "south" and door.width_m == pytest.approx(0.9, abs=0.03)
        v.push(start_at_event(door.eye_m, door.yaw_deg))
        steps(v)
        assert np.allclose(v.controller.eye_m, door.eye_m, atol=1e-3)
        assert v.controller.yaw_deg == pytest.approx(door.yaw_deg, abs=1e-6)
        v.push("teleport_spawn")
        steps(v)
        assert np.allclose(v.controller.eye_m, [0.0, 1.7, 7.5], atol=1e-3)


@pytest.mark.parametrize("section", ["sun", "view", "bounce-light", "walk", "stats"])
def test_no_two_panel_widgets_share_an_imgui_id(section, xvfb_display, monkeypatch, repo_root,
                                                tmp_path):
    # ImGui finds an id conflict only for the item under the mouse (and then draws its
    # "Programmer error" box over the panel): hover every row of the open section.
    from imgui_bundle import imgui

    from archwalk.app.viewer import RunOptions, Viewer
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions
    from archwalk.settings import Settings

    monkeypatch.setenv("DISPLAY", xvfb_display)
    monkeypatch.setenv("ARCHWALK_CONFIG_DIR", str(tmp_path / "config"))
    scene = load_scene(repo_root / "assets" / "house.glb", LoadOptions(use_cache=False))
    settings = Settings()
    settings.viewer.width, settings.viewer.height, settings.viewer.vsync = 640, 880, False
    settings.render.gi = "off"
    run = RunOptions(gamepad=False, panel_visible=True, panel_sections=frozenset([section]))
    conflicts = []
    hovered = set()
    with Viewer(scene, settings, run, title_name="house.glb") as v:
        steps(v, 3)
        for y in range(20, 870, 6):
            for x in (40.0, 200.0):
                v.router.on_cursor_pos(x, float(y))
                steps(v, 1)
                context = imgui.get_current_context()
                hovered.add(context.hovered_id_previous_frame)
                if context.debug_draw_id_conflicts_count > 1:
                    conflicts.append((x, y, context.debug_draw_id_conflicts_count))
    assert len(hovered) > 6             # the mouse did pass over the sections' widgets
    assert conflicts == []

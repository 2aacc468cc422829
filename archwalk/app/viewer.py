"""The viewer loop: window events -> FrameInput -> controller -> render (only when needed) ->
present -> swap.

One frame (`Viewer.step`):
1. poll window events (or sleep until one arrives while nothing moves);
2. build this frame's `FrameInput` from the keyboard and mouse, or take it from a replay;
   append it to the recording if one is being written;
3. ``controller.update(frame)`` moves the visitor;
4. `_draw`: if the camera, the framebuffer size or the scene changed since the last rendered
   frame, ``renderer.render``; then ``renderer.present`` copies the last image to the window.
   Anything drawn over the scene (a UI panel) goes right after the present, before the swap.
   A still frame with no panel or help overlay shown (or just hidden), no expose/refresh event
   from the window system (glfw's window-refresh callback) and no screenshot does no GL work
   at all: no present, no swap — the window keeps showing its last image — and the loop sleeps
   in ``glfw.wait_events_timeout`` until an event arrives.  While bounce light is baked, a
   still frame with the panel shown is drawn only when the panel could look different (an
   input event, the bake's progress, a status line: `_overlay_changed`), so the bake has the
   cores;
5. the panel (F1, `archwalk.app.panel`) and help overlay (H) are drawn by ImGui over the
   presented image — after FXAA and motion blur, so text stays crisp — and changing the panel
   alone never re-renders the scene;
6. screenshots (F12 or ``screenshot_frames``: the window as shown, panel included), swap,
   title with FPS.

Panel actions, drops and picks are recordable events (`archwalk.app.events`), handled by
`archwalk.app.actions.ViewerActions`; models open in the background (`archwalk.app.loading`).
"""

from __future__ import annotations

import collections
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

import numpy as np

from archwalk.app.actions import ViewerActions, load_recent
from archwalk.app.door_view import DoorView
from archwalk.app.input_state import InputCollector
from archwalk.app.options import SunOptions
from archwalk.app.routing import InputRouter
from archwalk.app.screenshot import take_screenshot
from archwalk.app.startup import PREPARING_WAIT_S, StartupActions, look_only
from archwalk.app.stats import LoopStats
from archwalk.app.sun_control import adopt_site
from archwalk.app.window import GlfwSurface, GlfwWindow
from archwalk.settings import Settings
from archwalk.walk.input import FrameInput
from archwalk.walk.storeys import RoomLine

# While nothing moves, wait for events at most this long between frames (keeps an idle viewer
# near 0 % CPU without vsync) — short enough that the FPS counter and replays stay responsive.
_IDLE_WAIT_S = 1.0 / 30.0
_MINIMISED_WAIT_S = 0.1
_TITLE_INTERVAL_S = 0.5
_FRAME_HISTORY = 300     # frame times kept for the Stats graph (about 5-10 s)
# While a bake runs and the view stands still: the loop wakes this often (input wakes it at once)
# and draws the panel again only when it changed, so the bake gets the cores.
_BAKING_IDLE_WAIT_S = 0.1
_OVERLAY_SETTLE_FRAMES = 2


@dataclass
class RunOptions:
    """How one viewer session is driven (the scripting flags of ``archwalk [FILE]``).

    record_path:        write every frame's input to this recording (JSON lines).
    replay_path:        take the input from this recording instead of keyboard and mouse.
    screenshot_frames:  frame numbers (1 = the first frame) after which to save a screenshot.
    max_frames:         exit after this many frames; None = until the window closes (or the
                        replay ends).
    panel_visible:      show the panel (F1) from the first frame.
    ui:                 create the ImGui layer at all (False: a bare view, F1 does nothing).
    gamepad:            read glfw gamepads (never during a replay).
    panel_sections:     panel sections opened at the start ("file", "sun", "view", "walk",
                        "stats", "inspect").
    wait_for_walking:   the first frame waits until collision is ready (the window shows the
                        model and "preparing collision" meanwhile; frames, input and the
                        recording start then, so replays and scripted runs are deterministic).
                        False: the visitor looks around while it is prepared (`archwalk FILE`;
                        a replay always waits).
    quit_when_walkable: stop as soon as walking is ready (first-start benchmarks).
    startup_error:      a one-line error to show in a message box from the start (a file that
                        could not be opened by a double-click, `archwalk.commands.view`).
    collision_gate:     tests: a `threading.Event` the collision preparation waits for first.
    """

    record_path: Path | None = None
    replay_path: Path | None = None
    screenshot_frames: frozenset[int] = field(default_factory=frozenset)
    max_frames: int | None = None
    panel_visible: bool = False
    ui: bool = True
    gamepad: bool = True
    panel_sections: frozenset[str] = field(default_factory=frozenset)
    wait_for_walking: bool = True
    quit_when_walkable: bool = False
    startup_error: str = ""
    collision_gate: object = None


def _camera_key(camera) -> tuple:
    """What decides the picture on the camera side (file-frame metres, degrees)."""
    return (tuple(np.round(np.asarray(camera.position_m, dtype=np.float64), 9)),
            round(float(camera.yaw_deg), 9), round(float(camera.pitch_deg), 9),
            float(camera.fov_y_deg), float(camera.near_m), float(camera.far_m))


class Viewer(StartupActions, ViewerActions):
    """A window showing ``scene``, walked through with ``settings``; ``sun`` (SunOptions, or
    ``settings.sun`` when the settings tree has one) places the sun.

    Use as a context manager or call `close`; `run` loops until the window closes, Ctrl+Q,
    ``max_frames`` or the end of a replay, and returns the `LoopStats`."""

    def __init__(self, scene, settings: Settings, run: RunOptions | None = None, *,
                 title_name: str = "", out: TextIO | None = None, sun: SunOptions | None = None):
        from archwalk.app.startup import preview_controller

        self.scene = scene
        self.run_options = run or RunOptions()
        self.title_name = title_name
        self.out = out or sys.stdout
        self.stats = LoopStats()
        self.window = self.surface = self.renderer = self.ui = None
        self._recorder = self._replayer = None
        self._collision_resources: list = []
        if self.run_options.replay_path is not None:
            from archwalk.walk.recording import Replayer

            # Read (and validate) the whole recording before a window opens; the replay walks
            # with the recorded settings (`archwalk.commands.view` saves them only where a
            # recorded event changed them, as for one-off command-line flags).
            self._replayer = Replayer(self.run_options.replay_path)
            self._replay_frames = iter(self._replayer)
            self._replayer.apply_settings(settings.walk, settings.viewer)
        self.settings = settings
        self.changed_options: set[tuple[str, str]] = set()   # by `assign_options`
        self.sun = sun or settings.sun
        adopt_site(self.sun, scene.site)  # an IFC model's place and north
        self._init_panel_state()
        # Collision (the caster, the spawn search) is prepared in the background once the
        # window shows the model: a look-only view from outside until then.
        self.caster = self.collision_job = self.caster_job = None
        self.controller = None
        self.first_frame_s = self.walk_ready_s = None    # process age at those moments
        try:
            self._init_sun()
            # With bounce light on (--gi) the bake starts before the window opens: it needs
            # only the scene and the sun, and its process (started early) bakes while the
            # window opens; in mode window it waits until the viewer has started (`starting`).
            self.bounce.poll(scene, settings.render, settings.load.use_cache,
                             animating=self.sun.animate, starting=True)
            self._open_window()
            # after the window: its view is found while the scene's buffers fill (GpuScene)
            self.controller = preview_controller(scene, settings)
            self._start_collision()
        except BaseException:
            self.close()
            raise
        self.camera_start = self.pose()
        self._init_loop()

    def _init_panel_state(self) -> None:
        """What the panel shows besides the settings (`archwalk.app.panel_state`)."""
        self.current_path = self.scene.source_path or ""
        self.recent_files = load_recent()
        self.load_job = None
        self.load_error = self.collision_error = self.pick_message = ""
        self.startup_error = self.run_options.startup_error
        self.panel_visible = bool(self.run_options.panel_visible)
        self.help_visible = False
        self.pick_mode: str | None = None     # "teleport" or "tape" while waiting for a click
        self.tape_points: list = []
        self.inspect_wanted = False
        self.inspected: dict | None = None
        self.room_line = RoomLine()           # the IFC room under the visitor, on screen
        self.profile = False
        self.last_frame_stats = None
        self.frame_times_ms: collections.deque = collections.deque(maxlen=_FRAME_HISTORY)
        self._scene_summary = None            # (scene, `SceneSummary`) for the Stats section
        from archwalk.app.bounce_light import BounceLight

        self.bounce = BounceLight()           # bounce light baked in the background
        if self.settings.render.gi == "on":   # (`window` bakes once started: `_poll_bounce`)
            self.bounce.prestart()            # its process loads while the window opens
        self.gi_shown_s = None                # process age when bounce light was first shown
        self._door_view = DoorView()          # draws the door leaves where the controller has them

    def _open_window(self) -> None:
        """The window, its GL surface, the renderer with the scene, input, the ImGui layer."""
        from archwalk.render.renderer import Renderer

        v = self.settings.viewer
        self.window = GlfwWindow(self._title(), v.width, v.height, vsync=v.vsync,
                                 fullscreen=v.fullscreen)
        self.surface = GlfwSurface(self.window)
        self.renderer = Renderer(self.surface.ctx, self.settings.render, scene=self.scene,
                                 live=True)
        self.collector = InputCollector(self.window.set_cursor_captured)
        if self.run_options.ui:
            from archwalk.app.imgui_gl import ImGuiLayer
            from archwalk.app.panel import Panel
            from archwalk.app.panel_state import PanelCommands

            self.ui = ImGuiLayer(self.surface.ctx)
            self.panel = Panel(PanelCommands(self))
        self.router = InputRouter(
            self.collector, self.ui, visible=self._overlays_take_input,
            pick=self._pick, drop=lambda paths: paths and self.push("drop:" + paths[0]))
        self.window.connect(self.router)
        self._gamepads = None
        if self.run_options.gamepad and self._replayer is None:
            from archwalk.app.gamepad import Gamepads

            self._gamepads = Gamepads(self.window.glfw)
        # The window system asks for a redraw (expose, un-hide): glfw's refresh callback.
        self._refresh_callback = lambda _window: self._on_refresh()
        self.window.glfw.set_window_refresh_callback(self.window.handle, self._refresh_callback)

    def _init_sun(self) -> None:
        if self.sun.enabled:
            self._update_sun()
        else:
            from archwalk.app.sun_control import compute

            self.sun_state = compute(self.sun)

    def _init_loop(self) -> None:
        """The frame loop's state: what was last rendered and presented (`_draw`)."""
        self._last_time_s = time.perf_counter()
        self._last_title_s = 0.0
        self._rendered_key: tuple | None = None  # camera + size of the last rendered image
        self._settle = False  # render once more after motion stops (motion blur must clear)
        self._dirty = True    # the scene or render settings changed: render next frame
        self._last_rendered = True
        self._replay_done = False
        # Still frames that did no GL work (no render, present or swap), and frames that did.
        self.kept_frames = 0
        self.gl_frames = 0
        self._drew_last = False       # whether the back buffer holds the last frame's picture
        self._ui_shown = False        # whether the last drawn frame showed the panel or help
        self._needs_present = True    # expose/refresh from the window system, or un-minimised
        self._overlay_signature: tuple | None = None   # what the overlays showed last
        self._overlay_settle = 0
        # True: present and swap every frame as before (benchmarks compare the two)
        self.present_every_frame = False

    # -- setup --------------------------------------------------------------------------------
    def _title(self, rate: str | None = None, mode: str | None = None) -> str:
        """``house.glb - archwalk - 58 fps - walk`` (``rate``: `LoopStats.rate_text`)."""
        parts = [self.title_name or "archwalk"]
        if self.title_name:
            parts.append("archwalk")
        if rate:
            parts.append(rate)
        if mode:
            parts.append(mode)
        return " - ".join(parts)

    def pose(self) -> dict:
        """Where the visitor is: eye ``position_m`` (file frame, metres), ``yaw_deg``,
        ``pitch_deg`` and the controller's ``mode`` — plain JSON-ready values."""
        camera = self.controller.camera(self.settings.render.fov_y_deg)
        return {"position_m": [float(x) for x in camera.position_m],
                "yaw_deg": float(camera.yaw_deg), "pitch_deg": float(camera.pitch_deg),
                "mode": str(self.controller.mode)}

    def panel_state(self):
        """This frame's `archwalk.app.panel_state.PanelState`."""
        from archwalk.app.panel_state import panel_state, scene_summary
        from archwalk.app.panel_tools import memory_mb

        if self._scene_summary is None or self._scene_summary[0] is not self.scene:
            self._scene_summary = (self.scene, scene_summary(self.scene))
        return panel_state(self, self._scene_summary[1], memory_mb())

    def invalidate(self) -> None:
        """Force a render on the next frame (after changing the scene or render options)."""
        self._dirty = True

    def _on_refresh(self) -> None:
        """The window's content was damaged (expose) or must be drawn again: present next frame."""
        self._needs_present = True

    def _overlays_take_input(self) -> bool:
        """Whether ImGui gets the mouse: the panel, the help or a message box is shown."""
        return self.panel_visible or self.help_visible or bool(self.startup_error)

    def _overlays_shown(self) -> bool:
        return self.ui is not None and (self._overlays_take_input() or bool(self._status_line()))

    # -- the loop -----------------------------------------------------------------------------
    def run(self) -> LoopStats:
        while self.step():
            pass
        return self.stats

    def step(self) -> bool:
        """Run one frame; False when the viewer should stop."""
        waits = self.run_options.wait_for_walking or self._replayer is not None
        if self.collision_job is not None and waits:
            if not self._wait_for_walking():
                return False
        self.window.poll(self._wait_s())
        if self.window.should_close() or self.collector.quit_requested:
            return False
        if self._poll_collision() and self.run_options.quit_when_walkable:
            return False
        now = time.perf_counter()
        frame_s, self._last_time_s = now - self._last_time_s, now
        frame = self._next_input(frame_s)
        if frame is None:
            return False
        if self._gamepads is not None:
            self._gamepads.apply(frame, self.controller.look_deg_per_px)
        if self._recorder is not None:
            self._recorder.write(frame)
        self._app_events(frame)
        self._poll_load()
        self._poll_caster()
        if self.sun.animate:
            from archwalk.app.sun_control import advance

            advance(self.sun, frame.frame_s)
            self._update_sun()
        self._poll_bounce()
        self.controller.update(frame if self.walkable else look_only(frame))
        self.renderer.advance_time(frame.frame_s)   # auto exposure adapts over this time
        if self._door_view.sync(self.controller, self.renderer):
            self.invalidate()   # a door leaf moved: the still-view shortcut must not hide it
        self._update_room_line(now)
        self.stats.note_collider(self.controller.collider if self.walkable else None)
        self.stats.frames += 1
        self.frame_times_ms.append(frame_s * 1000.0)
        size = self.surface.size()
        if size[0] <= 0 or size[1] <= 0:
            self.stats.skipped += 1  # minimised: nothing to draw, never a 0-size target
            self._last_rendered = False
            self._needs_present = True   # the restored window's content may be gone
            self._drew_last = False
            if self._screenshot_wanted(frame):
                print(f"archwalk: warning: no screenshot at frame {self.stats.frames}: the "
                      "window is minimised", file=sys.stderr)
        else:
            drew = self._draw(size, force=self._screenshot_wanted(frame))
            self._screenshots(frame)
            if drew:
                self._swap()
        self._update_title(now)
        limit = self.run_options.max_frames
        return limit is None or self.stats.frames < limit

    def _poll_bounce(self) -> None:
        """Show a bounce-light grid that has just been baked (or none, when switched off)."""
        # start-up: until the first frame is shown and the first walking preparation ended
        starting = self.first_frame_s is None or (self.walk_ready_s is None
                                                  and self.collision_job is not None)
        changed, grid = self.bounce.poll(self.scene, self.settings.render,
                                         self.settings.load.use_cache, animating=self.sun.animate,
                                         starting=starting)
        if changed:
            self.renderer.set_irradiance(grid)
            self.invalidate()
            if grid is not None and self.gi_shown_s is None:
                from archwalk.app.startup import process_age_s

                self.gi_shown_s = process_age_s()

    def _wait_s(self) -> float:
        if self._replayer is not None or self.stats.frames == 0:
            return 0.0
        size = self.surface.size()
        if size[0] <= 0 or size[1] <= 0:
            return _MINIMISED_WAIT_S
        still = (not self._last_rendered and not self.collector.held
                 and not self.sun.animate and self.load_job is None)
        if still and self.collision_job is not None:
            return PREPARING_WAIT_S
        if still and self.bounce.baking:
            return _BAKING_IDLE_WAIT_S
        return _IDLE_WAIT_S if still else 0.0

    def _next_input(self, frame_s: float) -> FrameInput | None:
        """Live input, or the next replayed frame (None once a replay ends and no frame limit
        keeps the window open; after that, still frames)."""
        live = self.collector.take_frame(frame_s)
        if self._replayer is None:
            return live
        if not self._replay_done:
            frame = next(self._replay_frames, None)
            if frame is not None:
                return frame
            self._replay_done = True
        if self.run_options.max_frames is None:
            return None
        return FrameInput(frame_s=frame_s)

    def _draw(self, size: tuple[int, int], force: bool = False) -> bool:
        """Render if anything that shows changed, then present the image to the window; a
        still frame with nothing new to show does no GL work.  True when the back buffer was
        drawn (and must be swapped); ``force`` draws it anyway (a screenshot reads it)."""
        if self.renderer.attach_lod():   # levels made meanwhile: their job's arrays freed now
            from archwalk.app.heap import release_free_heap

            release_free_heap()
        camera = self.controller.camera(self.settings.render.fov_y_deg)
        key = (_camera_key(camera), size)
        last = self._rendered_key
        if key != last or self._dirty or self._settle or self.renderer.needs_another_frame():
            extra = ("id",) if self.inspect_wanted else ()
            if self.first_frame_s is None:
                self._first_frame_levels()
            self.last_frame_stats = self.renderer.render(camera, size, extra_outputs=extra,
                                                         profile=self.profile)
            self.stats.count_rendered()
            self._update_inspect(size)
            # The camera moved since the last image: that image may carry motion blur, so the
            # first still frame after it is rendered once more (sharp) before re-presenting.
            self._settle = last is not None and key[0] != last[0]
            self._rendered_key = key
            self._dirty = False
            self._last_rendered = True
        else:
            self._last_rendered = False
        ui = self._overlays_shown()
        overlay_changes = ui or self._ui_shown
        if overlay_changes and self.bounce.baking and ui == self._ui_shown:
            # A bake shares the cores: a still panel is drawn again only when what it shows
            # could have changed (input, the bake's progress, a status line), not every frame.
            overlay_changes = self._overlay_changed()
        if not (self._last_rendered or overlay_changes or force or self._needs_present
                or self.present_every_frame):
            # Nothing changed: the window still shows the last image (counted as shown).
            self.kept_frames += 1
            self._drew_last = False
            self.stats.count_presented()
            return False
        self.renderer.present(self.surface.framebuffer(), (0, 0, size[0], size[1]))
        self._draw_ui(size)
        self._ui_shown = ui
        self._needs_present = False
        self._drew_last = True
        self.gl_frames += 1
        self.stats.count_presented()
        return True

    def _overlay_changed(self) -> bool:
        """Whether the overlays (panel, help, status line) may look different from the last
        drawn frame: an input event, the bake's progress or a shown line changed since, or one
        of the `_OVERLAY_SETTLE_FRAMES` frames after such a change (ImGui shows the effect of
        an input a frame or two after it)."""
        b = self.bounce.status()
        signature = (self.router.events, b.state, round(b.fraction, 2), b.message, b.error,
                     self._status_line(), self.room_line.text, self.panel_visible,
                     self.help_visible, self.startup_error, self.pick_message, self.load_error,
                     self.collision_error, self.load_job is None)
        if signature != self._overlay_signature:
            self._overlay_signature = signature
            self._overlay_settle = _OVERLAY_SETTLE_FRAMES
        elif self._overlay_settle > 0:
            self._overlay_settle -= 1
        else:
            return False
        return True

    def _swap(self) -> None:
        self.window.swap()
        if self.first_frame_s is None:
            from archwalk.app.startup import process_age_s

            self.first_frame_s = process_age_s()
            self._first_frame_shown()    # walking's preparation may start now

    def _update_room_line(self, now_s: float) -> None:
        """The room under the visitor (IFC models, while walking), a few times a second; a
        changed line is presented even on a still frame (a shown line alone redraws nothing)."""
        if self.walkable and self.scene.rooms and self.ui is not None:
            changed = self.room_line.update(self.scene, self.controller.eye_m,
                                            self.controller.options.eye_height_m, now_s)
        else:
            changed = self.room_line.clear()
        if changed:
            self._needs_present = True

    def _draw_ui(self, size: tuple[int, int]) -> None:
        """The panel, help, status line (or the room under the visitor) and message box over
        the presented image, in the window's pixels."""
        if not (self._overlays_shown() or (self.ui is not None and self.room_line.text)):
            return
        from archwalk.app.panel_tools import draw_help
        from archwalk.app.startup import draw_message, draw_status

        ww, wh = self.window.window_size()
        self.ui.new_frame((ww, wh), size, self.frame_times_ms[-1] / 1000.0
                          if self.frame_times_ms else 1 / 60)
        if self.panel_visible:
            self.panel.draw(self.panel_state(), wh, self.run_options.panel_sections)
        if self.help_visible:
            draw_help(self.ui.imgui, ww, wh)
        status = self._status_line() or self.room_line.text
        if status:
            draw_status(self.ui.imgui, ww, wh, status)
        if self.startup_error:
            self._message_answer(draw_message(self.ui.imgui, ww, wh, self.startup_error))
        self.surface.framebuffer().use()
        self.ui.render(size)

    def _screenshot_wanted(self, frame: FrameInput) -> bool:
        return ("screenshot" in frame.events
                or self.stats.frames in self.run_options.screenshot_frames)

    def _screenshots(self, frame: FrameInput) -> None:
        if not self._screenshot_wanted(frame):
            return
        path = take_screenshot(self._window_pixels())
        self.stats.screenshots.append(str(path))
        print(path, file=self.out, flush=True)

    def _window_pixels(self) -> np.ndarray:
        """What the window shows (panel included), (H, W, 3) uint8, row 0 at the top; read
        from the back buffer before the swap (drawn again first if this frame kept the last
        image without drawing, since a swapped back buffer's content is undefined)."""
        fbo = self.surface.framebuffer()
        w, h = self.surface.size()
        if not self._drew_last and w > 0 and h > 0:
            self.renderer.present(fbo, (0, 0, w, h))
            self._draw_ui((w, h))
            self._drew_last = True
        raw = fbo.read(viewport=(0, 0, w, h), components=3, alignment=1)
        return np.frombuffer(raw, np.uint8).reshape(h, w, 3)[::-1].copy()

    def _update_title(self, now_s: float) -> None:
        if now_s - self._last_title_s >= _TITLE_INTERVAL_S:
            self._last_title_s = now_s
            mode = self.controller.mode if self.walkable else "preparing collision"
            self.window.set_title(self._title(self.stats.rate_text(), mode))

    # -- teardown -----------------------------------------------------------------------------
    def close(self) -> None:
        """Release GL objects, then the window; finish the recording.  Safe to call twice."""
        if self._recorder is not None:
            self._recorder.close()
            self._recorder = None
        self.bounce.close()
        self._release_collision()
        if self.ui is not None:
            self.ui.release()
            self.ui = None
        if self.renderer is not None:
            self.renderer.release()
            self.renderer = None
        if self.surface is not None:
            self.surface.release()
            self.surface = None
        if self.window is not None:
            self.window.close()
            self.window = None

    def __enter__(self) -> "Viewer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

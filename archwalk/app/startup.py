"""The viewer's first seconds: a picture before the collision code is ready, the status line
meanwhile, the message box for a file that could not be opened, and the start-up clock.

On a first start numba compiles the collision kernels (15-60 s, `archwalk.walk.warmup`).  The
window does not wait for that: it opens on the default exterior view (`archwalk.views`, no ray
cast needed) with a look-only controller — the mouse turns the view, nothing moves — and a line
"preparing collision - first start only" with its progress, while
`archwalk.app.loading.start_collision` prepares walking in the background.  When that is done
the visitor is put at the spawn pose and walking switches on.  That preparation starts once the
first frame is on screen (`AfterFirstFrame`): on two cores its build would otherwise take a
third of the CPU the first frame needs (the buffers' fill, the levels' read, llvmpipe).
"""

from __future__ import annotations

import dataclasses
import importlib
import os
import sys
import threading
import time

from archwalk.app.stats import LoopStats
from archwalk.walk.input import FrameInput

_IMPORTED_S = time.perf_counter()
PREPARING_WAIT_S = 0.1   # while collision is prepared: the status line needs no faster redraw
STATUS_COLOUR = (1.0, 0.93, 0.55, 1.0)   # the status line's text (RGBA 0..1): warm yellow
# The first frame waits at most this long for levels of detail being read from the cache
# (`Renderer.wait_for_cached_lod`): a full-detail frame of a 10 M triangle model takes longer
# on a software rasteriser, and a small model's levels are read in milliseconds.
FIRST_FRAME_LOD_WAIT_S = 3.0
# Imported on a thread while the model is read (`prefetch_ui_modules`): ImGui's extension
# module alone takes 0.2-0.4 s, otherwise spent on the window's thread before the first frame.
# Third-party only, so the thread never holds the import lock of an archwalk module that the
# reading thread may need.
PREFETCHED_MODULES = ("imgui_bundle", "imgui_bundle.imgui", "imgui_bundle.implot")
# The collision preparation waits for the first frame at most this long (a window never drawn,
# minimised from the start, still gets walking).
COLLISION_HOLD_S = 10.0


class AfterFirstFrame:
    """The collision job's gate (`start_collision`'s ``gate``): open once the first frame is
    swapped (`shown`) or after `COLLISION_HOLD_S`, then ``then`` (a tests' gate) if given."""

    def __init__(self, then=None):
        self.shown = threading.Event()
        self.then = then

    def wait(self) -> None:
        self.shown.wait(COLLISION_HOLD_S)
        if self.then is not None:
            self.then.wait()


class StartupActions:
    """Mixin for `archwalk.app.viewer.Viewer`: walking switched on when its background
    preparation ends, the wait of scripted runs, the status line and the start-up message box.
    Needs the viewer's ``scene``, ``settings``, ``renderer``, ``window``, ``surface``,
    ``collector``, ``stats``, ``run_options``, ``_replayer`` and its `_draw` / `_swap`."""

    @property
    def walkable(self) -> bool:
        """Whether collision is ready and the visitor can walk (before: look only)."""
        return self.caster is not None

    def _first_frame_levels(self) -> None:
        """Before the first frame: wait for levels of detail read from the cache
        (`Renderer.wait_for_cached_lod`); once attached, their job's arrays are freed."""
        gpu_scene = self.renderer.gpu_scene
        if gpu_scene is None or gpu_scene.lod is not None:
            return
        if self.renderer.wait_for_cached_lod(FIRST_FRAME_LOD_WAIT_S):
            from archwalk.app.heap import release_free_heap

            release_free_heap()

    def _first_frame_shown(self) -> None:
        """The first frame is on screen: the scene's vertex normals that only the buffers'
        upload needed are dropped (`_release_uploaded_normals`), then walking's preparation
        may start (its build is the peak of the viewer's memory)."""
        self._release_uploaded_normals()
        self._collision_hold.shown.set()

    def _release_uploaded_normals(self) -> None:
        """Drop the CPU normals of the shown scene once its buffers are filled, but for the
        objects a door leaf can be found in with the walk options' door words (their leaves
        move: `archwalk.render.moving_parts`); 12 bytes a vertex, about 7 a triangle."""
        gpu_scene = self.renderer.gpu_scene
        if gpu_scene is None or gpu_scene.scene is not self.scene:
            return
        from archwalk.app.heap import release_free_heap
        from archwalk.render.moving_parts import release_uploaded_normals
        from archwalk.walk.doors import door_candidates

        keep = door_candidates(self.scene, self.settings.walk.door_words)
        if release_uploaded_normals(gpu_scene, keep):
            release_free_heap()

    def _start_collision(self) -> None:
        from archwalk.app.loading import start_collision

        self._collision_scene = self.scene
        self._collision_hold = AfterFirstFrame(self.run_options.collision_gate)
        if self.first_frame_s is not None:
            self._collision_hold.shown.set()
        self.collision_job = start_collision(self.scene, self.settings, self._replayer,
                                             gate=self._collision_hold)

    def _poll_collision(self) -> bool:
        """Switch walking on when its preparation has just ended; True once it has ended."""
        job = self.collision_job
        if job is None:
            return True
        if not job.done:
            return False
        self.collision_job = None
        if self._collision_scene is not self.scene:
            return True          # a model opened from the panel meanwhile brought its own
        if job.error:
            self.collision_error = job.error
            print(f"archwalk: warning: {job.error}", file=sys.stderr)
            return True
        self.caster, self.controller = job.caster, job.controller
        self.walk_ready_s = process_age_s()
        self.camera_start = self.pose()
        # The jump from the preview to the spawn is no camera motion: no motion blur across it.
        self.renderer.pass_named("motion_blur").previous_camera = None
        self.invalidate()
        if self.run_options.record_path is not None:
            from archwalk.walk.recording import Recorder

            # The recording starts with walking, so its header holds the state a replay needs.
            self._recorder = Recorder(self.run_options.record_path, controller=self.controller,
                                      scene_file=self.scene.source_path or None)
        return True

    def _wait_for_walking(self) -> bool:
        """Scripted runs: show the model and the status line until collision is ready, then
        count frames from there (input meanwhile is dropped).  False if the window closed."""
        while not self._poll_collision():
            self.window.poll(PREPARING_WAIT_S)
            if self.window.should_close() or self.collector.quit_requested:
                return False
            self.collector.take_frame(0.0)
            size = self.surface.size()
            if size[0] > 0 and size[1] > 0 and self._draw(size):
                self._swap()
        self.stats = LoopStats()
        self.kept_frames = self.gl_frames = 0
        self._rendered_key, self._settle, self._dirty = None, False, True
        self._needs_present = True
        self._last_time_s = time.perf_counter()
        return True

    def set_collision(self, kind: str) -> None:
        """As `ViewerActions.set_collision`; before walking is ready only the setting changes."""
        if self.caster is None:
            self.settings.walk.collision = self.controller.options.collision = "ray"
            if kind != "ray":
                self.collision_error = "collision is still being prepared: try again in a moment"
            return
        super().set_collision(kind)

    def _pick(self, x: float, y: float) -> bool:
        if self.caster is None and self.pick_mode is not None:
            self.pick_message = "collision is still being prepared: try again in a moment"
            return True
        return self.pick_at(x, y)

    def _status_line(self) -> str:
        if self.collision_job is not None:
            return status_text(self.collision_job.message, self.collision_job.fraction)
        if self.caster is None and self.collision_error:
            return f"walking is off: {self.collision_error}"
        return ""

    def _message_answer(self, answer: str | None) -> None:
        """The start-up message box's buttons: Open... (the panel's file dialog) or Close."""
        if answer is None:
            return
        self.startup_error = ""
        if answer == "open":
            self.panel_visible = True
            self.panel.open_dialog()


def preview_controller(scene, settings):
    """A `Controller` with no collider at the default exterior view (file frame), for the
    frames before walking is ready; `look_only` keeps it from moving."""
    from archwalk.views import default_exterior_camera
    from archwalk.walk.controller import Controller

    camera = default_exterior_camera(scene, settings.render.fov_y_deg, settings.walk.eye_height_m)
    return Controller(settings.walk, None, eye_m=camera.position_m, yaw_deg=camera.yaw_deg,
                      pitch_deg=camera.pitch_deg, look=settings.viewer, origin_m=scene.origin_m)


def look_only(frame: FrameInput) -> FrameInput:
    """``frame`` without its movement (walk, run, jump, up/down): only the look and the
    events stay, since nothing can collide yet."""
    return dataclasses.replace(frame, forward=0.0, right=0.0, up=0.0, run=False, jump=False,
                               events=list(frame.events))


def status_text(message: str, fraction: float) -> str:
    """Two lines: ``preparing collision - first start only (40 %)`` and what it is doing."""
    return (f"preparing collision - first start only ({100.0 * fraction:.0f} %)\n"
            f"{message or 'starting'} - look around; walking starts when ready")


STATUS_WIDTH_PX = 540     # the status box's width (narrower windows: their width less a margin)


def draw_status(imgui, window_w: int, window_h: int, text: str) -> None:
    """``text`` (one or more lines, wrapped to the box) in a box at the bottom centre."""
    imgui.set_next_window_pos(imgui.ImVec2(window_w * 0.5, window_h - 8.0), imgui.Cond_.always,
                              imgui.ImVec2(0.5, 1.0))
    # Height 0: fitted to the wrapped text every frame.
    imgui.set_next_window_size(imgui.ImVec2(min(STATUS_WIDTH_PX, window_w - 16.0), 0.0),
                               imgui.Cond_.always)
    imgui.set_next_window_bg_alpha(0.8)
    flags = (imgui.WindowFlags_.no_decoration | imgui.WindowFlags_.no_saved_settings
             | imgui.WindowFlags_.no_inputs | imgui.WindowFlags_.no_focus_on_appearing
             | imgui.WindowFlags_.no_nav)
    imgui.begin("##archwalk-status", None, flags)
    imgui.push_style_color(imgui.Col_.text, imgui.ImVec4(*STATUS_COLOUR))
    for line in text.splitlines():
        imgui.text_wrapped(line)
    imgui.pop_style_color()
    imgui.end()


ERROR_COLOUR = (1.0, 0.45, 0.4, 1.0)     # error text, as in the panel's File section
MESSAGE_WIDTH_PX = 420


def draw_message(imgui, window_w: int, window_h: int, text: str) -> str | None:
    """A box in the middle of the window: "Cannot open the model", the one-line ``text``,
    and the buttons Open... and Close; returns "open" or "close" when one was clicked."""
    imgui.set_next_window_pos(imgui.ImVec2(window_w * 0.5, window_h * 0.5), imgui.Cond_.always,
                              imgui.ImVec2(0.5, 0.5))
    imgui.set_next_window_size(imgui.ImVec2(min(MESSAGE_WIDTH_PX, window_w - 16.0), 0.0),
                               imgui.Cond_.always)
    flags = (imgui.WindowFlags_.no_collapse | imgui.WindowFlags_.no_saved_settings
             | imgui.WindowFlags_.no_resize | imgui.WindowFlags_.no_move)
    imgui.begin("Cannot open the model", None, flags)
    imgui.push_style_color(imgui.Col_.text, imgui.ImVec4(*ERROR_COLOUR))
    imgui.text_wrapped(text)
    imgui.pop_style_color()
    imgui.text_wrapped("Open another model, or close this box to look at the sample house.")
    answer = None
    if imgui.button("Open..."):
        answer = "open"
    imgui.same_line()
    if imgui.button("Close"):
        answer = "close"
    imgui.end()
    return answer


def prefetch_ui_modules() -> threading.Thread:
    """Start importing `PREFETCHED_MODULES` on a daemon thread (the interpreter lock is free
    while the model file is read); an import that fails there is left for the window's thread
    to raise as usual."""
    def run():
        for name in PREFETCHED_MODULES:
            try:
                importlib.import_module(name)
            except Exception:  # noqa: BLE001 - the window's own import reports it
                return

    thread = threading.Thread(target=run, name="archwalk-prefetch", daemon=True)
    thread.start()
    return thread


def process_age_s() -> float:
    """Seconds since this process started (Linux: from /proc, 10 ms resolution; elsewhere
    since archwalk's app modules were imported)."""
    try:
        with open("/proc/self/stat", encoding="ascii") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        with open("/proc/uptime", encoding="ascii") as f:
            uptime_s = float(f.read().split()[0])
        return max(0.0, uptime_s - int(fields[19]) / os.sysconf("SC_CLK_TCK"))
    except (OSError, ValueError, IndexError, AttributeError):
        return time.perf_counter() - _IMPORTED_S

"""What the panel reads and what it may do: `PanelState`, a snapshot the viewer takes each frame
the panel is drawn, and `PanelCommands`, the only way the panel changes anything.

The panel never holds the viewer.  Options in the snapshot are copies, so a widget cannot
change a setting behind the viewer's back: every change is a command.  Commands that change
the walk or the picture are sent as recordable events (`archwalk.app.events`: replays repeat
them); the view aids — the pick mode, the measuring tape, pass timing and the object-ID target
of the Inspect section — apply at once and are not recorded, since they move nothing.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from archwalk.app.events import set_event, start_at_event


@dataclass(frozen=True)
class LoadProgress:
    """A model being opened in the background: its path, 0..1 done, what it is doing."""

    path: str
    fraction: float
    message: str


@dataclass(frozen=True)
class SceneSummary:
    """The open model in numbers; ``size_m`` is its bounding box (file frame, metres)."""

    objects: int
    triangles: int
    materials: int
    size_m: tuple[float, float, float]
    storeys: tuple           # `archwalk.scene.Storey`s, lowest first as the file lists them


@dataclass(frozen=True)
class PanelState:
    """Everything the panel shows, read from the viewer at the start of the panel's frame."""

    # File
    model_path: str
    recent_files: tuple[str, ...]
    load_progress: LoadProgress | None
    load_error: str
    # Options: copies of the viewer's settings sections (`archwalk.settings.Settings`)
    render: object
    walk: object
    viewer: object
    sun: object
    sun_state: object        # `archwalk.app.sun_control.SunState`
    # Walk
    walkable: bool           # collision is ready (before: look only)
    mode: str                # the controller's mode now (walk / fly / noclip)
    eye_m: tuple[float, float, float]    # file frame, metres
    yaw_deg: float
    collider_stats: dict     # the controller's collider counters (ray/idbuffer disagreements)
    collision_error: str
    spawn: object            # `archwalk.walk.spawn.Spawn`, None until walking is ready
    room_text: str           # the IFC room under the visitor, "" outside or for other models
    pick_mode: str | None    # "teleport" or "tape" while a click into the view is awaited
    pick_message: str
    # Stats
    frame_times_ms: np.ndarray
    rate_text: str
    profile: bool            # each pass is timed
    frame_stats: object      # `archwalk.render.frame.FrameStats` of the last render, or None
    frames_rendered: int
    frames: int
    collision_text: str
    lod_text: str            # `Renderer.lod_status`
    bounce: object           # `archwalk.app.bounce_light.BounceStatus`
    scene: SceneSummary
    memory_mb: float
    # Inspect
    inspect_on: bool
    inspected: dict | None   # {"name", "material"} under the crosshair, None for the sky
    tape_points: tuple       # file-frame points clicked for the tape (0, 1 or 2)


def panel_state(viewer, scene_summary: SceneSummary, memory_mb: float) -> PanelState:
    """The snapshot of ``viewer`` (`archwalk.app.viewer.Viewer`) the panel draws from."""
    job, ctrl = viewer.load_job, viewer.controller
    progress = None
    if job is not None and not job.done:
        progress = LoadProgress(job.path, float(job.fraction), job.message)
    s = viewer.settings
    return PanelState(
        model_path=viewer.current_path, recent_files=tuple(viewer.recent_files),
        load_progress=progress, load_error=viewer.load_error,
        render=dataclasses.replace(s.render), walk=dataclasses.replace(s.walk),
        viewer=dataclasses.replace(s.viewer), sun=dataclasses.replace(viewer.sun),
        sun_state=viewer.sun_state,
        walkable=viewer.walkable, mode=ctrl.mode, eye_m=tuple(float(v) for v in ctrl.eye_m),
        yaw_deg=float(ctrl.yaw_deg), collider_stats=dict(ctrl.stats),
        collision_error=viewer.collision_error, spawn=ctrl.spawn,
        room_text=viewer.room_line.text, pick_mode=viewer.pick_mode,
        pick_message=viewer.pick_message,
        frame_times_ms=np.asarray(viewer.frame_times_ms, dtype=np.float64),
        rate_text=viewer.stats.rate_text(), profile=viewer.profile,
        frame_stats=viewer.last_frame_stats, frames_rendered=viewer.stats.rendered,
        frames=viewer.stats.frames, collision_text=viewer.stats.collision_text(),
        lod_text=viewer.renderer.lod_status() if viewer.renderer is not None else "",
        bounce=viewer.bounce.status(),
        scene=scene_summary, memory_mb=memory_mb,
        inspect_on=viewer.inspect_wanted, inspected=viewer.inspected,
        tape_points=tuple(viewer.tape_points))


def scene_summary(scene) -> SceneSummary:
    """`SceneSummary` of ``scene`` (its bounds are a pass over every vertex: take it once per
    model, not per frame)."""
    lo, hi = scene.bounds_file()
    size = np.asarray(hi, dtype=np.float64) - np.asarray(lo, dtype=np.float64)
    return SceneSummary(objects=len(scene.objects), triangles=int(scene.triangle_count),
                        materials=len(scene.materials),
                        size_m=tuple(float(v) for v in size), storeys=tuple(scene.storeys))


class PanelCommands:
    """What the panel may do to ``viewer``; each method says whether it is recorded."""

    def __init__(self, viewer):
        self._viewer = viewer

    # -- recorded: sent as events, applied at the start of the next frame ----------------------
    def send(self, event: str) -> None:
        """Send one event (`archwalk.app.events`)."""
        self._viewer.push(event)

    def set_option(self, section: str, name: str, value) -> None:
        """Set option ``section.name`` (checked against its declaration when applied)."""
        self.send(set_event(section, name, value))

    def open_model(self, path: str) -> None:
        self.send("open:" + path)

    def reload(self) -> None:
        self.send("reload")

    def reset_settings(self) -> None:
        self.send("reset_settings")

    def bake_anyway(self) -> None:
        """Bake the bounce light of a model too big to bake unasked."""
        self.send("bake_anyway")

    def teleport_to_start(self) -> None:
        self.send("teleport_spawn")

    def start_at(self, eye_m, yaw_deg: float) -> None:
        """Put the eye at ``eye_m`` (file frame, metres) facing ``yaw_deg``, level."""
        self.send(start_at_event(eye_m, yaw_deg))

    def go_to_storey(self, index: int) -> None:
        """Stand on storey ``index``'s floor facing as now (sent as ``start_at:`` with the pose
        found, so a replay needs no search); a line in the Walk section says what happened."""
        from archwalk.walk.storeys import storey_eye

        v = self._viewer
        if not 0 <= index < len(v.scene.storeys):
            return                       # a model without that storey opened meanwhile
        storey = v.scene.storeys[index]
        if v.caster is None:
            v.pick_message = "collision is still being prepared: try again in a moment"
            return
        eye = storey_eye(v.scene, v.caster, storey, v.controller.options)
        if eye is None:
            v.pick_message = f"no floor to stand on found on {storey.name}"
        else:
            self.start_at(eye, v.controller.yaw_deg)
            v.pick_message = f"went to {storey.name}"

    # -- view aids: at once, not recorded ------------------------------------------------------
    def set_pick_mode(self, mode: str | None) -> None:
        """Wait for a click into the view: "teleport" (onto a floor), "tape" (measure), or
        None (stop); starting or leaving the tape forgets its points."""
        v = self._viewer
        if "tape" in (mode, v.pick_mode):
            v.tape_points = []
        v.pick_mode = mode

    def set_profile(self, on: bool) -> None:
        """Time each pass (slower) or not; the next frame is rendered to show it."""
        self._viewer.profile = bool(on)
        self._viewer.invalidate()

    def set_inspect(self, on: bool) -> None:
        """Name the object under the crosshair (the next render writes the object-ID target)."""
        v = self._viewer
        if v.inspect_wanted != bool(on):
            v.inspect_wanted = bool(on)
            v.invalidate()

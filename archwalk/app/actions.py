"""What the viewer does for the panel's (recordable) events, drops, picks and background loads —
the application side of `archwalk.app.viewer.Viewer`, kept apart from its frame loop.

Frames: picked points and ``teleport:`` targets are in the file frame (metres, +Y up); the ray
caster works in the scene frame (file frame minus ``Scene.origin_m``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import sys

import numpy as np

from archwalk.app import events as ev
from archwalk.errors import InputError

RECENT_MAX = 8
# Walk options a collider takes when it is built (`archwalk.probe.factory.make_collider`);
# the controller and body read every other one live.
_COLLIDER_OPTIONS = ("max_slope_deg", "idprobe_resolution")


def recent_path():
    from archwalk.settings import default_path

    return default_path().parent / "recent.json"


def load_recent() -> list[str]:
    """The recent-files list (newest first) saved next to the settings file."""
    try:
        data = json.loads(recent_path().read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return []
    return [p for p in data if isinstance(p, str)][:RECENT_MAX] if isinstance(data, list) else []


def save_recent(paths: list[str]) -> None:
    path = recent_path()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(paths[:RECENT_MAX], indent=1), encoding="utf-8")
    except OSError as exc:
        print(f"archwalk: warning: cannot save the recent files list: {exc}", file=sys.stderr)


class ViewerActions:
    """Mixin for `Viewer`: needs ``settings``, ``sun``, ``controller``, ``caster``, ``scene``,
    ``renderer``, ``surface``, ``window``, ``collector`` and the panel state it sets up."""

    # -- events -------------------------------------------------------------------------------
    def push(self, event: str) -> None:
        """Queue ``event`` for the next frame (it is recorded with that frame's input)."""
        self.collector.push_event(event)

    def _app_events(self, frame) -> None:
        """Handle the frame's application events (the controller handles its own)."""
        for event in list(frame.events):
            try:
                self._app_event(event)
            except InputError as exc:
                self.load_error = exc.one_line()
                print(f"archwalk: warning: {exc.one_line()}", file=sys.stderr)

    def _app_event(self, event: str) -> None:
        if event == "toggle_panel":
            self.panel_visible = not self.panel_visible
            if self.panel_visible:
                self.collector.capture(False)   # the panel is for the mouse: free it
                if self.ui is not None:         # where the cursor is now, for hovering
                    self.ui.on_cursor_pos(*self.router.cursor)
        elif event == "toggle_help":
            self.help_visible = not self.help_visible
        elif event == "toggle_fullscreen":
            self.window.toggle_fullscreen()
        elif event.startswith("set:"):
            self._apply_set(event)
        elif event.startswith(("open:", "drop:")):
            self.open_model(event.split(":", 1)[1])
        elif event == "reload" and self.current_path:
            self.open_model(self.current_path)
        elif event.startswith("teleport:"):
            x, y, z = ev.parse_point(event[len("teleport:"):])
            self.controller.teleport((x, y, z))
        elif event.startswith("start_at:"):
            x, y, z, yaw = ev.parse_pose(event[len("start_at:"):])
            self.controller.teleport((x, y, z), yaw, 0.0)
        elif event == "reset_settings":
            self.reset_settings()
        elif event == "bake_anyway":
            self.bounce.bake_anyway()           # the next poll starts the bake
            self.invalidate()

    # -- options: the one path every change takes ----------------------------------------------
    def _sections(self) -> dict:
        s = self.settings
        return {"render": s.render, "walk": s.walk, "viewer": s.viewer, "sun": self.sun,
                "load": s.load}

    def _apply_set(self, event: str) -> None:
        try:
            section, name, value = ev.parse_set(event, self._sections())
            self.assign_options([(section, name, value)])
        except InputError as exc:
            if event.startswith("set:walk.collision="):   # shown in the Walk section too
                self.collision_error = exc.one_line()
            raise

    def assign_options(self, changes) -> None:
        """Set each (section, name, value) of ``changes`` (checked values) in the one settings
        tree, note it in ``changed_options`` (what the session changed: saved at exit), then let
        what depends on them follow, once per change of kind.  Everything else
        reads the tree by reference: the renderer its render options, the controller the walk
        options and the viewer options' mouse settings (`archwalk.app.walker`)."""
        sections = self._sections()
        follow: dict = {}
        for section, name, value in changes:
            setattr(sections[section], name, value)
            self.changed_options.add((section, name))
            if section == "render":
                follow["render"] = self.invalidate
            elif section == "sun":
                follow["sun"] = self._update_sun
            elif (section, name) == ("walk", "mode"):
                follow["mode"] = lambda v=value: self._set_mode(str(v))
            elif (section, name) == ("walk", "collision"):
                follow["collision"] = lambda v=value: self.set_collision(str(v))
            elif section == "walk" and name in ("door_opening", "door_words"):
                follow["caster"] = self._rebuild_caster
            elif section == "walk" and name in _COLLIDER_OPTIONS and "collision" not in follow:
                # colliders are built from these: build the current kind again
                follow["collision"] = lambda: self.set_collision(self.settings.walk.collision)
        for react in follow.values():
            react()

    def _set_mode(self, mode: str) -> None:
        try:
            self.controller.set_mode(mode)
        except ValueError as exc:
            self.settings.walk.mode = self.controller.mode
            raise InputError("event", str(exc)) from None

    def _update_sun(self) -> None:
        from archwalk.app.sun_control import apply_to_render

        self.sun_state = apply_to_render(self.sun, self.settings.render)
        self.invalidate()

    def reset_settings(self) -> None:
        """Every option back to its default (through `assign_options`); the window keeps its
        size and the visitor its place (mode and collision go back to their defaults)."""
        from archwalk import options_schema as schema

        changes = [(section, name, spec.default)
                   for section, options in self._sections().items()
                   for name, spec in schema.specs(type(options))
                   if (section, name) not in (("viewer", "width"), ("viewer", "height"))]
        self.assign_options(changes)

    # -- collision ----------------------------------------------------------------------------
    # The ID-buffer collider never waits for the GPU (answers 2 frames late); False: the
    # synchronous probe, a read-back stall per physics step (benchmarks compare the two).
    collision_probe_async = True

    def set_collision(self, kind: str) -> None:
        """Switch the collision method, keeping the visitor's exact state."""
        from archwalk.app.walker import with_collider
        from archwalk.probe.factory import make_collider

        self.collision_error = ""
        try:
            collider, resources = make_collider(kind, self.scene, self.caster,
                                                self.controller.options, self.surface.ctx,
                                                asynchronous=self.collision_probe_async)
        except ValueError as exc:
            self.collision_error = str(exc)
            self.settings.walk.collision = self.controller.options.collision
            return
        self._release_collision()
        self.controller = with_collider(self.controller, collider)
        self.controller.options.collision = kind
        self.settings.walk.collision = kind
        self._collision_resources = resources

    def _rebuild_caster(self) -> None:
        """Door opening switched on where the caster has no doors, or other door names: build
        the caster again in the background (`_poll_caster` swaps it in, the visitor keeping
        their place).  Switched off, a caster with doors closes them and needs nothing new."""
        from archwalk.app.loading import start_caster
        from archwalk.walk.door_caster import DoorCaster

        if self.caster is None:
            return         # walking is being prepared: that job reads the options as they are
        if self.settings.walk.door_opening == "off" and not isinstance(self.caster, DoorCaster):
            return
        self.caster_job = start_caster(self.scene, self.settings.walk)

    def _poll_caster(self) -> None:
        job = self.caster_job
        if job is None or not job.done:
            return
        self.caster_job = None
        if job.scene is not self.scene:
            return                                   # another model opened meanwhile
        if job.error:
            self.collision_error = job.error
            return
        self.caster = job.caster
        self.set_collision(self.settings.walk.collision)   # the same method, the new caster

    def _release_collision(self) -> None:
        for res in getattr(self, "_collision_resources", []):
            res.release()
        self._collision_resources = []

    # -- loading ------------------------------------------------------------------------------
    def open_model(self, path: str) -> None:
        """Start loading ``path`` in the background.  A newer request supersedes one still
        running (that one's result is dropped when it ends)."""
        from archwalk.app.loading import start_load

        self.load_error = ""
        self.load_job = start_load(os.path.expanduser(path), self.settings.load,
                                   dataclasses.replace(self.settings.walk))

    def _poll_load(self) -> None:
        job = self.load_job
        if job is None or not job.done:
            return
        self.load_job = None
        if job.error:
            self.load_error = job.error           # the current model stays
            print(f"archwalk: error: {job.error}", file=sys.stderr)
            return
        self._swap_model(job.result)

    def _swap_model(self, model) -> None:
        """Show ``model`` (a `LoadedModel`): GPU upload here, on the main thread."""
        from archwalk.app.walker import make_controller

        self.renderer.set_scene(model.scene, live=True)   # releases the previous scene's GL objects
        self.bounce.new_scene()                   # its bounce light is baked afresh
        self.renderer.set_irradiance(None)
        self._release_collision()
        self.scene, self.caster = model.scene, model.caster
        self.controller = make_controller(model.scene, self.settings, caster=model.caster,
                                          spawn=model.spawn)
        from archwalk.app.sun_control import adopt_site

        if adopt_site(self.sun, model.scene.site):
            self._update_sun()
        self.settings.walk.collision = "ray"
        self.current_path = model.path
        self.title_name = os.path.basename(model.path)
        self.tape_points = []
        path = os.path.abspath(model.path)
        self.recent_files = [path] + [p for p in self.recent_files if p != path]
        del self.recent_files[RECENT_MAX:]
        save_recent(self.recent_files)
        for warning in model.scene.warnings:
            print(f"archwalk: warning: {warning}", file=sys.stderr)
        self.invalidate()

    # -- picking ------------------------------------------------------------------------------
    def ray_through(self, x: float, y: float):
        """(origin, unit direction) in the scene frame of the view ray through window point
        (x, y) (screen coordinates, origin top-left)."""
        ww, wh = self.window.window_size()
        camera = self.controller.camera(self.settings.render.fov_y_deg)
        t = math.tan(math.radians(camera.fov_y_deg) / 2.0)
        nx = (2.0 * (x + 0.5) / max(ww, 1) - 1.0) * t * (ww / max(wh, 1))
        ny = (1.0 - 2.0 * (y + 0.5) / max(wh, 1)) * t
        fwd, right = np.asarray(camera.forward()), np.asarray(camera.right())
        up = np.cross(right, fwd)
        d = fwd + nx * right + ny * up
        return np.asarray(camera.position_m) - self.scene.origin_m, d / np.linalg.norm(d)

    def pick_at(self, x: float, y: float) -> bool:
        """A click in the view while a pick mode is on; True when it was used."""
        if self.pick_mode is None:
            return False
        origin, direction = self.ray_through(x, y)
        hit = self.caster.cast(origin, direction)
        if hit is None:
            self.pick_message = "nothing there (sky)"
            return True
        point = hit.point + self.scene.origin_m           # file frame
        if self.pick_mode == "teleport":
            max_slope = math.radians(self.controller.options.max_slope_deg)
            if hit.normal[1] < math.cos(max_slope) - 1e-9:
                self.pick_message = "that is not a floor: click a floor"
                return True
            eye = point + np.array([0.0, self.controller.options.eye_height_m + 0.01, 0.0])
            self.push("teleport:" + ",".join(repr(float(v)) for v in eye))
            self.pick_message = f"teleported onto {self.scene.objects[hit.object_index].name}"
            self.pick_mode = None
        else:
            if len(self.tape_points) >= 2:
                self.tape_points = []
            self.tape_points.append(point)
        return True

    def _update_inspect(self, size) -> None:
        """Name and material of the object under the crosshair (from the last ID target)."""
        if not self.inspect_wanted:
            return
        index = self.renderer.object_at(size[0] // 2, size[1] // 2)
        if index is None or not (0 <= index < len(self.scene.objects)):
            self.inspected = None
            return
        obj = self.scene.objects[index]
        mats = sorted({self.scene.materials[p.material].name for p in obj.primitives
                       if 0 <= p.material < len(self.scene.materials)})
        self.inspected = {"name": obj.name, "material": ", ".join(mats) or "(none)"}

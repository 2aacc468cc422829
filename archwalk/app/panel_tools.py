"""The panel's Walk, Stats and Inspect sections, and the H help overlay (see `archwalk.app.panel`).

Each section draws from the frame's `archwalk.app.panel_state.PanelState` and acts through
`archwalk.app.panel_state.PanelCommands`.  Clicks into the view for "teleport to a clicked floor
point" and the measuring tape are picked with the exact CPU ray caster by the viewer
(`Viewer.pick_at`); this module only switches the pick mode and shows the answers.
"""

from __future__ import annotations

import numpy as np

from archwalk import options_schema as schema
from archwalk.walk.options import WalkOptions

HELP_LINES = (
    ("W A S D / arrows", "walk (Shift: run)"),
    ("mouse (after a click)", "look around; Esc frees the mouse"),
    ("Space / C", "jump; up / down when flying"),
    ("Tab", "walk / fly"),
    ("N", "no-clip (through walls)"),
    ("Home", "back to the start"),
    ("E", "open / close the door in front"),
    ("F1", "panel"),
    ("H", "this help"),
    ("F11", "full screen"),
    ("F12", "screenshot (Pictures folder)"),
    ("Ctrl+Q", "quit"),
    ("gamepad", "left stick walks, right stick looks, A jumps, Y walk/fly"),
)
MODES = schema.choices_of(WalkOptions, "mode")
SECTIONS = ("file", "sun", "view", "bounce-light", "walk", "stats", "inspect")


def header(imgui, opening: frozenset, label: str, default_open: bool = False) -> bool:
    """A collapsing section header, opened now if its name (lower case, spaces as hyphens:
    `SECTIONS`) is in ``opening`` (`archwalk.app.panel.Panel.draw`: ``--panel-open`` on the
    first draw)."""
    if label.lower().replace(" ", "-") in opening:
        imgui.set_next_item_open(True, imgui.Cond_.always)
    flags = imgui.TreeNodeFlags_.default_open if default_open else 0
    return imgui.collapsing_header(label, flags)
COLLISIONS = schema.choices_of(WalkOptions, "collision")


def option_slider(imgui, cls, name: str, value, fmt: str = "%.3f"):
    """A slider for field ``name`` of options class ``cls`` over its declared range
    (`archwalk.options_schema.slider_range`), labelled by its declaration; returns (changed,
    value), the value clamped to the range in double precision (ImGui's float32 ends can lie
    a hair outside it, which a ``set:`` event would refuse)."""
    lo, hi = schema.slider_range(cls, name)
    label = schema.spec_of(cls, name).label
    if schema.spec_of(cls, name).kind is int:
        return imgui.slider_int(label, int(value), int(lo), int(hi))
    changed, new = imgui.slider_float(label, float(value), float(lo), float(hi), fmt)
    return changed, min(max(float(new), float(lo)), float(hi))


def memory_mb() -> float:
    """Resident memory of this process in MiB (/proc/self/statm; elsewhere the peak from
    getrusage)."""
    try:
        import os

        with open("/proc/self/statm", encoding="ascii") as f:
            pages = int(f.read().split()[1])
        return pages * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (OSError, ValueError, IndexError, AttributeError):
        import resource
        import sys

        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        return peak / 2**20 if sys.platform == "darwin" else peak / 1024.0


class Tools:
    """The Walk, Stats and Inspect sections, acting through ``commands`` (`PanelCommands`)."""

    def __init__(self, commands):
        self.commands = commands

    # -- Walk ---------------------------------------------------------------------------------
    def walk(self, imgui, state, opening: frozenset = frozenset()) -> None:
        do = self.commands
        if not header(imgui, opening, "Walk"):
            return
        w = state.walk
        mode = MODES.index(state.mode) if state.mode in MODES else 0
        changed, mode = imgui.combo(schema.spec_of(WalkOptions, "mode").label, mode, list(MODES))
        if changed:
            do.set_option("walk", "mode", MODES[mode])
        method = COLLISIONS.index(w.collision) if w.collision in COLLISIONS else 0
        changed, method = imgui.combo(schema.spec_of(WalkOptions, "collision").label, method,
                                      list(COLLISIONS))
        if changed:
            do.set_option("walk", "collision", COLLISIONS[method])
        doors = schema.choices_of(WalkOptions, "door_opening")
        index = doors.index(w.door_opening) if w.door_opening in doors else 0
        changed, index = imgui.combo(schema.spec_of(WalkOptions, "door_opening").label, index,
                                     list(doors))
        if changed:
            do.set_option("walk", "door_opening", doors[index])
        s = state.collider_stats
        imgui.text(f"disagreements ray/idbuffer: {s.get('disagreements', 0)}"
                   + (f" of {s['compared']}" if "compared" in s else ""))
        if state.collision_error:
            imgui.text_colored(imgui.ImVec4(1.0, 0.45, 0.4, 1.0), state.collision_error)
        changed, eye = option_slider(imgui, WalkOptions, "eye_height_m", w.eye_height_m, "%.2f m")
        if changed:
            do.set_option("walk", "eye_height_m", eye)
        if imgui.button("Teleport to start"):
            do.teleport_to_start()
        imgui.same_line()
        picking = state.pick_mode == "teleport"
        if imgui.button("Cancel click" if picking else "Teleport to a clicked floor"):
            do.set_pick_mode(None if picking else "teleport")
        if picking:
            imgui.text_disabled("click a floor in the view")
        self._doors(imgui, state.spawn)
        self._storeys(imgui, state.scene.storeys)
        if state.room_text:
            imgui.text(f"room: {state.room_text}")
        if state.pick_message:
            imgui.text_wrapped(state.pick_message)
        p = state.eye_m
        imgui.text(f"eye {p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f} m  yaw {state.yaw_deg:.0f}")

    def _doors(self, imgui, spawn) -> None:
        """Why the start is where it is, and a "start at" button per exterior door found
        (`archwalk.walk.spawn.Spawn`; none while walking is being prepared)."""
        if spawn is None:
            return
        imgui.text_wrapped(f"start: {spawn.reason}")
        for k, door in enumerate(spawn.entrances):
            if imgui.button(f"Start at door {k + 1}##door{k}"):
                self.commands.start_at(door.eye_m, door.yaw_deg)
            imgui.same_line()
            imgui.text(door.label())

    def _storeys(self, imgui, storeys) -> None:
        """A "go to" button per storey of an IFC model (`PanelCommands.go_to_storey`)."""
        for k, storey in enumerate(storeys):
            if imgui.button(f"Go to {storey.name} ({storey.elevation_m:.2f} m)##storey{k}"):
                self.commands.go_to_storey(k)

    # -- Stats --------------------------------------------------------------------------------
    def stats(self, imgui, state, opening: frozenset = frozenset()) -> None:
        from imgui_bundle import implot

        if not header(imgui, opening, "Stats"):
            return
        times = state.frame_times_ms
        rate = state.rate_text  # rendered frames per second, or "idle"
        imgui.text(f"{rate}  (frame {times[-1]:.1f} ms)" if len(times) else rate)
        if len(times) > 1 and implot.begin_plot("##frames", imgui.ImVec2(-1, 110)):
            implot.setup_axes("frames (last seconds)", "ms",
                              implot.AxisFlags_.no_tick_labels, implot.AxisFlags_.auto_fit)
            implot.plot_line("frame ms", times)
            implot.end_plot()
        changed, on = imgui.checkbox("Time each pass (slower)", state.profile)
        if changed:
            self.commands.set_profile(on)
        fs = state.frame_stats
        if fs is not None:
            imgui.text(f"draw calls {fs.draw_calls}, triangles {fs.triangles:,}")
            imgui.text(f"objects visible {fs.objects_visible}, culled {fs.objects_culled}")
            for name in fs.passes_run:
                ms = fs.pass_ms.get(name)
                imgui.text(f"  {name:<14} " + (f"{ms:6.2f} ms" if ms is not None else "ran"))
            for name, why in fs.passes_skipped.items():
                imgui.text_disabled(f"  {name:<14} skipped: {why}")
            imgui.text(f"rendered {state.frames_rendered} of {state.frames} frames")
        imgui.text(state.collision_text)
        if state.lod_text:
            imgui.text_wrapped(state.lod_text)
        scene = state.scene
        imgui.text(f"scene: {scene.objects} objects, {scene.triangles:,} triangles, "
                   f"{scene.materials} materials")
        size = scene.size_m
        if all(np.isfinite(size)):
            imgui.text(f"size {size[0]:.1f} x {size[1]:.1f} x {size[2]:.1f} m")
        imgui.text(f"memory {state.memory_mb:.0f} MiB")

    # -- Inspect ------------------------------------------------------------------------------
    def inspect(self, imgui, state, opening: frozenset = frozenset()) -> None:
        opened = header(imgui, opening, "Inspect")
        self.commands.set_inspect(opened)   # the object-ID target is written only while open
        if not opened:
            return
        found = state.inspected
        if found is None:
            imgui.text("crosshair: sky / nothing")
        else:
            imgui.text_wrapped(f"crosshair: {found['name']}")
            imgui.text_wrapped(f"material: {found['material']}")
        measuring = state.pick_mode == "tape"
        if imgui.button("Stop measuring" if measuring else "Measure (click two points)"):
            self.commands.set_pick_mode(None if measuring else "tape")
        pts = state.tape_points
        if measuring and len(pts) < 2:
            imgui.text_disabled(f"click point {len(pts) + 1} of 2 in the view")
        if len(pts) == 2:
            d = float(np.linalg.norm(np.subtract(pts[1], pts[0])))
            imgui.text(f"distance {d:.3f} m")


def draw_help(imgui, window_w: int, window_h: int) -> None:
    """The key list, centred in the window (H toggles it)."""
    imgui.set_next_window_pos(imgui.ImVec2(window_w * 0.5, window_h * 0.5),
                              imgui.Cond_.always, imgui.ImVec2(0.5, 0.5))
    imgui.set_next_window_bg_alpha(0.85)
    flags = (imgui.WindowFlags_.always_auto_resize | imgui.WindowFlags_.no_collapse
             | imgui.WindowFlags_.no_saved_settings)
    imgui.begin("Keys  (H closes)", None, flags)
    for keys, what in HELP_LINES:
        imgui.text(keys)
        imgui.same_line(190)
        imgui.text(what)
    imgui.end()

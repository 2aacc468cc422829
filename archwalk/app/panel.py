"""The ImGui panel (F1): File, Sun and View sections here; Walk, Stats, Inspect and the help
overlay in `archwalk.app.panel_tools`.

The panel reads a `archwalk.app.panel_state.PanelState` (a snapshot the viewer takes each
frame it is drawn) and changes things only through `archwalk.app.panel_state.PanelCommands`:
an option change is a recordable ``set:`` event the viewer applies at the start of the next
frame, re-rendering the scene only for options that change the picture.
"""

from __future__ import annotations

import os
import shutil
import sys

from archwalk import options_schema as schema
from archwalk.app import panel_tools
from archwalk.app.options import SunOptions, ViewerOptions
from archwalk.app.panel_tools import option_slider
from archwalk.render.options import RenderOptions
from archwalk.render.presets import PRESET_NAMES, preset_values
from archwalk.walk.options import WalkOptions

PANEL_WIDTH = 380
LABEL_WIDTH = 130   # pixels kept right of each field for its label
MODEL_FILTERS = ["Models (.glb .gltf .obj .ply .stl .dae .json)",
                 "*.glb *.gltf *.obj *.ply *.stl *.dae *.json", "All files", "*"]
def _label(cls, name: str) -> str:
    """The panel label of option ``name`` of ``cls`` (its declaration)."""
    return schema.spec_of(cls, name).label


def dialog_available() -> bool:
    """Whether portable-file-dialogs has a program to show a dialog with (on Linux it runs
    zenity, matedialog, qarma or kdialog; Windows and macOS always have one)."""
    if not sys.platform.startswith(("linux", "freebsd", "openbsd", "netbsd")):
        return True
    return any(shutil.which(n) for n in ("zenity", "matedialog", "qarma", "kdialog"))


class Panel:
    """Draws the panel once per frame while visible (`draw`); ``commands`` (`PanelCommands`)
    is how it acts."""

    def __init__(self, commands):
        self.commands = commands
        self.dialog = None          # a pending portable_file_dialogs.open_file
        self.dialog_error = ""
        self.path_text = ""
        self.model_path = ""        # the model shown when last drawn (the dialog starts there)
        self.tools = panel_tools.Tools(commands)
        self.draws = 0              # times drawn (1 during the first)

    # -- frame --------------------------------------------------------------------------------
    def draw(self, state, window_h: int, open_sections: frozenset = frozenset()) -> None:
        """Draw from ``state``; ``open_sections`` (lower-case section names) are opened the
        first time the panel is drawn (``--panel-open``, for screenshots and tests)."""
        from imgui_bundle import imgui

        self.draws += 1
        self.model_path = state.model_path
        opening = frozenset(open_sections) if self.draws == 1 else frozenset()
        self._poll_dialog()
        imgui.set_next_window_pos(imgui.ImVec2(8, 8), imgui.Cond_.first_use_ever)
        imgui.set_next_window_size(imgui.ImVec2(PANEL_WIDTH, max(200, window_h - 16)),
                                   imgui.Cond_.first_use_ever)
        expanded, _ = imgui.begin("archwalk  (F1 hides)")
        if expanded:
            imgui.push_item_width(-LABEL_WIDTH)
            self._file(imgui, state, opening)
            self._sun(imgui, state, opening)
            self._view(imgui, state, opening)
            self._bounce_light(imgui, state, opening)
            self.tools.walk(imgui, state, opening)
            self.tools.stats(imgui, state, opening)
            self.tools.inspect(imgui, state, opening)
            if imgui.button("Reset all settings"):
                self.commands.reset_settings()
            imgui.pop_item_width()
        imgui.end()

    # -- File ---------------------------------------------------------------------------------
    def _file(self, imgui, state, opening) -> None:
        do = self.commands
        if not panel_tools.header(imgui, opening, "File", default_open=True):
            return
        imgui.text_wrapped(f"Model: {os.path.basename(state.model_path) or '(none)'}")
        if imgui.button("Open..."):
            self.open_dialog()
        imgui.same_line()
        if imgui.button("Reload") and state.model_path:
            do.reload()
        imgui.set_next_item_width(-60)
        _, self.path_text = imgui.input_text("##path", self.path_text)
        imgui.same_line()
        if imgui.button("Load") and self.path_text.strip():
            do.open_model(self.path_text.strip())
        imgui.text_disabled("or drop a file onto the window")
        job = state.load_progress
        if job is not None:
            imgui.progress_bar(job.fraction, imgui.ImVec2(-1, 0),
                               f"{os.path.basename(job.path)}: {job.message}")
        for line in (self.dialog_error, state.load_error):
            if line:
                imgui.push_style_color(imgui.Col_.text, imgui.ImVec4(1.0, 0.45, 0.4, 1.0))
                imgui.text_wrapped(line)
                imgui.pop_style_color()
        if state.recent_files and imgui.tree_node("Recent files"):
            for path in state.recent_files:
                if imgui.selectable(os.path.basename(path) + f"##{path}", False)[0]:
                    do.open_model(path)
                if imgui.is_item_hovered():
                    imgui.set_tooltip(path)
            imgui.tree_pop()

    def open_dialog(self) -> None:
        """Show the system's file dialog (the answer is polled each frame), or say in the
        File section why there is none."""
        self.dialog_error = ""
        if self.dialog is not None:
            return
        if not dialog_available():
            self.dialog_error = ("no file dialog on this system (install zenity or kdialog): "
                                 "type a path above or drop a file onto the window")
            return
        try:
            from imgui_bundle import portable_file_dialogs as pfd

            start = os.path.dirname(self.model_path) if self.model_path else ""
            self.dialog = pfd.open_file("Open a model", start, MODEL_FILTERS)
        except Exception as exc:  # noqa: BLE001 - a dialog that cannot start is a panel line
            self.dialog = None
            self.dialog_error = f"cannot show the file dialog: {exc}"

    def _poll_dialog(self) -> None:
        if self.dialog is None or not self.dialog.ready(0):
            return
        chosen = self.dialog.result()
        self.dialog = None
        if chosen:
            self.commands.open_model(chosen[0])

    # -- Sun ----------------------------------------------------------------------------------
    def _sun(self, imgui, panel_state, opening) -> None:
        from archwalk.app import sun_control
        from archwalk.sun_places import PLACES

        sun, state = panel_state.sun, panel_state.sun_state
        if not panel_tools.header(imgui, opening, "Sun"):
            return

        def put(name, value):
            self.commands.set_option("sun", name, value)
            if name != "enabled" and not sun.enabled:
                self.commands.set_option("sun", "enabled", True)

        changed, on = imgui.checkbox(_label(SunOptions, "enabled"), sun.enabled)
        if changed:
            put("enabled", on)
        names = [p.name for p in PLACES]
        current = names.index(sun.place) if sun.place in names else -1
        changed, index = imgui.combo(_label(SunOptions, "place"), current, names)
        if changed and 0 <= index < len(PLACES):
            p = PLACES[index]
            for name, value in (("place", p.name), ("latitude_deg", p.latitude_deg),
                                ("longitude_deg", p.longitude_deg), ("time_zone", p.time_zone)):
                put(name, value)
        for name in ("latitude_deg", "longitude_deg"):
            spec = schema.spec_of(SunOptions, name)
            changed, deg = imgui.input_float(spec.label, getattr(sun, name), 0.1, 1.0, "%.4f")
            if changed and spec.problem(deg) is None:
                put(name, deg)
                put("place", "")
        changed, zone = imgui.input_text(_label(SunOptions, "time_zone"), sun.time_zone,
                                         imgui.InputTextFlags_.enter_returns_true)
        if changed:
            put("time_zone", zone.strip())
        changed, day = imgui.input_text(_label(SunOptions, "local_date"), sun.local_date,
                                        imgui.InputTextFlags_.enter_returns_true)
        if changed:
            put("local_date", day.strip())
        try:
            minutes = sun_control.minutes_of(sun.local_time)
        except Exception:  # noqa: BLE001 - a bad saved time shows as midnight until moved
            minutes = 0.0
        changed, minutes = imgui.slider_float(_label(SunOptions, "local_time"), minutes, 0.0,
                                              24 * 60 - 1, sun_control.clock_of(minutes))
        if changed:
            put("local_time", sun_control.clock_of(minutes))
        changed, north = option_slider(imgui, SunOptions, "north_deg", sun.north_deg, "%.1f")
        if changed:
            put("north_deg", north)
        label = "Stop" if sun.animate else "Animate day"
        if imgui.button(label):
            put("animate", not sun.animate)
        imgui.same_line()
        imgui.set_next_item_width(100)
        changed, speed = option_slider(imgui, SunOptions, "animate_hours_per_s",
                                       sun.animate_hours_per_s, "%.1f")
        if changed:
            put("animate_hours_per_s", speed)
        if state.error:
            imgui.text_colored(imgui.ImVec4(1.0, 0.45, 0.4, 1.0), state.error)
        else:
            imgui.text(f"azimuth {state.azimuth_deg:.2f} deg, elevation "
                       f"{state.elevation_deg:.2f} deg")
            imgui.text(f"sunrise {state.sunrise}, sunset {state.sunset} ({sun.time_zone})")
        r = panel_state.render
        imgui.text_disabled(f"renderer: azimuth {r.sun_azimuth_deg:.1f}, elevation "
                            f"{r.sun_elevation_deg:.1f} (model frame)")

    # -- View ---------------------------------------------------------------------------------
    def _view(self, imgui, state, opening) -> None:
        put = self.commands.set_option
        if not panel_tools.header(imgui, opening, "View"):
            return
        r, v, w = state.render, state.viewer, state.walk
        # the same presets as `archwalk render --preset`; none is selected once a setting differs
        names = list(PRESET_NAMES)
        matching = [n for n in names if all(getattr(r, k) == value
                                            for k, value in preset_values(n).items())]
        index = names.index(matching[0]) if matching else -1
        changed, index = imgui.combo("Quality", index, names)
        if changed and 0 <= index < len(names):
            for key, value in preset_values(names[index]).items():
                put("render", key, value)
        changed, fov = option_slider(imgui, RenderOptions, "fov_y_deg", r.fov_y_deg, "%.0f deg")
        if changed:
            put("render", "fov_y_deg", fov)
        changed, sens = option_slider(imgui, ViewerOptions, "mouse_sensitivity_deg_px",
                                      v.mouse_sensitivity_deg_px, "%.3f")
        if changed:
            put("viewer", "mouse_sensitivity_deg_px", sens)
        changed, inv = imgui.checkbox(_label(ViewerOptions, "invert_y"), v.invert_y)
        if changed:
            put("viewer", "invert_y", inv)
        changed, speed = option_slider(imgui, WalkOptions, "walk_speed_m_s", w.walk_speed_m_s,
                                       "%.1f m/s")
        if changed:
            put("walk", "walk_speed_m_s", speed)
        imgui.separator()
        imgui.text_disabled("effects")
        for name, spec in schema.specs(RenderOptions):
            if spec.panel:
                self._render_field(imgui, name, getattr(r, name), spec)

    # -- Bounce light -------------------------------------------------------------------------
    def _bounce_light(self, imgui, state, opening) -> None:
        """The mode and quality (`RenderOptions.gi`, ``gi_quality``), the bake's progress, why
        a model too big is not baked (with *Bake anyway*) and what the last bake cost
        (`archwalk.app.bounce_light`)."""
        if not panel_tools.header(imgui, opening, "Bounce light"):
            return
        r = state.render
        for name in ("gi", "gi_quality"):
            self._render_field(imgui, name, getattr(r, name), schema.spec_of(RenderOptions, name))
        b = state.bounce
        if b.state == "baking":
            imgui.progress_bar(b.fraction, imgui.ImVec2(-1, 0), f"baking: {b.message}")
        elif b.state == "queued":
            imgui.text_disabled("baking once the model is shown and walking is ready")
        elif b.state == "waiting":
            imgui.text_disabled("the sun moved: baking again once it holds still")
        elif b.state == "failed":
            imgui.text_colored(imgui.ImVec4(1.0, 0.45, 0.4, 1.0), b.error)
        elif b.state == "off":
            imgui.text_disabled("off: sky light from the hemisphere, no bounces")
        elif b.state == "skipped":
            imgui.text_wrapped(b.message)
            if imgui.button("Bake anyway"):
                self.commands.bake_anyway()
        st = b.stats
        if st and b.state not in ("off", "skipped"):
            rate = f", {st['mrays_per_s']:.2f} M rays/s" if st.get("mrays_per_s") else ""
            source = "read from the cache" if st.get("cached") else f"baked in {st['seconds']:.1f} s"
            imgui.text_wrapped(f"{source}: {st['probes']:,} probes ({st['active_probes']:,} "
                               f"active) {st['spacing_m']:.2f} m apart{rate}")

    def _render_field(self, imgui, name: str, value, spec) -> None:
        """One render option's widget, by its declaration: a drop-down for choices, a
        checkbox for a switch, a slider over the declared range for a number.  Its ImGui id is
        the option's name, so that a label equal to its section's ("Bounce light") is no
        conflict."""
        imgui.push_id(name)
        try:
            self._render_widget(imgui, name, value, spec)
        finally:
            imgui.pop_id()

    def _render_widget(self, imgui, name: str, value, spec) -> None:
        if spec.choices is not None:
            options = list(spec.choices)
            index = options.index(value) if value in options else -1
            changed, index = imgui.combo(spec.label, index, [str(o) for o in options])
            new = options[index] if 0 <= index < len(options) else value
        elif spec.kind is bool:
            changed, new = imgui.checkbox(spec.label, value)
        elif spec.kind in (int, float):
            changed, new = option_slider(imgui, RenderOptions, name, value, "%.3f")
        else:
            changed, new = imgui.input_text(spec.label, value,
                                            imgui.InputTextFlags_.enter_returns_true)
        if changed:
            self.commands.set_option("render", name, new)

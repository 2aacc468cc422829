"""The ImGui panel (F1): File, Sun and View sections here; Walk, Stats, Inspect and the help
overlay in `archwalk.app.panel_tools`.

The panel never changes anything directly: every widget that is touched sends a recordable
event (`archwalk.app.events`) through ``app.push``; the viewer applies it at the start of the
next frame and re-renders the scene only for options that change the picture.  ``app`` is the
`archwalk.app.viewer.Viewer` (see the attributes used below).
"""

from __future__ import annotations

import os
import shutil
import sys

from archwalk import options_schema as schema
from archwalk.app import panel_tools
from archwalk.app.events import set_event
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
    """Draws the panel for ``app`` once per frame while visible (`draw`)."""

    def __init__(self, app):
        self.app = app
        self.dialog = None          # a pending portable_file_dialogs.open_file
        self.dialog_error = ""
        self.path_text = ""
        self.tools = panel_tools.Tools(app)
        self.draws = 0              # times drawn (1 during the first)

    # -- frame --------------------------------------------------------------------------------
    def draw(self, window_h: int) -> None:
        from imgui_bundle import imgui

        self.draws += 1
        self._poll_dialog()
        imgui.set_next_window_pos(imgui.ImVec2(8, 8), imgui.Cond_.first_use_ever)
        imgui.set_next_window_size(imgui.ImVec2(PANEL_WIDTH, max(200, window_h - 16)),
                                   imgui.Cond_.first_use_ever)
        expanded, _ = imgui.begin("archwalk  (F1 hides)")
        if expanded:
            imgui.push_item_width(-LABEL_WIDTH)
            self._file(imgui)
            self._sun(imgui)
            self._view(imgui)
            self.tools.walk(imgui)
            self.tools.stats(imgui)
            self.tools.inspect(imgui)
            if imgui.button("Reset all settings"):
                self.app.push("reset_settings")
            imgui.pop_item_width()
        imgui.end()

    # -- File ---------------------------------------------------------------------------------
    def _file(self, imgui) -> None:
        app = self.app
        if not panel_tools.header(imgui, app, "File", default_open=True):
            return
        imgui.text_wrapped(f"Model: {os.path.basename(app.current_path) or '(none)'}")
        if imgui.button("Open..."):
            self._open_dialog()
        imgui.same_line()
        if imgui.button("Reload") and app.current_path:
            app.push("reload")
        imgui.set_next_item_width(-60)
        _, self.path_text = imgui.input_text("##path", self.path_text)
        imgui.same_line()
        if imgui.button("Load") and self.path_text.strip():
            app.push("open:" + self.path_text.strip())
        imgui.text_disabled("or drop a file onto the window")
        job = app.load_job
        if job is not None and not job.done:
            imgui.progress_bar(job.fraction, imgui.ImVec2(-1, 0),
                               f"{os.path.basename(job.path)}: {job.message}")
        for line in (self.dialog_error, app.load_error):
            if line:
                imgui.push_style_color(imgui.Col_.text, imgui.ImVec4(1.0, 0.45, 0.4, 1.0))
                imgui.text_wrapped(line)
                imgui.pop_style_color()
        if app.recent_files and imgui.tree_node("Recent files"):
            for path in list(app.recent_files):
                if imgui.selectable(os.path.basename(path) + f"##{path}", False)[0]:
                    app.push("open:" + path)
                if imgui.is_item_hovered():
                    imgui.set_tooltip(path)
            imgui.tree_pop()

    def _open_dialog(self) -> None:
        self.dialog_error = ""
        if self.dialog is not None:
            return
        if not dialog_available():
            self.dialog_error = ("no file dialog on this system (install zenity or kdialog): "
                                 "type a path above or drop a file onto the window")
            return
        try:
            from imgui_bundle import portable_file_dialogs as pfd

            start = os.path.dirname(self.app.current_path) if self.app.current_path else ""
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
            self.app.push("open:" + chosen[0])

    # -- Sun ----------------------------------------------------------------------------------
    def _sun(self, imgui) -> None:
        from archwalk.app import sun_control
        from archwalk.sun_places import PLACES

        app = self.app
        sun, state = app.sun, app.sun_state
        if not panel_tools.header(imgui, app, "Sun"):
            return

        def put(name, value):
            app.push(set_event("sun", name, value))
            if name != "enabled" and not sun.enabled:
                app.push(set_event("sun", "enabled", True))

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
        r = app.settings.render
        imgui.text_disabled(f"renderer: azimuth {r.sun_azimuth_deg:.1f}, elevation "
                            f"{r.sun_elevation_deg:.1f} (model frame)")

    # -- View ---------------------------------------------------------------------------------
    def _view(self, imgui) -> None:
        app = self.app
        if not panel_tools.header(imgui, app, "View"):
            return
        r, v, w = app.settings.render, app.settings.viewer, app.settings.walk
        # the same presets as `archwalk render --preset`; none is selected once a setting differs
        names = list(PRESET_NAMES)
        matching = [n for n in names if all(getattr(r, k) == value
                                            for k, value in preset_values(n).items())]
        index = names.index(matching[0]) if matching else -1
        changed, index = imgui.combo("Quality", index, names)
        if changed and 0 <= index < len(names):
            for key, value in preset_values(names[index]).items():
                app.push(set_event("render", key, value))
        changed, fov = option_slider(imgui, RenderOptions, "fov_y_deg", r.fov_y_deg, "%.0f deg")
        if changed:
            app.push(set_event("render", "fov_y_deg", fov))
        changed, sens = option_slider(imgui, ViewerOptions, "mouse_sensitivity_deg_px",
                                      v.mouse_sensitivity_deg_px, "%.3f")
        if changed:
            app.push(set_event("viewer", "mouse_sensitivity_deg_px", sens))
        changed, inv = imgui.checkbox(_label(ViewerOptions, "invert_y"), v.invert_y)
        if changed:
            app.push(set_event("viewer", "invert_y", inv))
        changed, speed = option_slider(imgui, WalkOptions, "walk_speed_m_s", w.walk_speed_m_s,
                                       "%.1f m/s")
        if changed:
            app.push(set_event("walk", "walk_speed_m_s", speed))
        imgui.separator()
        imgui.text_disabled("effects")
        for name, spec in schema.specs(RenderOptions):
            if spec.panel:
                self._render_field(imgui, name, getattr(r, name), spec)

    def _render_field(self, imgui, name: str, value, spec) -> None:
        """One render option's widget, by its declaration: a drop-down for choices, a
        checkbox for a switch, a slider over the declared range for a number."""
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
            self.app.push(set_event("render", name, new))

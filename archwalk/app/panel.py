"""The ImGui panel (F1): File, Sun and View sections here; Walk, Stats, Inspect and the help
overlay in `archwalk.app.panel_tools`.

The panel never changes anything directly: every widget that is touched sends a recordable
event (`archwalk.app.events`) through ``app.push``; the viewer applies it at the start of the
next frame and re-renders the scene only for options that change the picture.  ``app`` is the
`archwalk.app.viewer.Viewer` (see the attributes used below).
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import sys
import typing

from archwalk.app import panel_tools
from archwalk.app.events import set_event
from archwalk.render.presets import PRESET_NAMES, preset_values

PANEL_WIDTH = 380
LABEL_WIDTH = 130   # pixels kept right of each field for its label
MODEL_FILTERS = ["Models (.glb .gltf .obj .ply .stl .dae .json)",
                 "*.glb *.gltf *.obj *.ply *.stl *.dae *.json", "All files", "*"]
# Slider ranges of render options by name; other numbers get a plain drag field.
_RANGES = {
    "fov_y_deg": (20.0, 120.0), "exposure": (0.05, 8.0), "anisotropy": (1.0, 16.0),
    "ssao_samples": (4, 64), "ssao_radius_m": (0.05, 3.0), "ssao_bias_m": (0.0, 0.2),
    "ssao_intensity": (0.1, 4.0), "motion_blur_samples": (2, 64),
    "motion_blur_shutter": (0.0, 1.0), "motion_blur_max_px": (1.0, 128.0),
}
# Options with a few allowed values: a drop-down.
_CHOICES = {"shadow_map_size": (512, 1024, 2048, 4096)}
# Quality presets used when the renderer defines none (only options it has are set).
# Shown in the Sun section, or internal: not in View.
_VIEW_HIDDEN = {"sun_azimuth_deg", "sun_elevation_deg", "fov_y_deg", "reversed_z"}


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

        changed, on = imgui.checkbox("Sun from place and time", sun.enabled)
        if changed:
            put("enabled", on)
        names = [p.name for p in PLACES]
        current = names.index(sun.place) if sun.place in names else -1
        changed, index = imgui.combo("City", current, names)
        if changed and 0 <= index < len(PLACES):
            p = PLACES[index]
            for name, value in (("place", p.name), ("latitude_deg", p.latitude_deg),
                                ("longitude_deg", p.longitude_deg), ("time_zone", p.time_zone)):
                put(name, value)
        changed, lat = imgui.input_float("Latitude", sun.latitude_deg, 0.1, 1.0, "%.4f")
        if changed and -90.0 <= lat <= 90.0:
            put("latitude_deg", lat)
            put("place", "")
        changed, lon = imgui.input_float("Longitude", sun.longitude_deg, 0.1, 1.0, "%.4f")
        if changed and -180.0 <= lon <= 180.0:
            put("longitude_deg", lon)
            put("place", "")
        changed, zone = imgui.input_text("Time zone", sun.time_zone,
                                         imgui.InputTextFlags_.enter_returns_true)
        if changed:
            put("time_zone", zone.strip())
        changed, day = imgui.input_text("Date", sun.local_date,
                                        imgui.InputTextFlags_.enter_returns_true)
        if changed:
            put("local_date", day.strip())
        try:
            minutes = sun_control.minutes_of(sun.local_time)
        except Exception:  # noqa: BLE001 - a bad saved time shows as midnight until moved
            minutes = 0.0
        changed, minutes = imgui.slider_float("Time", minutes, 0.0, 24 * 60 - 1,
                                              sun_control.clock_of(minutes))
        if changed:
            put("local_time", sun_control.clock_of(minutes))
        changed, north = imgui.slider_float("North (deg)", sun.north_deg, -180.0, 180.0, "%.1f")
        if changed:
            put("north_deg", north)
        label = "Stop" if sun.animate else "Animate day"
        if imgui.button(label):
            put("animate", not sun.animate)
        imgui.same_line()
        imgui.set_next_item_width(100)
        changed, speed = imgui.slider_float("h/s", sun.animate_hours_per_s, 0.1, 6.0, "%.1f")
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
        changed, fov = imgui.slider_float("Field of view", r.fov_y_deg, 20.0, 120.0, "%.0f deg")
        if changed:
            app.push(set_event("render", "fov_y_deg", fov))
        changed, sens = imgui.slider_float("Mouse (deg/px)", v.mouse_sensitivity_deg_px,
                                           0.01, 1.0, "%.3f")
        if changed:
            app.push(set_event("viewer", "mouse_sensitivity_deg_px", sens))
        changed, inv = imgui.checkbox("Invert Y", v.invert_y)
        if changed:
            app.push(set_event("viewer", "invert_y", inv))
        changed, speed = imgui.slider_float("Walk speed", w.walk_speed_m_s, 0.2, 10.0, "%.1f m/s")
        if changed:
            app.push(set_event("walk", "walk_speed_m_s", speed))
        imgui.separator()
        imgui.text_disabled("effects")
        hints = typing.get_type_hints(type(r))
        for f in dataclasses.fields(r):
            if f.name in _VIEW_HIDDEN or f.name == "preset":
                continue
            self._render_field(imgui, f.name, getattr(r, f.name), hints[f.name])

    def _render_field(self, imgui, name: str, value, hint) -> None:
        label = name.replace("_", " ")
        push = self.app.push
        if name in _CHOICES:
            options = list(_CHOICES[name])
            index = options.index(value) if value in options else -1
            changed, index = imgui.combo(label, index, [str(o) for o in options])
            new = options[index] if 0 <= index < len(options) else value
        elif isinstance(value, bool):
            changed, new = imgui.checkbox(label, value)
        elif isinstance(value, int):
            lo, hi = _RANGES.get(name, (0, 64))
            changed, new = imgui.slider_int(label, value, int(lo), int(hi))
        elif isinstance(value, float):
            if name in _RANGES:
                lo, hi = _RANGES[name]
                changed, new = imgui.slider_float(label, value, float(lo), float(hi), "%.3f")
            else:
                changed, new = imgui.drag_float(label, value, 0.01, 0.0, 0.0, "%.3f")
        elif isinstance(value, str):
            changed, new = imgui.input_text(label, value, imgui.InputTextFlags_.enter_returns_true)
        else:
            return
        if changed:
            push(set_event("render", name, new))



"""Who gets the window's input: the walking controls (`InputCollector`), the panel (ImGui) or a
pick in the view (teleport target, measuring tape).

Rules:
* While the cursor is captured for mouse-look, mouse motion and buttons go to the collector
  only — ImGui is told the mouse is gone, so the panel can never grab it mid-look.  Esc frees
  the cursor, and so does opening the panel with F1 (the hidden cursor cannot aim at it).
* Otherwise a click over the panel is the panel's; a click elsewhere in the view picks a point
  when a pick mode is on, and else captures the mouse for looking (the collector's rule).
* While a panel text field has the keyboard focus, keys type into it and do not walk (F1 and
  Esc still work); key releases always reach the collector so no key stays held.
"""

from __future__ import annotations

import glfw

from archwalk.app.input_state import InputCollector

_ALWAYS_KEYS = {glfw.KEY_F1, glfw.KEY_ESCAPE}


class InputRouter:
    """Callbacks with the collector's interface (plus chars, scroll and drops).

    ui:       an `archwalk.app.imgui_gl.ImGuiLayer` or None.
    visible:  a function, True while the panel (or help) is shown.
    pick:     a function ``pick(x, y) -> bool`` (window coordinates) that takes a click in the
              view when a pick mode is on (True: consumed).
    drop:     a function taking the list of dropped paths."""

    def __init__(self, collector: InputCollector, ui=None, visible=lambda: False,
                 pick=lambda x, y: False, drop=lambda paths: None):
        self.collector = collector
        self.ui = ui
        self.visible = visible
        self.pick = pick
        self.drop = drop
        self.cursor = (0.0, 0.0)
        self.events = 0     # window events routed so far (the viewer: did anything happen?)

    def _ui_on(self) -> bool:
        return self.ui is not None and self.visible() and not self.collector.captured

    def on_key(self, key: int, action: int, mods: int) -> None:
        self.events += 1
        down = action != glfw.RELEASE
        # ImGui hears keys only while it is shown (a hidden panel must not pile up input),
        # and every release, so it never keeps a key held.
        if self.ui is not None and (self._ui_on() or not down):
            self.ui.on_key(key, down)
        typing = self._ui_on() and self.ui.wants_text
        if typing and key not in _ALWAYS_KEYS and action != glfw.RELEASE:
            return
        self.collector.on_key(key, action, mods)

    def on_char(self, codepoint: int) -> None:
        self.events += 1
        if self._ui_on():
            self.ui.on_char(codepoint)

    def on_mouse_button(self, button: int, action: int, mods: int) -> None:
        self.events += 1
        if self.collector.captured:
            self.collector.on_mouse_button(button, action, mods)
            return
        if self._ui_on() and (self.ui.wants_mouse or action == glfw.RELEASE):
            self.ui.on_mouse_button(button, action == glfw.PRESS)
            return
        if button == glfw.MOUSE_BUTTON_LEFT and action == glfw.PRESS and self.pick(*self.cursor):
            return
        was = self.collector.captured
        self.collector.on_mouse_button(button, action, mods)
        if self.collector.captured and not was and self.ui is not None:
            self.ui.mouse_gone()

    def on_cursor_pos(self, x: float, y: float) -> None:
        self.events += 1
        self.cursor = (float(x), float(y))
        if self.collector.captured:
            self.collector.on_cursor_pos(x, y)
        elif self._ui_on():
            self.ui.on_cursor_pos(x, y)

    def on_scroll(self, dx: float, dy: float) -> None:
        self.events += 1
        if self._ui_on():
            self.ui.on_scroll(dx, dy)

    def on_focus(self, focused: bool) -> None:
        self.events += 1
        self.collector.on_focus(focused)
        if not focused and self.ui is not None:
            self.ui.mouse_gone()

    def on_drop(self, paths) -> None:
        self.events += 1
        self.drop([str(p) for p in paths])

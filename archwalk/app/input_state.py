"""Keyboard and mouse state gathered from glfw callbacks and turned into one `FrameInput` per frame.

The collector holds no glfw window: the window forwards its callbacks here and gives a
``set_capture(bool)`` function that grabs or frees the cursor.  That keeps the key map and the
mouse-delta bookkeeping testable without a display.

Key map (physical keys, US layout names):
  W/S or Up/Down: forward/back;  A/D or Left/Right: strafe;  Shift: run;
  Space/C: up/down in fly mode (Space is also jump in walk mode);  Tab: walk/fly;  N: noclip;
  Home: back to the spawn point;  E: open or close the door in front;  F12: screenshot;  F1: panel;  H: help;  F11: full screen;
  left click: capture the mouse for looking;
  Esc: release the mouse (never quits);  Ctrl+Q / Cmd+Q or closing the window: quit.
"""

from __future__ import annotations

from typing import Callable

import glfw

from archwalk.walk.input import FrameInput

_FORWARD = {glfw.KEY_W: 1.0, glfw.KEY_UP: 1.0, glfw.KEY_S: -1.0, glfw.KEY_DOWN: -1.0}
_RIGHT = {glfw.KEY_D: 1.0, glfw.KEY_RIGHT: 1.0, glfw.KEY_A: -1.0, glfw.KEY_LEFT: -1.0}
_UP = {glfw.KEY_SPACE: 1.0, glfw.KEY_C: -1.0}
_RUN = {glfw.KEY_LEFT_SHIFT, glfw.KEY_RIGHT_SHIFT}
# One-shot commands, sent once per key press (auto-repeat ignored).
_EVENTS = {
    glfw.KEY_TAB: "toggle_fly",
    glfw.KEY_N: "toggle_noclip",
    glfw.KEY_HOME: "teleport_spawn",
    glfw.KEY_E: "use_door",
    glfw.KEY_F12: "screenshot",
    glfw.KEY_F1: "toggle_panel",
    glfw.KEY_H: "toggle_help",
    glfw.KEY_F11: "toggle_fullscreen",
}
_QUIT_MODS = glfw.MOD_CONTROL | glfw.MOD_SUPER  # Ctrl+Q on Linux/Windows, Cmd+Q on macOS


def _axis(held: set[int], table: dict[int, float]) -> float:
    return max(-1.0, min(1.0, sum(v for k, v in table.items() if k in held)))


class InputCollector:
    """Accumulates input between frames.

    ``set_capture(True/False)`` is called to grab/free the cursor (the window implements it)
    and may return the cursor position (x, y) right after the grab.  Mouse motion counts only
    while the cursor is captured, measured from that position (or, if none was returned, from
    the first position reported after the grab), so capturing never makes the view jump."""

    def __init__(self, set_capture: Callable[[bool], tuple[float, float] | None] | None = None):
        self._set_capture = set_capture or (lambda on: None)
        self.held: set[int] = set()
        self.captured = False
        self.quit_requested = False
        self._last_cursor: tuple[float, float] | None = None
        self._dx = 0.0
        self._dy = 0.0
        self._jump = False
        self._events: list[str] = []

    # -- glfw callbacks (window argument already stripped) -------------------------------------
    def on_key(self, key: int, action: int, mods: int) -> None:
        if action == glfw.RELEASE:
            self.held.discard(key)
            return
        if action == glfw.PRESS:
            self.held.add(key)
            if key == glfw.KEY_Q and mods & _QUIT_MODS:
                self.quit_requested = True
            elif key == glfw.KEY_ESCAPE:
                self.capture(False)
            elif key == glfw.KEY_SPACE:
                self._jump = True
            if key in _EVENTS:
                self._events.append(_EVENTS[key])

    def on_mouse_button(self, button: int, action: int, mods: int) -> None:
        if button == glfw.MOUSE_BUTTON_LEFT and action == glfw.PRESS and not self.captured:
            self.capture(True)

    def on_cursor_pos(self, x: float, y: float) -> None:
        """Cursor position in screen coordinates (what glfw reports; with the cursor disabled it
        is a virtual, unbounded position)."""
        if not self.captured:
            return
        if self._last_cursor is not None:
            self._dx += x - self._last_cursor[0]
            self._dy += y - self._last_cursor[1]
        self._last_cursor = (x, y)

    def on_focus(self, focused: bool) -> None:
        # Keys released while another window has focus never reach us: forget them, and give
        # the mouse back so the visitor can use the other window.
        if not focused:
            self.held.clear()
            self.capture(False)

    # -- commands -----------------------------------------------------------------------------
    def capture(self, on: bool) -> None:
        """Grab (True) or free (False) the cursor for mouse-look."""
        if on == self.captured:
            return
        self.captured = on
        # The reference for the next delta: the cursor position right after the grab if the
        # window reports it (glfw's virtual position continues from there), else the next
        # position reported.  Either way the view does not jump.
        position = self._set_capture(on)
        self._last_cursor = tuple(position) if (on and position is not None) else None

    def push_event(self, name: str) -> None:
        """Queue a command for the next frame (e.g. from a menu or the panel)."""
        self._events.append(name)

    def take_frame(self, frame_s: float) -> FrameInput:
        """The input for a frame of ``frame_s`` seconds; resets the per-frame accumulators."""
        frame = FrameInput(
            frame_s=float(frame_s),
            forward=_axis(self.held, _FORWARD),
            right=_axis(self.held, _RIGHT),
            up=_axis(self.held, _UP),
            run=bool(self.held & _RUN),
            jump=self._jump,
            look_dx_px=self._dx,
            look_dy_px=self._dy,
            events=self._events,
        )
        self._dx = self._dy = 0.0
        self._jump = False
        self._events = []
        return frame


def frame_has_input(frame: FrameInput) -> bool:
    """True when the frame asks for any movement, look or command (a still frame is False)."""
    return bool(frame.forward or frame.right or frame.up or frame.jump
                or frame.look_dx_px or frame.look_dy_px or frame.events)

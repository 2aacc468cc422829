"""Gamepads through glfw's gamepad API (SDL's controller database: Xbox layout names).

Left stick walks (up = forward), right stick looks; A jumps, Y toggles walk/fly, Start/Back go
back to the start.  Sticks have a radial dead zone (``DEAD_ZONE``, fraction of full tilt), and the
remaining range is rescaled so motion starts smoothly at its edge.
"""

from __future__ import annotations

import math

DEAD_ZONE = 0.15
LOOK_DEG_PER_S = 120.0     # full right-stick tilt turns this fast


def dead_zone(x: float, y: float, zone: float = DEAD_ZONE) -> tuple[float, float]:
    """Apply a radial dead zone to a stick at (x, y), each -1..1: inside ``zone`` -> (0, 0);
    outside, the length is mapped from [zone, 1] onto [0, 1], direction kept."""
    if not (math.isfinite(x) and math.isfinite(y)):
        return 0.0, 0.0
    r = math.hypot(x, y)
    if r <= zone:
        return 0.0, 0.0
    scale = min(1.0, (r - zone) / (1.0 - zone)) / r
    return x * scale, y * scale


class Gamepads:
    """Reads the first connected gamepad each frame and adds it to a `FrameInput`."""

    def __init__(self, glfw):
        self.glfw = glfw
        self._pressed: set[int] = set()

    def _state(self):
        glfw = self.glfw
        for jid in range(glfw.JOYSTICK_1, glfw.JOYSTICK_LAST + 1):
            if glfw.joystick_present(jid) and glfw.joystick_is_gamepad(jid):
                state = glfw.get_gamepad_state(jid)
                if state is not None:
                    return state
        return None

    def apply(self, frame, look_deg_per_px: float) -> None:
        """Add the pad's sticks and buttons to ``frame`` (axes add to the keyboard's, clamped;
        look is turned into the pixels the mouse would have moved)."""
        state = self._state()
        if state is None:
            return
        glfw = self.glfw
        axes, buttons = list(state.axes), list(state.buttons)
        lx, ly = dead_zone(axes[glfw.GAMEPAD_AXIS_LEFT_X], axes[glfw.GAMEPAD_AXIS_LEFT_Y])
        rx, ry = dead_zone(axes[glfw.GAMEPAD_AXIS_RIGHT_X], axes[glfw.GAMEPAD_AXIS_RIGHT_Y])
        frame.forward = max(-1.0, min(1.0, frame.forward - ly))
        frame.right = max(-1.0, min(1.0, frame.right + lx))
        px = LOOK_DEG_PER_S * frame.frame_s / max(look_deg_per_px, 1e-6)
        frame.look_dx_px += rx * px
        frame.look_dy_px += ry * px
        for button, action in ((glfw.GAMEPAD_BUTTON_A, "jump"),
                               (glfw.GAMEPAD_BUTTON_Y, "toggle_fly"),
                               (glfw.GAMEPAD_BUTTON_START, "teleport_spawn"),
                               (glfw.GAMEPAD_BUTTON_BACK, "teleport_spawn")):
            down = bool(buttons[button])
            if down and button not in self._pressed:
                if action == "jump":
                    frame.jump = True
                else:
                    frame.events.append(action)
            (self._pressed.add if down else self._pressed.discard)(button)

"""What the visitor asked for in one frame, independent of where it came from (keyboard and mouse,
a gamepad, a replayed recording).  The window fills one `FrameInput` per frame; the controller
consumes it; recordings are sequences of them, so a replay drives exactly the same code.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field


@dataclass
class FrameInput:
    """One frame of input.

    frame_s:      wall-clock duration of the frame being simulated, seconds (the controller
                  caps it and splits it into fixed physics steps).
    forward:      -1..1, W/Up minus S/Down (or the left stick).
    right:        -1..1, D/Right minus A/Left.
    up:           -1..1, Space minus C (fly mode only).
    run:          Shift held.
    jump:         Space pressed this frame (walk mode).
    look_dx_px:   mouse motion to the right since the last frame, pixels.
    look_dy_px:   mouse motion downwards since the last frame, pixels.
    events:       discrete commands this frame, e.g. "toggle_fly", "toggle_noclip",
                  "teleport_spawn", "screenshot", "toggle_panel".
    """

    frame_s: float = 1.0 / 60.0
    forward: float = 0.0
    right: float = 0.0
    up: float = 0.0
    run: bool = False
    jump: bool = False
    look_dx_px: float = 0.0
    look_dy_px: float = 0.0
    events: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> "FrameInput":
        known = {k: data[k] for k in cls.__dataclass_fields__ if k in data}
        return cls(**known)

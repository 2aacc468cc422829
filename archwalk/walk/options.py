"""Walking and collision options (shared by the CLI flags, the panel and the settings file)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class WalkOptions:
    """The visitor's body and how it moves.  Lengths in metres, speeds in m/s.

    eye_height_m:    eye above the feet.  Default 1.7.
    body_height_m:   capsule height, feet to top of head.  Default 1.8.
    body_radius_m:   capsule radius.  Default 0.25.
    walk_speed_m_s:  walking speed.  Default 1.4.
    run_factor:      speed multiplier while Shift is held.  Default 2.5.
    step_height_m:   highest step climbed without jumping.  Default 0.35.
    max_slope_deg:   steepest walkable floor.  Default 45.
    gravity_m_s2:    downward acceleration in walk mode, m/s^2.  Default 9.81.
    jump_speed_m_s:  upward speed of a jump.  Default 4.0.
    mode:            "walk" (gravity + collisions), "fly" (collisions), "noclip".  Default "walk".
    collision:       "ray" (exact CPU ray casts), "idbuffer" (GPU object-id buffer) or "both"
                     (compared every step).  Default "ray".
    physics_hz:      fixed physics step rate.  Default 120.
    max_frame_s:     longest frame time simulated; longer hitches are capped.  Default 0.25.
    idprobe_resolution: pixels per side of the object-ID collision probe (16 .. 128 are
                     sensible; see benchmarks/bench_idprobe.py).  Default 32.
    """

    eye_height_m: float = 1.7
    body_height_m: float = 1.8
    body_radius_m: float = 0.25
    walk_speed_m_s: float = 1.4
    run_factor: float = 2.5
    step_height_m: float = 0.35
    max_slope_deg: float = 45.0
    gravity_m_s2: float = 9.81
    jump_speed_m_s: float = 4.0
    mode: str = "walk"
    collision: str = "ray"
    physics_hz: float = 120.0
    max_frame_s: float = 0.25
    idprobe_resolution: int = 32

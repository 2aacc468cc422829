"""Walking and collision options (shared by the CLI flags, the panel and the settings file).

Each field is declared once with `archwalk.options_schema.option` (range, unit, help).
"""

from __future__ import annotations

from dataclasses import dataclass

from archwalk.options_schema import option
from archwalk.walk.doors import DEFAULT_DOOR_WORDS


@dataclass
class WalkOptions:
    """The visitor's body and how it moves.  Lengths in metres, speeds in m/s."""

    eye_height_m: float = option(1.7, lo=0.5, hi=2.5, unit="m", label="Eye height",
                                 help="eye above the feet.")
    body_height_m: float = option(1.8, lo=0.5, hi=3.0, unit="m", label="Body height",
                                  help="capsule height, feet to top of head.")
    body_radius_m: float = option(0.25, lo=0.05, hi=1.0, unit="m", label="Body radius",
                                  help="capsule radius.")
    walk_speed_m_s: float = option(1.4, lo=0.2, hi=10.0, unit="m/s", label="Walk speed",
                                   help="walking speed.")
    run_factor: float = option(2.5, lo=1.0, hi=10.0, label="Run factor",
                               help="speed multiplier while Shift is held.")
    step_height_m: float = option(0.35, lo=0.0, hi=1.0, unit="m", label="Step height",
                                  help="highest step climbed without jumping.")
    max_slope_deg: float = option(45.0, lo=0.0, hi=89.0, unit="deg", label="Steepest floor",
                                  help="steepest walkable floor.")
    gravity_m_s2: float = option(9.81, lo=0.0, hi=100.0, unit="m/s^2", label="Gravity",
                                 help="downward acceleration in walk mode, m/s^2.")
    jump_speed_m_s: float = option(4.0, lo=0.0, hi=20.0, unit="m/s", label="Jump speed",
                                   help="upward speed of a jump.")
    mode: str = option("walk", choices=("walk", "fly", "noclip"), label="Mode",
                       help='"walk" (gravity + collisions), "fly" (collisions), "noclip".')
    collision: str = option("ray", choices=("ray", "idbuffer", "both"), label="Collision",
                            help='"ray" (exact CPU ray casts), "idbuffer" (GPU object-id '
                                 'buffer) or "both" (compared every step).')
    physics_hz: float = option(120.0, lo=10.0, hi=1000.0, unit="Hz", label="Physics rate",
                               help="fixed physics step rate.")
    max_frame_s: float = option(0.25, lo=0.01, hi=2.0, unit="s", label="Longest frame",
                                help="longest frame time simulated; longer hitches are capped.")
    idprobe_resolution: int = option(
        32, lo=4, hi=512, unit="px", label="ID probe resolution",
        help="pixels per side of the object-ID collision probe (16 .. 128 are sensible; see "
             "benchmarks/bench_idprobe.py).")
    door_opening: str = option(
        "auto", choices=("auto", "key", "off"), label="Doors",
        help='"auto": door leaves swing open, away from the visitor, as they walk up to them '
             '(or press E) and close behind them; "key": only on E; "off": doors are walls.')
    door_words: str = option(
        DEFAULT_DOOR_WORDS, label="Door names",
        help="comma-separated words that name a door leaf's object or material (whole words, "
             "any case; IFC doors always count).")
    door_trigger_m: float = option(1.2, lo=0.3, hi=5.0, unit="m", label="Door trigger distance",
                                   help="a door opens when the visitor walks towards it from "
                                        "this close.")
    door_speed_deg_s: float = option(120.0, lo=10.0, hi=720.0, unit="deg/s", label="Door speed",
                                     help="how fast a door leaf swings.")

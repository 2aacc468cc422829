"""The sun and sky model's per-frame part: every colour that depends only on the sun's
elevation, computed once per frame on the CPU and handed to the shaders as uniforms
(`sky_uniforms`).  The per-pixel part (the gradient along a view ray, the sun's glow and disc,
the hemisphere blend by the surface normal) stays in ``shaders/inc_sky.glsl``.

They used to be evaluated for every pixel of the lighting and glass passes (on llvmpipe both
sides of the sky/surface branch run for every pixel); once per frame is the right place for
them, though on llvmpipe the lighting pass's time did not measurably change (its texture
fetches dominate, benchmarks/bench_frame.py).

The sky's colours follow the sun (s = sin of its elevation): blue by day, warm near the horizon
at sunset, dark blue at night with a minimum ambient, so that night is dim but never black.
All values are linear-RGB radiance in the renderer's own units (exposure 1 + ACES maps ~1.6 to
mid-grey-ish).  Mirrored independently in numpy by tests/imgcheck.py (the reference model).
"""

from __future__ import annotations

import numpy as np

SUN_WHITE = np.array([1.00, 0.96, 0.90])
SUN_WARM = np.array([1.00, 0.50, 0.22])
SUN_INTENSITY = 1.8

ZENITH_DAY = np.array([0.12, 0.28, 0.72])
HORIZON_DAY = np.array([0.62, 0.76, 0.95])
ZENITH_DUSK = np.array([0.10, 0.12, 0.30])
HORIZON_DUSK = np.array([0.95, 0.50, 0.28])
ZENITH_NIGHT = np.array([0.006, 0.009, 0.025])
HORIZON_NIGHT = np.array([0.015, 0.020, 0.040])
AMBIENT_FLOOR = np.array([0.020, 0.025, 0.040])
# Light sent back up by the ground (and floors): a neutral warm grey lit by sun and sky.  A
# blue bounce (a share of the sky colour) made every ceiling navy, which no room looks like.
GROUND_ALBEDO = np.array([0.30, 0.28, 0.24])
GROUND_BOUNCE = 0.5
# sky irradiance relative to the mean sky radiance (keeps the blue sky from washing out
# sunlit colours)
SKY_AMBIENT = 0.6


def _smoothstep(e0: float, e1: float, x: float) -> float:
    t = min(max((x - e0) / (e1 - e0), 0.0), 1.0)
    return t * t * (3.0 - 2.0 * t)


def _mix(a, b, t: float):
    return a * (1.0 - t) + b * t


def day_weight(s: float) -> float:
    return _smoothstep(0.0, 0.3, s)


def night_weight(s: float) -> float:
    return 1.0 - _smoothstep(-0.25, 0.0, s)


def sky_zenith(s: float) -> np.ndarray:
    return _mix(_mix(ZENITH_DUSK, ZENITH_DAY, day_weight(s)), ZENITH_NIGHT, night_weight(s))


def sky_horizon(s: float) -> np.ndarray:
    return _mix(_mix(HORIZON_DUSK, HORIZON_DAY, day_weight(s)), HORIZON_NIGHT, night_weight(s))


def sun_radiance(s: float) -> np.ndarray:
    """Radiance arriving from the sun (before the cosine term); 0 once the disc has set."""
    tint = _mix(SUN_WARM, SUN_WHITE, _smoothstep(0.0, 0.4, s))
    return tint * SUN_INTENSITY * _smoothstep(-0.02, 0.05, s)


def ambient_colours(s: float) -> tuple[np.ndarray, np.ndarray]:
    """(irradiance from the sky above, from the ground's bounce below) of the hemisphere
    ambient; a surface blends them by its normal's y (inc_sky.glsl)."""
    sky = SKY_AMBIENT * 0.5 * (sky_zenith(s) + sky_horizon(s))
    ground = GROUND_BOUNCE * GROUND_ALBEDO * (sky + sun_radiance(s) * max(s, 0.0))
    return sky, ground


def sky_uniforms(sun_dir) -> dict:
    """The uniforms inc_sky.glsl declares, for the unit direction towards the sun (world axes,
    +Y up)."""
    s = float(np.clip(sun_dir[1], -1.0, 1.0))
    sky, ground = ambient_colours(s)

    def vec(v):
        return tuple(float(c) for c in v)

    return {"u_sky_zenith": vec(sky_zenith(s)), "u_sky_horizon": vec(sky_horizon(s)),
            "u_sun_radiance": vec(sun_radiance(s)), "u_ambient_sky": vec(sky),
            "u_ambient_ground": vec(ground), "u_ambient_floor": vec(AMBIENT_FLOOR)}

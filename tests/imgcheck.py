"""Image comparison helpers for render tests.

`assert_close` compares two arrays with an explicit absolute tolerance; on failure it writes
``actual``, ``expected`` and an amplified ``diff`` PNG under ``tests/_failures/`` (git-ignored)
and puts their paths in the assertion message, so a failing image test can be looked at.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

FAILURE_DIR = Path(__file__).resolve().parent / "_failures"


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_") or "image"


def to_png_array(img: np.ndarray) -> np.ndarray:
    """Something PIL can write as 8-bit: uint8 kept, floats scaled by their finite range."""
    a = np.asarray(img)
    if a.dtype == np.uint8:
        return a
    a = a.astype(np.float64)
    finite = np.isfinite(a)
    if not finite.any():
        return np.zeros(a.shape, np.uint8)
    lo, hi = a[finite].min(), a[finite].max()
    scaled = (a - lo) / (hi - lo) if hi > lo else np.zeros_like(a)
    return np.where(finite, np.clip(scaled * 255.0, 0, 255), 0).astype(np.uint8)


def write_failure_images(name: str, actual: np.ndarray, expected: np.ndarray | None = None) -> list[Path]:
    """Write actual / expected / diff PNGs for ``name``; returns their paths."""
    from PIL import Image

    FAILURE_DIR.mkdir(parents=True, exist_ok=True)
    base = FAILURE_DIR / _slug(name)
    paths = [base.with_name(base.name + "_actual.png")]
    Image.fromarray(to_png_array(actual)).save(paths[0])
    if expected is not None:
        expected_arr = np.broadcast_to(np.asarray(expected), np.shape(actual))
        paths.append(base.with_name(base.name + "_expected.png"))
        Image.fromarray(to_png_array(expected_arr)).save(paths[1])
        diff = np.abs(np.asarray(actual, np.float64) - np.asarray(expected_arr, np.float64))
        diff = np.where(np.isfinite(diff), diff, 255.0)
        paths.append(base.with_name(base.name + "_diff.png"))
        Image.fromarray(np.clip(diff * 8.0, 0, 255).astype(np.uint8)).save(paths[2])
    return paths


def assert_close(actual, expected, tol: float, name: str, mask=None) -> None:
    """Assert |actual - expected| <= tol everywhere (or where ``mask`` is True).

    ``expected`` may be a full array or anything broadcastable (a colour, a scalar)."""
    actual = np.asarray(actual)
    expected_arr = np.broadcast_to(np.asarray(expected), actual.shape)
    diff = np.abs(actual.astype(np.float64) - expected_arr.astype(np.float64))
    both_inf = np.isinf(actual.astype(np.float64)) & (actual == expected_arr)
    diff = np.where(both_inf, 0.0, diff)
    diff = np.where(np.isnan(diff), np.inf, diff)
    bad = diff > tol
    if mask is not None:
        m = np.asarray(mask, dtype=bool)
        while m.ndim < bad.ndim:
            m = m[..., None]
        bad &= np.broadcast_to(m, bad.shape)
    if bad.any():
        paths = write_failure_images(name, actual, expected_arr)
        where = np.argwhere(bad)[0]
        raise AssertionError(
            f"{name}: {int(bad.sum())} values differ by more than {tol} (max {diff[bad].max():.4g}; "
            f"first at {tuple(int(i) for i in where)}: actual {actual[tuple(where)]!r}, expected "
            f"{expected_arr[tuple(where)]!r}); images: {', '.join(str(p) for p in paths)}")


def assert_true(condition: bool, message: str, name: str, image) -> None:
    """Assert a property of ``image``; on failure write it and name the file."""
    if not condition:
        paths = write_failure_images(name, image)
        raise AssertionError(f"{message}; image: {paths[0]}")


# -- small scenes built in code, shared by the render tests ----------------------------------
def quad(center, right, up, material: int, uv: bool = True, flip: bool = False):
    """A rectangle centred at ``center`` spanning +-``right`` and +-``up`` (scene frame, m),
    front face (counter-clockwise) towards right x up; uv (0,0) at its top-left corner."""
    from archwalk.scene import Primitive

    c, r, u = (np.asarray(v, np.float64) for v in (center, right, up))
    positions = np.array([c - r - u, c + r - u, c + r + u, c - r + u], np.float32)
    normal = np.cross(r, u)
    normal /= np.linalg.norm(normal)
    indices = np.array([[0, 1, 2], [0, 2, 3]], np.uint32)
    if flip:
        indices = indices[:, ::-1].copy()
        normal = -normal
    uvs = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32) if uv else None
    return Primitive(positions, np.tile(normal, (4, 1)).astype(np.float32), uvs, indices, material)


def scene_of(objects, materials, origin=(0.0, 0.0, 0.0)):
    """A Scene from [(name, [primitives])] and materials, scene frame offset by ``origin``."""
    from archwalk.scene import Scene, SceneObject

    return Scene([SceneObject(name, list(prims)) for name, prims in objects], list(materials),
                 origin_m=np.asarray(origin, np.float64))


# -- the renderer's lighting model, written again in numpy from its equations ----------------
# (inc_color.glsl, inc_sky.glsl).  Tests compare rendered pixels against these.
SUN_WHITE = np.array([1.00, 0.96, 0.90])
SUN_WARM = np.array([1.00, 0.50, 0.22])
SUN_INTENSITY = 1.8
ZENITH = {"day": np.array([0.12, 0.28, 0.72]), "dusk": np.array([0.10, 0.12, 0.30]),
          "night": np.array([0.006, 0.009, 0.025])}
HORIZON = {"day": np.array([0.62, 0.76, 0.95]), "dusk": np.array([0.95, 0.50, 0.28]),
           "night": np.array([0.015, 0.020, 0.040])}
AMBIENT_FLOOR = np.array([0.020, 0.025, 0.040])
GROUND_ALBEDO = np.array([0.30, 0.28, 0.24])
GROUND_BOUNCE = 0.5
SKY_AMBIENT = 0.6


def smoothstep(e0, e1, x):
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def srgb_encode(c):
    c = np.clip(np.asarray(c, np.float64), 0.0, 1.0)
    return np.where(c <= 0.0031308, c * 12.92, 1.055 * c ** (1 / 2.4) - 0.055)


def srgb_decode(c):
    c = np.asarray(c, np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def aces(x):
    x = np.asarray(x, np.float64) * 0.6
    return np.clip((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0)


def to_display(hdr, exposure=1.0):
    """Linear HDR -> the 8-bit sRGB value the tone-map pass writes (float, unrounded)."""
    return srgb_encode(aces(np.asarray(hdr) * exposure)) * 255.0


def sky_colours(s):
    day, night = smoothstep(0.0, 0.3, s), 1.0 - smoothstep(-0.25, 0.0, s)
    mixc = lambda table: (table["dusk"] * (1 - day) + table["day"] * day) * (1 - night) + table["night"] * night
    return mixc(ZENITH), mixc(HORIZON)


def sun_radiance(s):
    tint = SUN_WARM + (SUN_WHITE - SUN_WARM) * smoothstep(0.0, 0.4, s)
    return tint * SUN_INTENSITY * smoothstep(-0.02, 0.05, s)


def ambient(n, s):
    zen, hor = sky_colours(s)
    sky = SKY_AMBIENT * 0.5 * (zen + hor)
    k = 0.5 + 0.5 * np.clip(n[1], -1.0, 1.0)
    ground = GROUND_BOUNCE * GROUND_ALBEDO * (sky + sun_radiance(s) * max(s, 0.0))
    return np.maximum(ground * (1 - k) + sky * k, AMBIENT_FLOOR)


def shade(albedo_linear, n, sun_dir):
    n, l = np.asarray(n, np.float64), np.asarray(sun_dir, np.float64)
    s = l[1]
    return np.asarray(albedo_linear) * (sun_radiance(s) * max(float(n @ l), 0.0) + ambient(n, s))


def gbuffer_albedo(linear_rgb):
    """The G-buffer stores albedo as the 8-bit square root of the linear value: what the
    lighting pass decodes."""
    return (np.round(np.sqrt(np.clip(linear_rgb, 0.0, 1.0)) * 255.0) / 255.0) ** 2


def offscreen_context():
    """A fresh offscreen GL context for a test module (released by the caller)."""
    from archwalk.render.context import create_offscreen_context

    return create_offscreen_context()

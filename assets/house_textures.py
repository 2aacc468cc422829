"""Procedural, seamlessly tiling textures for the sample house (numpy + Pillow, fixed seeds).

Each function returns an RGB ``PIL.Image`` whose pixels depend only on its arguments, so the
generated GLB is byte-identical run after run.  Images are sRGB-encoded like any PNG texture.
Tiling comes from periodic construction: noise is blurred with wrap-around (``np.roll``) and
stripes use whole periods across the image.
"""

from __future__ import annotations

import numpy as np
from PIL import Image


def _periodic_noise(rng: np.random.Generator, size: int, blur_px: int) -> np.ndarray:
    """Tileable smooth noise in [0, 1]: white noise box-blurred with wrap-around."""
    field = rng.random((size, size))
    for axis in (0, 1):
        acc = np.zeros_like(field)
        for shift in range(-blur_px, blur_px + 1):
            acc += np.roll(field, shift, axis=axis)
        field = acc / (2 * blur_px + 1)
    lo, hi = field.min(), field.max()
    return (field - lo) / max(hi - lo, 1e-12)


def _to_image(rgb: np.ndarray) -> Image.Image:
    return Image.fromarray(np.clip(np.rint(rgb), 0, 255).astype(np.uint8), mode="RGB")


def grass(size: int = 256, seed: int = 1) -> Image.Image:
    """Lawn: mottled greens with short light/dark blade speckles."""
    rng = np.random.default_rng(seed)
    coarse = _periodic_noise(rng, size, 12)
    medium = _periodic_noise(rng, size, 3)
    speck = rng.random((size, size))
    shade = 0.55 * coarse + 0.30 * medium + 0.15 * speck
    dark = np.array([38.0, 82.0, 26.0])
    light = np.array([104.0, 158.0, 56.0])
    rgb = dark + shade[..., None] * (light - dark)
    blades = speck > 0.93  # a few bright blade tips
    rgb[blades] = rgb[blades] * 0.6 + np.array([170.0, 200.0, 90.0]) * 0.4
    return _to_image(rgb)


def wood(size: int = 256, planks: int = 4, seed: int = 2) -> Image.Image:
    """Floorboards: ``planks`` boards across the image (rows), grain along u, dark joints."""
    rng = np.random.default_rng(seed)
    v = np.arange(size)[:, None] / size
    u = np.arange(size)[None, :] / size
    board = np.floor(v * planks).astype(int)                       # which plank each row is in
    offsets = rng.random(planks)                                   # per-plank grain phase
    tones = 0.85 + 0.3 * rng.random(planks)                        # per-plank colour variation
    wobble = _periodic_noise(rng, size, 6)
    # Grain: stripes with a whole number of periods across the image so the tile repeats.
    phase = 2.0 * np.pi * (6.0 * (v * planks - board) + offsets[board] * 3.0) + 2.5 * wobble
    grain = 0.5 + 0.5 * np.sin(phase + 2.0 * np.pi * 2.0 * u)
    base = np.array([150.0, 100.0, 58.0])
    rgb = base[None, None, :] * (tones[board] * (0.82 + 0.18 * grain))[..., None]
    # Joints between boards and staggered butt joints along each board.
    in_board = v * planks - board
    joint = (in_board < 0.025) | (in_board > 0.975)
    butt_u = (offsets[board] + 0.5 * (board % 2)) % 1.0
    butt = np.abs(((u - butt_u + 0.5) % 1.0) - 0.5) < 0.004
    rgb[joint | butt] *= 0.45
    return _to_image(rgb)


def tiles(size: int = 128, count: int = 2, seed: int = 3) -> Image.Image:
    """Square ceramic tiles (``count`` x ``count`` per image) with light grout lines."""
    rng = np.random.default_rng(seed)
    v = np.arange(size)[:, None] / size * count
    u = np.arange(size)[None, :] / size * count
    fu, fv = u - np.floor(u), v - np.floor(v)
    grout = (fu < 0.04) | (fu > 0.96) | (fv < 0.04) | (fv > 0.96)
    which = (np.floor(v).astype(int) * count + np.floor(u).astype(int)) % (count * count)
    tone = 0.92 + 0.12 * rng.random(count * count)
    mottle = _periodic_noise(rng, size, 4)
    tile_rgb = np.array([196.0, 204.0, 210.0])
    rgb = tile_rgb[None, None, :] * (tone[which] * (0.94 + 0.08 * mottle))[..., None]
    rgb[grout] = np.array([232.0, 228.0, 218.0])
    return _to_image(rgb)

"""Baked bounce light for ``archwalk render``: the ``--gi`` / ``--gi-quality`` flags (declared in
`archwalk.render.options.RenderOptions`), the bake (through `archwalk.gi.cache`, unless
``--no-cache``), its ``--stats`` entry and the ``irradiance`` AOV.

The ``irradiance`` AOV is the linear irradiance, in E / pi units (what the lighting pass
multiplies by the albedo: `archwalk.gi.lights`), that lights each pixel's surface besides the
direct sun, before SSAO: with ``--gi`` the baked probes' value (`archwalk.gi.probes.sample`,
which inc_gi.glsl evaluates the same way on the GPU) at least the night floor, else the
hemisphere ambient of inc_sky.glsl.  It is evaluated in numpy at the surface points rebuilt from
the frame's depth and normal AOVs (the G-buffer's own values); sky pixels are 0.  Written as a
float32 TIFF of three pages, R, G and B (Pillow has no RGB float32 TIFF mode)."""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from archwalk import options_schema as schema
from archwalk.render.options import RenderOptions

GI_FLAGS = ("gi", "gi_quality")


def add_gi_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("bounce light")
    schema.add_flags(group, RenderOptions, GI_FLAGS)


def gi_options_from_args(args: argparse.Namespace, options):
    """``options`` with ``--gi`` / ``--gi-quality`` applied (`InputError` for a bad value)."""
    from archwalk.commands.common import options_from_args

    return options_from_args(args, options, GI_FLAGS)


def bake_for_render(scene, options, use_cache: bool):
    """(probe grid, stats dict) for ``scene`` under the sun of ``options``: bake_s (wall time
    of the bake or of the cache read), bvh_s, bounds_s (finding the building), bounds_m (the
    grid's box, scene frame), cached, probes, active_probes, rays (probe + shadow rays traced; 0
    from the cache) and mrays_per_s (None from the cache).  The grid covers the building
    (`archwalk.gi.extent.bake_bounds`); the site around it gets the hemisphere ambient."""
    from archwalk.gi.bake import bake
    from archwalk.gi.cache import bake_or_load
    from archwalk.gi.extent import bake_bounds
    from archwalk.gi.lights import SunSky
    from archwalk.gi.quality import settings_for
    from archwalk.gi.surfaces import LightScene
    from archwalk.render.frame import sun_direction

    started = time.perf_counter()
    light_scene = LightScene.from_scene(scene)
    light = SunSky.from_sun(sun_direction(options.sun_azimuth_deg, options.sun_elevation_deg))
    settings = settings_for(options.gi_quality)
    bvh_s = time.perf_counter() - started
    t0 = time.perf_counter()
    bounds = bake_bounds(light_scene)
    bounds_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    if use_cache:
        grid, result = bake_or_load(light_scene, light, settings, bounds)
    else:
        result = bake(light_scene, light, settings, bounds)
        grid = result.grid
    bake_s = time.perf_counter() - t0
    rays = result.rays if result is not None else 0
    stats = {"bake_s": round(bake_s, 3), "bvh_s": round(bvh_s, 3),
             "bounds_s": round(bounds_s, 3), "cached": result is None,
             "probes": grid.probe_count, "active_probes": int(np.count_nonzero(grid.active)),
             "spacing_m": float(grid.spacing_m), "quality": options.gi_quality, "rays": int(rays),
             # the renderer's visibility field (archwalk/gi/visfield.py): bricks and bytes
             "visibility_bricks": 0 if grid.vis_bricks is None else int(grid.vis_bricks.shape[0]),
             "visibility_mb": 0.0 if grid.vis_bricks is None else round(
                 (grid.vis_bricks.nbytes + grid.vis_cells.nbytes) / 1e6, 3),
             "bounds_m": [[round(float(v), 3) for v in corner] for corner in bounds],
             "mrays_per_s": round(rays / bake_s / 1e6, 3) if result is not None and bake_s > 0
             else None}
    return grid, stats


def surface_points(camera, depth: np.ndarray, origin_m) -> np.ndarray:
    """(H, W, 3) scene-frame points (metres) of the pixels of a depth AOV (view-axis metres,
    rows top-first, inf = sky -> the eye), through pixel centres as the lighting pass sees them."""
    h, w = depth.shape
    t = math.tan(math.radians(camera.fov_y_deg) / 2.0)
    xs = (2.0 * (np.arange(w) + 0.5) / w - 1.0) * t * w / h
    ys = (1.0 - 2.0 * (np.arange(h) + 0.5) / h) * t
    view = np.stack(np.broadcast_arrays(xs[None, :], ys[:, None], -np.ones((h, w))), axis=-1)
    view = view * np.where(np.isfinite(depth), depth, 0.0)[..., None]
    view_to_world = camera.rotation_matrix()[:3, :3].T
    eye_scene = np.asarray(camera.position_m, np.float64) - np.asarray(origin_m, np.float64)
    return view @ view_to_world.T + eye_scene


def pixel_irradiance(grid, camera, depth, normal, origin_m, sun_dir) -> np.ndarray:
    """(H, W, 3) float32 irradiance (E / pi) at each pixel's surface, as the module says."""
    from archwalk.render import sky

    s = float(np.clip(sun_dir[1], -1.0, 1.0))
    surface = np.isfinite(depth) & np.any(normal != 0.0, axis=-1)
    sel = np.flatnonzero(surface.ravel())
    n = normal.reshape(-1, 3)[sel].astype(np.float64)
    out = np.zeros((depth.size, 3), np.float32)
    if sel.size == 0:
        return out.reshape(depth.shape + (3,))
    if grid is not None:
        from archwalk.gi.probes import sample

        points = surface_points(camera, depth.astype(np.float64), origin_m).reshape(-1, 3)[sel]
        values = np.maximum(sample(grid, points, n), sky.AMBIENT_FLOOR)
    else:
        sky_e, ground_e = sky.ambient_colours(s)
        k = (0.5 + 0.5 * np.clip(n[:, 1], -1.0, 1.0))[:, None]
        values = np.maximum(ground_e * (1.0 - k) + sky_e * k, sky.AMBIENT_FLOOR)
    out[sel] = values
    return out.reshape(depth.shape + (3,))


def save_irradiance_tiff(rgb: np.ndarray, path: str) -> None:
    """Write (H, W, 3) float32 as a three-page float32 TIFF (pages R, G, B)."""
    from PIL import Image

    from archwalk.errors import InputError

    pages = [Image.fromarray(np.ascontiguousarray(rgb[..., c], np.float32), "F") for c in range(3)]
    try:
        pages[0].save(path, save_all=True, append_images=pages[1:])
    except (OSError, ValueError) as exc:
        raise InputError("-o", f"{path}: cannot write the image ({exc})") from None

"""`archwalk bench` section ``gi``: baked bounce light (`archwalk.gi`): bake time and the lighting
pass's cost against the error of the baked irradiance, for probe spacing, rays per probe and
bounce count.

Scene: the sample house under the renderer's default sun (`RenderOptions` azimuth and
elevation), baked over `archwalk.gi.extent.bake_bounds` (the box the viewer and ``render --gi``
bake).  Rows: the default bake (the default ``gi_quality``'s settings, `archwalk.gi.quality`)
and one step to either side in one parameter at a time: spacing x 4/3 and x 2/3, rays per probe
and bounces halved and doubled (``--quick``: rays halved and doubled only).  Per row:
the bake's wall time (one bake; ratio to the default's), probes, rays per second (probe rays
and shadow rays over the wall time); the mean and 95th percentile relative error (all three
channels) of `probes.sample` against the reference path tracer at the interior points of
assets/house.json's rooms (each room's floor, ceiling and four walls at their centres, 1 cm
off the surface, facing in; points the light does not reach are left out); the leak ratio on
two rooms sharing a 0.2 m wall, one lit through a window and one sealed (its exact irradiance
is 0): the sealed room's largest baked irradiance over the lit room's mean; and the lighting
pass at 1280x720 from inside the largest room with the row's grid (`Renderer.set_irradiance`)
against the same renderer setup without one (the hemisphere ambient), per-pass timing
(``profile=True``), frames alternating, the median of the pairs' ratios.  The grid's cost is
the lighting pass plus the ``gi_irradiance`` pass (the half-size probe lookup and its upsample,
`archwalk.render.passes.gi_irradiance`), which is cached while the view stands still: measured
with the view turning 0.2 deg every frame (``lighting_ratio``: what walking and looking around
cost) and standing still (``lighting_still_ratio``: a still view rendered again).
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import statistics

import numpy as np

from archwalk.bench.measure import row, spread

SECTION = "gi"
# (spacing_m, rays_per_probe, bounces) rows; None: `rows_around` the default bake
ROWS = None
ROWS_QUICK = None
REFERENCE_PATHS = 8000
REFERENCE_PATHS_QUICK = 2000
LIGHTING_SIZE = (1280, 720)
LIGHTING_PAIRS = 7
LIGHTING_PAIRS_QUICK = 4
WALL_M = 0.2
SURFACE_OFFSET_M = 0.01       # interior points sit this far off their surface
LEAK_SUN = (90.0, 30.0)       # azimuth, elevation (deg): from +x, through the lit room's window
REFERENCE = ("the path tracer archwalk.gi.pathtrace.irradiance (sky and every bounce of sun "
             "and sky, no direct sun at the point) at the rooms' interior points; leak: a "
             "sealed room, exact irradiance 0")


def default_settings():
    """The bake the viewer and ``render --gi`` use by default: the `BakeSettings` of the
    default ``gi_quality`` (`RenderOptions`)."""
    from archwalk.gi.quality import settings_for
    from archwalk.render.options import RenderOptions

    return settings_for(RenderOptions().gi_quality)


def rows_around(d, quick: bool) -> list[tuple[float, int, int]]:
    """(spacing_m, rays_per_probe, bounces) rows around the bake ``d``: ``d`` and one step to
    either side in one parameter at a time (spacing x 4/3 and x 2/3, rays and bounces halved
    and doubled); ``quick``: rays halved, ``d``, rays doubled."""
    s, r, b = d.spacing_m, d.rays_per_probe, d.bounces
    if quick:
        return [(s, r // 2, b), (s, r, b), (s, 2 * r, b)]
    return [(round(s * 4 / 3, 2), r, b), (s, r // 2, b), (s, r, max(1, b // 2)), (s, r, b),
            (s, 2 * r, b), (s, r, 2 * b), (round(s * 2 / 3, 2), r, b)]


def interior_points(scene, rooms) -> tuple[np.ndarray, np.ndarray]:
    """(points (6R, 3), inward unit normals (6R, 3)), scene frame, metres: the centres of each
    room's floor, ceiling and four walls (``rooms``: house.json's room boxes, file frame),
    ``SURFACE_OFFSET_M`` inside."""
    pts, nrm = [], []
    e = SURFACE_OFFSET_M
    for room in rooms:
        lo, hi = scene.to_scene_frame(room["min"]), scene.to_scene_frame(room["max"])
        c = 0.5 * (lo + hi)
        for axis in range(3):
            for side, sign in ((lo, 1.0), (hi, -1.0)):
                p = c.copy()
                p[axis] = side[axis] + sign * e
                n = np.zeros(3)
                n[axis] = sign
                pts.append(p)
                nrm.append(n)
    return np.array(pts, np.float64), np.array(nrm, np.float64)


def _box(lo, hi) -> np.ndarray:
    from archwalk.walk.shapes import box_triangles

    return box_triangles(lo, hi)


def room_slabs(x0: float, x1: float, window: bool, east_wall: bool = True) -> np.ndarray:
    """(K, 3, 3) solid ``WALL_M`` slabs (outward faces) around the room [x0, x1] x [0, 3] x
    [0, 4] m: floor, ceiling, the west, south and north walls, and the east wall (with a
    1.6 x 1.4 m window, sill at 0.8 m, when ``window``; none when not ``east_wall``)."""
    t = WALL_M
    parts = [_box((x0 - t, -t, -t), (x1 + t, 0, 4 + t)),
             _box((x0 - t, 3, -t), (x1 + t, 3 + t, 4 + t)),
             _box((x0 - t, 0, -t), (x0, 3, 4 + t)), _box((x0, 0, -t), (x1, 3, 0)),
             _box((x0, 0, 4), (x1, 3, 4 + t))]
    if window:
        parts += [_box((x1, 0, -t), (x1 + t, 0.8, 4 + t)),
                  _box((x1, 2.2, -t), (x1 + t, 3, 4 + t)),
                  _box((x1, 0.8, -t), (x1 + t, 2.2, 1.2)),
                  _box((x1, 0.8, 2.8), (x1 + t, 2.2, 4 + t))]
    elif east_wall:
        parts.append(_box((x1, 0, -t), (x1 + t, 3, 4 + t)))
    return np.concatenate(parts)


def room_surface_points(x0: float, x1: float) -> tuple[np.ndarray, np.ndarray]:
    """Points 1 mm off the six inner faces of the room [x0, x1] x [0, 3] x [0, 4] and their
    inward normals."""
    e, xm = 1e-3, 0.5 * (x0 + x1)
    pts = [[x0 + e, 1.5, 2.0], [x1 - e, 1.5, 2.0], [xm, e, 2.0], [x0 + 0.8, e, 1.0],
           [x1 - 0.3, e, 3.0], [xm, 3 - e, 2.0], [xm, 1.5, e], [xm, 1.5, 4 - e]]
    nrm = [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, 1, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1],
           [0, 0, -1]]
    return np.array(pts, float), np.array(nrm, float)


class LeakScene:
    """A room lit through an east window, x in [0, 4], and a sealed room, x in [-4.2, -0.2], that
    share the 0.2 m slab x in [-0.2, 0]; white (albedo 0.8)."""

    bounds = ((-4.2, 0.0, 0.0), (4.0, 3.0, 4.0))

    def __init__(self):
        from archwalk.gi.lights import SunSky
        from archwalk.gi.surfaces import LightScene
        from archwalk.render.frame import sun_direction

        tris = np.concatenate([room_slabs(0.0, 4.0, True),
                               room_slabs(-4.2, -0.2, False, east_wall=False)])
        self.light_scene = LightScene(tris, np.full((len(tris), 3), 0.8))
        self.light = SunSky.from_sun(sun_direction(*LEAK_SUN))
        self.lit = room_surface_points(0.0, 4.0)
        self.dark = room_surface_points(-4.2, -0.2)

    def leak_ratio(self, settings) -> float:
        """The sealed room's largest baked irradiance (any channel) over the lit room's mean."""
        from archwalk.gi.bake import bake
        from archwalk.gi.probes import sample

        grid = bake(self.light_scene, self.light, settings, bounds=self.bounds).grid
        lit = sample(grid, *self.lit)
        dark = sample(grid, *self.dark)
        return float(dark.max() / max(float(lit.mean()), 1e-12))


def interior_camera(scene, rooms):
    """A camera (file frame) at eye height in the largest room of ``rooms``, looking at its far
    corner, so every pixel of the frame is inside the baked grid."""
    from archwalk.camera import Camera

    room = max(rooms, key=lambda r: (r["max"][0] - r["min"][0]) * (r["max"][2] - r["min"][2]))
    lo, hi = np.asarray(room["min"], float), np.asarray(room["max"], float)
    eye = np.array([0.5 * (lo[0] + hi[0]), lo[1] + 1.6, 0.5 * (lo[2] + hi[2])])
    target = np.array([hi[0] - 0.2, lo[1] + 1.0, lo[2] + 0.2])
    return Camera.look_at(eye, target)


class LightingTimer:
    """The lighting pass with and without a baked grid: two renderers of the house with the
    default options, one given the grid."""

    def __init__(self, ctx, scene, camera, size):
        from archwalk.render.options import RenderOptions
        from archwalk.render.renderer import Renderer

        self.camera, self.size = camera, size
        self.with_grid = Renderer(ctx, RenderOptions())
        self.without = Renderer(ctx, RenderOptions())
        for r in (self.with_grid, self.without):
            r.set_scene(scene)

    def measure(self, grid, pairs: int) -> dict:
        """{"gi_ms", "ambient_ms", "ratio"} with the view turning every frame and
        {"still_gi_ms", "still_ambient_ms", "still_ratio"} with a still view: medians of the
        lighting (+ gi_irradiance) passes' time with ``grid`` and without, and the median of
        the alternating pairs' ratios."""
        self.with_grid.set_irradiance(grid)
        for r in (self.with_grid, self.without):     # compile the variant, draw the shadow map
            r.render(self.camera, self.size, profile=True)
        turned = copy.deepcopy(self.camera)
        turned.yaw_deg += 0.2
        out = {}
        for prefix, views in (("", (turned, self.camera)), ("still_", (self.camera,))):
            gi_ms, ambient_ms = [], []
            for k in range(pairs):
                view = views[k % len(views)]     # both renderers: another view than before
                order = ((self.with_grid, self.without) if k % 2 == 0
                         else (self.without, self.with_grid))
                for r in order:
                    ms = r.render(view, self.size, profile=True).pass_ms
                    cost = ms.get("lighting", math.nan) + ms.get("gi_irradiance", 0.0)
                    (gi_ms if r is self.with_grid else ambient_ms).append(cost)
            ratios = [a / b for a, b in zip(gi_ms, ambient_ms) if b > 0]
            out.update({f"{prefix}gi_ms": statistics.median(gi_ms),
                        f"{prefix}ambient_ms": statistics.median(ambient_ms),
                        f"{prefix}ratio": statistics.median(ratios) if ratios else math.nan})
        return out

    def release(self) -> None:
        self.with_grid.release()
        self.without.release()


def _label(spacing: float, rays: int, bounces: int) -> str:
    """"0.75 m / 256 rays / 8 bounces (medium, default)": the quality level it is, if any."""
    import dataclasses

    from archwalk.gi.quality import QUALITY_SETTINGS

    d = default_settings()
    s = dataclasses.replace(d, spacing_m=spacing, rays_per_probe=rays, bounces=bounces)
    tags = [q for q, v in QUALITY_SETTINGS.items() if v == s] + (["default"] if s == d else [])
    return f"{spacing:g} m / {rays} rays / {bounces} bounces" + (
        f" ({', '.join(tags)})" if tags else "")


def _reference(ls, light, pts, nrm, paths: int, log):
    from archwalk.gi import pathtrace

    ref = pathtrace.irradiance(ls, light, pts, nrm, paths=paths, seed=7)
    lit = ref.irradiance.min(axis=1) > 1e-3        # points the light reaches at all
    rel_stderr = ref.stderr[lit] / ref.irradiance[lit]
    log(f"  gi reference: {len(pts)} points ({int(lit.sum())} lit), {paths} paths, median "
        f"relative standard error {np.median(rel_stderr):.3f}")
    return ref, lit, rel_stderr


def run(ctx, house, rooms_json, quick: bool, log=print) -> tuple[list[dict], list[str]]:
    from archwalk.gi.bake import BakeSettings, bake
    from archwalk.gi.extent import bake_bounds
    from archwalk.gi.lights import SunSky
    from archwalk.gi.probes import sample
    from archwalk.gi.surfaces import LightScene
    from archwalk.render.frame import sun_direction
    from archwalk.render.options import RenderOptions

    options = RenderOptions()
    rooms = json.loads(rooms_json.read_text(encoding="utf-8"))["rooms"]
    ls = LightScene.from_scene(house)
    light = SunSky.from_sun(sun_direction(options.sun_azimuth_deg, options.sun_elevation_deg))
    bounds = bake_bounds(ls)
    pts, nrm = interior_points(house, rooms)
    paths = REFERENCE_PATHS_QUICK if quick else REFERENCE_PATHS
    ref, lit, rel_stderr = _reference(ls, light, pts, nrm, paths, log)   # once per run
    leak_scene = LeakScene()
    default = default_settings()
    settings_rows = (ROWS_QUICK if quick else ROWS) or rows_around(default, quick)
    bake(ls, light, BakeSettings(spacing_m=2.0, rays_per_probe=32, bounces=1), bounds)  # JIT
    timer = LightingTimer(ctx, house, interior_camera(house, rooms), LIGHTING_SIZE)
    measured = []
    try:
        for spacing, rays, bounces in settings_rows:
            s = dataclasses.replace(default, spacing_m=spacing, rays_per_probe=rays,
                                    bounces=bounces)
            result = bake(ls, light, s, bounds)
            got = sample(result.grid, pts, nrm)
            rel = (np.abs(got - ref.irradiance) / np.maximum(ref.irradiance, 1e-9))[lit]
            leak = leak_scene.leak_ratio(s)
            lighting = timer.measure(result.grid, LIGHTING_PAIRS_QUICK if quick else LIGHTING_PAIRS)
            measured.append((s, result, rel, leak, lighting))
            log(f"  gi {_label(spacing, rays, bounces)}: bake {result.seconds:.1f} s, mean rel. "
                f"error {rel.mean():.3f}, leak {leak:.4f}, lighting x{lighting['ratio']:.2f} "
                f"(still view x{lighting['still_ratio']:.2f})")
    finally:
        timer.release()
    base = next((r.seconds for s, r, *_ in measured if s == default), None)
    base_label = _label(default.spacing_m, default.rays_per_probe, default.bounces)
    rows = []
    for s, result, rel, leak, lighting in measured:
        rows.append(row(
            SECTION, "sample house", _label(s.spacing_m, s.rays_per_probe, s.bounces),
            spread([result.seconds]), "s",
            {"mean_rel": float(rel.mean()), "p95_rel": float(np.percentile(rel, 95)),
             "leak_ratio": leak}, REFERENCE, base_label if base else None, base,
            spacing_m=s.spacing_m, rays_per_probe=s.rays_per_probe, bounces=s.bounces,
            grid_spacing_m=float(result.grid.spacing_m), probes=int(result.grid.probe_count),
            inactive_probes=int(result.inactive), rays=int(result.rays),
            rays_per_s=result.rays / result.seconds, trace_s=result.timings.get("trace_s"),
            lighting_gi_ms=lighting["gi_ms"], lighting_ambient_ms=lighting["ambient_ms"],
            lighting_ratio=lighting["ratio"], lighting_still_gi_ms=lighting["still_gi_ms"],
            lighting_still_ratio=lighting["still_ratio"], reference_paths=paths,
            reference_rel_stderr_median=float(np.median(rel_stderr)),
            reference_rel_stderr_max=float(rel_stderr.max()), points=int(lit.sum())))
    lo, hi = np.round(bounds[0], 2).tolist(), np.round(bounds[1], 2).tolist()
    notes = [f"reference: {paths} paths per point at {len(pts)} interior points "
             f"({int(lit.sum())} reached by light); its relative standard error: median "
             f"{np.median(rel_stderr):.3f}, largest {rel_stderr.max():.3f}",
             f"bake bounds (bake_bounds, scene frame): {lo} .. {hi}; sun azimuth "
             f"{options.sun_azimuth_deg:g} deg, elevation {options.sun_elevation_deg:g} deg",
             "bake time: one bake per row (after a warm-up bake), the shared machine's noise "
             "included; rays/s = probe rays + shadow rays over the bake's wall time",
             f"leak ratio: two rooms sharing a {WALL_M} m wall, sun from azimuth {LEAK_SUN[0]:g} "
             f"deg at {LEAK_SUN[1]:g} deg through the lit room's window, baked over the two "
             "rooms' box with the row's settings",
             f"lighting pass: {LIGHTING_SIZE[0]}x{LIGHTING_SIZE[1]} inside the largest room, "
             "profile=True (ctx.finish() around each pass); ratio = median over alternating "
             "frame pairs of (with the grid: lighting + gi_irradiance) / (hemisphere ambient), "
             "the view turning 0.2 deg every frame; lighting_still_ratio: the same with a still "
             "view (gi_irradiance cached)"]
    return rows, notes

"""Filling a `ProbeGrid` (archwalk/gi/probes.py) with sky and bounced sun and sky light.

Each probe traces ``rays_per_probe`` rays once, in a spherical-Fibonacci set turned by a random
rotation per probe (fixed seed: a bake is reproducible); every hit gets its albedo and its
direct sun (a shadow ray).  Bounces then cost no more rays: bounce k gives each ray the radiance
``albedo * (direct sun + irradiance of bounce k - 1 sampled at the hit)`` (the environment on a
miss), projects it to cosine-convolved L2 SH, and so bounce k holds light that reflected up to k
times before reaching the shaded point (DDGI's "infinite bounce" by iteration, done to
convergence offline instead of across frames).  A hit outside the grid's box gets the
hemisphere ambient there (`probes.sample`'s rule), as the renderer shows it.  Each bounce of a
chunk is one compiled pass (`_bounce.bounce`: lookup at the hits, radiance and SH projection
fused); the hits' cage weights are computed once for all bounces, by `visibility.traced_cage`:
the moments' weights, with a shadow ray to the probe where the moments cannot tell whether it
sees the hit (without them light from outside reached sealed rooms, archwalk/gi/visibility.py).

Last, the renderer's visibility field (`visfield.build`: per grid cell near geometry, which
of its 8 probes each node a quarter spacing apart sees), which `probes.sample` and the shader
multiply their weights by.

Probes inside solids: a probe whose rays see the back of a triangle (its winding) 25 % of the
time or more is inside something; it is moved through the closest back face it sees (at most
0.45 spacings, DDGI's relocation), traced again, and switched off if still inside.  Rooms must
therefore be built of solids with outward faces or of double-sided surfaces, as exported models
are; inward-only hollow boxes read as "inside" from within.

Progressive: probes are traced in chunks of ``chunk_probes``; ``progress(fraction, message)`` is
called after each chunk and each bounce.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numba
import numpy as np

from . import visfield
from ._bounce import bounce
from ._sampling import direct_sun, random_rotations, sphere_fibonacci
from .probes import ProbeGrid, sh_basis, texel_directions
from .visibility import traced_cage

_INSIDE_FRACTION = 0.25
_MAX_RELOCATE = 0.45  # spacings


@dataclass(frozen=True)
class BakeSettings:
    """spacing_m: metres between probes (grown until at most ``max_probes`` fit the bounds).
    rays_per_probe: rays each probe traces.  bounces: diffuse reflections of light included
    (1 = sky + one bounce of sun and sky).  moment_resolution: octahedral map size M of the
    distance moments.  chunk_probes: probes traced per progress step.  normal_bias_spacings:
    a shaded point is pushed this many spacings along its normal before the lookup (DDGI's
    self-shadow bias).  seed: the ray rotations' seed."""

    spacing_m: float = 0.75
    rays_per_probe: int = 256
    bounces: int = 16
    moment_resolution: int = 8
    chunk_probes: int = 1024
    max_probes: int = 40000
    normal_bias_spacings: float = 0.25
    seed: int = 0

    def key(self) -> list:
        return [self.spacing_m, self.rays_per_probe, self.bounces, self.moment_resolution,
                self.max_probes, self.normal_bias_spacings, self.seed]


@dataclass
class BakeResult:
    """grid: the baked probes; rays: rays traced (probe rays + shadow rays); seconds: wall time
    of the bake; inactive: probes switched off (inside solids)."""

    grid: ProbeGrid
    rays: int
    seconds: float
    inactive: int = 0
    timings: dict = field(default_factory=dict)


def grid_layout(lo, hi, spacing_m: float, max_probes: int):
    """(origin (3,), spacing, counts (3,)) of a grid over [lo, hi] (scene frame, metres): one
    probe at the centre of each ``spacing``-sized cell (so probes sit half a spacing inside
    walls that bound the box, not on them), at least 2 per axis, centred on the box, the
    spacing grown until the grid has at most ``max_probes`` probes."""
    lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    spacing = float(spacing_m)
    while True:
        counts = np.maximum(np.ceil((hi - lo) / spacing - 1e-9).astype(np.int64), 2)
        if int(np.prod(counts)) <= max_probes:
            break
        spacing *= 1.05
    origin = 0.5 * (lo + hi) - 0.5 * (counts - 1) * spacing
    return origin, spacing, counts


class _Rays:
    """The probe rays of some probes: directions, capped distances, hits, what they reflect."""

    def __init__(self, ls, light, positions, rotations, base_dirs, cap_m):
        n, r = positions.shape[0], base_dirs.shape[0]
        self.dirs = np.einsum("pij,rj->pri", rotations, base_dirs).reshape(-1, 3)
        origins = np.repeat(positions, r, axis=0)
        dist, tri, normal = ls.caster.cast_batch(origins, np.ascontiguousarray(self.dirs))
        self.hit = tri >= 0
        self.distance = np.minimum(dist, cap_m).reshape(n, r)
        h = np.flatnonzero(self.hit)
        self.backface = np.zeros(n * r, bool)
        self.backface[h] = np.einsum("ij,ij->i", ls.face_normals[tri[h]], self.dirs[h]) > 0.0
        self.backface = self.backface.reshape(n, r)
        self.points = origins[h] + self.dirs[h] * dist[h, None]
        self.normals = np.ascontiguousarray(normal[h])
        self.albedo = ls.albedo[tri[h]]
        self.reflected_sun = self.albedo * direct_sun(ls.caster, self.points, self.normals, light)
        self.sky = light.environment(self.dirs[~self.hit])
        self.count = n * r + h.size
        self.caster = ls.caster
        self.visibility_rays = 0
        self._cage = self._slots = self._miss = None

    def cage(self, previous: ProbeGrid):
        """`visibility.traced_cage` of the hits in ``previous`` (`probes.cage` with shadow rays
        where the moments are unsure): the probes' geometry is the same for every bounce, so it
        is computed once."""
        if self._cage is None:
            index, weight, inside, self.visibility_rays = traced_cage(
                previous, self.caster, self.points, self.normals)
            self._cage = index, weight, inside
        return self._cage

    def hit_slot(self) -> np.ndarray:
        """(n * r,) int64: each ray's row in the per-hit arrays, -1 for a miss."""
        if self._slots is None:
            self._slots = np.where(self.hit, np.cumsum(self.hit) - 1, -1).astype(np.int64)
        return self._slots

    def miss_radiance(self) -> np.ndarray:
        """(n * r, 3) the environment's radiance along each ray that misses (0 for hits)."""
        if self._miss is None:
            self._miss = np.zeros((self.dirs.shape[0], 3))
            self._miss[~self.hit] = self.sky
        return self._miss


def _relocate(rays: _Rays, positions, spacing):
    """(new positions, moved mask) for probes that sit inside a solid."""
    inside = rays.backface.mean(axis=1) >= _INSIDE_FRACTION
    moved = positions.copy()
    r = rays.backface.shape[1]
    dirs = rays.dirs.reshape(-1, r, 3)
    for p in np.flatnonzero(inside):
        back = np.flatnonzero(rays.backface[p])
        k = back[np.argmin(rays.distance[p, back])]
        step = rays.distance[p, k] + 0.05 * spacing
        if step <= _MAX_RELOCATE * spacing:
            moved[p] = positions[p] + dirs[p, k] * step
    return moved, inside


@numba.njit(cache=True, parallel=True)
def _moments_kernel(distance, dirs, texels, power, cutoff, out):
    for p in numba.prange(distance.shape[0]):
        for t in range(texels.shape[0]):
            tx, ty, tz = texels[t, 0], texels[t, 1], texels[t, 2]
            s0 = s1 = s2 = 0.0
            for k in range(distance.shape[1]):
                c = tx * dirs[p, k, 0] + ty * dirs[p, k, 1] + tz * dirs[p, k, 2]
                if c <= cutoff:
                    continue
                w = c ** power
                x = distance[p, k]
                s0 += w
                s1 += w * x
                s2 += w * x * x
            s0 = max(s0, 1e-12)
            out[p, t, 0] = s1 / s0
            out[p, t, 1] = s2 / s0


def _moments(distance: np.ndarray, dirs: np.ndarray, texels: np.ndarray, power: float):
    """(n, T, 2) cosine-power weighted mean and mean-square of ray distances (n, r) per texel
    direction (T, 3), for ray directions (n, r, 3).  Rays whose weight is under 1e-6 of a
    head-on ray's are skipped (they change the means by less than that, and skipping them
    skips most of the powers)."""
    out = np.empty((distance.shape[0], texels.shape[0], 2))
    _moments_kernel(np.ascontiguousarray(distance, np.float64), np.ascontiguousarray(dirs,
                    np.float64), np.ascontiguousarray(texels, np.float64), float(power),
                    float(1e-6 ** (1.0 / power)), out)
    return out


def bake(light_scene, light, settings: BakeSettings = BakeSettings(), bounds=None,
         progress=None) -> BakeResult:
    """Bake bounce light for ``light_scene`` (`archwalk.gi.surfaces.LightScene`) under ``light``
    (`archwalk.gi.lights.SunSky`) on a grid over ``bounds`` ((lo, hi) scene frame, metres;
    default the scene's bounds; `archwalk.gi.extent.bake_bounds` gives the building's, outside
    which `probes.sample` is the hemisphere ambient).  ``timings``: trace_s (probe rays,
    relocation, shadow rays), visibility_s (the hits' cage lookups and their visibility rays,
    `visibility.traced_cage`), field_s (the renderer's visibility field, `visfield.build`:
    its cells and rays) and bounces_s (the rest: distance moments, the rays' SH basis and
    every bounce, `_bounce.bounce`)."""
    started = time.perf_counter()
    lo, hi = bounds if bounds is not None else light_scene.bounds()
    origin, spacing, counts = grid_layout(lo, hi, settings.spacing_m, settings.max_probes)
    ii, jj, kk = np.meshgrid(*(np.arange(c) for c in counts), indexing="ij")
    index = np.stack([ii.ravel(order="F"), jj.ravel(order="F"), kk.ravel(order="F")], axis=1)
    positions = origin + index * spacing  # probe i + nx * (j + ny * k)
    total = positions.shape[0]
    rng = np.random.default_rng(settings.seed)
    rotations = random_rotations(total, rng)
    base = sphere_fibonacci(settings.rays_per_probe)
    cap = 2.0 * np.sqrt(3.0) * spacing
    report = progress or (lambda fraction, message: None)
    steps = -(-total // settings.chunk_probes) + settings.bounces
    chunks, rays_traced = [], 0
    for c, start in enumerate(range(0, total, settings.chunk_probes)):
        sl = slice(start, min(start + settings.chunk_probes, total))
        rays = _Rays(light_scene, light, positions[sl], rotations[sl], base, cap)
        moved, inside = _relocate(rays, positions[sl], spacing)
        rays_traced += rays.count
        if inside.any():
            again = _Rays(light_scene, light, moved[inside], rotations[sl][inside], base, cap)
            rays_traced += again.count
            positions[sl] = np.where(inside[:, None], moved, positions[sl])
            rays = _merge(rays, again, inside)
        chunks.append(rays)
        report((c + 1) / steps, f"traced {sl.stop} of {total} probes")
    traced_s = time.perf_counter() - started
    active = np.concatenate([r.backface.mean(axis=1) < _INSIDE_FRACTION for r in chunks])
    m = settings.moment_resolution
    texels = texel_directions(m)
    power = max(4.0, settings.rays_per_probe / 8.0 - 1.0)
    moments = np.concatenate([_moments(r.distance, r.dirs.reshape(-1, settings.rays_per_probe, 3),
                                       texels, power) for r in chunks])
    basis = [sh_basis(r.dirs) for r in chunks]
    ambient = (np.asarray(light.sky_radiance, np.float64), np.asarray(light.ground_radiance,
                                                                        np.float64))
    grid = ProbeGrid(origin, spacing, counts, positions, active,
                     np.zeros((total, 9, 3), np.float32),
                     moments.reshape(total, m, m, 2).astype(np.float32),
                     settings.normal_bias_spacings * spacing, *ambient)
    visibility_s = 0.0
    if settings.bounces > 1:   # the hits' lookups, with their visibility rays, for bounce 2 on
        seen = time.perf_counter()
        for r in chunks:
            r.cage(grid)
            rays_traced += r.visibility_rays
        visibility_s = time.perf_counter() - seen
    previous = None
    for b in range(settings.bounces):
        sh = [bounce(r, previous, settings.rays_per_probe, y) for r, y in zip(chunks, basis)]
        grid = ProbeGrid(origin, spacing, counts, positions, active,
                         np.concatenate(sh).astype(np.float32), grid.moments, grid.normal_bias_m,
                         *ambient)
        previous = grid
        report((steps - settings.bounces + b + 1) / steps, f"bounce {b + 1} of {settings.bounces}")
    field_started = time.perf_counter()
    grid.vis_cells, grid.vis_bricks, field_rays = visfield.build(grid, light_scene.caster,
                                                                 light_scene.triangles)
    rays_traced += field_rays
    field_s = time.perf_counter() - field_started
    seconds = time.perf_counter() - started
    return BakeResult(grid, rays_traced, seconds, int(total - active.sum()),
                      {"trace_s": traced_s, "visibility_s": visibility_s, "field_s": field_s,
                       "bounces_s": seconds - traced_s - visibility_s - field_s})


def _merge(rays: _Rays, again: _Rays, moved: np.ndarray) -> _Rays:
    """``rays`` with the probes flagged in ``moved`` replaced by their retraced ``again``."""
    r = rays.distance.shape[1]
    n = moved.shape[0]
    owner_old = np.repeat(np.arange(n), r)
    keep_old = ~moved[owner_old]
    new_owner = np.flatnonzero(moved)
    merged = _Rays.__new__(_Rays)
    order = np.concatenate([np.flatnonzero(keep_old), n * r + np.arange(again.dirs.shape[0])])
    owners = np.concatenate([owner_old[keep_old], np.repeat(new_owner, r)])
    perm = order[np.argsort(owners, kind="stable")]
    cat = lambda a, b: np.concatenate([a, b])
    merged.dirs = cat(rays.dirs, again.dirs)[perm]
    hit_all = cat(rays.hit, again.hit)
    merged.hit = hit_all[perm]
    merged.distance = cat(rays.distance.ravel(), again.distance.ravel())[perm].reshape(n, r)
    merged.backface = cat(rays.backface.ravel(), again.backface.ravel())[perm].reshape(n, r)
    # Per-hit arrays follow the hits in the new ray order.
    hit_rank = np.cumsum(hit_all) - 1
    hit_sel = hit_rank[perm[hit_all[perm]]]
    for name in ("points", "normals", "albedo", "reflected_sun"):
        setattr(merged, name, cat(getattr(rays, name), getattr(again, name))[hit_sel])
    miss_rank = np.cumsum(~hit_all) - 1
    merged.sky = cat(rays.sky, again.sky)[miss_rank[perm[~hit_all[perm]]]]
    merged.count = 0
    merged.caster = rays.caster
    merged.visibility_rays = 0
    merged._cage = merged._slots = merged._miss = None
    return merged

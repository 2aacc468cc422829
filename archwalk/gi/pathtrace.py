"""Reference irradiance by path tracing on the scene's BVH: what the bake is measured against.

``irradiance(light_scene, light, points, normals)`` estimates, at each point, the irradiance
(E / pi units, see `archwalk.gi.lights`) arriving on the side its normal faces, excluding the
direct sun at the point itself unless ``include_direct_sun`` (so by default it is exactly the
quantity that replaces the lighting pass's ``ambient(n)``: sky plus every bounce of sun and sky).

Estimator: cosine-weighted directions (pdf cos / pi, so each path's weight is the radiance it
finds); Lambertian surfaces of the scene's albedo (`archwalk.gi.surfaces`); at every hit the
sun by next-event estimation (a shadow ray with ``occluded_batch``); the environment where a
path escapes (the sun is not in it, so it is never counted twice).  Paths end after
``max_bounces`` surface hits (default 64: a closed white room still holds a tenth of its light
after 16) or earlier by Russian roulette from the 3rd hit on (survival
probability = the path's largest colour throughput, clamped to [0.05, 0.95]; unbiased).
The standard error returned is the sample standard deviation of the per-path estimates over
sqrt(paths).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._sampling import SURFACE_OFFSET_M, cosine_directions, direct_sun

_BATCH_PATHS = 1 << 18  # paths traced together (memory stays ~100 MB)
_ROULETTE_FROM = 3


@dataclass
class Estimate:
    """irradiance, stderr: (P, 3) linear RGB, E / pi units; paths: paths per point."""

    irradiance: np.ndarray
    stderr: np.ndarray
    paths: int


def _trace_paths(ls, light, origins, normals, rng, max_bounces: int) -> np.ndarray:
    """(N, 3) single-path estimates of indirect irradiance for surfaces at origins/normals."""
    n = origins.shape[0]
    result = np.zeros((n, 3))
    alive = np.arange(n)
    pos = origins + normals * SURFACE_OFFSET_M
    nrm = normals
    throughput = np.ones((n, 3))
    for depth in range(max_bounces + 1):
        dirs = cosine_directions(nrm, rng)
        dist, tri, hit_n = ls.caster.cast_batch(np.ascontiguousarray(pos), dirs)
        missed = tri < 0
        if missed.any():
            result[alive[missed]] += throughput[missed] * light.environment(dirs[missed])
        hit = ~missed
        if depth == max_bounces or not hit.any():
            break
        alive, throughput = alive[hit], throughput[hit] * ls.albedo[tri[hit]]
        points = pos[hit] + dirs[hit] * dist[hit, None]
        nrm = hit_n[hit]
        result[alive] += throughput * direct_sun(ls.caster, points, nrm, light)
        if depth + 1 >= _ROULETTE_FROM:
            survive = np.clip(throughput.max(axis=1), 0.05, 0.95)
            keep = rng.random(alive.size) < survive
            alive, throughput = alive[keep], throughput[keep] / survive[keep, None]
            points, nrm = points[keep], nrm[keep]
        if alive.size == 0:
            break
        pos = points + nrm * SURFACE_OFFSET_M
    return result


def irradiance(light_scene, light, points, normals, paths: int = 1024, max_bounces: int = 64,
               include_direct_sun: bool = False, seed: int = 0) -> Estimate:
    """Reference irradiance at points (P, 3) with unit normals (P, 3), scene frame, metres.

    light_scene: `archwalk.gi.surfaces.LightScene`; light: `archwalk.gi.lights.SunSky`.
    paths: paths per point; max_bounces: surface hits after the first ray (0 = sky only)."""
    pts = np.asarray(points, np.float64).reshape(-1, 3)
    nrm = np.asarray(normals, np.float64).reshape(-1, 3)
    nrm = nrm / np.linalg.norm(nrm, axis=1, keepdims=True)
    rng = np.random.default_rng(seed)
    total = np.zeros((pts.shape[0], 3))
    total_sq = np.zeros((pts.shape[0], 3))
    per_batch = max(1, _BATCH_PATHS // max(1, pts.shape[0]))
    done = 0
    while done < paths:
        k = min(per_batch, paths - done)
        owner = np.repeat(np.arange(pts.shape[0]), k)
        est = _trace_paths(light_scene, light, pts[owner], nrm[owner], rng, max_bounces)
        est = est.reshape(pts.shape[0], k, 3)
        total += est.sum(axis=1)
        total_sq += (est * est).sum(axis=1)
        done += k
    mean = total / paths
    var = np.maximum(total_sq / paths - mean * mean, 0.0) * paths / max(paths - 1, 1)
    stderr = np.sqrt(var / paths)
    if include_direct_sun:
        mean = mean + direct_sun(light_scene.caster, pts, nrm, light)
    return Estimate(mean, stderr, paths)

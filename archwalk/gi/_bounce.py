"""One bounce of the bake for a chunk of probes, in one compiled pass (archwalk/gi/bake.py).

It is `probes.blend` at every ray's hit, the radiance each ray carries back, and its projection
onto the probe's cosine-convolved L2 SH, fused: per probe, per ray, with no (rays, 3) arrays in
between.  The lookup is `probes.blend`'s arithmetic term for term (same weights, same clamp at
0, same mix with the hemisphere ambient by the inside share), so a bake's answer does not depend
on which of the two computed it (tests/test_gi_extent.py checks the two against each other).
"""

from __future__ import annotations

import numba
import numpy as np

from .probes import SH_COSINE, irradiance_at


@numba.njit(cache=True, parallel=True)
def bounce_kernel(rays_per_probe, hit_slot, basis, miss_radiance, reflected_sun, albedo, normals,
                  cage_index, cage_weight, inside, sh, sky, ground, use_previous, cosine, out):
    """out (n, 9, 3): each probe's cosine-convolved SH of the radiance along its rays.

    Ray j = p * rays_per_probe + r of probe p: hit_slot[j] is its hit's row in the per-hit
    arrays (reflected_sun = albedo * direct sun, albedo, normals, the cage of the previous
    grid) or -1 for a miss, which carries miss_radiance[j].  A hit carries reflected_sun +
    albedo * (the previous grid's irradiance there) when use_previous, else reflected_sun.
    basis (n * rays_per_probe, 9): the SH of the ray directions.  Monte Carlo weight 4 pi / r."""
    scale = 4.0 * np.pi / rays_per_probe
    for p in numba.prange(out.shape[0]):
        acc = np.zeros((9, 3))
        e = np.zeros(3)
        for r in range(rays_per_probe):
            j = p * rays_per_probe + r
            h = hit_slot[j]
            if h < 0:
                l0, l1, l2 = miss_radiance[j, 0], miss_radiance[j, 1], miss_radiance[j, 2]
            else:
                l0, l1, l2 = reflected_sun[h, 0], reflected_sun[h, 1], reflected_sun[h, 2]
                if use_previous:
                    irradiance_at(h, normals, cage_index, cage_weight, inside, sh, sky, ground, e)
                    l0 += albedo[h, 0] * e[0]
                    l1 += albedo[h, 1] * e[1]
                    l2 += albedo[h, 2] * e[2]
            for k in range(9):
                y = basis[j, k]
                acc[k, 0] += y * l0
                acc[k, 1] += y * l1
                acc[k, 2] += y * l2
        for k in range(9):
            c = scale * cosine[k]
            out[p, k, 0] = acc[k, 0] * c
            out[p, k, 1] = acc[k, 1] * c
            out[p, k, 2] = acc[k, 2] * c


def bounce(rays, previous, rays_per_probe: int, basis: np.ndarray) -> np.ndarray:
    """(n, 9, 3) SH irradiance of one bounce for the probes of ``rays`` (a `bake._Rays`), given
    the previous bounce's `ProbeGrid` (None: the first bounce, sun and sky only)."""
    n = rays.distance.shape[0]
    out = np.empty((n, 9, 3))
    use_previous = previous is not None and rays.points.shape[0] > 0
    if use_previous:
        index, weight, inside = rays.cage(previous)
        sh = np.ascontiguousarray(previous.sh, np.float32)
        sky = np.asarray(previous.ambient_sky, np.float64).reshape(3)
        ground = np.asarray(previous.ambient_ground, np.float64).reshape(3)
    else:
        index, weight, inside = np.zeros((1, 8), np.int64), np.zeros((1, 8)), np.zeros(1)
        sh, sky, ground = np.zeros((1, 9, 3), np.float32), np.zeros(3), np.zeros(3)
    bounce_kernel(rays_per_probe, rays.hit_slot(), basis, rays.miss_radiance(),
                  np.ascontiguousarray(rays.reflected_sun, np.float64),
                  np.ascontiguousarray(rays.albedo, np.float64),
                  np.ascontiguousarray(rays.normals, np.float64), index, weight, inside, sh, sky,
                  ground, use_previous, SH_COSINE, out)
    return out

"""Baked bounce light as a grid of irradiance probes, and `sample`: the lookup the lighting pass
will do per pixel (written per point, in the shader's own terms, and compiled with numba).

Representation (DDGI: Majercik, Guertin, Nowrouzezahrai, McGuire, "Dynamic Diffuse Global
Illumination with Ray-Traced Irradiance Fields", JCGT 8(2), 2019), baked once instead of updated
per frame:

* a regular grid of probes over the building's bounds, ``spacing_m`` apart; a probe that lands
  inside a solid is moved out (up to 0.45 spacings) or switched off (``active``);
* each probe stores the irradiance (E / pi units, `archwalk.gi.lights`) arriving from every
  direction as L2 spherical harmonics, already convolved with the clamped cosine (Ramamoorthi &
  Hanrahan, "An Efficient Representation for Irradiance Environment Maps", SIGGRAPH 2001): 9
  RGB coefficients, so evaluating ``sum c_k Y_k(n)`` is the irradiance for normal n;
* and, per direction, the mean and mean square of the distance to the nearest surface in an
  ``M x M`` octahedral map (DDGI's visibility): a probe behind a wall as seen from the shaded
  point fails a Chebyshev test and gets no weight, which is what stops light leaking through
  thin walls.

`sample` blends the 8 probes of the grid cell around ``point + normal * normal_bias`` with
DDGI's weights: trilinear x ((dot(dir_to_probe, n) + 1) / 2)^2 + 0.2 x Chebyshev^3, weights
under 0.2 crushed; switched-off probes weigh 0.  Irradiance is clamped at 0 (SH can ring).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

SH_COUNT = 9
# Convolution with the clamped cosine, divided by pi (E / pi units): A_l / pi for l = 0, 1, 2.
SH_COSINE = np.array([1.0, 2.0 / 3.0, 2.0 / 3.0, 2.0 / 3.0, 0.25, 0.25, 0.25, 0.25, 0.25])


@dataclass
class ProbeGrid:
    """origin_m: (3,) scene-frame position of probe (0, 0, 0) before relocation; spacing_m:
    metres between probes; counts: (nx, ny, nz), probe (i, j, k) is index i + nx * (j + ny * k).
    positions: (P, 3) float64, relocated probe positions.  active: (P,) bool.  sh: (P, 9, 3)
    float32 cosine-convolved irradiance coefficients.  moments: (P, M, M, 2) float32 mean and
    mean-square distance (metres, m^2) over the octahedral map of directions from the probe.
    normal_bias_m: how far along the normal a shaded point is pushed before the lookup."""

    origin_m: np.ndarray
    spacing_m: float
    counts: np.ndarray
    positions: np.ndarray
    active: np.ndarray
    sh: np.ndarray
    moments: np.ndarray
    normal_bias_m: float

    @property
    def probe_count(self) -> int:
        return int(self.positions.shape[0])


def sh_basis(d: np.ndarray) -> np.ndarray:
    """(N, 9) real L2 spherical harmonics of unit directions (N, 3)."""
    x, y, z = d[:, 0], d[:, 1], d[:, 2]
    return np.stack([np.full_like(x, 0.282095), 0.488603 * y, 0.488603 * z, 0.488603 * x,
                     1.092548 * x * y, 1.092548 * y * z, 0.315392 * (3.0 * z * z - 1.0),
                     1.092548 * x * z, 0.546274 * (x * x - y * y)], axis=1)


def octahedral_encode(d: np.ndarray) -> np.ndarray:
    """(N, 2) in [-1, 1]^2 for unit directions (N, 3) (z folds the lower half outwards)."""
    p = d[:, :2] / np.abs(d).sum(axis=1, keepdims=True)
    fold = (1.0 - np.abs(p[:, ::-1])) * np.where(p >= 0.0, 1.0, -1.0)
    return np.where(d[:, 2:3] < 0.0, fold, p)


def octahedral_decode(p: np.ndarray) -> np.ndarray:
    """Unit directions (N, 3) of octahedral coordinates (N, 2) in [-1, 1]^2."""
    z = 1.0 - np.abs(p[:, 0]) - np.abs(p[:, 1])
    xy = np.where((z < 0.0)[:, None], (1.0 - np.abs(p[:, ::-1])) * np.where(p >= 0.0, 1.0, -1.0), p)
    d = np.concatenate([xy, z[:, None]], axis=1)
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def texel_directions(resolution: int) -> np.ndarray:
    """(M * M, 3) directions of the octahedral map's texel centres, row (v) major."""
    c = (np.arange(resolution) + 0.5) / resolution * 2.0 - 1.0
    v, u = np.meshgrid(c, c, indexing="ij")
    return octahedral_decode(np.stack([u.ravel(), v.ravel()], axis=1))


@numba.njit(cache=True, inline="always")
def _sh_irradiance(sh, p, nx, ny, nz, channel):
    c = sh[p, :, channel]
    return (c[0] * 0.282095 + 0.488603 * (c[1] * ny + c[2] * nz + c[3] * nx)
            + 1.092548 * (c[4] * nx * ny + c[5] * ny * nz + c[7] * nx * nz)
            + c[6] * 0.315392 * (3.0 * nz * nz - 1.0) + c[8] * 0.546274 * (nx * nx - ny * ny))


@numba.njit(cache=True, inline="always")
def _moments_at(moments, p, dx, dy, dz):
    """Bilinear mean and mean-square distance of probe p towards unit (dx, dy, dz)."""
    m = moments.shape[1]
    s = abs(dx) + abs(dy) + abs(dz)
    u, v = dx / s, dy / s
    if dz < 0.0:
        u, v = (1.0 - abs(v)) * (1.0 if u >= 0.0 else -1.0), (1.0 - abs(u)) * (1.0 if v >= 0.0 else -1.0)
    fu = min(max((u + 1.0) * 0.5 * m - 0.5, 0.0), m - 1.0)
    fv = min(max((v + 1.0) * 0.5 * m - 0.5, 0.0), m - 1.0)
    iu, iv = min(int(fu), m - 2), min(int(fv), m - 2)
    au, av = fu - iu, fv - iv
    mean = ((moments[p, iv, iu, 0] * (1 - au) + moments[p, iv, iu + 1, 0] * au) * (1 - av)
            + (moments[p, iv + 1, iu, 0] * (1 - au) + moments[p, iv + 1, iu + 1, 0] * au) * av)
    mean2 = ((moments[p, iv, iu, 1] * (1 - au) + moments[p, iv, iu + 1, 1] * au) * (1 - av)
             + (moments[p, iv + 1, iu, 1] * (1 - au) + moments[p, iv + 1, iu + 1, 1] * au) * av)
    return mean, mean2


@numba.njit(cache=True, parallel=True)
def _cage_kernel(points, normals, origin, spacing, counts, positions, active, moments, bias,
                 out_index, out_weight):
    """For each point: its 8 cage probes and their normalised weights (0 where switched off;
    all 0 when no probe is usable).  The weights depend on the grid's geometry only, not on its
    irradiance, so a bake computes them once for all its bounces."""
    for i in numba.prange(points.shape[0]):
        nx, ny, nz = normals[i, 0], normals[i, 1], normals[i, 2]
        px, py, pz = points[i, 0] + nx * bias, points[i, 1] + ny * bias, points[i, 2] + nz * bias
        g = ((px - origin[0]) / spacing, (py - origin[1]) / spacing, (pz - origin[2]) / spacing)
        base = np.empty(3, np.int64)
        alpha = np.empty(3)
        for a in range(3):
            b = min(max(int(np.floor(g[a])), 0), max(counts[a] - 2, 0))
            base[a] = b
            alpha[a] = min(max(g[a] - b, 0.0), 1.0)
        wsum = 0.0
        for corner in range(8):
            idx = np.empty(3, np.int64)
            tri = 1.0
            for a in range(3):
                off = (corner >> a) & 1
                idx[a] = min(base[a] + off, counts[a] - 1)
                tri *= alpha[a] if off else 1.0 - alpha[a]
            p = idx[0] + counts[0] * (idx[1] + counts[1] * idx[2])
            out_index[i, corner] = p
            out_weight[i, corner] = 0.0
            if not active[p]:
                continue
            dx, dy, dz = positions[p, 0] - px, positions[p, 1] - py, positions[p, 2] - pz
            dist = np.sqrt(dx * dx + dy * dy + dz * dz)
            if dist > 1e-9:
                dx, dy, dz = dx / dist, dy / dist, dz / dist
            facing = (dx * nx + dy * ny + dz * nz + 1.0) * 0.5
            w = facing * facing + 0.2
            mean, mean2 = _moments_at(moments, p, -dx, -dy, -dz)
            if dist > mean:
                var = abs(mean2 - mean * mean)
                cheb = var / (var + (dist - mean) * (dist - mean))
                w *= max(cheb * cheb * cheb, 0.0)
            w = max(w, 1e-6)
            if w < 0.2:
                w *= w * w / 0.04  # crush tiny weights: they are light through walls
            w *= tri
            out_weight[i, corner] = w
            wsum += w
        for corner in range(8):
            out_weight[i, corner] = out_weight[i, corner] / wsum if wsum > 0.0 else 0.0


@numba.njit(cache=True, parallel=True)
def _blend_kernel(index, weight, sh, normals, out):
    """Irradiance at each point: its cage probes' SH for its normal (clamped at 0), blended."""
    for i in numba.prange(index.shape[0]):
        nx, ny, nz = normals[i, 0], normals[i, 1], normals[i, 2]
        acc0 = acc1 = acc2 = 0.0
        for corner in range(8):
            w = weight[i, corner]
            if w == 0.0:
                continue
            p = index[i, corner]
            acc0 += w * max(_sh_irradiance(sh, p, nx, ny, nz, 0), 0.0)
            acc1 += w * max(_sh_irradiance(sh, p, nx, ny, nz, 1), 0.0)
            acc2 += w * max(_sh_irradiance(sh, p, nx, ny, nz, 2), 0.0)
        out[i, 0], out[i, 1], out[i, 2] = acc0, acc1, acc2


def _unit_rows(points, normals):
    pts = np.ascontiguousarray(np.asarray(points, np.float64).reshape(-1, 3))
    nrm = np.asarray(normals, np.float64).reshape(-1, 3)
    return pts, np.ascontiguousarray(nrm / np.linalg.norm(nrm, axis=1, keepdims=True))


def cage(grid: ProbeGrid, points, normals) -> tuple[np.ndarray, np.ndarray]:
    """(probe index (N, 8) int64, normalised weight (N, 8)) of each point's cage probes: the
    visibility half of `sample` (points, unit normals (N, 3), scene frame, metres)."""
    pts, nrm = _unit_rows(points, normals)
    index = np.empty((pts.shape[0], 8), np.int64)
    weight = np.empty((pts.shape[0], 8))
    if pts.shape[0]:
        _cage_kernel(pts, nrm, np.asarray(grid.origin_m, np.float64), float(grid.spacing_m),
                     np.asarray(grid.counts, np.int64), np.asarray(grid.positions, np.float64),
                     np.asarray(grid.active, np.bool_), np.asarray(grid.moments, np.float32),
                     float(grid.normal_bias_m), index, weight)
    return index, weight


def blend(grid: ProbeGrid, index, weight, normals) -> np.ndarray:
    """(N, 3) irradiance from `cage`'s answer for unit normals (N, 3): the SH half of `sample`."""
    out = np.empty((index.shape[0], 3))
    if index.shape[0]:
        _blend_kernel(index, weight, np.ascontiguousarray(grid.sh, np.float32),
                      np.ascontiguousarray(normals, np.float64), out)
    return out


def sample(grid: ProbeGrid, points, normals) -> np.ndarray:
    """(N, 3) baked irradiance (E / pi, linear RGB: sky + bounced sun and sky, no direct sun)
    at points (N, 3), scene frame, metres, for unit normals (N, 3) on the side being lit.
    Points outside the grid use its nearest cell (cell coordinates clamped), as a clamped 3D
    texture lookup would; a point whose cage probes are all switched off gets 0."""
    pts, nrm = _unit_rows(points, normals)
    index, weight = cage(grid, pts, nrm)
    return blend(grid, index, weight, nrm)

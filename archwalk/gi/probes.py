"""Baked bounce light as a grid of irradiance probes, and `sample`: the lookup the lighting pass
will do per pixel (written per point, in the shader's own terms, and compiled with numba).

Representation (DDGI: Majercik, Guertin, Nowrouzezahrai, McGuire, "Dynamic Diffuse Global
Illumination with Ray-Traced Irradiance Fields", JCGT 8(2), 2019), baked once instead of updated
per frame:

* a regular grid of probes over given bounds (the building's: `archwalk.gi.extent`),
  ``spacing_m`` apart; a probe that lands inside a solid is moved out (up to 0.45 spacings) or
  switched off (``active``);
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
under 0.2 crushed; switched-off probes weigh 0; then each weight times that probe's
visibility in the grid's visibility field (`archwalk.gi.visfield`: traced at bake time, read
trilinearly at the same point), which is what keeps a sealed room dark where the moments let
outside probes through.  Irradiance is clamped at 0 (SH can ring).

Outside the grid the answer is the renderer's hemisphere ambient ``ambient(n) = mix(ground, sky,
0.5 + 0.5 n.y)`` of the light the grid was baked under (``ambient_sky``, ``ambient_ground``: in
these units the unoccluded irradiance of `archwalk.gi.lights.SunSky`), which is what the
lighting pass shows without a grid, so a grid over the building only (`archwalk.gi.extent`)
hands over to the open site without a seam.  The hand-over is the spacing just outside the grid
box (the box whose cell centres the probes are: half a spacing beyond the outermost probes):
with the outermost probes at ``lo`` and ``hi`` (per axis) and the lookup point q, each axis gives
``f = smoothstep(0, 1, min(q - lo, hi - q) / spacing + 1.5)`` (1 inside the grid box, 0 from one
spacing beyond it; in between the clamped lookup of the outermost cell mixes with the ambient)
and the irradiance is ``mix(ambient(n), baked, fx * fy * fz)``.  Inside the grid box nothing
changes, so bounds drawn tight around rooms (the benchmark's, the tests') still light their walls
from the probes alone.  The bake's own lookup of the previous bounce at its rays' hits is the
same, so light bounced off the garden is the ambient there, as the renderer will show it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

SH_COUNT = 9
# Convolution with the clamped cosine, divided by pi (E / pi units): A_l / pi for l = 0, 1, 2.
SH_COSINE = np.array([1.0, 2.0 / 3.0, 2.0 / 3.0, 2.0 / 3.0, 0.25, 0.25, 0.25, 0.25, 0.25])
# The visibility field's bricks (`archwalk.gi.visfield`): node steps per cell edge (the node
# spacing is spacing / NODE_STEPS) and nodes per brick edge, both faces included.
NODE_STEPS = 4
NODES = NODE_STEPS + 1


@dataclass
class ProbeGrid:
    """origin_m: (3,) scene-frame position of probe (0, 0, 0) before relocation; spacing_m:
    metres between probes; counts: (nx, ny, nz), probe (i, j, k) is index i + nx * (j + ny * k).
    positions: (P, 3) float64, relocated probe positions.  active: (P,) bool.  sh: (P, 9, 3)
    float32 cosine-convolved irradiance coefficients.  moments: (P, M, M, 2) float32 mean and
    mean-square distance (metres, m^2) over the octahedral map of directions from the probe.
    normal_bias_m: how far along the normal a shaded point is pushed before the lookup.
    ambient_sky, ambient_ground: (3,) float64 linear RGB (E / pi) of the hemisphere ambient the
    grid hands over to outside its box: `SunSky.sky_radiance` / `ground_radiance` of the bake.
    vis_cells, vis_bricks: the visibility field (`archwalk.gi.visfield`: per cell a brick index
    or -1, and the bricks' unorm8 visibility of the 8 cage probes at each node); None: every
    probe counts as seen (a grid baked without it)."""

    origin_m: np.ndarray
    spacing_m: float
    counts: np.ndarray
    positions: np.ndarray
    active: np.ndarray
    sh: np.ndarray
    moments: np.ndarray
    normal_bias_m: float
    ambient_sky: np.ndarray
    ambient_ground: np.ndarray
    vis_cells: np.ndarray | None = None
    vis_bricks: np.ndarray | None = None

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


@numba.njit(cache=True, inline="always")
def _inside_weight(g, counts):
    """The share of the baked light (1 in the grid box, 0 from one spacing beyond it, smooth
    between) at grid coordinates g (units of spacing, probe (0, 0, 0) at 0): the module says."""
    f = 1.0
    for a in range(3):
        t = min(max(min(g[a], counts[a] - 1.0 - g[a]) + 1.5, 0.0), 1.0)
        f *= t * t * (3.0 - 2.0 * t)
    return f


@numba.njit(cache=True, inline="always")
def cell_base(g, counts, base, alpha):
    """Fill base (3,) int64 with the lower corner of the grid cell around grid coordinates g
    and alpha (3,) with g's position in it (clamped to [0, 1]: the outermost cell's lookup)."""
    for a in range(3):
        b = min(max(int(np.floor(g[a])), 0), max(counts[a] - 2, 0))
        base[a] = b
        alpha[a] = min(max(g[a] - b, 0.0), 1.0)


@numba.njit(cache=True, inline="always")
def corner_probe(base, alpha, counts, corner):
    """(probe index, trilinear weight) of cage corner 0..7 (bit a: +1 along axis a)."""
    i0 = i1 = i2 = 0
    tri = 1.0
    for a in range(3):
        off = (corner >> a) & 1
        idx = min(base[a] + off, counts[a] - 1)
        if a == 0:
            i0 = idx
        elif a == 1:
            i1 = idx
        else:
            i2 = idx
        tri *= alpha[a] if off else 1.0 - alpha[a]
    return i0 + counts[0] * (i1 + counts[1] * i2), tri


@numba.njit(cache=True, inline="always")
def tap_terms(positions, moments, p, px, py, pz, nx, ny, nz):
    """(facing weight ((dir . n + 1) / 2)^2 + 0.2, distance, mean, mean-square distance of the
    probe's moments towards the point) of probe p seen from the lookup point (px, py, pz) with
    unit normal (nx, ny, nz)."""
    dx, dy, dz = positions[p, 0] - px, positions[p, 1] - py, positions[p, 2] - pz
    dist = np.sqrt(dx * dx + dy * dy + dz * dz)
    if dist > 1e-9:
        dx, dy, dz = dx / dist, dy / dist, dz / dist
    facing = (dx * nx + dy * ny + dz * nz + 1.0) * 0.5
    mean, mean2 = _moments_at(moments, p, -dx, -dy, -dz)
    return facing * facing + 0.2, dist, mean, mean2


@numba.njit(cache=True, inline="always")
def moment_weight(w, dist, mean, mean2):
    """Facing weight w times DDGI's Chebyshev visibility (cubed; none when the point is nearer
    than the mean distance), tiny weights crushed."""
    if dist > mean:
        var = abs(mean2 - mean * mean)
        cheb = var / (var + (dist - mean) * (dist - mean))
        w *= max(cheb * cheb * cheb, 0.0)
    w = max(w, 1e-6)
    if w < 0.2:
        w *= w * w / 0.04  # crush tiny weights: they are light through walls
    return w


@numba.njit(cache=True, inline="always")
def cage_visibility(cells, bricks, ncell, base, alpha, out):
    """out[0:8] = the visibility (0..1) of the cage's corners at position alpha (3,) in [0, 1]
    of cell ``base`` (3,) in the visibility field (`archwalk.gi.visfield`: ``cells``, ``bricks``,
    cells per axis ``ncell``), trilinear between the brick's nodes; 1 for a cell without a
    brick."""
    b = cells[base[0] + ncell[0] * (base[1] + ncell[1] * base[2])] if cells.shape[0] else -1
    for c in range(8):
        out[c] = 1.0 if b < 0 else 0.0
    if b < 0:
        return
    k0 = np.empty(3, np.int64)
    t = np.empty(3)
    for a in range(3):
        f = alpha[a] * NODE_STEPS
        k0[a] = min(int(f), NODE_STEPS - 1)
        t[a] = f - k0[a]
    for n in range(8):
        ox, oy, oz = n & 1, (n >> 1) & 1, (n >> 2) & 1
        w = ((t[0] if ox else 1.0 - t[0]) * (t[1] if oy else 1.0 - t[1])
             * (t[2] if oz else 1.0 - t[2]))
        if w == 0.0:
            continue
        for c in range(8):
            out[c] += w * (bricks[b, k0[2] + oz, k0[1] + oy, k0[0] + ox, c] / 255.0)


@numba.njit(cache=True, parallel=True)
def _cage_kernel(points, normals, origin, spacing, counts, positions, active, moments, bias,
                 vis_cells, vis_bricks, out_index, out_weight, out_inside):
    """For each point: its 8 cage probes and their normalised weights (0 where switched off or
    unseen in the visibility field; all 0 when no probe is usable), and the share of the baked
    light against the ambient.  The weights depend on the grid's geometry only, not on its
    irradiance.  ``vis_cells`` empty: no visibility field."""
    ncell = np.empty(3, np.int64)
    for a in range(3):
        ncell[a] = max(counts[a] - 1, 1)
    for i in numba.prange(points.shape[0]):
        nx, ny, nz = normals[i, 0], normals[i, 1], normals[i, 2]
        px, py, pz = points[i, 0] + nx * bias, points[i, 1] + ny * bias, points[i, 2] + nz * bias
        g = ((px - origin[0]) / spacing, (py - origin[1]) / spacing, (pz - origin[2]) / spacing)
        inside = _inside_weight(g, counts)
        out_inside[i] = inside
        if inside == 0.0:   # the ambient alone: no probe is read
            for corner in range(8):
                out_index[i, corner] = 0
                out_weight[i, corner] = 0.0
            continue
        base = np.empty(3, np.int64)
        alpha = np.empty(3)
        cell_base(g, counts, base, alpha)
        seen = np.empty(8)
        cage_visibility(vis_cells, vis_bricks, ncell, base, alpha, seen)
        wsum = 0.0
        for corner in range(8):
            p, tri = corner_probe(base, alpha, counts, corner)
            out_index[i, corner] = p
            out_weight[i, corner] = 0.0
            if not active[p]:
                continue
            w, dist, mean, mean2 = tap_terms(positions, moments, p, px, py, pz, nx, ny, nz)
            w = moment_weight(w, dist, mean, mean2) * tri * seen[corner]
            out_weight[i, corner] = w
            wsum += w
        for corner in range(8):
            out_weight[i, corner] = out_weight[i, corner] / wsum if wsum > 0.0 else 0.0


@numba.njit(cache=True, inline="always")
def _sh_dot(sh, p, ch, y0, y1, y2, y3, y4, y5, y6, y7, y8):
    """Probe p's SH of channel ch evaluated for a normal whose basis is y0..y8."""
    return (sh[p, 0, ch] * y0 + (sh[p, 1, ch] * y1 + sh[p, 2, ch] * y2 + sh[p, 3, ch] * y3)
            + (sh[p, 4, ch] * y4 + sh[p, 5, ch] * y5 + sh[p, 7, ch] * y7)
            + sh[p, 6, ch] * y6 + sh[p, 8, ch] * y8)


@numba.njit(cache=True, inline="always")
def irradiance_at(h, normals, cage_index, cage_weight, inside, sh, sky, ground, out):
    """`blend` for point h: out[0:3] = the irradiance (E / pi) of its cage probes' SH for its
    normal (clamped at 0), blended, then mixed with the hemisphere ambient by its inside share
    (the bake's bounces, archwalk/gi/_bounce.py, and `blend` both call it)."""
    nx, ny, nz = normals[h, 0], normals[h, 1], normals[h, 2]
    f = inside[h]
    k = 0.5 + 0.5 * min(max(ny, -1.0), 1.0)
    amb0 = ground[0] + (sky[0] - ground[0]) * k
    amb1 = ground[1] + (sky[1] - ground[1]) * k
    amb2 = ground[2] + (sky[2] - ground[2]) * k
    if f == 0.0:
        out[0], out[1], out[2] = amb0, amb1, amb2
        return
    y0 = 0.282095
    y1, y2, y3 = 0.488603 * ny, 0.488603 * nz, 0.488603 * nx
    y4, y5, y7 = 1.092548 * nx * ny, 1.092548 * ny * nz, 1.092548 * nx * nz
    y6 = 0.315392 * (3.0 * nz * nz - 1.0)
    y8 = 0.546274 * (nx * nx - ny * ny)
    acc0 = acc1 = acc2 = 0.0
    for corner in range(8):
        w = cage_weight[h, corner]
        if w == 0.0:
            continue
        p = cage_index[h, corner]
        acc0 += w * max(_sh_dot(sh, p, 0, y0, y1, y2, y3, y4, y5, y6, y7, y8), 0.0)
        acc1 += w * max(_sh_dot(sh, p, 1, y0, y1, y2, y3, y4, y5, y6, y7, y8), 0.0)
        acc2 += w * max(_sh_dot(sh, p, 2, y0, y1, y2, y3, y4, y5, y6, y7, y8), 0.0)
    if f == 1.0:
        out[0], out[1], out[2] = acc0, acc1, acc2
    else:
        out[0] = amb0 * (1.0 - f) + acc0 * f
        out[1] = amb1 * (1.0 - f) + acc1 * f
        out[2] = amb2 * (1.0 - f) + acc2 * f


@numba.njit(cache=True, parallel=True)
def _blend_kernel(index, weight, inside, sh, sky, ground, normals, out):
    """`irradiance_at` for every point."""
    for i in numba.prange(index.shape[0]):
        irradiance_at(i, normals, index, weight, inside, sh, sky, ground, out[i])


def _unit_rows(points, normals):
    pts = np.ascontiguousarray(np.asarray(points, np.float64).reshape(-1, 3))
    nrm = np.asarray(normals, np.float64).reshape(-1, 3)
    return pts, np.ascontiguousarray(nrm / np.linalg.norm(nrm, axis=1, keepdims=True))


def visibility_arrays(grid: ProbeGrid) -> tuple[np.ndarray, np.ndarray]:
    """(cells int32, bricks uint8) of the grid's visibility field, both empty without one."""
    if grid.vis_cells is None or grid.vis_bricks is None:
        return np.zeros(0, np.int32), np.zeros((0, NODES, NODES, NODES, 8), np.uint8)
    return (np.ascontiguousarray(grid.vis_cells, np.int32),
            np.ascontiguousarray(grid.vis_bricks, np.uint8))


def cage(grid: ProbeGrid, points, normals) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(probe index (N, 8) int64, normalised weight (N, 8), inside share (N,) in [0, 1]) of each
    point's cage probes: the visibility half of `sample` (points, unit normals (N, 3), scene
    frame, metres).  The inside share is the baked light's part against the ambient."""
    pts, nrm = _unit_rows(points, normals)
    index = np.empty((pts.shape[0], 8), np.int64)
    weight = np.empty((pts.shape[0], 8))
    inside = np.empty(pts.shape[0])
    if pts.shape[0]:
        _cage_kernel(pts, nrm, np.asarray(grid.origin_m, np.float64), float(grid.spacing_m),
                     np.asarray(grid.counts, np.int64), np.asarray(grid.positions, np.float64),
                     np.asarray(grid.active, np.bool_), np.asarray(grid.moments, np.float32),
                     float(grid.normal_bias_m), *visibility_arrays(grid), index, weight, inside)
    return index, weight, inside


def blend(grid: ProbeGrid, index, weight, inside, normals) -> np.ndarray:
    """(N, 3) irradiance from `cage`'s answer for unit normals (N, 3): the SH half of `sample`,
    mixed with the grid's hemisphere ambient by the inside share."""
    out = np.empty((index.shape[0], 3))
    if index.shape[0]:
        _blend_kernel(index, weight, np.ascontiguousarray(inside, np.float64),
                      np.ascontiguousarray(grid.sh, np.float32),
                      np.asarray(grid.ambient_sky, np.float64).reshape(3),
                      np.asarray(grid.ambient_ground, np.float64).reshape(3),
                      np.ascontiguousarray(normals, np.float64), out)
    return out


def sample(grid: ProbeGrid, points, normals) -> np.ndarray:
    """(N, 3) baked irradiance (E / pi, linear RGB: sky + bounced sun and sky, no direct sun)
    at points (N, 3), scene frame, metres, for unit normals (N, 3) on the side being lit.
    Inside the grid's box as before; from one spacing beyond it the hemisphere ambient, exactly;
    in that spacing a smooth mix of the two (the module says how).  A point inside whose cage
    probes are all switched off gets 0 (times its inside share)."""
    pts, nrm = _unit_rows(points, normals)
    index, weight, inside = cage(grid, pts, nrm)
    return blend(grid, index, weight, inside, nrm)

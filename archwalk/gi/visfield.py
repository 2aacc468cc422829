"""The visibility field: which of its cage probes each point of a grid cell sees, traced once at
bake time, so that the renderer's per-pixel lookup (`probes.sample`, inc_gi.glsl) stops reading
light through walls where the distance moments cannot tell (archwalk/gi/visibility.py says why
they cannot: probes just outside a wall, a lookup point inside a solid).

Each grid cell (the box between 2 x 2 x 2 probes, before relocation) that any triangle may cut
gets a brick of ``NODES`` ^ 3 nodes, ``NODE_STEPS`` steps of spacing / 4 per axis, its faces
included, holding for each node the visibility of the cell's 8 cage probes: 1 where a shadow
ray from the node to the (relocated) probe is free, 0 where it is blocked or the probe is off;
where the probe's distance moments towards the node are sure (`SURE_SHARE`), their answer
without a ray.
A node on a cell face is shared with the cell beside it, and its ray to a probe of that face is
the same ray, so the field is continuous across cells.  Other cells (nothing between their
nodes and their probes can block: the box of the cell and its probes meets no triangle) have
no brick and read 1 everywhere.  The lookup at point q (already pushed along the normal) reads
its cell's brick trilinearly at q's position in the cell, per corner, and multiplies that
corner's weight by it.  The node step is the normal bias (0.25 spacings), so the 8 nodes
around a point pushed off a wall lie on the wall's own side of it (for walls along the grid's
axes): a room's inner faces read room-side nodes, whose rays to probes outside are blocked.

Stored as unorm8 (value / 255), as the shader's RGBA8 textures hold it, so numpy and GLSL read
the same numbers.  ``cells``: (cells,) int32 brick index per cell (i + cx * (j + cy * k), cx =
nx - 1 ...), -1 for no brick; ``bricks``: (B, NODES, NODES, NODES, 8) uint8, indexed [b, kz,
ky, kx, corner] (corner bit a: +1 along axis a, as `probes.corner_probe`).
"""

from __future__ import annotations

import numba
import numpy as np

from ._sampling import SURFACE_OFFSET_M
from .probes import NODE_STEPS, NODES, _moments_at

# Bump when the field's meaning or layout changes: the bake cache's key includes it.
FIELD_VERSION = 1
# Rays set up and traced per batch (56 bytes each): bounds the bake's transient memory.
CHUNK_PAIRS = 1 << 20
# A (node, probe) pair gets no ray where the probe's distance moments towards the node are
# sure, by archwalk/gi/visibility.py's rule (the one-sided Chebyshev bound on the share of the
# distances on the other side of the node at most this): nearer than the mean, seen (the
# moment weight is then what the lookup uses, as without the field); farther, hidden (0, not
# the lookup's floored weight, which normalisation can raise back to a full probe's).
SURE_SHARE = 0.5
_HIDDEN, _SEEN = -1, -2      # `_owner_kernel`'s answers that need no ray


def cell_counts(counts) -> np.ndarray:
    """(3,) cells per axis of a grid with ``counts`` probes per axis (at least 1)."""
    return np.maximum(np.asarray(counts, np.int64) - 1, 1)


@numba.njit(cache=True, inline="always")
def _axis_overlap(p0, p1, p2, r):
    lo = min(p0, p1, p2)
    hi = max(p0, p1, p2)
    return not (lo > r or hi < -r)


@numba.njit(cache=True)
def _triangle_meets_box(v, centre, half):
    """Whether triangle v (3, 3) meets the axis-aligned box (centre, half sizes): the separating
    axis test of Akenine-Moeller, "Fast 3D Triangle-Box Overlap Testing" (2001)."""
    a = np.empty((3, 3))
    for i in range(3):
        for c in range(3):
            a[i, c] = v[i, c] - centre[c]
    for c in range(3):                  # the box's face normals
        if min(a[0, c], a[1, c], a[2, c]) > half[c] or max(a[0, c], a[1, c], a[2, c]) < -half[c]:
            return False
    e = np.empty((3, 3))
    for i in range(3):
        for c in range(3):
            e[i, c] = a[(i + 1) % 3, c] - a[i, c]
    for i in range(3):                  # edge x box axis
        for c in range(3):
            # axis = unit(c) x e[i]
            ax = np.zeros(3)
            c1, c2 = (c + 1) % 3, (c + 2) % 3
            ax[c1] = -e[i, c2]
            ax[c2] = e[i, c1]
            p0 = a[0, 0] * ax[0] + a[0, 1] * ax[1] + a[0, 2] * ax[2]
            p1 = a[1, 0] * ax[0] + a[1, 1] * ax[1] + a[1, 2] * ax[2]
            p2 = a[2, 0] * ax[0] + a[2, 1] * ax[1] + a[2, 2] * ax[2]
            r = half[0] * abs(ax[0]) + half[1] * abs(ax[1]) + half[2] * abs(ax[2])
            if not _axis_overlap(p0, p1, p2, r):
                return False
    nx = e[0, 1] * e[1, 2] - e[0, 2] * e[1, 1]   # the triangle's plane
    ny = e[0, 2] * e[1, 0] - e[0, 0] * e[1, 2]
    nz = e[0, 0] * e[1, 1] - e[0, 1] * e[1, 0]
    d = nx * a[0, 0] + ny * a[0, 1] + nz * a[0, 2]
    r = half[0] * abs(nx) + half[1] * abs(ny) + half[2] * abs(nz)
    return abs(d) <= r


@numba.njit(cache=True, parallel=True)
def _mark_cells_kernel(triangles, origin, spacing, ncell, box_lo, box_hi, reach, marked):
    """marked[cell] = 1 where a triangle meets the cell's box (box_lo/hi: the cell and its
    probes); ``reach``: how far (spacings) a box may extend beyond its cell."""
    for t in numba.prange(triangles.shape[0]):
        v = triangles[t]
        lo_i = np.empty(3, np.int64)
        hi_i = np.empty(3, np.int64)
        empty = False
        for c in range(3):
            tlo = (min(v[0, c], v[1, c], v[2, c]) - origin[c]) / spacing
            thi = (max(v[0, c], v[1, c], v[2, c]) - origin[c]) / spacing
            lo_i[c] = max(int(np.ceil(tlo - 1.0 - reach)), 0)
            hi_i[c] = min(int(np.floor(thi + reach)), ncell[c] - 1)
            if lo_i[c] > hi_i[c]:
                empty = True
        if empty:
            continue
        centre = np.empty(3)
        half = np.empty(3)
        for k in range(lo_i[2], hi_i[2] + 1):
            for j in range(lo_i[1], hi_i[1] + 1):
                for i in range(lo_i[0], hi_i[0] + 1):
                    cell = i + ncell[0] * (j + ncell[1] * k)
                    if marked[cell]:
                        continue
                    for c in range(3):
                        centre[c] = 0.5 * (box_lo[cell, c] + box_hi[cell, c])
                        half[c] = 0.5 * (box_hi[cell, c] - box_lo[cell, c]) + 1e-6
                    if _triangle_meets_box(v, centre, half):
                        marked[cell] = 1


def _cell_probes(counts) -> np.ndarray:
    """(cells, 8) int64: the probe at each cage corner of each cell."""
    n = np.asarray(counts, np.int64)
    nc = cell_counts(n)
    k, j, i = np.meshgrid(*(np.arange(c) for c in nc[::-1]), indexing="ij")
    base = np.stack([i.ravel(), j.ravel(), k.ravel()], axis=1)       # cell i + cx (j + cy k)
    corners = np.array([[(c >> a) & 1 for a in range(3)] for c in range(8)])
    idx = np.minimum(base[:, None, :] + corners[None], n - 1)
    return idx[..., 0] + n[0] * (idx[..., 1] + n[1] * idx[..., 2]), base


def _boxes(grid, probes, base):
    """(lo, hi) (cells, 3): the box of each cell (before relocation) and its 8 probes."""
    cell_lo = grid.origin_m + base * grid.spacing_m
    cell_hi = cell_lo + grid.spacing_m
    pos = np.asarray(grid.positions, np.float64)[probes]               # (cells, 8, 3)
    return np.minimum(cell_lo, pos.min(axis=1)), np.maximum(cell_hi, pos.max(axis=1))


def marked_cells(grid, triangles) -> np.ndarray:
    """(cells,) bool: the cells a triangle (T, 3, 3, scene frame) may block a ray in."""
    probes, base = _cell_probes(grid.counts)
    lo, hi = _boxes(grid, probes, base)
    spacing = float(grid.spacing_m)
    lattice = np.asarray(grid.origin_m) + base * spacing
    reach = float(max(np.max(lattice - lo), np.max(hi - lattice - spacing), 0.0) / spacing)
    marked = np.zeros(probes.shape[0], np.uint8)
    tris = np.ascontiguousarray(triangles, np.float64).reshape(-1, 3, 3)
    if tris.shape[0]:
        _mark_cells_kernel(tris, np.asarray(grid.origin_m, np.float64), spacing,
                           cell_counts(grid.counts), lo, hi, reach, marked)
    return marked.astype(bool)


def build(grid, caster, triangles) -> tuple[np.ndarray, np.ndarray, int]:
    """(cells (cells,) int32, bricks (B, NODES, NODES, NODES, 8) uint8, rays traced) of ``grid``
    (a `probes.ProbeGrid` with its final positions and ``active``) in the scene whose
    `RayCaster` is ``caster`` and whose triangles (T, 3, 3, scene frame, metres) are
    ``triangles``: the module's field."""
    probes, base = _cell_probes(grid.counts)
    which = np.flatnonzero(marked_cells(grid, triangles))
    cells = np.full(probes.shape[0], -1, np.int32)
    cells[which] = np.arange(which.size, dtype=np.int32)
    seen = np.zeros((which.size, NODES ** 3, 8), np.uint8)
    if which.size == 0:
        return cells, seen.reshape(-1, NODES, NODES, NODES, 8), 0
    ncell = cell_counts(grid.counts)
    # int32: at most 40 000 cells x 1000 pairs (`BakeSettings.max_probes`)
    owner = np.empty((which.size, NODES ** 3, 8), np.int32)
    probes_w = np.ascontiguousarray(probes[which])
    base_w = np.ascontiguousarray(base[which])
    _owner_kernel(probes_w, base_w, cells, ncell, np.asarray(grid.origin_m, np.float64),
                  float(grid.spacing_m / NODE_STEPS), np.asarray(grid.positions, np.float64),
                  np.asarray(grid.active, np.bool_), np.asarray(grid.moments, np.float32),
                  SURE_SHARE, owner)
    flat_owner = owner.reshape(-1)
    mine = np.flatnonzero(flat_owner == np.arange(flat_owner.size, dtype=np.int32))   # own rays
    rays = 0
    for start in range(0, mine.size, CHUNK_PAIRS):
        pair = mine[start:start + CHUNK_PAIRS]
        origins = np.empty((pair.size, 3))
        dirs = np.empty((pair.size, 3))
        t_max = np.empty(pair.size)
        _ray_kernel(pair, probes_w, base_w, np.asarray(grid.origin_m, np.float64),
                    float(grid.spacing_m / NODE_STEPS), np.asarray(grid.positions, np.float64),
                    SURFACE_OFFSET_M, origins, dirs, t_max)
        blocked = caster.occluded_batch(origins, dirs, t_max)
        seen.reshape(-1)[pair] = np.where(blocked, 0, 255).astype(np.uint8)
        rays += int(pair.size)
    _share_kernel(flat_owner, seen.reshape(-1))
    return cells, seen.reshape(-1, NODES, NODES, NODES, 8), rays


@numba.njit(cache=True, parallel=True)
def _owner_kernel(probes, base, cells, ncell, origin, node_step, positions, active, moments,
                  share, out):
    """out[b, node, corner]: _HIDDEN where the probe is off or its moments surely do not see
    the node, _SEEN where they surely do (`SURE_SHARE`), else the flat index (b', node',
    corner') of the pair whose ray answers brick b's (node, corner).  A node on a probe's plane
    is in the bricks on both sides of it, with the same ray to that probe: of the bricks that
    hold the pair, the first in (lower cell first per axis, x fastest) order owns it."""
    m = NODES ** 3
    for b in numba.prange(base.shape[0]):
        for node in range(m):
            k = (node % NODES, (node // NODES) % NODES, node // (NODES * NODES))
            for c in range(8):
                off = (c & 1, (c >> 1) & 1, (c >> 2) & 1)
                p = probes[b, c]
                if not active[p]:
                    out[b, node, c] = _HIDDEN
                    continue
                sure = _moments_decide(moments, positions, p, origin, node_step, base[b], k,
                                       share)
                if sure != 0:
                    out[b, node, c] = sure
                    continue
                # of the bricks holding the pair, the first: per axis where the node lies on
                # the probe's plane, the lower cell first, if it has a brick
                out[b, node, c] = (b * m + node) * 8 + c
                for combo in range(8):
                    cx, kx, ox, okx = _side(base[b, 0], k[0], off[0], (combo >> 0) & 1, ncell[0])
                    cy, ky, oy, oky = _side(base[b, 1], k[1], off[1], (combo >> 1) & 1, ncell[1])
                    cz, kz, oz, okz = _side(base[b, 2], k[2], off[2], (combo >> 2) & 1, ncell[2])
                    if not (okx and oky and okz):
                        continue
                    other = cells[cx + ncell[0] * (cy + ncell[1] * cz)]
                    if other >= 0:
                        out[b, node, c] = ((other * m + kx + NODES * (ky + NODES * kz)) * 8
                                           + ox + 2 * oy + 4 * oz)
                        break


@numba.njit(cache=True, inline="always")
def _side(base, k, off, side, ncell):
    """(cell, node step, corner bit, valid) on one axis of the brick holding a pair whose node is
    at step k of cell ``base`` and whose probe is its corner ``off``: side 0 the lower of the
    two cells that hold it where the node lies on the probe's plane (k == NODE_STEPS * off),
    side 1 the upper; a node off that plane is in this cell only (side 0)."""
    if k != NODE_STEPS * off:
        return base, k, off, side == 0
    cell = base + off - 1 + side
    return cell, NODE_STEPS * (1 - side), 1 - side, 0 <= cell < ncell


@numba.njit(cache=True, inline="always")
def _moments_decide(moments, positions, p, origin, node_step, base, k, share):
    """_SEEN or _HIDDEN where probe p's moments towards the node (lattice steps base *
    NODE_STEPS + k) are sure (the module's rule), else 0."""
    dx = origin[0] + (base[0] * NODE_STEPS + k[0]) * node_step - positions[p, 0]
    dy = origin[1] + (base[1] * NODE_STEPS + k[1]) * node_step - positions[p, 1]
    dz = origin[2] + (base[2] * NODE_STEPS + k[2]) * node_step - positions[p, 2]
    dist = np.sqrt(dx * dx + dy * dy + dz * dz)
    if dist < 1e-9:
        return _SEEN
    mean, mean2 = _moments_at(moments, p, dx / dist, dy / dist, dz / dist)
    var = abs(mean2 - mean * mean)
    gap = dist - mean
    if var + gap * gap <= 0.0 or var / (var + gap * gap) > share:
        return 0
    return _HIDDEN if gap > 0.0 else _SEEN


@numba.njit(cache=True, parallel=True)
def _ray_kernel(pair, probes, base, origin, node_step, positions, offset, origins, dirs, t_max):
    """Shadow ray of each flat pair index (brick, node, corner): node -> the corner's probe."""
    m = NODES ** 3
    for r in numba.prange(pair.size):
        b = pair[r] // (m * 8)
        node = (pair[r] // 8) % m
        c = pair[r] % 8
        k = (node % NODES, (node // NODES) % NODES, node // (NODES * NODES))
        p = probes[b, c]
        d = np.empty(3)
        for a in range(3):
            origins[r, a] = origin[a] + (base[b, a] * NODE_STEPS + k[a]) * node_step
            d[a] = positions[p, a] - origins[r, a]
        dist = np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        for a in range(3):
            dirs[r, a] = d[a] / max(dist, 1e-12)
        t_max[r] = max(dist - offset, 0.0)


@numba.njit(cache=True, parallel=True)
def _share_kernel(owner, seen):
    """Pairs answered by another brick's ray take its answer, those the moments decide theirs."""
    for i in numba.prange(owner.size):
        o = owner[i]
        if o == _HIDDEN:
            seen[i] = 0
        elif o == _SEEN:
            seen[i] = 255
        elif o != i:
            seen[i] = seen[o]

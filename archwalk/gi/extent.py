"""Where bounce light is worth baking: the building, not the site around it.

A model of a house usually brings its site: a ground plane tens of metres wide, a garden, trees,
fences.  Probes over all of it cost most of the bake and light nothing the visitor walks
through; outside the grid the renderer's hemisphere ambient (`archwalk.gi.probes.sample`,
inc_gi.glsl) is already the right answer for open ground.

The rule is `archwalk.views.building_bounds_scene`'s (which picks the building the default
exterior view looks at), on the light's triangles instead of the scene's objects, because a
`LightScene` holds triangles only (the viewer's bake worker rebuilds it from them):

* ground = the lowest vertex; a triangle is "tall" when it reaches more than
  ``BUILDING_MIN_HEIGHT_M`` above it, and its box is cut at that height (flat ground planes,
  paths and lawns drop out);
* the tall boxes are marked in a voxel grid of ``CELL_M`` cells (coarser when the site is huge:
  at most ``MAX_CELLS`` cells); boxes that share or neighbour a cell (6-connected) are one
  cluster, so walls, roof and furniture inside join while a tree or a shed standing free
  stays out;
* the building is the cluster with the largest box volume; its triangles' full boxes (down to
  where its walls really start), grown by ``PAD_M`` on every side.

Limits: a site with several houses gets the largest only (one grid is one box: the union would
also bake the garden between them); the others are lit by the hemisphere ambient.  Things
closer than about one cell to the building (a tree touching the eaves, a pergola against a wall)
join it and grow the box; a tall sloped terrain triangle that reaches the house joins it too.
No tall triangle at all (a flat model): the whole bounds, unpadded.
"""

from __future__ import annotations

import numba
import numpy as np

from archwalk.views import BUILDING_MIN_HEIGHT_M

CELL_M = 0.25         # voxel size of the "touching" test (metres)
MAX_CELLS = 4_000_000  # the voxel grid grows its cells rather than exceed this
# Growth of the building's box on every side, so that the grid's outermost probes stand outside
# the walls' outer faces (at least PAD_M - spacing / 2 from them: 0.5 m at 1 m spacing, the
# "low" level) and light them; the blend to the ambient (probes.sample) starts beyond the box.
PAD_M = 1.0


@numba.njit(cache=True)
def _mark_cells(lo_cell, hi_cell, dims):
    """(nx, ny, nz) bool occupancy of the cell ranges [lo_cell, hi_cell] (inclusive, (K, 3))."""
    occupied = np.zeros((dims[0], dims[1], dims[2]), np.bool_)
    for t in range(lo_cell.shape[0]):
        for i in range(lo_cell[t, 0], hi_cell[t, 0] + 1):
            for j in range(lo_cell[t, 1], hi_cell[t, 1] + 1):
                for k in range(lo_cell[t, 2], hi_cell[t, 2] + 1):
                    occupied[i, j, k] = True
    return occupied


@numba.njit(cache=True)
def _label_cells(occupied):
    """(nx, ny, nz) int32 labels of the 6-connected clusters of occupied cells (0 = empty)."""
    nx, ny, nz = occupied.shape
    labels = np.zeros((nx, ny, nz), np.int32)
    stack = np.empty((max(int(occupied.sum()), 1), 3), np.int32)  # each cell is pushed once
    current = 0
    for i0 in range(nx):
        for j0 in range(ny):
            for k0 in range(nz):
                if not occupied[i0, j0, k0] or labels[i0, j0, k0]:
                    continue
                current += 1
                labels[i0, j0, k0] = current
                stack[0, 0], stack[0, 1], stack[0, 2] = i0, j0, k0
                top = 1
                while top:
                    top -= 1
                    i, j, k = stack[top, 0], stack[top, 1], stack[top, 2]
                    for d in range(6):
                        a, b, c = i, j, k
                        if d == 0:
                            a -= 1
                        elif d == 1:
                            a += 1
                        elif d == 2:
                            b -= 1
                        elif d == 3:
                            b += 1
                        elif d == 4:
                            c -= 1
                        else:
                            c += 1
                        if a < 0 or b < 0 or c < 0 or a >= nx or b >= ny or c >= nz:
                            continue
                        if occupied[a, b, c] and not labels[a, b, c]:
                            labels[a, b, c] = current
                            stack[top, 0], stack[top, 1], stack[top, 2] = a, b, c
                            top += 1
    return labels


def _largest_cluster(box_lo: np.ndarray, box_hi: np.ndarray) -> np.ndarray:
    """(K,) bool: the boxes (K, 3) of the cluster whose union box has the largest volume."""
    region_lo, region_hi = box_lo.min(axis=0), box_hi.max(axis=0)
    extent = np.maximum(region_hi - region_lo, 1e-6)
    cell = max(CELL_M, float(np.cbrt(np.prod(extent + CELL_M) / MAX_CELLS)))
    dims = np.floor(extent / cell).astype(np.int64) + 1
    while int(np.prod(dims)) > MAX_CELLS:   # float rounding of the cube root
        cell *= 1.05
        dims = np.floor(extent / cell).astype(np.int64) + 1
    lo_cell = np.clip(np.floor((box_lo - region_lo) / cell), 0, dims - 1).astype(np.int64)
    hi_cell = np.clip(np.floor((box_hi - region_lo) / cell), 0, dims - 1).astype(np.int64)
    labels = _label_cells(_mark_cells(lo_cell, hi_cell, dims))
    owner = labels[lo_cell[:, 0], lo_cell[:, 1], lo_cell[:, 2]]  # a box's cells are one cluster
    best, best_volume = owner[0], -1.0
    for label in np.unique(owner):
        mine = owner == label
        volume = float(np.prod(box_hi[mine].max(axis=0) - box_lo[mine].min(axis=0) + cell))
        if volume > best_volume:
            best, best_volume = label, volume
    return owner == best


def bake_bounds(light_scene) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) corners, scene frame (metres), of the box to bake bounce light in for
    ``light_scene`` (`archwalk.gi.surfaces.LightScene`): the building's box grown by ``PAD_M``,
    found as the module says; the whole bounds when nothing stands above the ground."""
    lo_all, hi_all = light_scene.bounds()
    tris = light_scene.triangles
    if tris.shape[0] == 0:
        return np.asarray(lo_all, np.float64), np.asarray(hi_all, np.float64)
    tri_lo, tri_hi = tris.min(axis=1), tris.max(axis=1)
    cut_y = float(lo_all[1]) + BUILDING_MIN_HEIGHT_M
    tall = np.flatnonzero(tri_hi[:, 1] > cut_y)
    if tall.size == 0:
        return np.asarray(lo_all, np.float64), np.asarray(hi_all, np.float64)
    box_lo = tri_lo[tall].copy()
    box_lo[:, 1] = np.maximum(box_lo[:, 1], cut_y)
    members = tall[_largest_cluster(box_lo, tri_hi[tall])]
    lo = tri_lo[members].min(axis=0) - PAD_M
    hi = tri_hi[members].max(axis=0) + PAD_M
    return lo, hi

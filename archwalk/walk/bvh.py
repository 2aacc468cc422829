"""A flattened bounding volume hierarchy over triangles, built with a binned surface-area
heuristic (16 bins per axis, 3 axes) in numba.

Layout (what the kernels in `archwalk.walk._kernels` traverse):

* ``nodes`` float32 (M, 8), one 32-byte record per node: columns 0-5 the box [min x, y, z,
  max x, y, z] in the scene frame, metres, rounded outward from the float64 triangle bounds so
  every box contains its triangles exactly; columns 6-7, read as int32, a leaf's (first slot,
  count >= 1) or an inner node's (left, 0), whose right child is ``left + 1`` (siblings side by
  side, in one cache line).
* ``triangles`` float64 (P, 3, 3): the hittable triangles in leaf-slot order; ``slot_to_input``
  int32 (P,) maps a slot back to the caller's triangle index.

The build works on float32 boxes: the top levels run on one thread until the tree has split into
subtrees of at most 1/64 of the triangles, which are then built in parallel and packed together.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from numba import njit, prange

from ._bvh_build import LEAF_SIZE, build_frontier, build_subtree, pack_nodes, range_bounds

_TOP_SLOTS = 1024          # node slots reserved for the serial top of a parallel build
_PARALLEL_MIN = 65536      # smaller inputs are built on one thread


def _assign_tasks(sizes: np.ndarray, workers: int) -> np.ndarray:
    """Largest-first assignment of subtree builds to threads: (workers, k) task ids, -1 padded."""
    order = np.argsort(-sizes, kind="stable")
    load = np.zeros(workers)
    lists: list[list[int]] = [[] for _ in range(workers)]
    for f in order:
        w = int(np.argmin(load))
        lists[w].append(int(f))
        load[w] += sizes[f] * np.log2(max(sizes[f], 2))
    out = np.full((workers, max(len(x) for x in lists)), -1, np.int64)
    for w, tasks in enumerate(lists):
        out[w, :len(tasks)] = tasks
    return out


@njit(cache=True, error_model="numpy", parallel=True)
def prepare_triangles(tris, boxes, status):
    """Per triangle: status 0 = usable, 1 = not finite, 2 = zero area; boxes (T, 6) float32 bounds
    rounded outward (only meaningful for status 0)."""
    for t in prange(tris.shape[0]):
        finite = True
        for v in range(3):
            for k in range(3):
                if not abs(tris[t, v, k]) < np.inf:
                    finite = False
        if not finite:
            status[t] = 1
            continue
        e1x = tris[t, 1, 0] - tris[t, 0, 0]
        e1y = tris[t, 1, 1] - tris[t, 0, 1]
        e1z = tris[t, 1, 2] - tris[t, 0, 2]
        e2x = tris[t, 2, 0] - tris[t, 0, 0]
        e2y = tris[t, 2, 1] - tris[t, 0, 1]
        e2z = tris[t, 2, 2] - tris[t, 0, 2]
        nx = e1y * e2z - e1z * e2y
        ny = e1z * e2x - e1x * e2z
        nz = e1x * e2y - e1y * e2x
        n2 = nx * nx + ny * ny + nz * nz
        l2 = max(e1x * e1x + e1y * e1y + e1z * e1z, e2x * e2x + e2y * e2y + e2z * e2z)
        # Zero area up to a few ulps of the longest edge: such a triangle can never be hit.
        if not n2 > (2.0 ** -50 * l2) ** 2:
            status[t] = 2
            continue
        status[t] = 0
        for k in range(3):
            lo = min(tris[t, 0, k], tris[t, 1, k], tris[t, 2, k])
            hi = max(tris[t, 0, k], tris[t, 1, k], tris[t, 2, k])
            lo32 = np.float32(lo)
            hi32 = np.float32(hi)
            # Round outward; nextafter (a libm call) only where rounding went the wrong way.
            if np.float64(lo32) > lo:
                lo32 = np.nextafter(lo32, np.float32(-np.inf))
            if np.float64(hi32) < hi:
                hi32 = np.nextafter(hi32, np.float32(np.inf))
            boxes[t, k] = lo32
            boxes[t, k + 3] = hi32


@njit(cache=True, error_model="numpy", parallel=True)
def _gather(tris, source, out):
    """out[j] = tris[source[j]] for (T, 3, 3) float64 triangles."""
    for j in prange(source.shape[0]):
        src = source[j]
        for v in range(3):
            for k in range(3):
                out[j, v, k] = tris[src, v, k]


def _node_storage(count: int) -> np.ndarray:
    """(count, 8) float32 node records placed so that rows 1, 3, 5, ... start on a 64-byte
    boundary: sibling pairs (left children are always odd rows) then share one cache line."""
    raw = np.empty(count * 8 + 16, np.float32)
    shift = (32 - raw.ctypes.data % 64) % 64 // 4
    return raw[shift:shift + count * 8].reshape(count, 8)


@dataclass
class BVH:
    """A built hierarchy.  ``nodes`` float32 (M, 8) holds per node its bounds in columns 0-5 and,
    read as int32 (``nodes_i``, the same memory), its (first slot | left child, count) in columns
    6-7.  ``depth`` is the deepest node's depth (root = 0), which sizes the traversal stacks."""

    nodes: np.ndarray
    triangles: np.ndarray
    slot_to_input: np.ndarray
    depth: int

    @property
    def nodes_i(self) -> np.ndarray:
        return self.nodes.view(np.int32)

    @property
    def node_bounds(self) -> np.ndarray:
        """(M, 6) float32 view: min x, y, z, max x, y, z (scene frame, metres)."""
        return self.nodes[:, :6]

    @property
    def node_info(self) -> np.ndarray:
        """(M, 2) int32 view: (first slot, count) for leaves, (left child, 0) for inner nodes."""
        return self.nodes_i[:, 6:8]

    @property
    def node_count(self) -> int:
        return int(self.nodes.shape[0])

    @property
    def nbytes(self) -> int:
        return self.nodes.nbytes + self.triangles.nbytes + self.slot_to_input.nbytes


def build_bvh(triangles: np.ndarray, boxes: np.ndarray, input_index: np.ndarray) -> BVH:
    """Build over the triangles ``triangles[input_index]`` (float64 (T, 3, 3) scene frame;
    ``input_index`` int32 (P,), the caller's index of each triangle to include) whose
    outward-rounded float32 ``boxes`` (P, 6) are given in the same order (consumed: reordered in
    place)."""
    n = int(boxes.shape[0])
    if n == 0:
        return BVH(np.zeros((0, 8), np.float32), np.zeros((0, 3, 3)), np.zeros(0, np.int32), 0)
    idx = np.arange(n, dtype=np.int32)
    tmp = np.empty(12, np.float32)
    range_bounds(boxes, 0, n, tmp)
    parallel = n >= _PARALLEL_MIN and numba.get_num_threads() > 1
    if parallel:
        slots = _TOP_SLOTS + 2 * n
        defer_below = max(n // 64, LEAF_SIZE + 1)
        slot_limit = _TOP_SLOTS
        max_front = _TOP_SLOTS + 2
    else:
        slots = max(2 * n - 1, 1)
        defer_below = 0
        slot_limit = slots
        max_front = 1
    nb = np.empty((slots, 6), np.float32)
    ni = np.empty((slots, 2), np.int32)
    nb[0] = tmp[0:6]
    frontier = np.empty((max_front, 4), np.int64)
    frontier_cb = np.empty((max_front, 6), np.float32)
    top_used, depth, n_front = build_subtree(boxes, idx, 0, 0, n, 0, tmp[6:12].copy(), nb, ni, 1,
                                              slot_limit, defer_below, frontier, frontier_cb)
    if parallel and n_front > 0:
        used = np.zeros(n_front, np.int64)
        depths = np.zeros(n_front, np.int64)
        sizes = frontier[:n_front, 2] - frontier[:n_front, 1]
        workers = _assign_tasks(sizes, numba.get_num_threads())
        build_frontier(boxes, idx, nb, ni, frontier, frontier_cb, workers, _TOP_SLOTS, used,
                        depths)
        node_bounds, node_info = pack_nodes(nb, ni, top_used, frontier, n_front, _TOP_SLOTS, used)
        depth = max(depth, int(depths.max()))
    else:
        node_bounds = nb[:top_used]
        node_info = ni[:top_used]
    nodes = _node_storage(node_bounds.shape[0])
    nodes[:, :6] = node_bounds
    nodes.view(np.int32)[:, 6:8] = node_info
    del nb, ni, node_bounds, node_info
    source = input_index[idx]
    ordered = np.empty((n, 3, 3), np.float64)
    _gather(triangles, source, ordered)
    return BVH(nodes, ordered, source.astype(np.int32, copy=False), int(depth))

"""A flattened bounding volume hierarchy over triangles, built with a binned surface-area
heuristic (16 bins per axis, 3 axes) in numba.

The binary tree (``_bvh_build``: float32 boxes rounded outward from the float64 triangle bounds,
so every box contains its triangles exactly, leaves of at most LEAF_SIZE triangles) is collapsed
into a 4-wide tree of 128-byte nodes (``_bvh4``), which is what the kernels in
`archwalk.walk._kernels` traverse.  Triangles are stored in leaf-slot order, float32 when that is
lossless (see `BVH`), with ``slot_to_input`` mapping a slot back to the caller's triangle index.

The build works on float32 boxes: the top levels run on one thread until the tree has split into
subtrees of at most 1/64 of the triangles, which are then built in parallel and packed together.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from numba import njit, prange

from ._bvh4 import COL_CHILD, COL_COUNT, WIDE, WIDE_COLUMNS, aligned_empty, collapse_tree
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
def _inexact_in_float32(tris, source):
    """How many coordinates of the triangles tris[source] (float64) a float32 cannot hold."""
    bad = 0
    for j in prange(source.shape[0]):
        src = source[j]
        for v in range(3):
            for k in range(3):
                x = tris[src, v, k]
                if np.float64(np.float32(x)) != x:
                    bad += 1
    return bad


@njit(cache=True, error_model="numpy", parallel=True)
def _gather(tris, source, out):
    """out[j] = tris[source[j]] for (T, 3, 3) triangles (out float64, or float32 when the caller
    checked that the values are float32 numbers)."""
    for j in prange(source.shape[0]):
        src = source[j]
        for v in range(3):
            for k in range(3):
                out[j, v, k] = tris[src, v, k]


@dataclass
class BVH:
    """A built 4-wide hierarchy (layout in `archwalk.walk._bvh4`).

    nodes:          float32 (W, 32) wide nodes, root 0; ``nodes_i`` is the same memory as int32.
    triangles:      (P, 3, 3) hittable triangles in leaf-slot order, scene frame, metres:
                    float32 when every coordinate is a float32 number (scene positions are
                    float32, so this is lossless; the kernels compute in float64 either way),
                    else float64.
    slot_to_input:  int32 (P,) the caller's triangle index of each slot.
    depth:          wide nodes on the longest root-to-leaf path (sizes the traversal stacks).
    """

    nodes: np.ndarray
    triangles: np.ndarray
    slot_to_input: np.ndarray
    depth: int

    @property
    def nodes_i(self) -> np.ndarray:
        return self.nodes.view(np.int32)

    @property
    def node_count(self) -> int:
        return int(self.nodes.shape[0])

    @property
    def nbytes(self) -> int:
        return self.nodes.nbytes + self.triangles.nbytes + self.slot_to_input.nbytes

    def child_slots(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Every used child slot: (node (K,), link (K,) int32: wide node or first triangle slot,
        count (K,) int32: 0 inner, 1..LEAF_SIZE leaf, box (K, 6) float32 min xyz, max xyz)."""
        counts = self.nodes_i[:, COL_COUNT:COL_COUNT + WIDE]
        node, slot = np.nonzero(counts >= 0)
        box = np.stack([self.nodes[node, 4 * q + slot] for q in range(6)], axis=1)
        return (node, self.nodes_i[node, COL_CHILD + slot], counts[node, slot], box)


def build_bvh(triangles: np.ndarray, boxes: np.ndarray, input_index: np.ndarray) -> BVH:
    """Build over the triangles ``triangles[input_index]`` (float64 (T, 3, 3) scene frame;
    ``input_index`` int32 (P,), the caller's index of each triangle to include) whose
    outward-rounded float32 ``boxes`` (P, 6) are given in the same order (consumed: reordered in
    place)."""
    n = int(boxes.shape[0])
    if n == 0:
        return BVH(np.zeros((0, WIDE_COLUMNS), np.float32), np.zeros((0, 3, 3), np.float32),
                   np.zeros(0, np.int32), 0)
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
    del nb, ni
    nodes, wide_depth = collapse_tree(node_bounds, node_info, int(depth))
    del node_bounds, node_info
    source = input_index[idx]
    dtype = np.float32 if _inexact_in_float32(triangles, source) == 0 else np.float64
    ordered = aligned_empty((n, 3, 3), dtype)
    _gather(triangles, source, ordered)
    return BVH(nodes, ordered, source.astype(np.int32, copy=False), wide_depth)

"""A flattened bounding volume hierarchy over triangles, built with a binned surface-area
heuristic (16 bins per axis, 3 axes) in numba.

The binary tree (``_bvh_build``: float32 boxes rounded outward from the float64 triangle bounds,
so every box contains its triangles exactly, leaves of at most LEAF_SIZE triangles) is collapsed
into a 4-wide tree of 128-byte nodes (``_bvh4``), which is what the kernels in
`archwalk.walk._kernels` traverse.  Triangles are stored as a row of 4 int32 per leaf slot (the
rows of their 3 corners in a vertex array, and the caller's triangle index): 16 bytes a triangle
instead of a 36-byte float32 copy of its corners.  A soup's vertices are its corners in slot
order (float32 when that is lossless, see `BVH`); an indexed scene's are its own float32
positions, shared without a copy where its primitives are views of one array (a cached scene).

The build works on float32 boxes: the top levels run on one thread until the tree has split into
subtrees of at most 1/64 of the triangles, which are then built in parallel, each into its own
region of slots, and collapsed from where they were built.  `build_bvh_indexed` takes the
boxes and the slot rows straight from indexed vertices (a scene's primitives), so no triangle
soup is made.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import mmap
import sys
from dataclasses import dataclass

import numba
import numpy as np
from numba import njit, prange

from ._bvh4 import COL_CHILD, COL_COUNT, WIDE, WIDE_COLUMNS, aligned_empty, collapse_tree
from ._bvh_build import LEAF_SIZE, build_frontier, build_subtree, range_bounds
from ._kernels import SLOT_INPUT, WIDE_SLOT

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


@njit(cache=True, error_model="numpy", inline="always")
def _prepare_one(ax, ay, az, bx, by, bz, cx, cy, cz, boxes, status, t):
    """Status and box of triangle t with float64 corners a, b, c (see `prepare_triangles`)."""
    if not (abs(ax) < np.inf and abs(ay) < np.inf and abs(az) < np.inf
            and abs(bx) < np.inf and abs(by) < np.inf and abs(bz) < np.inf
            and abs(cx) < np.inf and abs(cy) < np.inf and abs(cz) < np.inf):
        status[t] = 1
        return
    e1x = bx - ax
    e1y = by - ay
    e1z = bz - az
    e2x = cx - ax
    e2y = cy - ay
    e2z = cz - az
    nx = e1y * e2z - e1z * e2y
    ny = e1z * e2x - e1x * e2z
    nz = e1x * e2y - e1y * e2x
    n2 = nx * nx + ny * ny + nz * nz
    l2 = max(e1x * e1x + e1y * e1y + e1z * e1z, e2x * e2x + e2y * e2y + e2z * e2z)
    # Zero area up to a few ulps of the longest edge: such a triangle can never be hit.
    if not n2 > (2.0 ** -50 * l2) ** 2:
        status[t] = 2
        return
    status[t] = 0
    _round_out(min(ax, bx, cx), max(ax, bx, cx), boxes, t, 0)
    _round_out(min(ay, by, cy), max(ay, by, cy), boxes, t, 1)
    _round_out(min(az, bz, cz), max(az, bz, cz), boxes, t, 2)


@njit(cache=True, error_model="numpy", inline="always")
def _round_out(lo, hi, boxes, t, k):
    """boxes[t, k], boxes[t, k + 3] = the float64 interval lo..hi in float32, rounded outward."""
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
def prepare_triangles(tris, boxes, status):
    """Per triangle of ``tris`` (float32 or float64 (T, 3, 3)): status 0 = usable, 1 = not
    finite, 2 = zero area; boxes (T, 6) float32 bounds rounded outward (only meaningful for
    status 0).  Arithmetic is float64 for either dtype, so float32 triangles and the same values
    in float64 give the same boxes and status."""
    for t in prange(tris.shape[0]):
        _prepare_one(np.float64(tris[t, 0, 0]), np.float64(tris[t, 0, 1]),
                     np.float64(tris[t, 0, 2]), np.float64(tris[t, 1, 0]),
                     np.float64(tris[t, 1, 1]), np.float64(tris[t, 1, 2]),
                     np.float64(tris[t, 2, 0]), np.float64(tris[t, 2, 1]),
                     np.float64(tris[t, 2, 2]), boxes, status, t)


@njit(cache=True, error_model="numpy", inline="always")
def _vertex(indices, t, v, last):
    """Vertex v of indexed triangle t, clipped to the last vertex (as np.take's mode="clip")."""
    i = np.int64(indices[t, v])
    return last if i > last else i


@njit(cache=True, error_model="numpy", parallel=True)
def prepare_indexed(positions, indices, row0, boxes, status):
    """`prepare_triangles` for the triangles ``indices`` (K, 3) of vertices ``positions``
    (V, 3) float32, written to rows row0 .. row0 + K of boxes and status: the same values as
    for the triangle soup of those rows, without the soup."""
    last = positions.shape[0] - 1
    for t in prange(indices.shape[0]):
        a = _vertex(indices, t, 0, last)
        b = _vertex(indices, t, 1, last)
        c = _vertex(indices, t, 2, last)
        _prepare_one(np.float64(positions[a, 0]), np.float64(positions[a, 1]),
                     np.float64(positions[a, 2]), np.float64(positions[b, 0]),
                     np.float64(positions[b, 1]), np.float64(positions[b, 2]),
                     np.float64(positions[c, 0]), np.float64(positions[c, 1]),
                     np.float64(positions[c, 2]), boxes, status, row0 + t)


@njit(cache=True, error_model="numpy", parallel=True)
def _scatter_indexed(positions, indices, row0, base, input_to_slot, slots):
    """slots[input_to_slot[row0 + t], 0:3] = the vertex rows of indexed triangle t, its corners
    ``indices[t]`` of ``positions`` (rows ``base`` .. of the BVH's vertex array; rows whose slot
    is -1, left out of the tree, are skipped)."""
    last = positions.shape[0] - 1
    for t in prange(indices.shape[0]):
        j = input_to_slot[row0 + t]
        if j < 0:
            continue
        for v in range(3):
            slots[j, v] = base + _vertex(indices, t, v, last)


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


_CHUNK_SLOTS = 4096   # slots per chunk of the soup's vertex merge (chunks run in parallel)
_WINDOW_SLOTS = 4     # a soup corner is merged with an equal corner of the 4 slots before it


@njit(cache=True, error_model="numpy", inline="always")
def _same_point(tris, s, w, src, v):
    """Whether corner w of triangle s and corner v of triangle src are the same bits (values
    equal, and a zero of the same sign: merging -0.0 with 0.0 could change a ray's answer)."""
    for k in range(3):
        a = tris[s, w, k]
        b = tris[src, v, k]
        if a != b or (a == 0.0 and np.copysign(1.0, a) != np.copysign(1.0, b)):
            return False
    return True


@njit(cache=True, error_model="numpy", inline="always")
def _earlier_corner(tris, source, first, j, v):
    """(slot, corner) of an earlier corner equal to corner v of slot j: one of slot j's own
    corners before v, or of the _WINDOW_SLOTS slots before j within its chunk (from
    ``first``); (-1, -1) when there is none."""
    src = source[j]
    for w in range(v):
        if _same_point(tris, src, w, src, v):
            return j, w
    for s in range(j - 1, max(first, j - _WINDOW_SLOTS) - 1, -1):
        for w in range(3):
            if _same_point(tris, source[s], w, src, v):
                return s, w
    return -1, -1


@njit(cache=True, error_model="numpy", parallel=True)
def _soup_vertex_counts(tris, source, counts):
    """counts[c] = the vertices chunk c of the slots (``_CHUNK_SLOTS`` each) needs: its
    corners less those `_earlier_corner` merges."""
    n = source.shape[0]
    for c in prange(counts.shape[0]):
        first = c * _CHUNK_SLOTS
        new = 0
        for j in range(first, min(n, first + _CHUNK_SLOTS)):
            for v in range(3):
                s, _ = _earlier_corner(tris, source, first, j, v)
                if s < 0:
                    new += 1
        counts[c] = new


@njit(cache=True, error_model="numpy", parallel=True)
def _gather_soup(tris, source, starts, verts, slots):
    """The slot rows of the (T, 3, 3) triangles tris[source[j]], j in slot order, and their
    vertices: chunk c's from row starts[c] of ``verts`` (float64, or float32 when the caller
    checked that the values are float32 numbers), a corner `_earlier_corner` finds sharing
    that corner's row."""
    n = source.shape[0]
    for c in prange(starts.shape[0]):
        first = c * _CHUNK_SLOTS
        row = starts[c]
        for j in range(first, min(n, first + _CHUNK_SLOTS)):
            src = source[j]
            for v in range(3):
                s, w = _earlier_corner(tris, source, first, j, v)
                if s >= 0:
                    slots[j, v] = slots[s, w]
                    continue
                for k in range(3):
                    verts[row, k] = tris[src, v, k]
                slots[j, v] = row
                row += 1
            slots[j, SLOT_INPUT] = src


@dataclass
class BVH:
    """A built 4-wide hierarchy (layout in `archwalk.walk._bvh4`).

    nodes:            float32 (W, 32) wide nodes, root 0; ``nodes_i`` is the same memory as int32.
    vertices:         (V, 3) C-contiguous, scene frame, metres: the corners of the hittable
                      triangles (and, when shared, whatever else the caller's array holds).
                      float32 when every coordinate is a float32 number (scene positions are
                      float32, so this is lossless; the kernels compute in float64 either way),
                      else float64.
    slots:            int32 (P, 4), one row per hittable triangle in leaf-slot order: the rows
                      of ``vertices`` of its 3 corners, then the caller's triangle index
                      (``slot_to_input``).
    depth:            wide nodes on the longest root-to-leaf path (sizes the traversal stacks).
    shares_vertices:  ``vertices`` is the caller's array (a scene's positions), not a copy made
                      for the BVH; `nbytes` leaves it out then.
    """

    nodes: np.ndarray
    vertices: np.ndarray
    slots: np.ndarray
    depth: int
    shares_vertices: bool = False

    @property
    def nodes_i(self) -> np.ndarray:
        return self.nodes.view(np.int32)

    @property
    def node_count(self) -> int:
        return int(self.nodes.shape[0])

    @property
    def slot_to_input(self) -> np.ndarray:
        """int32 (P,) the caller's triangle index of each slot (a view of ``slots``)."""
        return self.slots[:, SLOT_INPUT]

    @property
    def triangles(self) -> np.ndarray:
        """(P, 3, 3) the hittable triangles in leaf-slot order, in the vertices' dtype: a copy
        made on each call (the BVH itself holds no triangle array)."""
        return self.vertices[self.slots[:, :SLOT_INPUT]]

    @property
    def nbytes(self) -> int:
        """Bytes of the arrays the BVH made: nodes, slot rows and, unless shared, vertices."""
        own_vertices = 0 if self.shares_vertices else self.vertices.nbytes
        return self.nodes.nbytes + self.slots.nbytes + own_vertices

    def child_slots(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Every used child slot: (node (K,), link (K,) int32: wide node or first triangle slot,
        count (K,) int32: 0 inner, 1..LEAF_SIZE leaf, box (K, 6) float32 min xyz, max xyz)."""
        counts = self.nodes_i[:, COL_COUNT:COL_COUNT + WIDE]
        node, slot = np.nonzero(counts >= 0)
        box = np.stack([self.nodes[node, 4 * q + slot] for q in range(6)], axis=1)
        return (node, self.nodes_i[node, COL_CHILD + slot], counts[node, slot], box)


@dataclass
class BuiltBVH:
    """What `build_bvh` returns: the hierarchy and how many input triangles it left out."""

    bvh: BVH
    skipped_nonfinite: int
    skipped_degenerate: int


_INVERSE_STEPS = 8         # input rows of an indexed build per inverse: 1/_INVERSE_STEPS of them
_MASK_SLOTS = 64           # slots per bit mask of the input-row ranges they hold (`_range_masks`)


@njit(cache=True, error_model="numpy")
def _range_masks(slots, step, masks):
    """masks[b] = bit r // step set for every input row r (``slots[j, SLOT_INPUT]``) of the
    slots j of block b (_MASK_SLOTS slots each): which of the row ranges of ``step`` rows the
    block holds."""
    n = slots.shape[0]
    for b in range(masks.shape[0]):
        m = 0
        for j in range(b * _MASK_SLOTS, min(n, (b + 1) * _MASK_SLOTS)):
            m |= 1 << (slots[j, SLOT_INPUT] // step)
        masks[b] = m


@njit(cache=True, error_model="numpy")
def _invert_rows(slots, first_row, inverse, masks, bits):
    """inverse[r - first_row] = j for every slot j whose input row r (``slots[j, SLOT_INPUT]``)
    is one of the rows first_row .. first_row + len(inverse); -1 for the others.  Only the
    blocks of slots whose ``masks`` entry shares a bit with ``bits`` (`_range_masks`) are read:
    neighbours in the tree mostly come from a few primitives, so a block holds one range or
    two.  One thread: a parallel loop's start costs more than this pass where cores are busy."""
    m = inverse.shape[0]
    n = slots.shape[0]
    for r in range(m):
        inverse[r] = -1
    for b in range(masks.shape[0]):
        if masks[b] & bits:
            for j in range(b * _MASK_SLOTS, min(n, (b + 1) * _MASK_SLOTS)):
                r = np.int64(slots[j, SLOT_INPUT]) - first_row
                if 0 <= r < m:
                    inverse[r] = j


def _usable(boxes: np.ndarray, status: np.ndarray):
    """(boxes (P, 6) of the usable triangles, their input indices (P,) int32 or None when all
    are usable, non-finite count, zero-area count) from the per-triangle ``status``.  The boxes
    (the build's biggest temporary) are mapped on their own (`aligned_empty`), so that freeing
    them gives their memory back to the system: a block freed to malloc's heap below a live
    one stays resident."""
    nonfinite = int(np.count_nonzero(status == 1))
    degenerate = int(np.count_nonzero(status == 2))
    if nonfinite + degenerate == 0:
        return boxes, None, 0, 0
    keep = np.flatnonzero(status == 0).astype(np.int32)
    usable = aligned_empty((len(keep), 6), np.float32)
    np.take(boxes, keep, axis=0, out=usable)
    return usable, keep, nonfinite, degenerate


def _prepared_boxes(triangles: np.ndarray):
    """`_usable` for the triangle soup ``triangles`` (T, 3, 3)."""
    count = int(triangles.shape[0])
    boxes = aligned_empty((count, 6), np.float32)
    status = np.empty(count, np.uint8)
    if count:
        prepare_triangles(triangles, boxes, status)
    return _usable(boxes, status)


def _indexed_boxes(parts, count: int):
    """`_usable` for the indexed triangles of ``parts()`` (see `build_bvh_indexed`)."""
    boxes = aligned_empty((count, 6), np.float32)
    status = np.empty(count, np.uint8)
    for row0, positions, indices, _ in parts():
        if indices.shape[0]:
            prepare_indexed(positions, indices, row0, boxes, status)
    return _usable(boxes, status)


def _sparse_empty(shape: tuple, dtype) -> np.ndarray:
    """An uninitialised array on a private anonymous mapping of 4 KiB pages, without the
    huge-page hint numpy gives big arrays: a page is made resident only when written, so the
    binary tree's slots no subtree reaches (about 70 % of them: 2 reserved per triangle, about
    0.6 used) cost no memory."""
    dtype = np.dtype(dtype)
    nbytes = max(int(np.prod(shape, dtype=np.int64)) * dtype.itemsize, 1)
    buf = mmap.mmap(-1, nbytes, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS)
    return np.frombuffer(buf, np.uint8, count=int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
                         ).view(dtype).reshape(shape)


_FRONTIER_BATCHES = 8      # the deferred subtrees are built in about this many rounds


def _build_frontier_in_batches(boxes, idx, nb, ni, frontier, frontier_cb, used, depths) -> None:
    """`build_frontier` for the deferred subtrees ``frontier`` (node, start, end, depth) in
    rounds of consecutive box ranges of about 1/_FRONTIER_BATCHES of the boxes each, in box
    order; after each round the boxes before the next pending range are given back to the
    system (`_release_rows`): only a subtree's build reads its boxes, so the binary tree
    grows while the boxes shrink instead of on top of them (the boxes, 24 bytes a triangle,
    and the tree, about 25, were the peak of the collision build).  Each subtree is built
    into its own slot region by one thread, so the tree is the same whatever the rounds."""
    order = np.argsort(frontier[:, 1], kind="stable")
    sizes = frontier[:, 2] - frontier[:, 1]
    total = int(sizes.sum())
    threads = numba.get_num_threads()
    begin = 0
    while begin < len(order):
        end, rows = begin, 0
        while end < len(order) and (rows == 0 or rows * _FRONTIER_BATCHES < total):
            rows += int(sizes[order[end]])
            end += 1
        batch = order[begin:end]
        workers = _assign_tasks(sizes[batch], threads)
        tasks = np.where(workers >= 0, batch[np.clip(workers, 0, None)], -1)
        build_frontier(boxes, idx, nb, ni, frontier, frontier_cb, tasks, _TOP_SLOTS, used,
                       depths)
        begin = end
        done_below = int(frontier[order[begin], 1]) if begin < len(order) else len(boxes)
        _release_rows(boxes, done_below)


def _release_rows(array: np.ndarray, rows: int) -> None:
    """Give the whole pages of ``array[:rows]`` (C-contiguous, on a mapping of its own, see
    `aligned_empty`) back to the system: they read as zeros afterwards.  Nothing is done for
    an array on the heap, or where madvise is unavailable."""
    _release_range(array, 0, rows)


def _release_range(array: np.ndarray, first_row: int, stop_row: int) -> None:
    """Give the whole pages of ``array[first_row:stop_row]`` back to the system, as
    `_release_rows` does for the rows before ``stop_row``."""
    if _MADVISE is None or not _mapped(array) or stop_row <= first_row:
        return
    row_bytes = array.nbytes // max(len(array), 1)
    start = array.ctypes.data + first_row * row_bytes
    stop = array.ctypes.data + stop_row * row_bytes
    first = -(-start // mmap.PAGESIZE) * mmap.PAGESIZE
    last = stop // mmap.PAGESIZE * mmap.PAGESIZE
    if last > first:
        _MADVISE(ctypes.c_void_p(first), ctypes.c_size_t(last - first), _MADV_DONTNEED)


def _mapped(array: np.ndarray) -> bool:
    """Whether ``array`` views memory of an anonymous mapping (`aligned_empty`'s big arrays)."""
    while isinstance(array.base, np.ndarray):
        array = array.base
    base = array.base
    return isinstance(getattr(base, "obj", base), mmap.mmap)


def _madvise_function():
    if not sys.platform.startswith("linux"):
        return None
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        madvise = libc.madvise
    except (OSError, AttributeError):
        return None
    madvise.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_int]
    madvise.restype = ctypes.c_int
    return madvise


_MADVISE = _madvise_function()
_MADV_DONTNEED = 4         # Linux: private anonymous pages are dropped, zeros on next read


def _binary_tree(boxes: np.ndarray):
    """The binary tree over ``boxes`` (P, 6) (reordered in place): (node boxes (M, 6) float32,
    node links (M, 2) int32 as `archwalk.walk._bvh4.collapse` reads them, the boxes' original
    positions in their new order (P,) int32, depth, inner node count, regions).  Slots no
    subtree used are left untouched (never written, so the pages behind them are never made
    resident) and unreachable.  ``regions``: None for a tree built on one thread, else the
    slot regions the deferred subtrees were built in, in slot order: (first slot (R,), nodes
    used (R,), slots reserved (R,)) int64."""
    n = int(boxes.shape[0])
    # on a mapping of its own, so that `_move_into_column` can give it back as it copies it
    idx = aligned_empty((n,), np.int32)
    for start in range(0, n, _MOVE_ROWS):
        stop = min(n, start + _MOVE_ROWS)
        idx[start:stop] = np.arange(start, stop, dtype=np.int32)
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
    nb = _sparse_empty((slots, 6), np.float32)
    ni = _sparse_empty((slots, 2), np.int32)
    nb[0] = tmp[0:6]
    frontier = np.empty((max_front, 4), np.int64)
    frontier_cb = np.empty((max_front, 6), np.float32)
    top_used, depth, n_front = build_subtree(boxes, idx, 0, 0, n, 0, tmp[6:12].copy(), nb, ni,
                                             1, slot_limit, defer_below, frontier, frontier_cb)
    inner = (int(top_used) - 1) // 2          # each split takes a pair of slots
    regions = None
    if parallel and n_front > 0:
        used = np.zeros(n_front, np.int64)
        depths = np.zeros(n_front, np.int64)
        _build_frontier_in_batches(boxes, idx, nb, ni, frontier[:n_front],
                                   frontier_cb[:n_front], used, depths)
        depth = max(depth, int(depths.max()))
        inner += int(used.sum()) // 2
        order = np.argsort(frontier[:n_front, 1], kind="stable")
        starts = frontier[order, 1]
        regions = (_TOP_SLOTS + 2 * starts, used[order], 2 * (frontier[order, 2] - starts))
    # Each subtree's links are absolute slot numbers, so the collapse reads the regions where
    # they were built: no packing copy.
    return nb, ni, idx, int(depth), inner, regions


def _released_regions(nb: np.ndarray, ni: np.ndarray, regions) -> tuple:
    """`collapse_tree`'s (regions, release) for the binary tree (nb, ni) built in ``regions``
    (`_binary_tree`): a region's nodes are given back to the system (`_release_range`) once
    the collapse has read them all, so that the binary tree shrinks while the wide nodes grow
    instead of both being whole at the collapse's end.  (None, None) for a tree of one
    region."""
    if regions is None:
        return None, None
    first, used, reserved = regions

    def release(region: int) -> None:
        start = int(first[region])
        stop = start + int(reserved[region])
        _release_range(nb, start, stop)
        _release_range(ni, start, stop)

    return (first, used), release


def _built(prepared, store) -> BuiltBVH:
    """The BVH from ``prepared()`` (`_usable`'s tuple) and ``store([source])``: (vertices, slot
    rows (P, 4) int32, whether the vertices are shared) for the input rows ``source`` (P,) int32
    in slot order, handed over in a one-item list the store empties (so that it holds the only
    reference).  The boxes and the binary tree are released before the store is made, so
    they never coexist with it."""
    boxes, keep, nonfinite, degenerate = prepared()
    n = int(boxes.shape[0])
    if n == 0:
        empty = BVH(np.zeros((0, WIDE_COLUMNS), np.float32), np.zeros((0, 3), np.float32),
                    np.zeros((0, WIDE_SLOT), np.int32), 0)
        return BuiltBVH(empty, nonfinite, degenerate)
    nb, ni, idx, depth, inner, regions = _binary_tree(boxes)
    del boxes
    if keep is not None:
        # the input rows of the slots, in place of the boxes' positions among the usable
        # ones: no second array of 4 bytes a triangle, and ``keep`` is freed before the
        # collapse
        np.take(keep, idx, out=idx)
        del keep
    nodes, wide_depth = collapse_tree(nb, ni, depth, inner, *_released_regions(nb, ni, regions))
    del nb, ni
    # `store` takes the only reference to the slots' input rows (``source.pop()``), so that it
    # can free them once it has copied them into the slot rows
    source = [idx]
    del idx
    vertices, slots, shared = store(source)
    return BuiltBVH(BVH(nodes, vertices, slots, wide_depth, shared), nonfinite, degenerate)


def build_bvh(triangles: np.ndarray) -> BuiltBVH:
    """Build over the triangles ``triangles`` ((T, 3, 3) float32 or float64, scene frame,
    metres), leaving out those with a non-finite coordinate or zero area.  The vertices are
    the triangles' corners in slot order, a corner equal (bit for bit) to one of the few slots
    before it sharing that one's row (a soup says nothing of which corners are shared; these
    neighbours in the tree are where most shared ones are): float32 input as it is, float64
    input float32 when every coordinate is a float32 number, else float64."""
    def store(taken):
        source = taken.pop()
        if triangles.dtype == np.float32 or _inexact_in_float32(triangles, source) == 0:
            dtype = np.float32
        else:
            dtype = np.float64
        counts = np.empty(-(-len(source) // _CHUNK_SLOTS), np.int64)
        _soup_vertex_counts(triangles, source, counts)
        starts = np.concatenate(([0], np.cumsum(counts)[:-1]))
        vertices = aligned_empty((int(counts.sum()), 3), dtype)
        slots = aligned_empty((len(source), WIDE_SLOT), np.int32)
        _gather_soup(triangles, source, starts, vertices, slots)
        return vertices, slots, False

    return _built(lambda: _prepared_boxes(triangles), store)


_MOVE_ROWS = 1 << 20       # rows per step of `_move_into_column` (and of the build's first order)


def _move_into_column(source: np.ndarray, table: np.ndarray, column: int) -> None:
    """table[:, column] = source (P,), a step of rows at a time, each step's rows of ``source``
    given back to the system behind it (`_release_range`, for a mapped ``source``): the table
    grows while the source shrinks, instead of both being whole at once."""
    for start in range(0, len(source), _MOVE_ROWS):
        stop = min(len(source), start + _MOVE_ROWS)
        table[start:stop, column] = source[start:stop]
        _release_range(source, start, stop)


def _scatter_parts(parts, count: int, slots: np.ndarray) -> None:
    """The vertex rows of the slot rows ``slots`` (whose input column is filled) from the
    indexed triangles of ``parts`` (`build_bvh_indexed`'s, rows 0 .. count in order), through
    inverses of 1/_INVERSE_STEPS of the input rows at a time (`_invert_rows`), so the slots
    never coexist with a whole inverse of 4 bytes a row.  A range starts where a part does
    that the one inverted last does not hold, so only a part longer than a range is scattered
    in pieces (each piece a parallel kernel call)."""
    step = max(1, -(-count // _INVERSE_STEPS))
    cells = -(-count // step)
    inverse = aligned_empty((step,), np.int32)
    masks = np.empty(-(-len(slots) // _MASK_SLOTS), np.uint8)
    _range_masks(slots, step, masks)
    first = -step                 # ``inverse`` holds rows first .. first + step
    for row0, positions, indices, base in parts:
        lo, rows = 0, indices.shape[0]
        while lo < rows:
            if not first <= row0 + lo < first + step or (
                    row0 + rows > first + step and row0 + lo != first):
                first = row0 + lo
                bits = (1 << (first // step)) | (1 << min(cells - 1, (first + step - 1) // step))
                _invert_rows(slots, first, inverse, masks, np.uint8(bits))
            hi = min(rows, first + step - row0)
            _scatter_indexed(positions, indices[lo:hi], row0 + lo - first, base, inverse, slots)
            lo = hi


def build_bvh_indexed(vertices: np.ndarray, parts, count: int,
                      shares_vertices: bool = False) -> BuiltBVH:
    """`build_bvh` over ``count`` indexed triangles without their soup, their corners rows of
    ``vertices`` ((V, 3) float32 C-contiguous, V < 2**31, kept by the BVH as it is):
    ``parts()`` yields (first row, positions, indices (K, 3) uint32 C-contiguous, base) for
    rows first .. first + K, together covering rows 0 .. count, where ``positions`` is
    ``vertices[base:base + n]`` (a view) and the indices count from it (it is called twice: for
    the boxes and for the slot rows).  Builds exactly the tree, and gives exactly the
    triangles, that `build_bvh` gives for the soup of those rows.  ``shares_vertices``: the
    array is the caller's (`BVH.shares_vertices`)."""
    if vertices.shape[0] >= 2**31:
        raise ValueError(f"{vertices.shape[0]} vertices: slot rows index at most 2**31 - 1")

    def store(taken):
        source = taken.pop()
        slots = aligned_empty((len(source), WIDE_SLOT), np.int32)
        _move_into_column(source, slots, SLOT_INPUT)
        del source
        _scatter_parts(parts(), count, slots)
        return vertices, slots, shares_vertices

    return _built(lambda: _indexed_boxes(parts, count), store)

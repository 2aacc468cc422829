"""Collapse of the binary BVH of `archwalk.walk._bvh_build` into the 4-wide layout the kernels
in `archwalk.walk._kernels` traverse.

Each wide node takes up to 4 children: starting from a binary node's two children, the inner
child with the largest surface area is repeatedly replaced by its own two children until there
are 4 or only leaves remain.  A wide node is one 128-byte record, ``WIDE_COLUMNS`` float32 values
(two cache lines, 128-byte aligned), structure-of-arrays over its 4 child slots:

* columns 0-23: the children's boxes as min x[4], min y[4], min z[4], max x[4], max y[4],
  max z[4] (scene frame, metres, float32 rounded outward from the triangles, as in the binary
  tree); an empty slot has min = +inf and max = -inf, which no slab or overlap test enters;
* columns 24-27 (read as int32): an inner child's wide-node index, or a leaf child's first
  triangle slot;
* columns 28-31 (read as int32): 0 for an inner child, the triangle count (1..LEAF_SIZE) for a
  leaf child, -1 for an empty slot.

Nodes are in depth-first order (a node's first inner child follows it), so the top of a
path shares pages and the hardware prefetcher's adjacent lines.  Halving the tree depth halves the
chain of dependent cache misses a cold query waits on.
"""

from __future__ import annotations

import mmap

import numpy as np
from numba import njit

WIDE = 4
WIDE_COLUMNS = 32
COL_CHILD = 24
COL_COUNT = 28


@njit(cache=True, error_model="numpy", inline="always")
def _area(nb, x):
    dx = np.float64(nb[x, 3]) - np.float64(nb[x, 0])
    dy = np.float64(nb[x, 4]) - np.float64(nb[x, 1])
    dz = np.float64(nb[x, 5]) - np.float64(nb[x, 2])
    return dx * dy + dy * dz + dz * dx


@njit(cache=True, error_model="numpy")
def collapse(nb, ni, depth_bound, out, out_i):
    """Collapse the binary tree (``nb`` (M, 6) float32 boxes, ``ni`` (M, 2) int32: a leaf's
    (first, count >= 1), an inner node's (left, 0) with right = left + 1; root 0) into wide
    nodes.  With ``out`` of shape (0, 32) only counts; otherwise fills ``out`` (float32) and its
    int32 view ``out_i``.  ``depth_bound`` is the binary tree's depth (sizes the stack).
    Returns (wide node count, wide depth: nodes on the longest root-to-leaf path)."""
    write = out.shape[0] > 0
    inf = np.float32(np.inf)
    if ni[0, 1] > 0:
        # The whole tree is one leaf: a root with that leaf as its only child.
        if write:
            for c in range(WIDE):
                for k in range(3):
                    out[0, 4 * k + c] = nb[0, k] if c == 0 else inf
                    out[0, 12 + 4 * k + c] = nb[0, k + 3] if c == 0 else -inf
                out_i[0, COL_CHILD + c] = ni[0, 0] if c == 0 else 0
                out_i[0, COL_COUNT + c] = ni[0, 1] if c == 0 else -1
        return 1, 1
    cap = 4 * (depth_bound + 2)
    st = np.empty((cap, 4), np.int64)     # (binary node, parent wide node, slot, depth)
    st[0, 0] = 0
    st[0, 1] = -1
    st[0, 2] = 0
    st[0, 3] = 1
    sp = 1
    ch = np.empty(WIDE, np.int64)
    count = 0
    max_depth = 0
    while sp > 0:
        sp -= 1
        b = st[sp, 0]
        parent = st[sp, 1]
        slot = st[sp, 2]
        depth = st[sp, 3]
        w = count
        count += 1
        if depth > max_depth:
            max_depth = depth
        if write and parent >= 0:
            out_i[parent, COL_CHILD + slot] = w
        ch[0] = ni[b, 0]
        ch[1] = ni[b, 0] + 1
        k = 2
        while k < WIDE:
            best = -1
            best_a = -1.0
            for c in range(k):
                x = ch[c]
                if ni[x, 1] == 0:
                    a = _area(nb, x)
                    if a > best_a:
                        best_a = a
                        best = c
            if best < 0:
                break
            x = ch[best]
            ch[best] = ni[x, 0]
            ch[k] = ni[x, 0] + 1
            k += 1
        # Push inner children last-first so the first one is laid out right after this node.
        for c in range(k - 1, -1, -1):
            x = ch[c]
            if ni[x, 1] == 0:
                st[sp, 0] = x
                st[sp, 1] = w
                st[sp, 2] = c
                st[sp, 3] = depth + 1
                sp += 1
        if not write:
            continue
        for c in range(WIDE):
            if c < k:
                x = ch[c]
                for q in range(3):
                    out[w, 4 * q + c] = nb[x, q]
                    out[w, 12 + 4 * q + c] = nb[x, q + 3]
                if ni[x, 1] > 0:
                    out_i[w, COL_CHILD + c] = ni[x, 0]
                    out_i[w, COL_COUNT + c] = ni[x, 1]
                else:
                    out_i[w, COL_COUNT + c] = 0     # the child index is set when it is laid out
            else:
                for q in range(3):
                    out[w, 4 * q + c] = inf
                    out[w, 12 + 4 * q + c] = -inf
                out_i[w, COL_CHILD + c] = 0
                out_i[w, COL_COUNT + c] = -1
    return count, max_depth


_HUGE = 2 << 20            # transparent huge page size on x86-64 Linux
_HUGE_MIN = 1 << 20        # arrays from this size get huge pages where the OS offers them


def aligned_empty(shape: tuple, dtype, align: int = 128) -> np.ndarray:
    """An uninitialised C-contiguous array starting on an ``align``-byte boundary.  Big ones are
    mapped on their own and marked MADV_HUGEPAGE: a query touches ~100 random nodes and leaves,
    and on 4 KiB pages each one also costs a TLB miss (a page walk, slow in a VM); numpy's
    own huge-page hint is lost when the allocator serves a big array from the heap."""
    dtype = np.dtype(dtype)
    nbytes = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
    if nbytes >= _HUGE_MIN and hasattr(mmap, "MADV_HUGEPAGE"):
        buf = mmap.mmap(-1, nbytes + _HUGE, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS)
        flat = np.frombuffer(buf, np.uint8)
        shift = -flat.ctypes.data % _HUGE
        try:
            buf.madvise(mmap.MADV_HUGEPAGE, shift, nbytes)
        except OSError:            # a kernel without THP: plain pages, same array
            pass
    else:
        flat = np.empty(nbytes + align, np.uint8)
        shift = -flat.ctypes.data % align
    return flat[shift:shift + nbytes].view(dtype).reshape(shape)


def wide_storage(count: int) -> np.ndarray:
    """(count, 32) float32 rows, each starting on a 128-byte boundary (one node = two whole
    cache lines, the pair the adjacent-line prefetcher fetches together)."""
    return aligned_empty((count, WIDE_COLUMNS), np.float32)


def collapse_tree(nb: np.ndarray, ni: np.ndarray, depth: int,
                  inner: int | None = None) -> tuple[np.ndarray, int]:
    """The wide nodes (float32 (W, 32), see the module docstring) and the wide depth of a
    binary tree (``nb`` (M, 6) float32 boxes, ``ni`` (M, 2) int32 links, binary ``depth``).
    ``inner``: the binary tree's inner node count when known, an upper bound of W (each wide
    node opens a distinct inner node): the nodes are then written in one pass into storage of
    that many rows, whose rows past W are never written (so never made resident), instead of a
    counting pass first."""
    nb = np.ascontiguousarray(nb)
    ni = np.ascontiguousarray(ni)
    if inner is None:
        empty = np.zeros((0, WIDE_COLUMNS), np.float32)
        count, _ = collapse(nb, ni, depth, empty, empty.view(np.int32))
        out = wide_storage(count)
    else:
        out = wide_storage(max(int(inner), 1))
    count, wide_depth = collapse(nb, ni, depth, out, out.view(np.int32))
    return out[:count], int(wide_depth)

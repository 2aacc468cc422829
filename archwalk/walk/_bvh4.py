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


@njit(cache=True, error_model="numpy", inline="always")
def _region_of(region_first, x):
    """The region (index into the ascending ``region_first``) holding binary node x, or -1 for
    a node of the top, below the first region."""
    if region_first.shape[0] == 0 or x < region_first[0]:
        return -1
    lo = 0
    hi = region_first.shape[0]
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if region_first[mid] <= x:
            lo = mid
        else:
            hi = mid
    return lo


@njit(cache=True, error_model="numpy", inline="always")
def _consume(region_first, remaining, finished, n_fin, x):
    """Count binary node x as read for the last time (nothing for a node of the top); a region
    whose nodes are all read is appended to ``finished``.  Returns the new count of
    ``finished``."""
    f = _region_of(region_first, x)
    if f < 0:
        return n_fin
    remaining[f] -= 1
    if remaining[f] == 0:
        finished[n_fin] = f
        n_fin += 1
    return n_fin


@njit(cache=True, error_model="numpy")
def collapse(nb, ni, out, out_i, st, state, region_first, remaining, finished, stop_nodes):
    """Collapse the binary tree (``nb`` (M, 6) float32 boxes, ``ni`` (M, 2) int32: a leaf's
    (first, count >= 1), an inner node's (left, 0) with right = left + 1; root 0) into wide
    nodes, or go on with a collapse that returned early.  With ``out`` of shape (0, 32) only
    counts; otherwise fills ``out`` (float32) and its int32 view ``out_i``.

    ``st``: the depth-first stack, int64 (4 * (binary depth + 2), 5), kept between calls;
    ``state``: int64 [stack size, wide nodes so far, wide depth so far, started], zeros for a
    new collapse.  The tree's nodes below the top may lie in regions (``region_first``
    ascending first slots, ``remaining`` their node counts, counted down here; empty arrays
    for none): each region's nodes are descendants of one node of the top.  Once the last node
    of a region has been read its index is written to ``finished``; once some region has
    finished and the call has read ``stop_nodes`` nodes or more it returns, so that the caller
    can give the finished regions' memory back before it calls again.  Returns the count written
    to ``finished``; the collapse is over when state[0] is 0."""
    write = out.shape[0] > 0
    inf = np.float32(np.inf)
    n_fin = 0
    if state[3] == 0:
        state[3] = 1
        if ni[0, 1] > 0:
            # The whole tree is one leaf: a root with that leaf as its only child.
            if write:
                for c in range(WIDE):
                    for k in range(3):
                        out[0, 4 * k + c] = nb[0, k] if c == 0 else inf
                        out[0, 12 + 4 * k + c] = nb[0, k + 3] if c == 0 else -inf
                    out_i[0, COL_CHILD + c] = ni[0, 0] if c == 0 else 0
                    out_i[0, COL_COUNT + c] = ni[0, 1] if c == 0 else -1
            state[0] = 0
            state[1] = 1
            state[2] = 1
            return 0
        st[0, 0] = 0
        st[0, 1] = -1
        st[0, 2] = 0
        st[0, 3] = 1
        st[0, 4] = -1
        state[0] = 1
    sp = state[0]
    count = state[1]
    max_depth = state[2]
    ch = np.empty(WIDE, np.int64)
    opened = np.empty(WIDE, np.int64)
    done_nodes = 0
    while sp > 0:
        sp -= 1
        b = st[sp, 0]
        parent = st[sp, 1]
        slot = st[sp, 2]
        depth = st[sp, 3]
        region = st[sp, 4]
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
            opened[k - 2] = x
            ch[best] = ni[x, 0]
            ch[k] = ni[x, 0] + 1
            k += 1
        # Push inner children last-first so the first one is laid out right after this node.
        leaves = 0
        for c in range(k - 1, -1, -1):
            x = ch[c]
            if ni[x, 1] == 0:
                st[sp, 0] = x
                st[sp, 1] = w
                st[sp, 2] = c
                st[sp, 3] = depth + 1
                st[sp, 4] = region if region >= 0 else _region_of(region_first, x)
                sp += 1
            else:
                leaves += 1
        if write:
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
        if region_first.shape[0] == 0:
            continue
        # What this node read for the last time: itself, the nodes it opened, its leaves (an
        # inner child is read again when it is popped).  Below the top they are all of its
        # own region: one count for them all.
        done_nodes += k - 1 + leaves
        if region >= 0:
            remaining[region] -= k - 1 + leaves
            if remaining[region] == 0:
                finished[n_fin] = region
                n_fin += 1
        else:
            n_fin = _consume(region_first, remaining, finished, n_fin, b)
            for c in range(k - 2):
                n_fin = _consume(region_first, remaining, finished, n_fin, opened[c])
            for c in range(k):
                if ni[ch[c], 1] > 0:
                    n_fin = _consume(region_first, remaining, finished, n_fin, ch[c])
        if n_fin > 0 and done_nodes >= stop_nodes:
            break
    state[0] = sp
    state[1] = count
    state[2] = max_depth
    return n_fin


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


_RELEASE_STEPS = 32        # a collapse over regions stops about this many times to give them back


def collapse_tree(nb: np.ndarray, ni: np.ndarray, depth: int, inner: int | None = None,
                  regions: tuple[np.ndarray, np.ndarray] | None = None,
                  release=None) -> tuple[np.ndarray, int]:
    """The wide nodes (float32 (W, 32), see the module docstring) and the wide depth of a
    binary tree (``nb`` (M, 6) float32 boxes, ``ni`` (M, 2) int32 links, binary ``depth``).
    ``inner``: the binary tree's inner node count when known, an upper bound of W (each wide
    node opens a distinct inner node): the nodes are then written in one pass into storage of
    that many rows, whose rows past W are never written (so never made resident), instead of a
    counting pass first.  ``regions``: (first slot (R,), node count (R,)) of subtrees built in
    slot regions of their own, below the top of the tree (`archwalk.walk.bvh`); ``release(r)``
    is then called for each region r once the collapse has read all of its nodes, while it goes
    on with the others, so that the binary tree can be given back as the wide nodes grow."""
    nb = np.ascontiguousarray(nb)
    ni = np.ascontiguousarray(ni)
    if inner is None:
        empty = np.zeros((0, WIDE_COLUMNS), np.float32)
        count, _ = _collapse(nb, ni, depth, empty, None, None)
        out = wide_storage(count)
    else:
        out = wide_storage(max(int(inner), 1))
    count, wide_depth = _collapse(nb, ni, depth, out, regions, release)
    return out[:count], int(wide_depth)


def _collapse(nb, ni, depth, out, regions, release) -> tuple[int, int]:
    """`collapse` to the end, calling ``release`` for the regions it finishes (see
    `collapse_tree`).  Returns (wide node count, wide depth)."""
    if regions is None or release is None or not out.shape[0]:
        first = np.zeros(0, np.int64)
        remaining = np.zeros(0, np.int64)
        stop_nodes = ni.shape[0]
    else:
        first = np.ascontiguousarray(regions[0], dtype=np.int64)
        remaining = np.array(regions[1], dtype=np.int64)
        stop_nodes = max(1, int(remaining.sum()) // _RELEASE_STEPS)
    finished = np.empty(len(first), np.int64)
    stack = np.empty((4 * (depth + 2), 5), np.int64)
    state = np.zeros(4, np.int64)
    out_i = out.view(np.int32)
    while True:
        n_fin = collapse(nb, ni, out, out_i, stack, state, first, remaining, finished,
                         stop_nodes)
        for r in finished[:n_fin]:
            release(int(r))
        if state[0] == 0:
            return int(state[1]), int(state[2])

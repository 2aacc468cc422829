"""Numba kernels that build the BVH of `archwalk.walk.bvh`: binned SAH (16 bins, 3 axes, a
strided sample of at most 4096 triangles per node), in-place partition, and the parallel build
of the subtrees below the serial top levels.  Boxes are float32, already rounded outward, so every
union computed here is exact and every node box contains its triangles.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

LEAF_SIZE = 4
N_BINS = 16
_BIN_SAMPLES = 4096        # triangles binned per node at most (a strided sample of bigger nodes)

@njit(cache=True, error_model="numpy", inline="always")
def _half_area(x0, y0, z0, x1, y1, z1):
    dx = x1 - x0
    dy = y1 - y0
    dz = z1 - z0
    return dx * dy + dy * dz + dz * dx


@njit(cache=True, error_model="numpy", inline="always")
def _bin_of(boxes, i, k, c_min, scale, n_bins):
    """Bin of triangle i on axis k: the same arithmetic as the binning (`_bin_index`), so the
    partition puts every triangle on the side its bin was counted on."""
    return _bin_index(boxes[i, k] + boxes[i, k + 3], c_min, scale, n_bins)


@njit(cache=True, error_model="numpy", inline="always")
def _bin_index(c, c_min, scale, n_bins):
    """`_bin_of` for a doubled centroid coordinate ``c`` (float32) already read."""
    b = int((c - c_min) * scale)
    if b < 0:
        return 0
    if b >= n_bins:
        return n_bins - 1
    return b


@njit(cache=True, error_model="numpy", inline="always")
def _bin_add(cnt, bb, k, b, x0, y0, z0, x1, y1, z1):
    """Count a triangle with box (x0, y0, z0)-(x1, y1, z1) in bin b of axis k."""
    cnt[k, b] += 1
    bb[k, b, 0] = min(bb[k, b, 0], x0)
    bb[k, b, 1] = min(bb[k, b, 1], y0)
    bb[k, b, 2] = min(bb[k, b, 2], z0)
    bb[k, b, 3] = max(bb[k, b, 3], x1)
    bb[k, b, 4] = max(bb[k, b, 4], y1)
    bb[k, b, 5] = max(bb[k, b, 5], z1)


@njit(cache=True, error_model="numpy")
def range_bounds(boxes, start, end, out):
    """Box and doubled-centroid bounds of boxes[start:end] into out[0:6], out[6:12]."""
    for k in range(6):
        out[k] = np.inf if k < 3 else -np.inf
        out[6 + k] = np.inf if k < 3 else -np.inf
    for i in range(start, end):
        for k in range(3):
            lo = boxes[i, k]
            hi = boxes[i, k + 3]
            c = lo + hi
            if lo < out[k]:
                out[k] = lo
            if hi > out[k + 3]:
                out[k + 3] = hi
            if c < out[6 + k]:
                out[6 + k] = c
            if c > out[9 + k]:
                out[9 + k] = c


@njit(cache=True, error_model="numpy", inline="always")
def _swap(boxes, idx, i, j):
    for q in range(6):
        tv = boxes[i, q]
        boxes[i, q] = boxes[j, q]
        boxes[j, q] = tv
    ti = idx[i]
    idx[i] = idx[j]
    idx[j] = ti


@njit(cache=True, error_model="numpy")
def _side_bounds(boxes, s, e, nb, node, cb):
    """The exact box of boxes[s:e] into nb[node] and its doubled-centroid bounds into cb."""
    # The bounds live in scalars (registers): an array would be reloaded after every update.
    inf = np.float32(np.inf)
    bx0 = by0 = bz0 = cx0 = cy0 = cz0 = inf
    bx1 = by1 = bz1 = cx1 = cy1 = cz1 = -inf
    for m in range(s, e):
        x0 = boxes[m, 0]
        y0 = boxes[m, 1]
        z0 = boxes[m, 2]
        x1 = boxes[m, 3]
        y1 = boxes[m, 4]
        z1 = boxes[m, 5]
        bx0 = min(bx0, x0)
        by0 = min(by0, y0)
        bz0 = min(bz0, z0)
        bx1 = max(bx1, x1)
        by1 = max(by1, y1)
        bz1 = max(bz1, z1)
        cx0 = min(cx0, x0 + x1)
        cy0 = min(cy0, y0 + y1)
        cz0 = min(cz0, z0 + z1)
        cx1 = max(cx1, x0 + x1)
        cy1 = max(cy1, y0 + y1)
        cz1 = max(cz1, z0 + z1)
    nb[node, 0] = bx0
    nb[node, 1] = by0
    nb[node, 2] = bz0
    nb[node, 3] = bx1
    nb[node, 4] = by1
    nb[node, 5] = bz1
    cb[0] = cx0
    cb[1] = cy0
    cb[2] = cz0
    cb[3] = cx1
    cb[4] = cy1
    cb[5] = cz1


@njit(cache=True, error_model="numpy", inline="always")
def _partition(boxes, idx, s, e, k, c_min, scale, split, n_bins, nb, left, cb_l, cb_r):
    """Move the triangles of boxes[s:e] whose bin on axis k is <= split to the front (Hoare:
    only misplaced pairs are swapped); write the two sides' exact boxes to nb[left],
    nb[left + 1] and their doubled-centroid bounds to cb_l, cb_r.  Returns the first index of
    the right side."""
    i = s
    j = e - 1
    while True:
        while i <= j and _bin_of(boxes, i, k, c_min, scale, n_bins) <= split:
            i += 1
        while i <= j and _bin_of(boxes, j, k, c_min, scale, n_bins) > split:
            j -= 1
        if i >= j:
            break
        _swap(boxes, idx, i, j)
        i += 1
        j -= 1
    # One pass per side for the bounds, after the swaps: each box is read once more, from
    # cache, instead of growing two sets of bounds inside the branchy loops above.
    _side_bounds(boxes, s, i, nb, left, cb_l)
    _side_bounds(boxes, i, e, nb, left + 1, cb_r)
    return i


@njit(cache=True, error_model="numpy", inline="always")
def _best_split(boxes, s, e, cb, cnt, bb, r_area, r_cnt, scales):
    """Binned SAH over the three axes for boxes[s:e] with doubled-centroid bounds cb.  Returns
    (axis, last bin of the left side, bins used); axis -1 when no split separates anything.
    ``scales`` receives each axis's bin scale (0 for an axis with no centroid extent)."""
    n = e - s
    # Binning pass over all three axes at once, on at most ~_BIN_SAMPLES evenly spaced
    # triangles: the split of a big node is as good from a sample, and the children's exact
    # bounds come from the partition pass below.
    step = max(1, n // _BIN_SAMPLES)
    # Small nodes get fewer bins: the sweep below costs O(bins) per node.
    n_bins = min(N_BINS, n)
    for k in range(3):
        for b in range(n_bins):
            cnt[k, b] = 0
            for q in range(3):
                bb[k, b, q] = np.inf
                bb[k, b, q + 3] = -np.inf
    for k in range(3):
        scales[k] = 0.0
        ext = np.float64(cb[k + 3]) - np.float64(cb[k])
        if ext > 0.0:
            scales[k] = n_bins * (1.0 - 1e-6) / ext
    # The box, bin origins and scales live in scalars: LLVM cannot tell the bin arrays from the
    # inputs, so values read through an array would be read again after every bin update.
    ox = np.float64(cb[0])
    oy = np.float64(cb[1])
    oz = np.float64(cb[2])
    sx = scales[0]
    sy = scales[1]
    sz = scales[2]
    for i in range(s, e, step):
        x0 = boxes[i, 0]
        y0 = boxes[i, 1]
        z0 = boxes[i, 2]
        x1 = boxes[i, 3]
        y1 = boxes[i, 4]
        z1 = boxes[i, 5]
        if sx != 0.0:
            _bin_add(cnt, bb, 0, _bin_index(x0 + x1, ox, sx, n_bins), x0, y0, z0, x1, y1, z1)
        if sy != 0.0:
            _bin_add(cnt, bb, 1, _bin_index(y0 + y1, oy, sy, n_bins), x0, y0, z0, x1, y1, z1)
        if sz != 0.0:
            _bin_add(cnt, bb, 2, _bin_index(z0 + z1, oz, sz, n_bins), x0, y0, z0, x1, y1, z1)
    best_cost = np.inf
    best_k = -1
    best_s = -1
    for k in range(3):
        if scales[k] == 0.0:
            continue
        x0 = y0 = z0 = np.inf
        x1 = y1 = z1 = -np.inf
        c = 0
        for b in range(n_bins - 1, -1, -1):
            x0 = min(x0, bb[k, b, 0])
            y0 = min(y0, bb[k, b, 1])
            z0 = min(z0, bb[k, b, 2])
            x1 = max(x1, bb[k, b, 3])
            y1 = max(y1, bb[k, b, 4])
            z1 = max(z1, bb[k, b, 5])
            c += cnt[k, b]
            r_cnt[b] = c
            r_area[b] = _half_area(x0, y0, z0, x1, y1, z1) if c > 0 else 0.0
        x0 = y0 = z0 = np.inf
        x1 = y1 = z1 = -np.inf
        c = 0
        for b in range(n_bins - 1):
            x0 = min(x0, bb[k, b, 0])
            y0 = min(y0, bb[k, b, 1])
            z0 = min(z0, bb[k, b, 2])
            x1 = max(x1, bb[k, b, 3])
            y1 = max(y1, bb[k, b, 4])
            z1 = max(z1, bb[k, b, 5])
            c += cnt[k, b]
            if c == 0 or r_cnt[b + 1] == 0:
                continue
            cost = _half_area(x0, y0, z0, x1, y1, z1) * c + r_area[b + 1] * r_cnt[b + 1]
            if cost < best_cost:
                best_cost = cost
                best_k = k
                best_s = b
    return best_k, best_s, n_bins


@njit(cache=True, error_model="numpy")
def build_subtree(boxes, idx, root, start, end, depth0, cb_root, nb, ni, next_slot, slot_limit,
                   defer_below, frontier, frontier_cb):
    """Build the subtree under node ``root`` (whose bounds are already in nb[root]) over
    boxes[start:end], allocating child pairs from ``next_slot``.  Tasks smaller than
    ``defer_below`` (or any task once the slots run short) are written to ``frontier`` instead
    (node, start, end, depth) for a later parallel pass.  Reorders boxes and idx in place.
    Returns (next free slot, deepest depth, frontier count)."""
    n_bins = N_BINS
    cnt = np.zeros((3, n_bins), np.int64)
    bb = np.empty((3, n_bins, 6), np.float32)
    r_area = np.empty(n_bins, np.float64)
    r_cnt = np.empty(n_bins, np.int64)
    tmp = np.empty(12, np.float32)
    cb = np.empty(6, np.float32)
    cb_l = np.empty(6, np.float32)
    cb_r = np.empty(6, np.float32)
    scales = np.zeros(3)
    cap = 64
    st_i = np.empty((cap, 4), np.int64)
    st_c = np.empty((cap, 6), np.float32)
    st_i[0, 0] = root
    st_i[0, 1] = start
    st_i[0, 2] = end
    st_i[0, 3] = depth0
    for q in range(6):
        st_c[0, q] = cb_root[q]
    sp = 1
    max_depth = depth0
    n_front = 0
    while sp > 0:
        sp -= 1
        node = st_i[sp, 0]
        s = st_i[sp, 1]
        e = st_i[sp, 2]
        depth = st_i[sp, 3]
        for q in range(6):
            cb[q] = st_c[sp, q]
        n = e - s
        if depth > max_depth:
            max_depth = depth
        if n <= LEAF_SIZE:
            ni[node, 0] = s
            ni[node, 1] = n
            continue
        if n < defer_below or next_slot + 2 > slot_limit:
            frontier[n_front, 0] = node
            frontier[n_front, 1] = s
            frontier[n_front, 2] = e
            frontier[n_front, 3] = depth
            for q in range(6):
                frontier_cb[n_front, q] = cb[q]
            n_front += 1
            continue
        best_k, best_s, n_bins = _best_split(boxes, s, e, cb, cnt, bb, r_area, r_cnt, scales)
        left = next_slot
        next_slot += 2
        ni[node, 0] = left
        ni[node, 1] = 0
        if best_k < 0:
            # Every centroid coincides: split by count; both halves keep the same centroid box.
            mid = s + n // 2
            range_bounds(boxes, s, mid, tmp)
            for q in range(6):
                nb[left, q] = tmp[q]
            range_bounds(boxes, mid, e, tmp)
            for q in range(6):
                nb[left + 1, q] = tmp[q]
                cb_l[q] = cb[q]
                cb_r[q] = cb[q]
        else:
            mid = _partition(boxes, idx, s, e, best_k, np.float64(cb[best_k]), scales[best_k],
                             best_s, n_bins, nb, left, cb_l, cb_r)
        if sp + 2 > cap:
            cap *= 2
            st_i2 = np.empty((cap, 4), np.int64)
            st_c2 = np.empty((cap, 6), np.float32)
            for m in range(sp):
                for q in range(4):
                    st_i2[m, q] = st_i[m, q]
                for q in range(6):
                    st_c2[m, q] = st_c[m, q]
            st_i = st_i2
            st_c = st_c2
        # Push right first so the left subtree is built (and laid out) next.
        st_i[sp, 0] = left + 1
        st_i[sp, 1] = mid
        st_i[sp, 2] = e
        st_i[sp, 3] = depth + 1
        for q in range(6):
            st_c[sp, q] = cb_r[q]
        sp += 1
        st_i[sp, 0] = left
        st_i[sp, 1] = s
        st_i[sp, 2] = mid
        st_i[sp, 3] = depth + 1
        for q in range(6):
            st_c[sp, q] = cb_l[q]
        sp += 1
    return next_slot, max_depth, n_front


@njit(cache=True, error_model="numpy", parallel=True)
def build_frontier(boxes, idx, nb, ni, frontier, frontier_cb, worker_tasks, region_base, used,
                    depths):
    """Build every deferred subtree, each into its own slot region; worker w builds the tasks
    listed in worker_tasks[w] (-1 = none), so the split between threads is chosen by the caller."""
    dummy_f = np.empty((1, 4), np.int64)
    dummy_c = np.empty((1, 6), np.float32)
    for w in prange(worker_tasks.shape[0]):
        for m in range(worker_tasks.shape[1]):
            f = worker_tasks[w, m]
            if f < 0:
                break
            s = frontier[f, 1]
            e = frontier[f, 2]
            base = region_base + 2 * s
            nxt, dep, _ = build_subtree(boxes, idx, frontier[f, 0], s, e, frontier[f, 3],
                                         frontier_cb[f], nb, ni, base, base + 2 * (e - s), 0,
                                         dummy_f, dummy_c)
            used[f] = nxt - base
            depths[f] = dep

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
    b = int(((boxes[i, k] + boxes[i, k + 3]) - c_min) * scale)
    if b < 0:
        return 0
    if b >= n_bins:
        return n_bins - 1
    return b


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


@njit(cache=True, error_model="numpy")
def _partition(boxes, idx, s, e, k, c_min, scale, split, n_bins, nb, left, cb_l, cb_r):
    """Move the triangles of boxes[s:e] whose bin on axis k is <= split to the front; write the
    two sides' exact boxes to nb[left], nb[left + 1] and their doubled-centroid bounds to cb_l,
    cb_r.  Returns the first index of the right side."""
    inf = np.float32(np.inf)
    lx0 = ly0 = lz0 = rx0 = ry0 = rz0 = inf
    lx1 = ly1 = lz1 = rx1 = ry1 = rz1 = -inf
    lcx0 = lcy0 = lcz0 = rcx0 = rcy0 = rcz0 = inf
    lcx1 = lcy1 = lcz1 = rcx1 = rcy1 = rcz1 = -inf
    i = s
    j = e - 1
    while i <= j:
        if _bin_of(boxes, i, k, c_min, scale, n_bins) <= split:
            m = i
            i += 1
            lx0 = min(lx0, boxes[m, 0])
            ly0 = min(ly0, boxes[m, 1])
            lz0 = min(lz0, boxes[m, 2])
            lx1 = max(lx1, boxes[m, 3])
            ly1 = max(ly1, boxes[m, 4])
            lz1 = max(lz1, boxes[m, 5])
            cx = boxes[m, 0] + boxes[m, 3]
            cy = boxes[m, 1] + boxes[m, 4]
            cz = boxes[m, 2] + boxes[m, 5]
            lcx0 = min(lcx0, cx)
            lcy0 = min(lcy0, cy)
            lcz0 = min(lcz0, cz)
            lcx1 = max(lcx1, cx)
            lcy1 = max(lcy1, cy)
            lcz1 = max(lcz1, cz)
        else:
            for q in range(6):
                tv = boxes[i, q]
                boxes[i, q] = boxes[j, q]
                boxes[j, q] = tv
            ti = idx[i]
            idx[i] = idx[j]
            idx[j] = ti
            m = j
            j -= 1
            rx0 = min(rx0, boxes[m, 0])
            ry0 = min(ry0, boxes[m, 1])
            rz0 = min(rz0, boxes[m, 2])
            rx1 = max(rx1, boxes[m, 3])
            ry1 = max(ry1, boxes[m, 4])
            rz1 = max(rz1, boxes[m, 5])
            cx = boxes[m, 0] + boxes[m, 3]
            cy = boxes[m, 1] + boxes[m, 4]
            cz = boxes[m, 2] + boxes[m, 5]
            rcx0 = min(rcx0, cx)
            rcy0 = min(rcy0, cy)
            rcz0 = min(rcz0, cz)
            rcx1 = max(rcx1, cx)
            rcy1 = max(rcy1, cy)
            rcz1 = max(rcz1, cz)
    nb[left, 0] = lx0
    nb[left, 1] = ly0
    nb[left, 2] = lz0
    nb[left, 3] = lx1
    nb[left, 4] = ly1
    nb[left, 5] = lz1
    nb[left + 1, 0] = rx0
    nb[left + 1, 1] = ry0
    nb[left + 1, 2] = rz0
    nb[left + 1, 3] = rx1
    nb[left + 1, 4] = ry1
    nb[left + 1, 5] = rz1
    cb_l[0] = lcx0
    cb_l[1] = lcy0
    cb_l[2] = lcz0
    cb_l[3] = lcx1
    cb_l[4] = lcy1
    cb_l[5] = lcz1
    cb_r[0] = rcx0
    cb_r[1] = rcy0
    cb_r[2] = rcz0
    cb_r[3] = rcx1
    cb_r[4] = rcy1
    cb_r[5] = rcz1
    return i


@njit(cache=True, error_model="numpy")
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
    for i in range(s, e, step):
        for k in range(3):
            if scales[k] == 0.0:
                continue
            b = _bin_of(boxes, i, k, np.float64(cb[k]), scales[k], n_bins)
            cnt[k, b] += 1
            for q in range(3):
                if boxes[i, q] < bb[k, b, q]:
                    bb[k, b, q] = boxes[i, q]
                if boxes[i, q + 3] > bb[k, b, q + 3]:
                    bb[k, b, q + 3] = boxes[i, q + 3]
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


@njit(cache=True, error_model="numpy")
def pack_nodes(nb, ni, top_used, frontier, n_front, region_base, used):
    """Pack the top nodes and the subtree regions into contiguous arrays, fixing child links."""
    total = top_used
    for f in range(n_front):
        total += used[f]
    out_b = np.empty((total, 6), np.float32)
    out_i = np.empty((total, 2), np.int32)
    for m in range(top_used):
        for q in range(6):
            out_b[m, q] = nb[m, q]
        out_i[m, 0] = ni[m, 0]
        out_i[m, 1] = ni[m, 1]
    pos = top_used
    for f in range(n_front):
        base = region_base + 2 * frontier[f, 1]
        shift = base - pos
        root = frontier[f, 0]
        if ni[root, 1] == 0:
            out_i[root, 0] = ni[root, 0] - shift
        for m in range(used[f]):
            for q in range(6):
                out_b[pos + m, q] = nb[base + m, q]
            out_i[pos + m, 1] = ni[base + m, 1]
            if ni[base + m, 1] == 0:
                out_i[pos + m, 0] = ni[base + m, 0] - shift
            else:
                out_i[pos + m, 0] = ni[base + m, 0]
        pos += used[f]
    return out_b, out_i

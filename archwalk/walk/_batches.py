"""Entry-point kernels for ray queries: ranges of rays on one thread, the same over all cores,
single rays, and the coherent ray order used for big batches.  The per-ray work is the
traversal in `archwalk.walk._wide_traversal`; ``nb``/``ni`` are the wide nodes as float32 and
as int32 (the same memory), ``verts``/``slots`` the triangles (the vertices, and per leaf slot
its vertex rows and input index: `archwalk.walk._kernels`), ``depth`` the wide tree's depth.
Each kernel here handles a whole range of rays per call because every call between numba
functions that passes arrays pays reference counting on each of them.  Scene frame, metres,
float64.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ._kernels import geometric_normal, input_index, usable_ray
from ._group_traversal import (BEST_J, BEST_T, DIR_X, DIR_Y, DIR_Z, GROUP, RAY, closest_hits,
                               row_size, start_ray)
from ._wide_traversal import any_hit, closest_hit, stack_size

# "no per-ray limits" and "rays in their own order" for `trace_query` (frozen into the kernel)
_NO_LIMITS = np.empty(0, np.float64)
_NO_ORDER = np.empty(0, np.int32)


@njit(cache=True, error_model="numpy", inline="always")
def _spread3(x):
    """Bits 0-2 of x moved to bits 0, 3, 6 (a 3-bit Morton interleave)."""
    return (x & 1) | ((x & 2) << 2) | ((x & 4) << 4)


@njit(cache=True, error_model="numpy")
def ray_order(o, d):
    """A permutation of the rays grouping similar ones: a counting sort on a 15-bit key made of
    the direction's octahedral cell (8 x 8) and the origin's Morton cell (8 x 8 x 8 within the
    origins' bounds).  Coherent rays share nodes and triangles in cache: batches run about 2x
    faster on big scenes than in a random order."""
    n = o.shape[0]
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for i in range(n):
        for k in range(3):
            v = o[i, k]
            if v < lo[k]:
                lo[k] = v
            if v > hi[k]:
                hi[k] = v
    scale = np.zeros(3)
    for k in range(3):
        ext = hi[k] - lo[k]
        if ext > 0.0 and ext < np.inf:
            scale[k] = 8.0 / ext
    keys = np.empty(n, np.int32)
    counts = np.zeros(32769, np.int64)
    for i in range(n):
        dx = d[i, 0]
        dy = d[i, 1]
        dz = d[i, 2]
        s = abs(dx) + abs(dy) + abs(dz)
        key = 0
        if s > 0.0 and s < np.inf:
            u = dx / s
            v = dy / s
            if dz < 0.0:
                u, v = ((1.0 - abs(v)) * (1.0 if u >= 0.0 else -1.0),
                        (1.0 - abs(u)) * (1.0 if v >= 0.0 else -1.0))
            cu = min(7, max(0, int((u + 1.0) * 4.0)))
            cv = min(7, max(0, int((v + 1.0) * 4.0)))
            m = 0
            for k in range(3):
                c = (o[i, k] - lo[k]) * scale[k]
                cell = min(7, max(0, int(c))) if c >= 0.0 and c < np.inf else 0
                m |= _spread3(cell) << k
            key = (((cu << 3) | cv) << 9) | m
        keys[i] = key
        counts[key + 1] += 1
    for b in range(1, 32769):
        counts[b] += counts[b - 1]
    order = np.empty(n, np.int32)
    for i in range(n):
        k = keys[i]
        order[counts[k]] = i
        counts[k] += 1
    return order


@njit(cache=True, error_model="numpy", inline="always")
def range_ray(o, d, t_max, t_all, order, q):
    """Ray number q of a range kernel's rays: (its index i in o/d, its limit, origin, unit
    direction, whether it can be answered at all; see `usable_ray`)."""
    i = order[q] if order.shape[0] > 0 else q
    tm = t_max[i] if t_max.shape[0] > 0 else t_all
    ox = o[i, 0]
    oy = o[i, 1]
    oz = o[i, 2]
    dx, dy, dz, ok = usable_ray(ox, oy, oz, d[i, 0], d[i, 1], d[i, 2], tm)
    return i, tm, ox, oy, oz, dx, dy, dz, ok


@njit(cache=True, error_model="numpy", inline="always")
def _trace_range(nb, ni, verts, slots, depth, o, d, t_max, t_all, order, start, end, out_t, out_tri,
                 out_n):
    """Nearest hits of rays ``order[start:end]`` (or ``start:end`` when ``order`` is empty) on one
    thread, in groups of up to ``GROUP`` rays taken in turns (`closest_hits`; the groups of a
    range are as even as possible, so a 9-ray query is one group).  t_max is (N,) per-ray
    limits, or empty: then every ray uses the scalar ``t_all`` (a scalar, so a small query needs
    no array made for it).  Misses get t = inf, triangle -1, normal 0.  Each call handles a
    whole range, so the per-call cost is paid once per range."""
    row = row_size(depth)
    buf_f = np.empty(GROUP * row, np.float64)
    buf_i = np.empty(GROUP * row, np.int64)
    groups = (end - start + GROUP - 1) // GROUP
    q = start
    for k in range(groups):
        stop = start + ((end - start) * (k + 1)) // groups
        g = 0
        while q < stop:
            i, tm, ox, oy, oz, dx, dy, dz, ok = range_ray(o, d, t_max, t_all, order, q)
            q += 1
            out_t[i] = np.inf
            out_tri[i] = -1
            out_n[i, 0] = 0.0
            out_n[i, 1] = 0.0
            out_n[i, 2] = 0.0
            if not ok:
                continue
            start_ray(buf_f, buf_i, g, row, i, ox, oy, oz, dx, dy, dz, tm)
            g += 1
        closest_hits(nb, ni, verts, slots, buf_f, buf_i, row, g)
        for r in range(g):
            f = r * row
            j = buf_i[f + BEST_J]
            if j >= 0:
                i = buf_i[f + RAY]
                out_t[i] = buf_f[f + BEST_T]
                out_tri[i] = input_index(slots, j)
                nx, ny, nz = geometric_normal(verts, slots, j, buf_f[f + DIR_X],
                                              buf_f[f + DIR_Y], buf_f[f + DIR_Z])
                out_n[i, 0] = nx
                out_n[i, 1] = ny
                out_n[i, 2] = nz


@njit(cache=True, error_model="numpy")
def trace_rays(nb, ni, verts, slots, depth, o, d, t_max, t_all, order, start, end, out_t, out_tri,
               out_n):
    """`_trace_range` as a kernel of its own (what `cast_rays_parallel` runs per chunk)."""
    _trace_range(nb, ni, verts, slots, depth, o, d, t_max, t_all, order, start, end, out_t, out_tri,
                 out_n)


@njit(cache=True, error_model="numpy")
def trace_query(nb, verts, slots, depth, o, d, t_all, out_t, out_tri, out_n):
    """`_trace_range` for every ray of o/d in order, all with the limit ``t_all``: a collision
    query's kernel.  It takes 10 arguments instead of 15 because numba's dispatch costs about
    55 ns per argument, a tenth of a 9-ray query's call overhead."""
    _trace_range(nb, nb.view(np.int32), verts, slots, depth, o, d, _NO_LIMITS, t_all, _NO_ORDER,
                 0, o.shape[0], out_t, out_tri, out_n)


@njit(cache=True, error_model="numpy", parallel=True)
def cast_rays_parallel(nb, ni, verts, slots, depth, o, d, t_max, t_all, order, out_t, out_tri,
                       out_n):
    """`trace_rays` over all cores in chunks of 256 rays taken in ``order`` (see `ray_order`:
    neighbouring rays touch the same nodes, which keeps them in cache)."""
    n = o.shape[0]
    chunk = 256
    n_chunks = (n + chunk - 1) // chunk
    for c in prange(n_chunks):
        trace_rays(nb, ni, verts, slots, depth, o, d, t_max, t_all, order, c * chunk,
                   min(n, (c + 1) * chunk), out_t, out_tri, out_n)


@njit(cache=True, error_model="numpy")
def cast_one(nb, ni, verts, slots, obj, depth, o, d, t_max, out):
    """One ray from the (3,) arrays o, d; writes [t, triangle, nx, ny, nz, px, py, pz, object]
    into ``out`` (t = inf and triangle -1 on a miss).  Scalars and (3,) arrays only, so the call
    itself is the whole per-ray overhead (no arrays are made for the ray)."""
    out[0] = np.inf
    out[1] = -1.0
    ox = o[0]
    oy = o[1]
    oz = o[2]
    dx, dy, dz, ok = usable_ray(ox, oy, oz, d[0], d[1], d[2], t_max)
    if not ok:
        return
    stack_n = np.empty(stack_size(depth), np.int32)
    stack_t = np.empty(stack_size(depth), np.float64)
    t, j = closest_hit(nb, ni, verts, slots, stack_n, stack_t, ox, oy, oz, dx, dy, dz, t_max)
    if j < 0:
        return
    nx, ny, nz = geometric_normal(verts, slots, j, dx, dy, dz)
    tri = input_index(slots, j)
    out[0] = t
    out[1] = tri
    out[2] = nx
    out[3] = ny
    out[4] = nz
    out[5] = ox + t * dx
    out[6] = oy + t * dy
    out[7] = oz + t * dz
    out[8] = obj[tri]


@njit(cache=True, error_model="numpy")
def occluded_rays(nb, ni, verts, slots, depth, o, d, t_max, t_all, order, start, end, out):
    """Any-hit for rays ``order[start:end]`` (or ``start:end``): out[i] is True where ray i hits
    something at 0 <= t <= t_max[i] (or ``t_all`` when t_max is empty)."""
    stack_n = np.empty(stack_size(depth), np.int32)
    for q in range(start, end):
        i, tm, ox, oy, oz, dx, dy, dz, ok = range_ray(o, d, t_max, t_all, order, q)
        out[i] = False
        if not ok:
            continue
        out[i] = any_hit(nb, ni, verts, slots, stack_n, ox, oy, oz, dx, dy, dz, tm)


@njit(cache=True, error_model="numpy", parallel=True)
def occluded_parallel(nb, ni, verts, slots, depth, o, d, t_max, t_all, order, out):
    """`occluded_rays` over all cores in chunks of 256 rays taken in ``order``."""
    n = o.shape[0]
    chunk = 256
    n_chunks = (n + chunk - 1) // chunk
    for c in prange(n_chunks):
        occluded_rays(nb, ni, verts, slots, depth, o, d, t_max, t_all, order, c * chunk,
                      min(n, (c + 1) * chunk), out)

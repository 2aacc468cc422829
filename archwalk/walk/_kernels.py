"""Numba kernels for ray queries against the flattened BVH built by `archwalk.walk.bvh`.

Everything here works in the scene frame, in metres, in float64, on triangles stored in BVH leaf
order (``tris[j]`` is the triangle of leaf slot ``j``; the caller maps slots back to input indices).

The ray/triangle test is Woop, Benthin and Wald, "Watertight Ray/Triangle Intersection" (JCGT
2013): the ray's dominant axis becomes z (kx, ky, kz permutation), the triangle is sheared into ray
space, and the 2D edge functions U, V, W decide inside/outside.  Each edge function is a 2D cross
product of two per-vertex values, so the two triangles that share an edge compute exactly negated
values and no ray slips between them.  When an edge function rounds to exactly 0 it is re-evaluated
exactly (Dekker's error-free product, the float64 analogue of the paper's double fallback), which
keeps that decision consistent for both triangles as well.  Both faces are reported.

The box test is the slab test with Ize's correction ("Robust BVH Ray Traversal", JCGT 2013): the
far distance is scaled by 1 + 2*gamma(3) so rounding can never cull a box the ray really enters;
the node boxes themselves are float32 rounded outward, so they always contain their triangles.

No kernel uses fastmath: fused or reassociated arithmetic would break the exact antisymmetry of the
edge functions that watertightness rests on.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

_EPS = 2.0 ** -53
# Ize's conservative factor for the far slab distance: 1 + 2 * gamma(3).
_ROBUST = 1.0 + 2.0 * (3.0 * _EPS) / (1.0 - 3.0 * _EPS)
# A projected area (det) this small next to the products it came from is rounding noise: the ray
# lies in the triangle's plane and T / det would be a meaningless number, so it is a miss.
_NOISE = 2.0 ** -46
_SPLIT = 134217729.0  # 2**27 + 1, Veltkamp splitting constant for float64


@njit(cache=True, error_model="numpy", inline="always")
def _product_error(a, b, p):
    """The exact rounding error of p = fl(a * b) (Dekker's TwoProduct without FMA)."""
    c = _SPLIT * a
    a_hi = c - (c - a)
    a_lo = a - a_hi
    c = _SPLIT * b
    b_hi = c - (c - b)
    b_lo = b - b_hi
    return ((a_hi * b_hi - p) + a_hi * b_lo + a_lo * b_hi) + a_lo * b_lo


@njit(cache=True, error_model="numpy")
def _exact_edge(a, b, c, d):
    """a*b - c*d when its float64 value rounded to exactly 0: then fl(a*b) == fl(c*d), and the sign
    of the true value is the sign of the difference of the two rounding errors."""
    p = a * b
    q = c * d
    if p != q:
        return p - q
    return _product_error(a, b, p) - _product_error(c, d, q)


@njit(cache=True, error_model="numpy", inline="always")
def ray_setup(dx, dy, dz):
    """Permutation (kx, ky, kz) and shear (Sx, Sy, Sz) for a ray direction (paper, section 3)."""
    ax = abs(dx)
    ay = abs(dy)
    az = abs(dz)
    if ax >= ay and ax >= az:
        kz = 0
    elif ay >= az:
        kz = 1
    else:
        kz = 2
    kx = kz + 1
    if kx == 3:
        kx = 0
    ky = kx + 1
    if ky == 3:
        ky = 0
    d = (dx, dy, dz)
    if d[kz] < 0.0:
        # Swapping keeps the winding (and so the sign of det) meaningful; both faces hit anyway.
        kx, ky = ky, kx
    sz = 1.0 / d[kz]
    sx = d[kx] * sz
    sy = d[ky] * sz
    return kx, ky, kz, sx, sy, sz


@njit(cache=True, error_model="numpy", inline="always")
def tri_intersect(tris, j, okx, oky, okz, kx, ky, kz, sx, sy, sz, t_max):
    """Distance along the (unit) ray to triangle slot j if it is hit at 0 <= t <= t_max, else inf.
    Hits strictly beyond t_max are misses; a hit at exactly t_max is kept only when t_max is not a
    previous hit (the caller passes the current nearest).  okx, oky, okz are the ray origin's
    coordinates permuted by (kx, ky, kz)."""
    akx = tris[j, 0, kx] - okx
    aky = tris[j, 0, ky] - oky
    akz = tris[j, 0, kz] - okz
    bkx = tris[j, 1, kx] - okx
    bky = tris[j, 1, ky] - oky
    bkz = tris[j, 1, kz] - okz
    ckx = tris[j, 2, kx] - okx
    cky = tris[j, 2, ky] - oky
    ckz = tris[j, 2, kz] - okz
    a_x = akx - sx * akz
    a_y = aky - sy * akz
    b_x = bkx - sx * bkz
    b_y = bky - sy * bkz
    c_x = ckx - sx * ckz
    c_y = cky - sy * ckz
    p_u = c_x * b_y
    q_u = c_y * b_x
    p_v = a_x * c_y
    q_v = a_y * c_x
    p_w = b_x * a_y
    q_w = b_y * a_x
    u = p_u - q_u
    v = p_v - q_v
    w = p_w - q_w
    if u == 0.0:
        u = _exact_edge(c_x, b_y, c_y, b_x)
    if v == 0.0:
        v = _exact_edge(a_x, c_y, a_y, c_x)
    if w == 0.0:
        w = _exact_edge(b_x, a_y, b_y, a_x)
    if (u < 0.0 or v < 0.0 or w < 0.0) and (u > 0.0 or v > 0.0 or w > 0.0):
        return np.inf
    det = u + v + w
    if det == 0.0:
        return np.inf
    scale = abs(p_u) + abs(q_u) + abs(p_v) + abs(q_v) + abs(p_w) + abs(q_w)
    if abs(det) <= _NOISE * scale:
        return np.inf
    t_num = u * (sz * akz) + v * (sz * bkz) + w * (sz * ckz)
    if det > 0.0:
        if t_num < 0.0 or t_num > t_max * det:
            return np.inf
    else:
        if t_num > 0.0 or t_num < t_max * det:
            return np.inf
    return t_num / det


@njit(cache=True, error_model="numpy", inline="always")
def box_enter(nb, node, ox, oy, oz, ix, iy, iz, nx, ny, nz, t_max):
    """Entry distance of the ray into node box ``node`` within [0, t_max], or inf if it misses.
    nx, ny, nz index the near slab per axis (0 / 3, 1 / 4, 2 / 5 by the sign of the direction).
    Comparisons are written so a NaN slab (origin exactly on a slab with a zero direction
    component) is ignored, which keeps the test conservative."""
    t_near = 0.0
    t_far = t_max
    t = (nb[node, nx] - ox) * ix
    if t > t_near:
        t_near = t
    t = (nb[node, ny] - oy) * iy
    if t > t_near:
        t_near = t
    t = (nb[node, nz] - oz) * iz
    if t > t_near:
        t_near = t
    t = (nb[node, 3 - nx] - ox) * ix
    if t < t_far:
        t_far = t
    t = (nb[node, 5 - ny] - oy) * iy
    if t < t_far:
        t_far = t
    t = (nb[node, 7 - nz] - oz) * iz
    if t < t_far:
        t_far = t
    if t_near <= t_far * _ROBUST:
        return t_near
    return np.inf


@njit(cache=True, error_model="numpy", inline="always")
def near_slabs(ix, iy, iz):
    """Column of the near slab per axis for the box test."""
    return (0 if ix >= 0.0 else 3), (1 if iy >= 0.0 else 4), (2 if iz >= 0.0 else 5)


@njit(cache=True, error_model="numpy")
def closest_hit(nb, ni, tris, stack_n, stack_t, ox, oy, oz, dx, dy, dz, t_max):
    """Nearest hit of a unit-direction ray: (t, slot) or (inf, -1)."""
    best_t = t_max
    best_j = -1
    if nb.shape[0] == 0:
        return np.inf, -1
    kx, ky, kz, sx, sy, sz = ray_setup(dx, dy, dz)
    ix = 1.0 / dx
    iy = 1.0 / dy
    iz = 1.0 / dz
    nx, ny, nz = near_slabs(ix, iy, iz)
    o = (ox, oy, oz)
    okx = o[kx]
    oky = o[ky]
    okz = o[kz]
    if box_enter(nb, 0, ox, oy, oz, ix, iy, iz, nx, ny, nz, best_t) == np.inf:
        return np.inf, -1
    node = 0
    sp = 0
    while True:
        count = ni[node, 7]
        if count > 0:
            first = ni[node, 6]
            for j in range(first, first + count):
                t = tri_intersect(tris, j, okx, oky, okz, kx, ky, kz, sx, sy, sz, best_t)
                # A hit exactly at t_max counts; a miss (inf) never does.
                if t < best_t or (t == best_t and best_j < 0 and t < np.inf):
                    best_t = t
                    best_j = j
        else:
            left = ni[node, 6]
            t_l = box_enter(nb, left, ox, oy, oz, ix, iy, iz, nx, ny, nz, best_t)
            t_r = box_enter(nb, left + 1, ox, oy, oz, ix, iy, iz, nx, ny, nz, best_t)
            if t_l != np.inf:
                if t_r != np.inf:
                    if t_l <= t_r:
                        stack_n[sp] = left + 1
                        stack_t[sp] = t_r
                        node = left
                    else:
                        stack_n[sp] = left
                        stack_t[sp] = t_l
                        node = left + 1
                    sp += 1
                else:
                    node = left
                continue
            elif t_r != np.inf:
                node = left + 1
                continue
        # Pop the next node that may still hold a nearer hit.
        found = False
        while sp > 0:
            sp -= 1
            if stack_t[sp] <= best_t * _ROBUST:
                node = stack_n[sp]
                found = True
                break
        if not found:
            break
    if best_j < 0:
        return np.inf, -1
    return best_t, best_j


@njit(cache=True, error_model="numpy")
def any_hit(nb, ni, tris, stack_n, ox, oy, oz, dx, dy, dz, t_max):
    """True if the unit-direction ray hits anything at 0 <= t <= t_max."""
    if nb.shape[0] == 0:
        return False
    kx, ky, kz, sx, sy, sz = ray_setup(dx, dy, dz)
    ix = 1.0 / dx
    iy = 1.0 / dy
    iz = 1.0 / dz
    nx, ny, nz = near_slabs(ix, iy, iz)
    o = (ox, oy, oz)
    okx = o[kx]
    oky = o[ky]
    okz = o[kz]
    if box_enter(nb, 0, ox, oy, oz, ix, iy, iz, nx, ny, nz, t_max) == np.inf:
        return False
    node = 0
    sp = 0
    while True:
        count = ni[node, 7]
        if count > 0:
            first = ni[node, 6]
            for j in range(first, first + count):
                if tri_intersect(tris, j, okx, oky, okz, kx, ky, kz, sx, sy, sz, t_max) != np.inf:
                    return True
        else:
            left = ni[node, 6]
            hit_l = box_enter(nb, left, ox, oy, oz, ix, iy, iz, nx, ny, nz, t_max) != np.inf
            hit_r = box_enter(nb, left + 1, ox, oy, oz, ix, iy, iz, nx, ny, nz, t_max) != np.inf
            if hit_l:
                if hit_r:
                    stack_n[sp] = left + 1
                    sp += 1
                node = left
                continue
            elif hit_r:
                node = left + 1
                continue
        if sp == 0:
            break
        sp -= 1
        node = stack_n[sp]
    return False


@njit(cache=True, error_model="numpy", inline="always")
def unit_direction(dx, dy, dz):
    """(dx, dy, dz) / |d| and whether it is usable (finite, non-zero)."""
    n = np.sqrt(dx * dx + dy * dy + dz * dz)
    if not (n > 0.0 and n < np.inf):
        return 0.0, 0.0, 0.0, False
    return dx / n, dy / n, dz / n, True


@njit(cache=True, error_model="numpy")
def geometric_normal(tris, j, dx, dy, dz):
    """Unit normal of slot j, flipped to face against the ray direction."""
    e1x = tris[j, 1, 0] - tris[j, 0, 0]
    e1y = tris[j, 1, 1] - tris[j, 0, 1]
    e1z = tris[j, 1, 2] - tris[j, 0, 2]
    e2x = tris[j, 2, 0] - tris[j, 0, 0]
    e2y = tris[j, 2, 1] - tris[j, 0, 1]
    e2z = tris[j, 2, 2] - tris[j, 0, 2]
    nx = e1y * e2z - e1z * e2y
    ny = e1z * e2x - e1x * e2z
    nz = e1x * e2y - e1y * e2x
    n = np.sqrt(nx * nx + ny * ny + nz * nz)
    nx /= n
    ny /= n
    nz /= n
    if nx * dx + ny * dy + nz * dz > 0.0:
        return -nx, -ny, -nz
    return nx, ny, nz


@njit(cache=True, error_model="numpy")
def _one_ray(nb, ni, tris, perm, stack_n, stack_t, o, d, i, t_max, out_t, out_tri, out_n):
    dx, dy, dz, ok = unit_direction(d[i, 0], d[i, 1], d[i, 2])
    ox = o[i, 0]
    oy = o[i, 1]
    oz = o[i, 2]
    out_t[i] = np.inf
    out_tri[i] = -1
    out_n[i, 0] = 0.0
    out_n[i, 1] = 0.0
    out_n[i, 2] = 0.0
    if not ok or not (abs(ox) < np.inf and abs(oy) < np.inf and abs(oz) < np.inf):
        return
    if not t_max >= 0.0:
        return
    t, j = closest_hit(nb, ni, tris, stack_n, stack_t, ox, oy, oz, dx, dy, dz, t_max)
    if j >= 0:
        out_t[i] = t
        out_tri[i] = perm[j]
        nx, ny, nz = geometric_normal(tris, j, dx, dy, dz)
        out_n[i, 0] = nx
        out_n[i, 1] = ny
        out_n[i, 2] = nz


@njit(cache=True, error_model="numpy")
def cast_rays_serial(nb, ni, tris, perm, depth, o, d, t_max, out_t, out_tri, out_n):
    """Nearest hits for a few rays on one thread (no thread start-up cost).  t_max has length 1
    (one limit for all) or N."""
    stack_n = np.empty(depth + 2, np.int32)
    stack_t = np.empty(depth + 2, np.float64)
    per_ray = t_max.shape[0] > 1
    for i in range(o.shape[0]):
        tm = t_max[i] if per_ray else t_max[0]
        _one_ray(nb, ni, tris, perm, stack_n, stack_t, o, d, i, tm, out_t, out_tri, out_n)


@njit(cache=True, error_model="numpy", parallel=True)
def cast_rays_parallel(nb, ni, tris, perm, depth, o, d, t_max, order, out_t, out_tri, out_n):
    """As `cast_rays_serial`, over all cores in chunks of 256 rays taken in ``order`` (see
    `ray_order`: neighbouring rays touch the same nodes, which keeps them in cache)."""
    n = o.shape[0]
    chunk = 256
    n_chunks = (n + chunk - 1) // chunk
    per_ray = t_max.shape[0] > 1
    for c in prange(n_chunks):
        stack_n = np.empty(depth + 2, np.int32)
        stack_t = np.empty(depth + 2, np.float64)
        for q in range(c * chunk, min(n, (c + 1) * chunk)):
            i = order[q]
            tm = t_max[i] if per_ray else t_max[0]
            _one_ray(nb, ni, tris, perm, stack_n, stack_t, o, d, i, tm, out_t, out_tri, out_n)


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


@njit(cache=True, error_model="numpy")
def cast_one(nb, ni, tris, perm, depth, ox, oy, oz, dx, dy, dz, t_max, out):
    """One ray; writes [t, triangle, nx, ny, nz, px, py, pz] into ``out`` (t = inf on a miss)."""
    out[0] = np.inf
    out[1] = -1.0
    ux, uy, uz, ok = unit_direction(dx, dy, dz)
    if not ok or not (abs(ox) < np.inf and abs(oy) < np.inf and abs(oz) < np.inf):
        return
    if not t_max >= 0.0:
        return
    stack_n = np.empty(depth + 2, np.int32)
    stack_t = np.empty(depth + 2, np.float64)
    t, j = closest_hit(nb, ni, tris, stack_n, stack_t, ox, oy, oz, ux, uy, uz, t_max)
    if j < 0:
        return
    nx, ny, nz = geometric_normal(tris, j, ux, uy, uz)
    out[0] = t
    out[1] = perm[j]
    out[2] = nx
    out[3] = ny
    out[4] = nz
    out[5] = ox + t * ux
    out[6] = oy + t * uy
    out[7] = oz + t * uz


@njit(cache=True, error_model="numpy")
def _one_occluded(nb, ni, tris, stack_n, o, d, i, t_max):
    dx, dy, dz, ok = unit_direction(d[i, 0], d[i, 1], d[i, 2])
    ox = o[i, 0]
    oy = o[i, 1]
    oz = o[i, 2]
    if not ok or not (abs(ox) < np.inf and abs(oy) < np.inf and abs(oz) < np.inf):
        return False
    if not t_max >= 0.0:
        return False
    return any_hit(nb, ni, tris, stack_n, ox, oy, oz, dx, dy, dz, t_max)


@njit(cache=True, error_model="numpy")
def occluded_serial(nb, ni, tris, depth, o, d, t_max, out):
    stack_n = np.empty(depth + 2, np.int32)
    per_ray = t_max.shape[0] > 1
    for i in range(o.shape[0]):
        tm = t_max[i] if per_ray else t_max[0]
        out[i] = _one_occluded(nb, ni, tris, stack_n, o, d, i, tm)


@njit(cache=True, error_model="numpy", parallel=True)
def occluded_parallel(nb, ni, tris, depth, o, d, t_max, order, out):
    n = o.shape[0]
    chunk = 256
    n_chunks = (n + chunk - 1) // chunk
    per_ray = t_max.shape[0] > 1
    for c in prange(n_chunks):
        stack_n = np.empty(depth + 2, np.int32)
        for q in range(c * chunk, min(n, (c + 1) * chunk)):
            i = order[q]
            tm = t_max[i] if per_ray else t_max[0]
            out[i] = _one_occluded(nb, ni, tris, stack_n, o, d, i, tm)

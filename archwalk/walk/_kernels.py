"""Numba kernels for one ray against one triangle, shared by the traversals of
`archwalk.walk._wide_traversal`.

Everything here works in the scene frame, in metres, in float64, on triangles stored as vertex
indices in BVH leaf order: ``slots[j, 0:3]`` are the rows of ``verts`` (V, 3) holding the corners of
the triangle of leaf slot ``j``, and ``slots[j, SLOT_INPUT]`` is its input index (`input_index`).

The ray/triangle test is Woop, Benthin and Wald, "Watertight Ray/Triangle Intersection" (JCGT
2013): the ray's dominant axis becomes z (kx, ky, kz permutation), the triangle is sheared into ray
space, and the 2D edge functions U, V, W decide inside/outside.  Each edge function is a 2D cross
product of two per-vertex values, so the two triangles that share an edge compute exactly negated
values and no ray slips between them.  When an edge function rounds to exactly 0 it is re-evaluated
exactly (Dekker's error-free product, the float64 analogue of the paper's double fallback), which
keeps that decision consistent for both triangles as well.  Both faces are reported.

Vertices may be stored float32 (when that is lossless) or float64: numba compiles one
specialisation per dtype, and every coordinate is converted to float64 before any arithmetic, so
both give bit-identical answers for the same values.

The functions here are inlined (``inline="always"``) into the range kernels of
`archwalk.walk._batches`, once each: a numba call that passes arrays pays reference counting on
every array, which would cost more than a triangle test.

Numba's disk cache checks only the source file of each cached function, not of what it inlines:
after editing this file, delete the cached kernels (``archwalk/walk/__pycache__/*.nbi`` and
``*.nbc``, or the folder NUMBA_CACHE_DIR names), or the range kernels keep the old code.

No kernel uses fastmath: fused or reassociated arithmetic would break the exact antisymmetry of the
edge functions that watertightness rests on.
"""

from __future__ import annotations

import numpy as np
from numba import njit

_EPS = 2.0 ** -53
# A projected area (det) this small next to the products it came from is rounding noise: the ray
# lies in the triangle's plane and T / det would be a meaningless number, so it is a miss.
_NOISE = 2.0 ** -46
_SPLIT = 134217729.0  # 2**27 + 1, Veltkamp splitting constant for float64
WIDE_SLOT = 4         # int32 columns of a slot row: its triangle's 3 vertex rows, its input index
SLOT_INPUT = 3        # the column of the input index


@njit(cache=True, error_model="numpy", inline="always")
def input_index(slots, j):
    """The caller's index of the triangle in leaf slot j."""
    return slots[j, SLOT_INPUT]


@njit(cache=True, error_model="numpy", inline="always")
def corner(verts, slots, j, v, k):
    """Coordinate k of corner v of the triangle in leaf slot j, as float64."""
    return np.float64(verts[slots[j, v], k])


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
def tri_intersect(verts, slots, j, okx, oky, okz, kx, ky, kz, sx, sy, sz, t_max):
    """Distance along the (unit) ray to triangle slot j if it is hit at 0 <= t <= t_max, else inf.
    Hits strictly beyond t_max are misses; a hit at exactly t_max is kept only when t_max is not a
    previous hit (the caller passes the current nearest).  okx, oky, okz are the ray origin's
    coordinates permuted by (kx, ky, kz)."""
    akx = corner(verts, slots, j, 0, kx) - okx
    aky = corner(verts, slots, j, 0, ky) - oky
    akz = corner(verts, slots, j, 0, kz) - okz
    bkx = corner(verts, slots, j, 1, kx) - okx
    bky = corner(verts, slots, j, 1, ky) - oky
    bkz = corner(verts, slots, j, 1, kz) - okz
    ckx = corner(verts, slots, j, 2, kx) - okx
    cky = corner(verts, slots, j, 2, ky) - oky
    ckz = corner(verts, slots, j, 2, kz) - okz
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
    # The decisions below are combined without branches (| and & on the comparisons, every
    # value computed): which of them rejects a triangle is a coin toss to the branch predictor,
    # and a mispredicted branch costs more than the arithmetic it would skip.
    outside = ((u < 0.0) | (v < 0.0) | (w < 0.0)) & ((u > 0.0) | (v > 0.0) | (w > 0.0))
    det = u + v + w
    scale = abs(p_u) + abs(q_u) + abs(p_v) + abs(q_v) + abs(p_w) + abs(q_w)
    # det == 0, or a projected area that is rounding noise: the ray lies in the plane
    flat = (det == 0.0) | (abs(det) <= _NOISE * scale)
    t_num = u * (sz * akz) + v * (sz * bkz) + w * (sz * ckz)
    t_lim = t_max * det
    beyond = ((t_num < 0.0) | (t_num > t_lim)) if det > 0.0 else ((t_num > 0.0) | (t_num < t_lim))
    t = t_num / det
    return np.inf if (outside | flat | beyond) else t


@njit(cache=True, error_model="numpy", inline="always")
def unit_direction(dx, dy, dz):
    """(dx, dy, dz) / |d| and whether it is usable (finite, non-zero)."""
    n = np.sqrt(dx * dx + dy * dy + dz * dz)
    if not (n > 0.0 and n < np.inf):
        return 0.0, 0.0, 0.0, False
    return dx / n, dy / n, dz / n, True


@njit(cache=True, error_model="numpy", inline="always")
def usable_ray(ox, oy, oz, dx, dy, dz, t_max):
    """The unit direction of a query ray and whether the query can be answered at all: a finite
    origin, a finite non-zero direction and t_max >= 0 (a NaN limit is not)."""
    ux, uy, uz, ok = unit_direction(dx, dy, dz)
    ok = ok and abs(ox) < np.inf and abs(oy) < np.inf and abs(oz) < np.inf and t_max >= 0.0
    return ux, uy, uz, ok


@njit(cache=True, error_model="numpy", inline="always")
def geometric_normal(verts, slots, j, dx, dy, dz):
    """Unit normal of slot j, flipped to face against the ray direction."""
    # float64 before subtracting: a float32 - float32 difference would stay float32 in numba.
    ax = corner(verts, slots, j, 0, 0)
    ay = corner(verts, slots, j, 0, 1)
    az = corner(verts, slots, j, 0, 2)
    e1x = corner(verts, slots, j, 1, 0) - ax
    e1y = corner(verts, slots, j, 1, 1) - ay
    e1z = corner(verts, slots, j, 1, 2) - az
    e2x = corner(verts, slots, j, 2, 0) - ax
    e2y = corner(verts, slots, j, 2, 1) - ay
    e2z = corner(verts, slots, j, 2, 2) - az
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

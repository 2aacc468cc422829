"""Capsule and sphere contact queries: every triangle within a radius of a segment, with the
exact (float64) closest points, found through the 4-wide BVH of `archwalk.walk.bvh` (the same
tree and traversal stack as the ray queries, with a box-overlap test per child).

Closest points between a segment and a triangle are the nearest of: the segment crossing the
triangle (distance 0); each segment end against the triangle (Ericson, "Real-Time Collision
Detection", 5.1.5); the segment against each triangle edge (Ericson 5.1.9).  That list is
complete: if neither closest point is on the triangle's boundary nor at a segment end, the segment
is parallel to the plane and the same distance is also reached at one of those.
Scene frame, metres, float64 throughout.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ._bvh4 import COL_CHILD, COL_COUNT, WIDE
from ._kernels import corner, input_index
from ._wide_traversal import leaf_entry, leaf_range, prefetch_leaf, prefetch_node, stack_size

_TINY = 1e-200  # squared lengths below this are points (a sphere is a capsule with a == b)


@njit(cache=True, error_model="numpy", inline="always")
def _clamp01(x):
    if x < 0.0:
        return 0.0
    if x > 1.0:
        return 1.0
    return x


@njit(cache=True, error_model="numpy", inline="always")
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True, error_model="numpy", inline="always")
def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(cache=True, error_model="numpy", inline="always")
def _axpy(a, s, d):
    """a + s * d"""
    return (a[0] + s * d[0], a[1] + s * d[1], a[2] + s * d[2])


@njit(cache=True, error_model="numpy", inline="always")
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(cache=True, error_model="numpy")
def closest_point_triangle(p, a, b, c):
    """Closest point to p on triangle abc (Ericson 5.1.5, Voronoi regions)."""
    ab = _sub(b, a)
    ac = _sub(c, a)
    ap = _sub(p, a)
    d1 = _dot(ab, ap)
    d2 = _dot(ac, ap)
    if d1 <= 0.0 and d2 <= 0.0:
        return a
    bp = _sub(p, b)
    d3 = _dot(ab, bp)
    d4 = _dot(ac, bp)
    if d3 >= 0.0 and d4 <= d3:
        return b
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        return _axpy(a, d1 / (d1 - d3), ab)
    cp = _sub(p, c)
    d5 = _dot(ab, cp)
    d6 = _dot(ac, cp)
    if d6 >= 0.0 and d5 <= d6:
        return c
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        return _axpy(a, d2 / (d2 - d6), ac)
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        return _axpy(b, (d4 - d3) / ((d4 - d3) + (d5 - d6)), _sub(c, b))
    denom = 1.0 / (va + vb + vc)
    v = vb * denom
    w = vc * denom
    return (a[0] + ab[0] * v + ac[0] * w, a[1] + ab[1] * v + ac[1] * w,
            a[2] + ab[2] * v + ac[2] * w)


@njit(cache=True, error_model="numpy")
def closest_segment_segment(p1, q1, p2, q2):
    """Closest points (on p1q1, on p2q2) between two segments (Ericson 5.1.9)."""
    d1 = _sub(q1, p1)
    d2 = _sub(q2, p2)
    r = _sub(p1, p2)
    a = _dot(d1, d1)
    e = _dot(d2, d2)
    f = _dot(d2, r)
    if a <= _TINY and e <= _TINY:
        return p1, p2
    if a <= _TINY:
        s = 0.0
        t = _clamp01(f / e)
    else:
        c = _dot(d1, r)
        if e <= _TINY:
            t = 0.0
            s = _clamp01(-c / a)
        else:
            b = _dot(d1, d2)
            denom = a * e - b * b
            s = _clamp01((b * f - c * e) / denom) if denom > 0.0 else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = _clamp01(-c / a)
            elif t > 1.0:
                t = 1.0
                s = _clamp01((b - c) / a)
    return _axpy(p1, s, d1), _axpy(p2, t, d2)


@njit(cache=True, error_model="numpy")
def segment_triangle(p0, p1, a, b, c):
    """(distance, closest point on triangle, closest point on segment) for segment p0p1 and
    triangle abc (non-degenerate), metres."""
    n = _cross(_sub(b, a), _sub(c, a))
    da = _dot(n, _sub(p0, a))
    db = _dot(n, _sub(p1, a))
    if ((da <= 0.0 <= db) or (db <= 0.0 <= da)) and not (da == 0.0 and db == 0.0):
        x = _axpy(p0, da / (da - db), _sub(p1, p0))
        if (_dot(_cross(_sub(b, a), _sub(x, a)), n) >= 0.0
                and _dot(_cross(_sub(c, b), _sub(x, b)), n) >= 0.0
                and _dot(_cross(_sub(a, c), _sub(x, c)), n) >= 0.0):
            return 0.0, x, x
    q = closest_point_triangle(p0, a, b, c)
    best = _dot(_sub(q, p0), _sub(q, p0))
    best_t = q
    best_s = p0
    q = closest_point_triangle(p1, a, b, c)
    d2 = _dot(_sub(q, p1), _sub(q, p1))
    if d2 < best:
        best, best_t, best_s = d2, q, p1
    for k in range(3):
        if k == 0:
            e0, e1 = a, b
        elif k == 1:
            e0, e1 = b, c
        else:
            e0, e1 = c, a
        on_seg, on_edge = closest_segment_segment(p0, p1, e0, e1)
        d2 = _dot(_sub(on_seg, on_edge), _sub(on_seg, on_edge))
        if d2 < best:
            best, best_t, best_s = d2, on_edge, on_seg
    return np.sqrt(best), best_t, best_s


@njit(cache=True, error_model="numpy")
def contacts_kernel(nb, ni, verts, slots, depth, ax, ay, az, bx, by, bz, radius, out_tri, out_pt,
                    out_ps, out_d):
    """Triangles within ``radius`` of segment ab.  Writes up to len(out_tri) of them and returns
    how many there are in all (the caller grows its buffers and asks again if that is more)."""
    if nb.shape[0] == 0 or not radius >= 0.0:
        return 0
    lo_x = min(ax, bx) - radius
    lo_y = min(ay, by) - radius
    lo_z = min(az, bz) - radius
    hi_x = max(ax, bx) + radius
    hi_y = max(ay, by) + radius
    hi_z = max(az, bz) + radius
    p0 = (ax, ay, az)
    p1 = (bx, by, bz)
    cap = out_tri.shape[0]
    stack = np.empty(stack_size(depth), np.int32)
    count = 0
    entry = 0
    sp = 0
    while True:
        if entry >= 0:
            for c in range(WIDE):
                # An empty slot's inverted box (+inf .. -inf) overlaps nothing.
                if (nb[entry, c] <= hi_x and nb[entry, 12 + c] >= lo_x
                        and nb[entry, 4 + c] <= hi_y and nb[entry, 16 + c] >= lo_y
                        and nb[entry, 8 + c] <= hi_z and nb[entry, 20 + c] >= lo_z):
                    link = ni[entry, COL_CHILD + c]
                    n_leaf = ni[entry, COL_COUNT + c]
                    if n_leaf > 0:
                        prefetch_leaf(slots, link, n_leaf)
                        stack[sp] = leaf_entry(link, n_leaf)
                    else:
                        prefetch_node(nb, link)
                        stack[sp] = link
                    sp += 1
        else:
            first, n_leaf = leaf_range(entry)
            for j in range(first, first + n_leaf):
                # float64 before any arithmetic (the vertices may be stored float32).
                va = (corner(verts, slots, j, 0, 0), corner(verts, slots, j, 0, 1),
                      corner(verts, slots, j, 0, 2))
                vb = (corner(verts, slots, j, 1, 0), corner(verts, slots, j, 1, 1),
                      corner(verts, slots, j, 1, 2))
                vc = (corner(verts, slots, j, 2, 0), corner(verts, slots, j, 2, 1),
                      corner(verts, slots, j, 2, 2))
                dist, qt, qs = segment_triangle(p0, p1, va, vb, vc)
                if dist <= radius:
                    if count < cap:
                        out_tri[count] = input_index(slots, j)
                        out_d[count] = dist
                        for k in range(3):
                            out_pt[count, k] = qt[k]
                            out_ps[count, k] = qs[k]
                    count += 1
        if sp == 0:
            break
        sp -= 1
        entry = stack[sp]
    return count


class ContactBuffer:
    """Reusable output buffers for contact queries, grown on demand."""

    def __init__(self, capacity: int = 256):
        self._alloc(capacity)

    def _alloc(self, capacity: int) -> None:
        self.tri = np.empty(capacity, np.int64)
        self.pt = np.empty((capacity, 3), np.float64)
        self.ps = np.empty((capacity, 3), np.float64)
        self.d = np.empty(capacity, np.float64)

    def query(self, caster, a: np.ndarray, b: np.ndarray, radius: float):
        if a.shape != (3,) or b.shape != (3,):
            raise ValueError("segment ends must be (3,) points")
        args = (caster._nb, caster._ni, caster._verts, caster._slots, caster._depth,
                float(a[0]), float(a[1]), float(a[2]), float(b[0]), float(b[1]), float(b[2]),
                radius)
        count = contacts_kernel(*args, self.tri, self.pt, self.ps, self.d)
        if count > self.tri.shape[0]:
            self._alloc(max(count, 2 * self.tri.shape[0]))
            count = contacts_kernel(*args, self.tri, self.pt, self.ps, self.d)
        # In input-triangle order: the controller's solver takes contacts in the order given, so
        # this keeps its path independent of the tree's layout and visiting order.
        order = np.argsort(self.tri[:count], kind="stable")
        return self.tri[order], self.pt[order], self.ps[order], self.d[order]

"""A brute-force, float64, pure-numpy implementation of the `RayCaster` query API.

`SoupCaster` answers the same questions as `archwalk.walk.raycast.RayCaster` (``cast``,
``cast_batch``, ``capsule_contacts``, ``sphere_contacts``) by testing every triangle whose
bounding box is near the query.  It exists as an independent reference for the controller's
tests (two implementations that agree are worth more than one) and as a fallback collider for
small scenes; it is O(triangles) per query, so the BVH caster is what the viewer uses.

All inputs and outputs are in the scene frame, metres, float64.
"""

from __future__ import annotations


import numpy as np


def _cross(a, b):
    """np.cross for (..., 3) arrays without its axis juggling (4x faster on small arrays)."""
    a, b = np.broadcast_arrays(a, b)
    out = np.empty(a.shape)
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def _closest_on_segments(p0, p1, q0, q1):
    """Closest points between segments p0-p1 (broadcast) and q0-q1, vectorised (Ericson 5.1.9).

    Returns (point on p, point on q), each (K, 3)."""
    d1 = p1 - p0
    d2 = q1 - q0
    r = p0 - q0
    a = np.einsum("ij,ij->i", d1, d1)
    e = np.einsum("ij,ij->i", d2, d2)
    f = np.einsum("ij,ij->i", d2, r)
    c = np.einsum("ij,ij->i", d1, r)
    b = np.einsum("ij,ij->i", d1, d2)
    tiny = 1e-18
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > tiny * np.maximum(a * e, tiny), np.clip((b * f - c * e) / denom, 0, 1), 0.0)
        s = np.where(a <= tiny, 0.0, s)
        t = np.where(e <= tiny, 0.0, (b * s + f) / np.where(e <= tiny, 1.0, e))
        # t outside [0, 1]: clamp it and recompute s for the clamped t.
        t_lo = t < 0
        t_hi = t > 1
        t = np.clip(t, 0, 1)
        s_new = np.clip((t * b - c) / np.where(a <= tiny, 1.0, a), 0, 1)
        s = np.where((t_lo | t_hi) & (a > tiny), s_new, s)
    return p0 + d1 * s[:, None], q0 + d2 * t[:, None]


def _closest_on_triangles(p, A, B, C):
    """Closest point on each triangle (A, B, C: (K, 3)) to points p ((K, 3))."""
    n = _cross(B - A, C - A)
    nn = np.einsum("ij,ij->i", n, n)
    safe = np.where(nn > 1e-30, nn, 1.0)
    # Projection onto the plane, and whether it falls inside the triangle.
    dist = np.einsum("ij,ij->i", p - A, n) / safe
    proj = p - n * dist[:, None]
    inside = nn > 1e-30
    for u, v in ((A, B), (B, C), (C, A)):
        inside &= np.einsum("ij,ij->i", _cross(v - u, proj - u), n) >= 0
    best = proj.copy()
    best_d = np.where(inside, np.einsum("ij,ij->i", p - proj, p - proj), np.inf)
    for u, v in ((A, B), (B, C), (C, A)):
        e = v - u
        ee = np.einsum("ij,ij->i", e, e)
        t = np.clip(np.einsum("ij,ij->i", p - u, e) / np.where(ee > 0, ee, 1.0), 0, 1)
        q = u + e * t[:, None]
        dq = np.einsum("ij,ij->i", p - q, p - q)
        better = dq < best_d
        best[better] = q[better]
        best_d = np.where(better, dq, best_d)
    return best


def _segment_hits_triangle(p0, p1, A, B, C):
    """Where segment p0-p1 crosses each triangle: (hit mask (K,), point (K, 3))."""
    d = p1 - p0
    e1 = B - A
    e2 = C - A
    h = _cross(d, e2)
    det = np.einsum("ij,ij->i", e1, h)
    ok = np.abs(det) > 1e-18
    inv = 1.0 / np.where(ok, det, 1.0)
    s = p0 - A
    u = np.einsum("ij,ij->i", s, h) * inv
    q = _cross(s, e1)
    v = np.einsum("ij,ij->i", d, q) * inv
    t = np.einsum("ij,ij->i", e2, q) * inv
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= 0) & (t <= 1)
    return hit, p0 + d * t[:, None]


class SoupCaster:
    """Brute-force queries over a triangle soup.

    triangles:  (T, 3, 3) float64, scene frame, metres.
    object_ids: (T,) int32, the object index of each triangle.
    """

    def __init__(self, triangles, object_ids):
        self.triangles = np.ascontiguousarray(triangles, dtype=np.float64).reshape(-1, 3, 3)
        self.object_ids = np.asarray(object_ids, dtype=np.int32).reshape(-1)
        if len(self.object_ids) != len(self.triangles):
            raise ValueError("object_ids must have one entry per triangle")
        self._lo = self.triangles.min(axis=1)
        self._hi = self.triangles.max(axis=1)
        e1 = self.triangles[:, 1] - self.triangles[:, 0]
        e2 = self.triangles[:, 2] - self.triangles[:, 0]
        n = _cross(e1, e2)
        ln = np.linalg.norm(n, axis=1)
        self._normals = n / np.where(ln > 0, ln, 1.0)[:, None]

    @classmethod
    def from_scene(cls, scene) -> "SoupCaster":
        tris, obj, _ = scene.triangle_soup()
        return cls(tris, obj)

    # -- rays -------------------------------------------------------------------------------
    def cast_batch(self, origins, directions, t_max=np.inf):
        """Nearest hits of N rays: (distance (N,) inf = miss, triangle (N,) -1 = miss,
        normal (N, 3) unit geometric normal facing the ray origin).  ``directions`` need not
        be unit; distances are in units of |direction| (metres for unit directions)."""
        o = np.asarray(origins, dtype=np.float64).reshape(-1, 3)
        d = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
        n_rays = len(o)
        t_max = np.broadcast_to(np.asarray(t_max, dtype=np.float64), (n_rays,))
        dist = np.full(n_rays, np.inf)
        tri = np.full(n_rays, -1, dtype=np.int64)
        normal = np.zeros((n_rays, 3))
        if len(self.triangles) == 0 or n_rays == 0:
            return dist, tri, normal
        finite = np.all(np.isfinite(o), axis=1) & np.all(np.isfinite(d), axis=1)
        # Only triangles whose box meets the rays' box (when the rays are bounded).
        ends = o + d * np.where(np.isfinite(t_max), t_max, 0.0)[:, None]
        if finite.any() and np.all(np.isfinite(t_max[finite])):
            lo = np.minimum(o[finite], ends[finite]).min(axis=0) - 1e-9
            hi = np.maximum(o[finite], ends[finite]).max(axis=0) + 1e-9
            cand = np.nonzero(np.all(self._hi >= lo, axis=1) & np.all(self._lo <= hi, axis=1))[0]
        else:
            cand = np.arange(len(self.triangles))
        if len(cand) == 0:
            return dist, tri, normal
        A = self.triangles[cand, 0]
        e1 = self.triangles[cand, 1] - A
        e2 = self.triangles[cand, 2] - A
        chunk = max(1, 200_000 // len(cand))
        rays = np.nonzero(finite)[0]
        for c0 in range(0, len(rays), chunk):
            r = rays[c0:c0 + chunk]
            oo, dd = o[r][:, None, :], d[r][:, None, :]
            h = _cross(dd, e2[None])
            det = np.einsum("rkj,kj->rk", h, e1)
            ok = np.abs(det) > 1e-18
            inv = 1.0 / np.where(ok, det, 1.0)
            s = oo - A[None]
            u = np.einsum("rkj,rkj->rk", s, h) * inv
            q = _cross(s, e1[None])
            v = np.einsum("rkj,rkj->rk", q, np.broadcast_to(dd, q.shape)) * inv
            t = np.einsum("rkj,kj->rk", q, e2) * inv
            hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= 0) & (t <= t_max[r][:, None])
            tt = np.where(hit, t, np.inf)
            k = np.argmin(tt, axis=1)
            best = tt[np.arange(len(r)), k]
            got = np.isfinite(best)
            rg = r[got]
            dist[rg] = best[got]
            tri[rg] = cand[k[got]]
            nk = self._normals[cand[k[got]]]
            flip = np.einsum("ij,ij->i", nk, d[rg]) > 0
            normal[rg] = np.where(flip[:, None], -nk, nk)
        return dist, tri, normal

    # -- proximity --------------------------------------------------------------------------
    def capsule_contacts(self, a, b, radius):
        """Triangles closer than ``radius`` to segment a-b: (triangle (K,), point_on_triangle
        (K, 3), point_on_segment (K, 3), distance (K,))."""
        a = np.asarray(a, dtype=np.float64).reshape(3)
        b = np.asarray(b, dtype=np.float64).reshape(3)
        radius = float(radius)
        lo = np.minimum(a, b) - radius
        hi = np.maximum(a, b) + radius
        cand = np.nonzero(np.all(self._hi >= lo, axis=1) & np.all(self._lo <= hi, axis=1))[0]
        empty = (np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0))
        if len(cand) == 0 or not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
            return empty
        T = self.triangles[cand]
        A, B, C = T[:, 0], T[:, 1], T[:, 2]
        k = len(cand)
        p0 = np.broadcast_to(a, (k, 3))
        p1 = np.broadcast_to(b, (k, 3))
        # Candidates: each segment end against the triangle, the segment against each edge.
        best_s = p0.copy()
        best_q = _closest_on_triangles(p0, A, B, C)
        best_d = np.einsum("ij,ij->i", best_s - best_q, best_s - best_q)
        cands = [(p1, _closest_on_triangles(p1, A, B, C))]
        for u, v in ((A, B), (B, C), (C, A)):
            cands.append(_closest_on_segments(p0, p1, u, v))
        for s, q in cands:
            dd = np.einsum("ij,ij->i", s - q, s - q)
            better = dd < best_d
            best_s = np.where(better[:, None], s, best_s)
            best_q = np.where(better[:, None], q, best_q)
            best_d = np.where(better, dd, best_d)
        hit, x = _segment_hits_triangle(p0, p1, A, B, C)
        best_s = np.where(hit[:, None], x, best_s)
        best_q = np.where(hit[:, None], x, best_q)
        best_d = np.where(hit, 0.0, best_d)
        dist = np.sqrt(best_d)
        keep = dist < radius
        return cand[keep], best_q[keep], best_s[keep], dist[keep]

    def sphere_contacts(self, centre, radius):
        """Triangles closer than ``radius`` to a point: same tuple as `capsule_contacts`."""
        return self.capsule_contacts(centre, centre, radius)

"""Which shadow casters can shade what this frame sees in the whole-site sun map.

While the sun moves, the whole-site map (read only beyond the near map, `render.shadow_fit`)
is drawn again on every frame.  A caster matters to it only if its shadow can fall on a
receiver that is visible this frame and looked up in that map.  Every visible point lies in
the view frustum and inside the scene's bounds, so the receivers lie in the convex solid
``R = frustum ∩ bounds``.  A caster shades a receiver point ``p`` only where it lies on the ray
from ``p`` towards the sun, i.e. at ``p``'s light-space x/y and sunward of it (larger light z).
So a caster box is needed only if

* its light-space x/y box, grown by the lookup's reach (normal offset and PCF taps, a few
  texels of the whole map), meets the light-space x/y outline of ``R`` (a convex polygon);
* it is not entirely inside the near window shrunk by that reach (and by the near lookup's own
  normal offset): every receiver behind it there reads the near map; and
* its highest light z is not below the lowest light z of ``R``.

The test is conservative (a box passing it may still cast nothing visible), never the other
way: `tests/test_shadow_receivers.py` checks it against rays cast from points of ``R``.
Frames: scene frame, metres; light space is a `ShadowFit`'s (x right, y up, z towards the sun).
"""

from __future__ import annotations

import numpy as np

from archwalk.render.projection import box_corners, projection_matrix

# How far (whole-map texels) from a receiver's light-space x/y its lookup reads: the normal
# offset (up to 1.5 texels), the PCF taps at +-0.5 texel and their bilinear footprint (+1),
# rounded up with a texel of room.
WHOLE_REACH_TEXELS = 4.0
# The near lookup's normal offset (up to 1.5 near texels), rounded up: a receiver within this
# of the near window's edge may still read the whole map.
NEAR_REACH_TEXELS = 2.0


def frustum_corners(view_rel: np.ndarray, fov_y_deg: float, aspect: float, near_m: float,
                    far_m: float) -> np.ndarray:
    """(8, 3) scene-frame corners of the view frustum of ``view_rel`` (scene frame -> view
    space, float64) and a perspective of ``fov_y_deg`` / ``aspect`` between ``near_m`` and
    ``far_m``; corner i has NDC x, y, z = -1 or +1 by its bits 0, 1, 2."""
    proj = projection_matrix(fov_y_deg, aspect, near_m, far_m, False)
    inv = np.linalg.inv(proj @ view_rel)
    ndc = np.array([[(i & 1) * 2 - 1, ((i >> 1) & 1) * 2 - 1, ((i >> 2) & 1) * 2 - 1, 1.0]
                    for i in range(8)], np.float64)
    h = ndc @ inv.T
    return h[:, :3] / h[:, 3:4]


# corner indices of the 6 faces of a box or frustum (corner bits as in `frustum_corners`)
_FACES = ((0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5))


def _planes(corners: np.ndarray) -> list[tuple[np.ndarray, float]]:
    """Inward (normal, offset) of a convex hexahedron's faces: inside where n . x >= offset."""
    centre = corners.mean(axis=0)
    out = []
    for face in _FACES:
        a, b, c, d = corners[list(face)]
        n = np.cross(c - a, b - a) + np.cross(d - b, c - b)    # robust for thin faces
        norm = np.linalg.norm(n)
        if norm == 0.0:
            continue
        n /= norm
        if n @ centre < n @ a:
            n = -n
        out.append((n, float(n @ (a + b + c + d) / 4.0)))
    return out


def _clip(polygon: np.ndarray, planes) -> np.ndarray:
    """Sutherland-Hodgman: the part of ``polygon`` ((N, 3)) inside every plane."""
    for n, offset in planes:
        if len(polygon) == 0:
            break
        dist = polygon @ n - offset
        out = []
        for i in range(len(polygon)):
            j = (i + 1) % len(polygon)
            if dist[i] >= 0.0:
                out.append(polygon[i])
            if (dist[i] >= 0.0) != (dist[j] >= 0.0):
                t = dist[i] / (dist[i] - dist[j])
                out.append(polygon[i] + t * (polygon[j] - polygon[i]))
        polygon = np.array(out).reshape(-1, 3)
    return polygon


def solid_vertices(frustum: np.ndarray, lo, hi) -> np.ndarray:
    """(N, 3) vertices of ``frustum`` ((8, 3) corners) ∩ the box ``lo``/``hi`` (N = 0 where
    they do not meet): the frustum's faces clipped by the box's planes give every vertex of the
    intersection (those of the frustum inside the box, where the frustum's edges cross the
    box's faces and where the box's edges cross the frustum's faces) but the box's own corners
    inside the frustum, which are added."""
    lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    planes = [(n, float(n @ (lo if n.sum() > 0 else hi))) for n in
              np.vstack([np.eye(3), -np.eye(3)])]
    parts = [_clip(frustum[list(face)], planes) for face in _FACES]
    box = box_corners(lo, hi)
    inside = np.ones(len(box), bool)
    for n, offset in _planes(frustum):
        inside &= box @ n >= offset - 1e-9 * max(1.0, abs(offset))
    return np.concatenate(parts + [box[inside]]).reshape(-1, 3)


def convex_hull_2d(points: np.ndarray) -> np.ndarray:
    """(M, 2) counter-clockwise hull of (N, 2) points (monotone chain; M may be < 3)."""
    pts = np.unique(np.round(np.asarray(points, np.float64), 9), axis=0)
    if len(pts) < 3:
        return pts

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    def half(seq):
        out = []
        for p in seq:
            while len(out) >= 2 and cross(out[-2], out[-1], p) <= 0.0:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def _meets_polygon(bmin: np.ndarray, bmax: np.ndarray, hull: np.ndarray) -> np.ndarray:
    """(K,) bool: boxes ``bmin``/``bmax`` ((K, 2)) meet the convex ``hull`` ((M, 2), CCW)
    (separating axes: x, y and the hull's edge normals)."""
    meets = np.all((bmax >= hull.min(axis=0)) & (bmin <= hull.max(axis=0)), axis=1)
    if len(hull) < 3:
        return meets
    corners = np.stack([bmin, np.column_stack([bmax[:, 0], bmin[:, 1]]), bmax,
                        np.column_stack([bmin[:, 0], bmax[:, 1]])], axis=1)     # (K, 4, 2)
    edges = np.roll(hull, -1, axis=0) - hull
    outward = np.column_stack([edges[:, 1], -edges[:, 0]])                      # CCW: right
    # (K, M): the nearest box corner's distance beyond each edge
    edge_offset = (hull * outward).sum(axis=1)
    beyond = np.einsum("kcd,md->kmc", corners, outward) - edge_offset[None, :, None]
    return meets & ~np.any(beyond.min(axis=2) > 0.0, axis=1)


class ReceiverRegion:
    """The light-space region of this frame's receivers in one map (see the module)."""

    def __init__(self, fit, near_fit, frustum: np.ndarray, bounds_lo, bounds_hi):
        """``fit``: the `ShadowFit` of the map being drawn; ``near_fit``: the near map's when
        ``fit`` is the whole map of a wide site (its receivers are left out), else None;
        ``frustum``: (8, 3) `frustum_corners`; ``bounds_lo``/``bounds_hi``: the scene's bounds
        (all that can be drawn), scene frame, metres."""
        self.fit = whole_fit = fit
        reach = WHOLE_REACH_TEXELS * whole_fit.texel_m
        pad = np.full(3, reach)          # a flat site's bounds still make a solid
        verts = solid_vertices(frustum, np.asarray(bounds_lo) - pad, np.asarray(bounds_hi) + pad)
        self.empty = len(verts) == 0
        if self.empty:
            return
        q = (verts - whole_fit.centre_m) @ whole_fit.rotation.T
        self.hull = convex_hull_2d(q[:, :2])
        # a margin: the lookup moves a receiver's depth by less (normal offset, bias)
        self.lowest_z = float(q[:, 2].min()) - reach
        self.reach = reach
        self.near_inner = None
        if near_fit is not None:
            shrink = near_fit.half_side_m - reach - NEAR_REACH_TEXELS * near_fit.texel_m
            if shrink > 0.0:
                self.near_inner = (near_fit.offset_xy_m - shrink, near_fit.offset_xy_m + shrink)

    def texel_rect(self) -> tuple[int, int, int, int]:
        """(x, y, width, height) texels of the map holding every texel a receiver of
        this region reads (the outline's box grown by the reach, a texel of room): the rest
        of the map need not be drawn this frame.  (0, 0, 0, 0) when nothing is read."""
        if self.empty:
            return (0, 0, 0, 0)
        size, fit = self.fit.size_px, self.fit
        lo = (self.hull.min(axis=0) - self.reach - fit.offset_xy_m) / fit.texel_m + 0.5 * size
        hi = (self.hull.max(axis=0) + self.reach - fit.offset_xy_m) / fit.texel_m + 0.5 * size
        x0, y0 = np.clip(np.floor(lo) - 1, 0, size).astype(int)
        x1, y1 = np.clip(np.ceil(hi) + 1, 0, size).astype(int)
        return (int(x0), int(y0), int(max(x1 - x0, 0)), int(max(y1 - y0, 0)))

    def casts(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """(K,) bool: which boxes ``lo``/``hi`` ((K, 3) scene frame, metres) may shade a
        receiver of this region in this map."""
        lo = np.asarray(lo, np.float64).reshape(-1, 3)
        if self.empty or len(lo) == 0:
            return np.zeros(len(lo), bool)
        corners = box_corners(lo, np.asarray(hi, np.float64).reshape(-1, 3))
        q = (corners - self.fit.centre_m) @ self.fit.rotation.T          # (K, 8, 3)
        qmin, qmax = q[..., :2].min(axis=1), q[..., :2].max(axis=1)
        keep = _meets_polygon(qmin - self.reach, qmax + self.reach, self.hull)
        keep &= q[..., 2].max(axis=1) >= self.lowest_z
        if self.near_inner is not None:
            inner_lo, inner_hi = self.near_inner
            keep &= ~np.all((qmin >= inner_lo) & (qmax <= inner_hi), axis=1)
        return keep

"""Collision answers from ID-buffer probes read back frames late (pure CPU, numpy).

An asynchronous probe is read back `latency` frames after it was rendered, so it cannot answer
"what is in front of the body now"; it can answer "what was inside this box", and the box does
not move.  `ProbeCache` keeps the last few probe images as world-space samples (one per pixel:
the point where that pixel's ray first met a surface, its object, a normal from the depth
around it) together with the box each was taken in, and answers the body's queries from them:

* a **sweep** (`SweepBox` of the body's motion) is answered by a cached probe box that
  *contains* the query box (all 8 corners inside): the samples inside the query box are the
  obstacles in the way, and the round body's travel is ``f - sqrt(R^2 - l^2)`` over them
  (forward f, lateral l, as in `archwalk.walk.collide.round_travel`).  A probe ray that hit
  something *before* reaching the query box leaves the box behind it unknown; such a ray inside
  the query's cross-section counts as an obstacle at the query's near face (conservative).
* a **ground** query is answered by a cached down-looking box that contains the footprint
  square and the height range: the highest sample in the footprint.
* a query no cached probe contains gets `HOLD`: the body must not move that way yet.  This is
  what makes late answers safe: the body never moves into space no probe has seen.  The probes
  are submitted ahead of the body (`archwalk.probe.async_collider.AsyncIdProbeCollider`), wide
  and deep enough for the motion of the frames until they come back, so holds happen only on the
  first frames, after a teleport, and for a frame or two after a sharp turn.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from archwalk.walk.collide import GroundHit, SweepBox, SweepHit

HOLD = "hold"
EPS_M = 1e-6
GRAZE_M = 0.005


# (8, 3): each corner as (lateral sign, vertical sign, fraction of the depth), in the order
# box_corners returns them.
_CORNER_STEPS = np.array([(sx, sy, depth) for sx in (-1.0, 1.0) for sy in (-1.0, 1.0)
                          for depth in (0.0, 1.0)])


def _cross(a, b) -> np.ndarray:
    """a x b for two (3,) vectors (np.cross's own overhead is most of the cache's time)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def _frame(box: SweepBox):
    f = np.asarray(box.forward, float)
    u = np.asarray(box.up, float)
    return f, u, _cross(f, u)


def box_corners(box: SweepBox) -> np.ndarray:
    """(8, 3) corners of a sweep box, scene frame."""
    f, u, r = _frame(box)
    s = _CORNER_STEPS
    return (np.asarray(box.centre, float) + (s[:, 0:1] * box.half_width_m) * r
            + (s[:, 1:2] * box.half_height_m) * u + (s[:, 2:3] * box.far_m) * f)


def contains(outer: SweepBox, inner: SweepBox, eps: float = 1e-6, inner_corners=None) -> bool:
    """Whether all 8 corners of ``inner`` (``inner_corners``: `box_corners` of it, when the
    caller has them) lie inside ``outer``."""
    f, u, r = _frame(outer)
    corners = box_corners(inner) if inner_corners is None else inner_corners
    rel = corners - outer.centre
    return bool(np.all(np.abs(rel @ r) <= outer.half_width_m + eps)
                and np.all(np.abs(rel @ u) <= outer.half_height_m + eps)
                and np.all(rel @ f >= -eps) and np.all(rel @ f <= outer.far_m + eps))


class _Entry:
    """One probe image as world-space samples."""

    def __init__(self, box: SweepBox, distance_m: np.ndarray, ids: np.ndarray):
        self.box = box
        n = distance_m.shape[0]
        f, u, r = _frame(box)
        c = (np.arange(n) + 0.5) / n * 2.0 - 1.0
        ys, xs = np.meshgrid(c * box.half_height_m, c * box.half_width_m, indexing="ij")
        base = box.centre + xs[..., None] * r + ys[..., None] * u  # (n, n, 3) ray origins
        self.hit = np.isfinite(distance_m)
        d = np.where(self.hit, distance_m, box.far_m)
        self.points = base + d[..., None] * f           # first hit, or the far end (free)
        self.origins = base
        self.ids = ids.astype(np.int64) - 1             # object index, -1 none
        self.spacing_m = 2.0 * max(box.half_width_m, box.half_height_m) / n
        self.normals = self._normals(d, f, r, u, n)

    def _normals(self, d, f, r, u, n):
        """Per-pixel normal from the depth gradient (central differences where the neighbours
        are on the same object and within 15 pixels of depth per pixel: walls down to ~4 degrees
        of grazing incidence), else -forward."""
        box = self.box
        px = 2.0 * box.half_width_m / n
        py = 2.0 * box.half_height_m / n
        normals = np.tile(-f, (n, n, 1))
        self.valid = np.zeros((n, n), bool)
        if n < 3:
            return normals
        gx = np.zeros((n, n))
        gy = np.zeros((n, n))
        okx = np.zeros((n, n), bool)
        oky = np.zeros((n, n), bool)
        same_x = (self.ids[:, 2:] == self.ids[:, :-2]) & self.hit[:, 2:] & self.hit[:, :-2]
        dx = d[:, 2:] - d[:, :-2]
        okx[:, 1:-1] = same_x & (np.abs(dx) <= 30.0 * px)
        gx[:, 1:-1] = dx / (2.0 * px)
        same_y = (self.ids[2:, :] == self.ids[:-2, :]) & self.hit[2:, :] & self.hit[:-2, :]
        dy = d[2:, :] - d[:-2, :]
        oky[1:-1, :] = same_y & (np.abs(dy) <= 30.0 * py)
        gy[1:-1, :] = dy / (2.0 * py)
        ok = okx & oky & self.hit
        # The surface d(x, y): its normal facing back along the probe is (gx r + gy u - f).
        nrm = gx[..., None] * r + gy[..., None] * u - f
        nrm /= np.linalg.norm(nrm, axis=-1, keepdims=True)
        normals[ok] = nrm[ok]
        self.valid = ok
        return normals


class ProbeCache:
    """The last ``size`` probe images per kind ("sweep" boxes and "ground" boxes)."""

    def __init__(self, size: int = 6):
        self._entries = {"sweep": deque(maxlen=size), "ground": deque(maxlen=size)}

    def clear(self) -> None:
        for q in self._entries.values():
            q.clear()

    def add(self, kind: str, box: SweepBox, distance_m: np.ndarray, ids: np.ndarray) -> None:
        self._entries[kind].appendleft(_Entry(box, np.asarray(distance_m, float), np.asarray(ids)))

    def sweep(self, query: SweepBox):
        """`SweepHit` (distance = travel + radius), None (free) or `HOLD`."""
        corners = box_corners(query)
        for e in self._entries["sweep"]:
            if contains(e.box, query, inner_corners=corners):
                answer = self._sweep_in(e, query)
                if answer is not HOLD:
                    return answer
        return HOLD

    def _sweep_in(self, e: _Entry, q: SweepBox):
        f, u, r = _frame(q)
        R = q.half_width_m
        if e.spacing_m > 0.5 * R:
            return HOLD  # too coarse: something thin could sit between its samples
        rel_p = (e.points - q.centre).reshape(-1, 3)
        lat = rel_p @ r
        ver = rel_p @ u
        fwd = rel_p @ f
        # Samples grazing the cross-section's side (within GRAZE_M) are left out: a wall the
        # body slides along is sampled at lateral ~R, and counting it would brake the slide.
        # The body can then drift at most GRAZE_M (< the 1 cm skin) towards such a wall.
        inside = (np.abs(lat) < R - GRAZE_M) & (np.abs(ver) <= q.half_height_m)
        hit = e.hit.reshape(-1)
        # Rays ending before the query's near face, with their end inside its cross-section:
        # what lies behind them is unknown.
        # (Well inside only: a wall the body slides along, at the edge of its cross-section,
        # is not a blind spot.)
        blind = (np.abs(lat) < R - 0.02) & (np.abs(ver) <= q.half_height_m) & hit & (fwd < -0.02)
        if blind.any():
            k = int(np.nonzero(blind)[0][0])
            return SweepHit(R, int(e.ids.reshape(-1)[k]), -f, 0.0)
        obstacle = inside & hit & (fwd <= q.far_m)
        if not obstacle.any():
            return None
        travel = fwd - np.sqrt(np.maximum(R * R - lat * lat, 0.0))
        travel = np.where(obstacle, travel, np.inf)
        k = int(np.argmin(travel))
        nearest = int(np.argmin(np.where(obstacle, fwd, np.inf)))
        # The slide normal: the mean of the valid normals where the body touches first (within
        # 1 cm of it), since the very first sample often sits on an edge (a sill, a jamb)
        # whose depth gradient is not defined.
        near = (travel <= travel[k] + 0.01) & e.valid.reshape(-1)
        if near.any():
            n = e.normals.reshape(-1, 3)[near].mean(axis=0)
            n = n / max(float(np.linalg.norm(n)), 1e-12)
        else:
            n = -f
        return SweepHit(float(fwd[nearest]), int(e.ids.reshape(-1)[nearest]), n, float(travel[k]))

    def ground(self, feet, half_m: float, up_m: float, down_m: float, min_normal_y: float):
        """`GroundHit` (highest sample in the footprint square), None, or `HOLD`."""
        centre = np.asarray(feet, float) + np.array([0.0, up_m, 0.0])
        query = SweepBox(centre, np.array([0.0, -1.0, 0.0]), np.array([0.0, 0.0, -1.0]),
                         half_m, half_m, up_m + down_m)
        corners = box_corners(query)
        for e in self._entries["ground"]:
            if contains(e.box, query, inner_corners=corners):
                if e.spacing_m > half_m:
                    return HOLD  # fewer than ~4 samples would fall in the footprint
                rel = (e.points - centre).reshape(-1, 3)
                inside = (e.hit.reshape(-1) & (np.abs(rel[:, 0]) <= half_m)
                          & (np.abs(rel[:, 2]) <= half_m) & (rel[:, 1] <= EPS_M)
                          & (rel[:, 1] >= -(up_m + down_m)))
                if not inside.any():
                    return None
                k = int(np.argmax(np.where(inside, rel[:, 1], -np.inf)))
                n = e.normals.reshape(-1, 3)[k]
                n = -n if n[1] < 0 else n
                return GroundHit(float(centre[1] + rel[k, 1]), n, int(e.ids.reshape(-1)[k]),
                                 bool(n[1] >= min_normal_y))
        return HOLD

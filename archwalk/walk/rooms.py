"""The largest room of a model seen from inside (scene frame, metres, +Y up): where a visitor
starts in an interior-only model.

A grid of points `ROOM_GRID_M` apart, `ROOM_PROBE_M` above the building's lowest point, covers
the building's box; a point is *in a room* when it is enclosed (`entrances.enclosed_many`) and
has a walkable floor within 1.5 m below.  Neighbouring room points with no wall between them (a
level ray from one reaches the other) are one room; the room with the most points is the
largest.  The visitor stands at its point farthest from the walls (the room's middle) and faces
its longest clear view.
"""

from __future__ import annotations

import math

import numpy as np

from archwalk.walk.entrances import cast_rays, enclosed_many, yaw_of

ROOM_GRID_M = 0.5
ROOM_PROBE_M = 1.2


def _components(ok: np.ndarray, link_x: np.ndarray, link_z: np.ndarray) -> np.ndarray:
    """Labels (-1: not a room point) of the 4-connected components of ``ok`` on the grid."""
    label = np.full(ok.shape, -1, dtype=np.int64)
    nx, nz = ok.shape
    count = 0
    for i0 in range(nx):
        for k0 in range(nz):
            if not ok[i0, k0] or label[i0, k0] >= 0:
                continue
            label[i0, k0] = count
            stack = [(i0, k0)]
            while stack:
                i, k = stack.pop()
                for di, dk, linked in ((1, 0, i + 1 < nx and link_x[i, k]),
                                       (-1, 0, i > 0 and link_x[i - 1, k]),
                                       (0, 1, k + 1 < nz and link_z[i, k]),
                                       (0, -1, k > 0 and link_z[i, k - 1])):
                    a, b = i + di, k + dk
                    if linked and ok[a, b] and label[a, b] < 0:
                        label[a, b] = count
                        stack.append((a, b))
            count += 1
    return label


def largest_room(caster, lo, hi, y_base: float, eye_h: float):
    """(eye (3,) scene frame, yaw_deg, floor area m^2) in the largest room, or None."""
    xs = np.arange(lo[0] + 0.5 * ROOM_GRID_M, hi[0], ROOM_GRID_M)
    zs = np.arange(lo[2] + 0.5 * ROOM_GRID_M, hi[2], ROOM_GRID_M)
    if len(xs) == 0 or len(zs) == 0:
        return None
    gx, gz = np.meshgrid(xs, zs, indexing="ij")
    y = y_base + ROOM_PROBE_M
    pts = np.stack([gx.ravel(), np.full(gx.size, y), gz.ravel()], axis=1)
    down, tri, nrm = cast_rays(caster, pts, (0.0, -1.0, 0.0), 1.5)
    ok = (tri >= 0) & (nrm[:, 1] > 0.7)
    ok &= enclosed_many(caster, pts)
    ok = ok.reshape(gx.shape)
    if not ok.any():
        return None
    free_x = cast_rays(caster, pts, (1.0, 0.0, 0.0), ROOM_GRID_M)[1].reshape(gx.shape) < 0
    free_z = cast_rays(caster, pts, (0.0, 0.0, 1.0), ROOM_GRID_M)[1].reshape(gx.shape) < 0
    label = _components(ok, free_x, free_z)
    sizes = np.bincount(label[label >= 0])
    room = int(np.argmax(sizes))
    cells = np.flatnonzero(label.ravel() == room)
    ring = np.array([(math.sin(a), 0.0, -math.cos(a)) for a in np.arange(16) * math.pi / 8])
    dist, _, _ = cast_rays(caster, np.repeat(pts[cells], 16, axis=0), np.tile(ring, (len(cells), 1)),
                       100.0)
    dist = dist.reshape(len(cells), 16)
    best = int(np.argmax(dist.min(axis=1)))
    cell = cells[best]
    view = ring[int(np.argmax(dist[best]))]
    floor = y - float(down[cell])
    eye = np.array([pts[cell, 0], floor + eye_h, pts[cell, 2]])
    return eye, yaw_of(view) or 0.0, float(sizes[room]) * ROOM_GRID_M ** 2

"""Which room (`archwalk.scene.Room`, an IFC IfcSpace volume) a point is in: a vertical ray
parity test against the room's closed triangle surface, pure numpy.

A point is inside a closed surface when a ray from it crosses the surface an odd number of
times.  The ray goes straight up (+Y), so a triangle is crossed when the point's (x, z) lies
inside the triangle's (x, z) projection and the triangle is above the point there.  Points on a
shared edge of two projected triangles are counted for exactly one of them (a tie-break on the
edge's direction, the rasteriser's top-left rule), so a ray through an edge or a vertex is not
counted twice.  Vertical triangles (zero projected area) are never crossed.
"""

from __future__ import annotations

import numpy as np


def _crossings(triangles: np.ndarray, point: np.ndarray) -> int:
    """How many of ``triangles`` (T, 3, 3) the upward ray from ``point`` (3,) crosses."""
    px, py, pz = (float(v) for v in point)
    a, b, c = (triangles[:, i, :].astype(np.float64) for i in range(3))
    area = (b[:, 0] - a[:, 0]) * (c[:, 2] - a[:, 2]) - (b[:, 2] - a[:, 2]) * (c[:, 0] - a[:, 0])
    flip = area < 0.0
    b, c = np.where(flip[:, None], c, b), np.where(flip[:, None], b, c)
    area = np.abs(area)
    inside = area > 0.0
    weights = []
    for p0, p1 in ((b, c), (c, a), (a, b)):  # edge opposite to a, b, c
        dx, dz = p1[:, 0] - p0[:, 0], p1[:, 2] - p0[:, 2]
        w = dx * (pz - p0[:, 2]) - dz * (px - p0[:, 0])
        owns_edge = (dz < 0.0) | ((dz == 0.0) & (dx > 0.0))
        inside &= (w > 0.0) | ((w == 0.0) & owns_edge)
        weights.append(w)
    if not np.any(inside):
        return 0
    wa, wb, wc = (w[inside] for w in weights)
    y = (wa * a[inside, 1] + wb * b[inside, 1] + wc * c[inside, 1]) / area[inside]
    return int(np.count_nonzero(y > py))


def room_at(rooms, point_scene) -> int | None:
    """Index into ``rooms`` of the room holding ``point_scene`` (scene frame, metres), or None.
    Where rooms overlap, the first in the list wins."""
    point = np.asarray(point_scene, dtype=np.float64).reshape(3)
    for index, room in enumerate(rooms):
        tris = room.triangles
        if not len(tris):
            continue
        lo, hi = tris.min(axis=(0, 1)), tris.max(axis=(0, 1))
        if np.any(point < lo) or np.any(point > hi):
            continue
        if _crossings(tris, point) % 2 == 1:
            return index
    return None


def rooms_along(scene, points_file, every_m: float = 0.25) -> list[str]:
    """The labels (`Room.label`) of the rooms a path passes through, in order; a room left and
    entered again with no other room in between is listed once.  ``points_file``: (K, 3) file-frame points (metres) along
    the path, sampled here every ``every_m`` of path length (and at its ends)."""
    rooms = getattr(scene, "rooms", None) or []
    points = np.asarray(points_file, dtype=np.float64).reshape(-1, 3)
    if not rooms or not len(points):
        return []
    names: list[str] = []
    last_room, since = -1, every_m
    for i, point in enumerate(points):
        if i:
            since += float(np.linalg.norm(point - points[i - 1]))
        if since < every_m and i != len(points) - 1:
            continue
        since = 0.0
        index = room_at(rooms, scene.to_scene_frame(point))
        if index is not None and index != last_room:
            names.append(rooms[index].label)
        if index is not None:
            last_room = index
    return names

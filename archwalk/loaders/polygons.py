"""Triangulating polygon faces (quads and n-gons) without filling in their concave parts.

Architectural OBJ files from Blender carry concave n-gons: a wall with a door cut by a Boolean
becomes one U-shaped polygon around the opening.  A fan triangulation (what most readers do)
covers the opening; here every polygon is projected onto its best-fit plane (Newell normal) and
ear-clipped with mapbox_earcut, and every output triangle keeps the polygon's winding.

Coordinates are whatever the caller gives (file units, float64); nothing here depends on units.
Each polygon is shifted to its first vertex before any arithmetic so that georeferenced models
(coordinates ~1e6) keep their precision.
"""

from __future__ import annotations

import mapbox_earcut
import numpy as np


def newell_normals(points: np.ndarray) -> np.ndarray:
    """Newell normals of a batch of polygons with the same corner count.

    points: (P, K, 3) float64 corner positions, in order around each polygon.
    Returns (P, 3) float64 normals, not normalised; their length is twice the projected area
    and they point to the side from which the corners run counter-clockwise.
    """
    p = points - points[:, :1, :]
    q = np.roll(p, -1, axis=1)
    # sum over edges of (p_i x p_{i+1}) — the exact area vector of a planar polygon.
    return np.cross(p, q).sum(axis=1)


def triangulate_quads(points: np.ndarray) -> np.ndarray:
    """Split quads into two triangles each, along a diagonal that keeps both triangles facing the
    way the quad does (so a concave "dart" quad is split through its reflex corner).

    points: (P, 4, 3) float64 corners a, b, c, d in file order.
    Returns (P, 2, 3) int64 corner numbers (0..3) into each quad, same winding as the quad.
    """
    n = newell_normals(points)
    a, b, c, d = (points[:, i, :] for i in range(4))
    # Split a-c gives (a, b, c) and (a, c, d); it is valid when both face along n.
    t1 = np.einsum("ij,ij->i", np.cross(b - a, c - a), n)
    t2 = np.einsum("ij,ij->i", np.cross(c - a, d - a), n)
    use_bd = ~((t1 > 0) & (t2 > 0))
    # Split b-d gives (a, b, d) and (b, c, d); only take it when it is actually valid, so that
    # degenerate quads (all products zero) keep the conventional a-c split.
    s1 = np.einsum("ij,ij->i", np.cross(b - a, d - a), n)
    s2 = np.einsum("ij,ij->i", np.cross(c - b, d - b), n)
    use_bd &= (s1 > 0) & (s2 > 0)
    out = np.empty((len(points), 2, 3), dtype=np.int64)
    out[:] = np.array([[0, 1, 2], [0, 2, 3]])
    out[use_bd] = np.array([[0, 1, 3], [1, 2, 3]])
    return out


def _plane_bases(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Orthonormal in-plane axes (u, v) with u x v along each normal, and which normals are
    usable (finite, non-zero).  normals: (P, 3)."""
    length = np.linalg.norm(normals, axis=1)
    ok = np.isfinite(length) & (length > 0)
    n = np.where(ok[:, None], normals / np.where(ok, length, 1.0)[:, None], [0.0, 0.0, 1.0])
    # Start from the world axis least aligned with n to keep u well conditioned.
    helper = np.zeros_like(n)
    helper[np.arange(len(n)), np.argmin(np.abs(n), axis=1)] = 1.0
    u = np.cross(helper, n)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(n, u)
    return u, v, ok


def triangulate_polygons(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ear-clip a batch of simple polygons (convex or concave) with the same corner count K.

    points: (P, K, 3) float64 corners in order.  Returns (tris, polygon): tris (T, 3) int64
    corner numbers (0..K-1) into their polygon, polygon (T,) int64 which polygon each belongs
    to, in polygon order.  Every triangle is wound like its polygon (normal along the Newell
    normal); a simple polygon gives K - 2 triangles, a degenerate one (collinear or repeated
    corners) what earcut manages, possibly none; one with non-finite corners is fanned, so that
    the normaliser sees (and rejects) the bad values instead of them vanishing here.
    """
    n_poly, k = points.shape[:2]
    if n_poly == 0 or k < 3:
        return np.zeros((0, 3), np.int64), np.zeros(0, np.int64)
    local = points - points[:, :1, :]
    normals = newell_normals(local)
    u, v, ok = _plane_bases(normals)
    finite = np.all(np.isfinite(normals), axis=1)
    with np.errstate(invalid="ignore"):
        flat = np.ascontiguousarray(np.stack([np.einsum("pkc,pc->pk", local, u),
                                              np.einsum("pkc,pc->pk", local, v)], axis=-1))
    ring = np.array([k], dtype=np.uint32)
    earcut = mapbox_earcut.triangulate_float64
    # (u, v, n) is right-handed, so each polygon runs counter-clockwise in its (u, v).
    usable = np.flatnonzero(ok)
    results = [earcut(flat[i], ring) for i in usable.tolist()]
    sizes = np.fromiter((np.size(r) // 3 for r in results), dtype=np.int64, count=len(results))
    pieces = [np.concatenate(results).astype(np.int64).reshape(-1)] if sizes.sum() else []
    owners = [np.repeat(usable, sizes)] if sizes.sum() else []
    fan_polys = np.flatnonzero(~finite)
    if len(fan_polys):
        fan = np.stack([np.zeros(k - 2, np.int64), np.arange(1, k - 1), np.arange(2, k)], axis=1)
        pieces.append(np.tile(fan.reshape(-1), len(fan_polys)))
        owners.append(np.repeat(fan_polys, k - 2))
    if not pieces:
        return np.zeros((0, 3), np.int64), np.zeros(0, np.int64)
    tris = np.concatenate(pieces).reshape(-1, 3)
    owner = np.concatenate(owners)
    # earcut's own output order is not the polygon's: flip triangles wound the other way.
    f = flat[owner[:, None], tris]  # (T, 3, 2)
    signed = ((f[:, 1, 0] - f[:, 0, 0]) * (f[:, 2, 1] - f[:, 0, 1])
              - (f[:, 1, 1] - f[:, 0, 1]) * (f[:, 2, 0] - f[:, 0, 0]))
    flip = (signed < 0) & ok[owner]
    tris[flip] = tris[flip][:, [0, 2, 1]]
    order = np.argsort(owner, kind="stable")
    return tris[order], owner[order]


def triangulate_polygon(points: np.ndarray) -> np.ndarray:
    """Ear-clip one polygon given as (K, 3) float64 corners in order: (T, 3) int64 corner
    numbers (0..K-1); see `triangulate_polygons`."""
    return triangulate_polygons(np.asarray(points, dtype=np.float64)[None])[0]


def triangulate_faces(positions: np.ndarray, corners: np.ndarray, counts: np.ndarray):
    """Triangulate a list of polygon faces.

    positions: (V, 3) float64 vertex positions (any units).
    corners:   (C,) int64 vertex numbers into ``positions``, the faces' corners concatenated.
    counts:    (F,) int64 corners per face (sum == C).
    Returns (tri_corners, tri_face, skipped): tri_corners (T, 3) int64 positions into
    ``corners`` (not vertex numbers: the caller maps them, so that per-corner data such as uvs
    follows), tri_face (T,) int64 face number of each triangle, and the number of faces that
    gave no triangle (fewer than 3 corners or degenerate).
    """
    counts = np.asarray(counts, dtype=np.int64)
    offsets = np.zeros(len(counts), dtype=np.int64)
    if len(counts) > 1:
        np.cumsum(counts[:-1], out=offsets[1:])
    pieces: list[tuple[np.ndarray, np.ndarray]] = []
    skipped = int(np.count_nonzero(counts < 3))

    tri_faces = np.flatnonzero(counts == 3)
    if len(tri_faces):
        base = offsets[tri_faces]
        pieces.append((base[:, None] + np.arange(3), tri_faces))

    quad_faces = np.flatnonzero(counts == 4)
    if len(quad_faces):
        base = offsets[quad_faces]
        quad_corners = base[:, None] + np.arange(4)
        local = triangulate_quads(positions[corners[quad_corners]])  # (Q, 2, 3) in 0..3
        tris = np.take_along_axis(quad_corners[:, None, :].repeat(2, axis=1), local, axis=2)
        pieces.append((tris.reshape(-1, 3), np.repeat(quad_faces, 2)))

    big = np.flatnonzero(counts > 4)
    for k in np.unique(counts[big]).tolist():
        faces = big[counts[big] == k]
        face_corners = offsets[faces][:, None] + np.arange(k)
        local, owner = triangulate_polygons(positions[corners[face_corners]])
        skipped += len(faces) - len(np.unique(owner))
        if len(local):
            pieces.append((face_corners[owner[:, None], local], faces[owner]))

    if not pieces:
        return np.zeros((0, 3), dtype=np.int64), np.zeros(0, dtype=np.int64), skipped
    if len(pieces) == 1 and len(big) == 0:
        return pieces[0][0], pieces[0][1], skipped  # only triangles or only quads: in face order
    tri_corners = np.concatenate([p[0] for p in pieces])
    tri_face = np.concatenate([p[1] for p in pieces])
    # Keep the file's face order (triangles, quads and n-gons were gathered separately).
    order = np.argsort(tri_face, kind="stable")
    return tri_corners[order], tri_face[order], skipped

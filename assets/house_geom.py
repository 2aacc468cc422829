"""Closed, flat-shaded convex solids for the sample house (pure numpy).

Every solid is built in the file frame (metres, +Y up) with world-scaled texture coordinates, so
a texture tiles every ``tile_m`` metres whatever the size of the piece.  Faces are planar convex
polygons, fan-triangulated, counter-clockwise seen from outside; each face has its own vertices so
normals are flat (a box is 24 vertices, 12 triangles) and edges stay crisp when lit.

uvs follow trimesh's convention (v up, origin at the image's bottom-left); trimesh's glTF export
writes ``(u, 1 - v)``.  Since every texture of the house tiles, only the tile size matters.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class MeshData:
    """A triangle mesh: positions (N,3) float64 metres, normals (N,3) unit, uvs (N,2), faces (M,3)."""

    positions: np.ndarray
    normals: np.ndarray
    uvs: np.ndarray
    faces: np.ndarray


def _newell_normal(poly: np.ndarray) -> np.ndarray:
    """Unit normal of a planar polygon (K,3) by Newell's method (robust for any convex K-gon)."""
    nxt = np.roll(poly, -1, axis=0)
    n = np.array([
        np.sum((poly[:, 1] - nxt[:, 1]) * (poly[:, 2] + nxt[:, 2])),
        np.sum((poly[:, 2] - nxt[:, 2]) * (poly[:, 0] + nxt[:, 0])),
        np.sum((poly[:, 0] - nxt[:, 0]) * (poly[:, 1] + nxt[:, 1])),
    ])
    length = np.linalg.norm(n)
    if length < 1e-15:
        raise ValueError("degenerate face")
    return n / length


def _project_uv(points: np.ndarray, normal: np.ndarray, tile_m: float) -> np.ndarray:
    """World-scaled planar uvs: drop the coordinate the face is most perpendicular to."""
    axis = int(np.argmax(np.abs(normal)))
    if axis == 1:      # floors, ceilings, tops: (x, z)
        uv = points[:, [0, 2]]
    elif axis == 0:    # faces looking along x: (z, y)
        uv = points[:, [2, 1]]
    else:              # faces looking along z: (x, y)
        uv = points[:, [0, 1]]
    return uv / tile_m


def convex_solid(vertices, face_loops, tile_m: float = 1.0) -> MeshData:
    """A closed convex solid from corner points and faces given as index loops (any winding).

    Each loop is re-oriented so that its normal points away from the solid's centroid, which is
    correct for convex solids and keeps callers free of winding bookkeeping."""
    verts = np.asarray(vertices, dtype=np.float64)
    centre = verts.mean(axis=0)
    positions, normals, uvs, faces = [], [], [], []
    base = 0
    for loop in face_loops:
        poly = verts[list(loop)]
        n = _newell_normal(poly)
        if np.dot(n, poly.mean(axis=0) - centre) < 0.0:
            poly = poly[::-1]
            n = -n
        k = len(poly)
        positions.append(poly)
        normals.append(np.repeat(n[None, :], k, axis=0))
        uvs.append(_project_uv(poly, n, tile_m))
        faces.extend((base, base + i, base + i + 1) for i in range(1, k - 1))
        base += k
    return MeshData(np.concatenate(positions), np.concatenate(normals), np.concatenate(uvs),
                    np.asarray(faces, dtype=np.int64))


# Corner index = 4*i + 2*j + k for the hexahedron corner (i, j, k) in {0,1}^3.
_HEX_FACES = [
    (0, 1, 3, 2), (4, 5, 7, 6),   # i = 0, i = 1
    (0, 1, 5, 4), (2, 3, 7, 6),   # j = 0, j = 1
    (0, 2, 6, 4), (1, 3, 7, 5),   # k = 0, k = 1
]


def hexahedron(corners, tile_m: float = 1.0) -> MeshData:
    """A convex six-sided solid from 8 corners ordered (i, j, k) -> index 4i + 2j + k, where i,
    j, k step along the solid's three edge directions (roughly x, y, z)."""
    return convex_solid(np.asarray(corners, dtype=np.float64).reshape(8, 3), _HEX_FACES, tile_m)


def box(lo, hi, tile_m: float = 1.0) -> MeshData:
    """An axis-aligned box from corner ``lo`` to corner ``hi`` (metres, file frame)."""
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    if np.any(hi - lo <= 0.0):
        raise ValueError(f"empty box {lo.tolist()} .. {hi.tolist()}")
    corners = [[(lo, hi)[i][0], (lo, hi)[j][1], (lo, hi)[k][2]]
               for i in (0, 1) for j in (0, 1) for k in (0, 1)]
    return hexahedron(corners, tile_m)


def prism_x(x0: float, x1: float, polygon_zy, tile_m: float = 1.0) -> MeshData:
    """A convex polygon in the (z, y) plane extruded along x from ``x0`` to ``x1`` (gables, roof
    slabs): ``polygon_zy`` is a list of (z, y) points in order around the polygon."""
    poly = np.asarray(polygon_zy, dtype=np.float64)
    k = len(poly)
    verts = [[x, y, z] for x in (x0, x1) for z, y in poly]
    loops = [list(range(k)), list(range(k, 2 * k))]
    loops += [[i, (i + 1) % k, k + (i + 1) % k, k + i] for i in range(k)]
    return convex_solid(verts, loops, tile_m)


def cylinder_y(centre_xz, y0: float, y1: float, radius: float, sections: int = 8,
               tile_m: float = 1.0) -> MeshData:
    """An upright prism with ``sections`` sides (a low-poly cylinder), from y0 to y1."""
    angles = 2.0 * np.pi * np.arange(sections) / sections
    ring = np.stack([centre_xz[0] + radius * np.cos(angles), centre_xz[1] + radius * np.sin(angles)], 1)
    verts = [[x, y, z] for y in (y0, y1) for x, z in ring]
    n = sections
    loops = [list(range(n)), list(range(n, 2 * n))]
    loops += [[i, (i + 1) % n, n + (i + 1) % n, n + i] for i in range(n)]
    return convex_solid(verts, loops, tile_m)


def icosphere(centre, radius: float, subdivisions: int = 1, tile_m: float = 1.0) -> MeshData:
    """A flat-shaded icosphere (low-poly tree crown): 20 * 4**subdivisions triangles."""
    import trimesh  # only for its (deterministic) icosphere topology

    ico = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    verts = np.asarray(ico.vertices, dtype=np.float64) + np.asarray(centre, dtype=np.float64)
    return convex_solid(verts, np.asarray(ico.faces).tolist(), tile_m)


def merge(meshes: list[MeshData]) -> MeshData:
    """Concatenate meshes into one (the pieces of one named object)."""
    if not meshes:
        raise ValueError("nothing to merge")
    offsets = np.cumsum([0] + [len(m.positions) for m in meshes[:-1]])
    return MeshData(
        np.concatenate([m.positions for m in meshes]),
        np.concatenate([m.normals for m in meshes]),
        np.concatenate([m.uvs for m in meshes]),
        np.concatenate([m.faces + off for m, off in zip(meshes, offsets)]),
    )


def quad_y(x0: float, x1: float, z0: float, z1: float, y: float, tile_m: float = 1.0) -> MeshData:
    """A single upward-facing rectangle at height y (the garden ground around the house)."""
    pts = np.array([[x0, y, z0], [x0, y, z1], [x1, y, z1], [x1, y, z0]], dtype=np.float64)
    n = np.array([0.0, 1.0, 0.0])
    return MeshData(pts, np.repeat(n[None], 4, axis=0), _project_uv(pts, n, tile_m),
                    np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int64))


def wall_pieces(u_range, y_range, n_range, openings, along: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """Split a straight wall into solid boxes around its rectangular openings.

    u_range: (u0, u1) extent along the wall; y_range: (y0, y1); n_range: (n0, n1) across the
    thickness; ``along`` is "x" (u = x, n = z) or "z" (u = z, n = x).  openings: (ua, ub, ya, yb)
    rectangles, non-overlapping along u, inside the wall.  Returns (lo, hi) box corners that
    tile the wall exactly minus the openings: full-height columns between openings, and pieces
    below and above each opening."""
    u0, u1 = u_range
    y0, y1 = y_range
    ops = sorted(openings)
    for (a0, a1, b0, b1) in ops:
        if not (u0 < a0 < a1 < u1 and y0 <= b0 < b1 <= y1):
            raise ValueError(f"opening {(a0, a1, b0, b1)} not inside wall {u_range} x {y_range}")
    for first, second in zip(ops, ops[1:]):
        if first[1] > second[0]:
            raise ValueError("openings overlap")
    rects = []  # (ua, ub, ya, yb) in the wall plane
    cursor = u0
    for (a0, a1, b0, b1) in ops:
        if a0 > cursor:
            rects.append((cursor, a0, y0, y1))
        if b0 > y0:
            rects.append((a0, a1, y0, b0))
        if b1 < y1:
            rects.append((a0, a1, b1, y1))
        cursor = a1
    if cursor < u1:
        rects.append((cursor, u1, y0, y1))
    n0, n1 = n_range
    boxes = []
    for (a0, a1, b0, b1) in rects:
        if along == "x":
            boxes.append((np.array([a0, b0, n0]), np.array([a1, b1, n1])))
        else:
            boxes.append((np.array([n0, b0, a0]), np.array([n1, b1, a1])))
    return boxes

"""Synthetic geometry for collision tests and benchmarks: boxes, floors, stairs, ramps, built
into a real `Scene` (so the ray caster, the ID probe and the controller all read the same
thing).  Coordinates given to the builder are scene-frame coordinates; ``build(origin_m)``
places the scene frame at ``origin_m`` in the file frame (file = scene + origin_m), so a
georeferenced model is one call away.  Metres, +Y up.
"""

from __future__ import annotations

import math

import numpy as np

from archwalk.scene import Material, Primitive, Scene, SceneObject

# The 12 outward-facing (counter-clockwise) triangles of a unit box, as corner indices where
# corner i has x = i & 1, y = (i >> 1) & 1, z = (i >> 2) & 1.
_BOX_FACES = np.array([
    [0, 4, 6], [0, 6, 2],  # -x
    [1, 3, 7], [1, 7, 5],  # +x
    [0, 1, 5], [0, 5, 4],  # -y
    [2, 6, 7], [2, 7, 3],  # +y
    [0, 2, 3], [0, 3, 1],  # -z
    [4, 5, 7], [4, 7, 6],  # +z
])


def box_triangles(lo, hi) -> np.ndarray:
    """(12, 3, 3) float64 triangles of the axis-aligned box [lo, hi] (metres)."""
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    corners = np.array([[hi[0] if i & 1 else lo[0], hi[1] if i & 2 else lo[1],
                         hi[2] if i & 4 else lo[2]] for i in range(8)])
    return corners[_BOX_FACES]


def quad_triangles(p0, p1, p2, p3) -> np.ndarray:
    """(2, 3, 3) triangles of the planar quad p0-p1-p2-p3 (in order)."""
    p = np.asarray([p0, p1, p2, p3], dtype=np.float64)
    return np.stack([p[[0, 1, 2]], p[[0, 2, 3]]])


class SceneBuilder:
    """Collects named objects made of triangles and builds a `Scene`."""

    def __init__(self):
        self._objects: list[tuple[str, np.ndarray]] = []

    def add(self, name: str, triangles) -> int:
        """Add an object; returns its object index."""
        self._objects.append((name, np.asarray(triangles, dtype=np.float64).reshape(-1, 3, 3)))
        return len(self._objects) - 1

    def box(self, name: str, lo, hi) -> int:
        return self.add(name, box_triangles(lo, hi))

    def floor(self, name: str, x0, x1, z0, z1, y=0.0, thickness=0.1) -> int:
        return self.box(name, (x0, y - thickness, z0), (x1, y, z1))

    def stairs(self, name: str, x0, x1, z_start, run_m, rise_m, count, y0=0.0, direction=-1) -> int:
        """A straight flight of ``count`` solid steps climbing along ``direction`` (+1 or -1)
        in z from ``z_start``: step k's top is at y0 + (k + 1) * rise_m."""
        tris = []
        for k in range(count):
            za = z_start + direction * k * run_m
            zb = z_start + direction * (k + 1) * run_m
            tris.append(box_triangles((x0, y0, min(za, zb)), (x1, y0 + (k + 1) * rise_m, max(za, zb))))
        return self.add(name, np.concatenate(tris))

    def ramp(self, name: str, x0, x1, z_start, length_m, slope_deg, y0=0.0) -> int:
        """A solid wedge rising towards -z from ``z_start`` at ``slope_deg``."""
        h = length_m * math.tan(math.radians(slope_deg))
        z1 = z_start - length_m
        a, b = (x0, y0, z_start), (x1, y0, z_start)
        c, d = (x1, y0 + h, z1), (x0, y0 + h, z1)
        e, f = (x1, y0, z1), (x0, y0, z1)
        tris = [quad_triangles(a, b, c, d), quad_triangles(f, e, b, a),  # slope, bottom
                quad_triangles(d, c, e, f),  # back wall
                np.array([[a, d, f]], dtype=float), np.array([[b, e, c]], dtype=float)]
        return self.add(name, np.concatenate(tris))

    def build(self, origin_m=(0.0, 0.0, 0.0)) -> Scene:
        """The `Scene`: one object per ``add``; the given coordinates are its scene frame and
        ``origin_m`` (file frame) its origin."""
        origin = np.asarray(origin_m, dtype=np.float64)
        objects = []
        for name, tris in self._objects:
            pos = tris.reshape(-1, 3)
            e1 = tris[:, 1] - tris[:, 0]
            e2 = tris[:, 2] - tris[:, 0]
            n = np.cross(e1, e2)
            n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
            normals = np.repeat(n, 3, axis=0)
            idx = np.arange(len(pos), dtype=np.uint32).reshape(-1, 3)
            prim = Primitive(pos.astype(np.float32), normals.astype(np.float32), None, idx, 0)
            objects.append(SceneObject(name, [prim]))
        return Scene(objects=objects, materials=[Material("default")], origin_m=origin,
                     source_path="<synthetic>", source_format="synthetic")

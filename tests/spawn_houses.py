"""Synthetic houses for the spawn tests: walls of boxes with door and window openings cut in
them, pitched roofs with eaves, flat roofs, porches, verandas, fences, slopes (scene frame =
file frame, metres, +Y up, -Z north).  Every house is built around its own local frame and then
turned by ``yaw_deg`` about +Y and moved to ``at``, so its doors' positions are known exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from archwalk.walk.shapes import SceneBuilder, box_triangles, quad_triangles

WALL_T = 0.2


@dataclass
class Door:
    """An opening in the side ``side`` ("s" +Z, "n" -Z, "e" +X, "w" -X) centred ``offset_m``
    along it (from the side's middle, towards +X on s/n and +Z on e/w); ``sill_m`` above the
    house floor (0 for a door)."""

    side: str
    offset_m: float = 0.0
    width_m: float = 1.0
    head_m: float = 2.1
    sill_m: float = 0.0


@dataclass
class House:
    """A one-room box house of outer size ``size_m`` (x, z) centred on the local origin, its
    floor at ``floor_y`` (local), walls ``wall_h`` high, a pitched roof with ``eaves_m``
    overhang (or a flat one), and openings."""

    size_m: tuple = (10.0, 8.0)
    floor_y: float = 0.0
    wall_h: float = 2.7
    eaves_m: float = 0.0
    roof: str = "pitched"
    openings: list = field(default_factory=list)
    inner_walls: list = field(default_factory=list)   # [(lo, hi) boxes, local]

    def triangles(self) -> dict[str, np.ndarray]:
        hx, hz = self.size_m[0] / 2, self.size_m[1] / 2
        y0, y1 = self.floor_y, self.floor_y + self.wall_h
        parts = {"floor": box_triangles((-hx, y0 - 0.2, -hz), (hx, y0, hz)),
                 "ceiling": box_triangles((-hx, y1, -hz), (hx, y1 + 0.1, hz))}
        # side: (axis along the wall, fixed axis, its outer coordinate, its inner coordinate)
        sides = {"s": (0, 2, hz, hz - WALL_T), "n": (0, 2, -hz, -hz + WALL_T),
                 "e": (2, 0, hx, hx - WALL_T), "w": (2, 0, -hx, -hx + WALL_T)}
        for name, (along, fixed, outer, inner) in sides.items():
            half = hx if along == 0 else hz
            if along == 2:
                half -= WALL_T  # e/w walls run between the s/n walls
            cuts = sorted((d for d in self.openings if d.side == name), key=lambda d: d.offset_m)
            tris, start = [], -half
            for d in cuts:
                a, b = d.offset_m - d.width_m / 2, d.offset_m + d.width_m / 2
                tris.append(self._piece(along, fixed, outer, inner, start, a, y0, y1))
                if d.sill_m > 0:
                    tris.append(self._piece(along, fixed, outer, inner, a, b, y0, y0 + d.sill_m))
                tris.append(self._piece(along, fixed, outer, inner, a, b, y0 + d.head_m, y1))
                start = b
            tris.append(self._piece(along, fixed, outer, inner, start, half, y0, y1))
            parts[f"wall_{name}"] = np.concatenate([t for t in tris if len(t)])
        for k, (lo, hi) in enumerate(self.inner_walls):
            parts[f"inner_{k}"] = box_triangles(lo, hi)
        parts["roof"] = self._roof(hx, hz, y1 + 0.1)
        return parts

    @staticmethod
    def _piece(along, fixed, outer, inner, a, b, ya, yb):
        if b - a < 1e-6 or yb - ya < 1e-6:
            return np.zeros((0, 3, 3))
        lo, hi = np.zeros(3), np.zeros(3)
        lo[along], hi[along] = a, b
        lo[fixed], hi[fixed] = min(outer, inner), max(outer, inner)
        lo[1], hi[1] = ya, yb
        return box_triangles(lo, hi)

    def _roof(self, hx, hz, y):
        e = self.eaves_m
        if self.roof == "flat":
            return box_triangles((-hx - e, y, -hz - e), (hx + e, y + 0.3, hz + e))
        ridge = y + 2.0
        x0, x1, z0, z1 = -hx - e, hx + e, -hz - e, hz + e
        tris = [quad_triangles((x0, y, z1), (x1, y, z1), (x1, ridge, 0.0), (x0, ridge, 0.0)),
                quad_triangles((x1, y, z0), (x0, y, z0), (x0, ridge, 0.0), (x1, ridge, 0.0)),
                quad_triangles((x0, y, z0), (x1, y, z0), (x1, y, z1), (x0, y, z1)),  # soffit
                np.array([[(x0, y, z1), (x0, ridge, 0.0), (x0, y, z0)],
                          [(x1, y, z0), (x1, ridge, 0.0), (x1, y, z1)]], dtype=float)]
        return np.concatenate(tris)


def place(tris, yaw_deg=0.0, at=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Turn triangles by ``yaw_deg`` about +Y (local -Z turns towards +X for positive yaw, the
    viewer's yaw convention) and move them to ``at``."""
    return transform_point(np.asarray(tris, float).reshape(-1, 3), yaw_deg, at).reshape(-1, 3, 3)


def transform_point(p, yaw_deg=0.0, at=(0.0, 0.0, 0.0)) -> np.ndarray:
    t = math.radians(yaw_deg)
    c, s = math.cos(t), math.sin(t)
    p = np.asarray(p, float)
    x, z = p[..., 0], p[..., 2]
    # yaw rotates -Z (north) towards +X (east): (0, 0, -1) -> (sin, 0, -cos).
    out = np.stack([c * x - s * z, p[..., 1], s * x + c * z], axis=-1)
    return out + np.asarray(at, float)


def door_centre(house: House, door: Door, yaw_deg=0.0, at=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The middle of ``door``'s opening on the outer facade plane at floor level (placed)."""
    hx, hz = house.size_m[0] / 2, house.size_m[1] / 2
    local = {"s": (door.offset_m, 0.0, hz), "n": (door.offset_m, 0.0, -hz),
             "e": (hx, 0.0, door.offset_m), "w": (-hx, 0.0, door.offset_m)}[door.side]
    local = np.array(local)
    local[1] = house.floor_y + door.sill_m
    return transform_point(local, yaw_deg, at)


def outward(side: str, yaw_deg=0.0) -> np.ndarray:
    local = {"s": (0, 0, 1), "n": (0, 0, -1), "e": (1, 0, 0), "w": (-1, 0, 0)}[side]
    return transform_point(np.array(local, float), yaw_deg)


def add_house(sb: SceneBuilder, house: House, prefix="house", yaw_deg=0.0, at=(0, 0, 0)):
    for name, tris in house.triangles().items():
        sb.add(f"{prefix}_{name}", place(tris, yaw_deg, at))


def ground(sb: SceneBuilder, half_m=30.0, y=0.0):
    sb.floor("ground", -half_m, half_m, -half_m, half_m, y=y)


def fence(sb: SceneBuilder, half_x, half_z, gate_x=0.0, gate_w=1.2, height=1.3):
    """Posts every 2 m and two rails around [-half_x, half_x] x [-half_z, half_z], with a gate
    gap ``gate_w`` wide at x = ``gate_x`` on the south side."""
    tris = []
    for z in (-half_z, half_z):
        for a, b in ((-half_x, half_x),) if z < 0 else ((-half_x, gate_x - gate_w / 2),
                                                         (gate_x + gate_w / 2, half_x)):
            for y in (0.4, height - 0.1):
                tris.append(box_triangles((a, y, z - 0.03), (b, y + 0.1, z + 0.03)))
            for x in list(np.arange(a, b, 2.0)) + [b - 0.1]:
                tris.append(box_triangles((x, 0.0, z - 0.05), (x + 0.1, height, z + 0.05)))
    for x in (-half_x, half_x):
        for y in (0.4, height - 0.1):
            tris.append(box_triangles((x - 0.03, y, -half_z), (x + 0.03, y + 0.1, half_z)))
        for z in np.arange(-half_z, half_z, 2.0):
            tris.append(box_triangles((x - 0.05, 0.0, z), (x + 0.05, height, z + 0.1)))
    sb.add("fence", np.concatenate(tris))

"""The bookkeeping shared by the house generator's modules: named parts, materials, rectangles.

A `Part` is one named node of the GLB (one mesh, one material).  Parts made of axis-aligned
boxes remember their boxes, so the description written to ``house.json`` comes from the very
numbers the geometry was built from.  All lengths are metres in the file frame (+Y up).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

try:  # imported as archwalk.assets.house_parts
    from .house_geom import MeshData, box, merge
except ImportError:  # run as a script: python assets/make_house.py
    from house_geom import MeshData, box, merge


@dataclass(frozen=True)
class MaterialSpec:
    """A glTF PBR material.  ``rgba8`` is the base colour factor in *linear* RGB + alpha, as
    8-bit numbers because trimesh stores factors as uint8 (so the GLB holds exactly n/255).
    ``texture`` names a generator in `house_textures` (None = plain colour); ``tile_m`` is the
    world size of one texture repeat."""

    name: str
    rgba8: tuple[int, int, int, int]
    texture: str | None = None
    tile_m: float = 1.0
    alpha_mode: str = "OPAQUE"
    double_sided: bool = False
    roughness: float = 0.8
    metallic: float = 0.0

    @property
    def base_color(self) -> list[float]:
        """Linear RGBA in [0, 1] exactly as written to the GLB."""
        return [c / 255.0 for c in self.rgba8]


MATERIALS: dict[str, MaterialSpec] = {m.name: m for m in [
    MaterialSpec("Plaster", (232, 228, 216, 255)),
    MaterialSpec("Render", (196, 148, 92, 255), roughness=0.9),
    MaterialSpec("Wood_Floor", (255, 255, 255, 255), texture="wood", tile_m=1.2, roughness=0.6),
    MaterialSpec("Tiles", (255, 255, 255, 255), texture="tiles", tile_m=0.6, roughness=0.4),
    MaterialSpec("Roof_Tiles", (140, 46, 30, 255), roughness=0.85),
    MaterialSpec("Glass", (150, 190, 210, 71), alpha_mode="BLEND", double_sided=True, roughness=0.05),
    MaterialSpec("Grass", (255, 255, 255, 255), texture="grass", tile_m=2.0, roughness=0.95),
    MaterialSpec("Paving", (150, 144, 132, 255), roughness=0.9),
    MaterialSpec("Bark", (84, 58, 36, 255), roughness=0.95),
    MaterialSpec("Leaves", (46, 112, 36, 255), roughness=0.9),
    MaterialSpec("Fence_Wood", (124, 84, 48, 255)),
    MaterialSpec("Metal_Railing", (58, 60, 64, 255), roughness=0.5),
    MaterialSpec("Wood_Table", (112, 70, 40, 255), roughness=0.7),
]}


@dataclass
class Part:
    """One named object: ``kind`` groups it in house.json ("wall", "step", "fence_post", ...)."""

    name: str
    kind: str
    material: str
    meshes: list[MeshData] = field(default_factory=list)
    boxes: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)

    def add_box(self, lo, hi) -> None:
        lo = np.asarray(lo, dtype=np.float64)
        hi = np.asarray(hi, dtype=np.float64)
        self.boxes.append((lo, hi))
        self.meshes.append(box(lo, hi, MATERIALS[self.material].tile_m))

    def mesh(self) -> MeshData:
        return merge(self.meshes)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        pos = np.concatenate([m.positions for m in self.meshes])
        return pos.min(axis=0), pos.max(axis=0)


def r6(value):
    """Round floats (recursively) to 6 decimals so house.json reads cleanly and stays stable."""
    if isinstance(value, (list, tuple, np.ndarray)):
        return [r6(v) for v in value]
    if isinstance(value, (float, np.floating)):
        out = round(float(value), 6)
        return 0.0 if out == 0.0 else out  # no "-0.0"
    if isinstance(value, np.integer):
        return int(value)
    return value


def box_json(lo, hi) -> dict:
    return {"min": r6(lo), "max": r6(hi)}


def rect_minus(rect, holes) -> list[tuple[float, float, float, float]]:
    """Split rectangle (a0, a1, b0, b1) minus axis-aligned rectangular holes into disjoint
    rectangles: cut into columns at every hole edge along a, then take each column's b intervals
    outside the holes that span the column.  Holes must lie inside ``rect``."""
    a0, a1, b0, b1 = rect
    cuts = sorted({a0, a1} | {h[0] for h in holes} | {h[1] for h in holes})
    out = []
    for ca, cb in zip(cuts, cuts[1:]):
        if cb <= ca:
            continue
        mid = 0.5 * (ca + cb)
        blocked = sorted((h[2], h[3]) for h in holes if h[0] < mid < h[1])
        cursor = b0
        for hb0, hb1 in blocked:
            if hb0 > cursor:
                out.append((ca, cb, cursor, hb0))
            cursor = max(cursor, hb1)
        if cursor < b1:
            out.append((ca, cb, cursor, b1))
    return out

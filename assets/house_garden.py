"""The garden of the sample house: grass ground with a paved path, a post-and-rail fence with a
gate opening, and a few low-poly trees.  File frame: metres, +Y up, ground at y = 0; the front
door is at (0, 0, 4.5) and the gate straight ahead of it at z = 14.
"""

from __future__ import annotations

import math

import numpy as np

try:  # imported as archwalk.assets.house_garden
    from .house_geom import cylinder_y, icosphere, quad_y
    from .house_parts import MATERIALS, Part, box_json, r6, rect_minus
    from .house_layout import X_OUT, Z_OUT
except ImportError:  # run as a script: python assets/make_house.py
    from house_geom import cylinder_y, icosphere, quad_y
    from house_parts import MATERIALS, Part, box_json, r6, rect_minus
    from house_layout import X_OUT, Z_OUT

GROUND = (-20.0, 20.0, -16.0, 20.0)            # x0, x1, z0, z1 of the ground plane at y = 0
HOUSE_HOLE = (-X_OUT, X_OUT, -Z_OUT, Z_OUT)    # no grass under the house (the floor is there)
FENCE = (-12.0, 12.0, -10.0, 14.0)             # post centre lines
PATH = (-0.6, 0.6, Z_OUT, FENCE[3] + 0.5)      # from the front door out through the gate
GATE_HALF = 0.8                                # gate posts at x = +-0.8 on the south side
POST_W, POST_H, POST_SPACING = 0.08, 1.1, 1.5
RAIL_T, RAIL_H, RAIL_LEVELS = 0.04, 0.07, (("Low", 0.45), ("High", 0.95))
TREES = [(-7.5, 8.5), (7.5, 9.5), (-8.5, -6.5), (8.0, -6.5)]   # trunk positions (x, z)
TREE_SEED = 7
SPAWN_EYE = (0.0, 1.7, 7.5)                    # 3 m outside the front door, at eye height
SPAWN_YAW_DEG = 0.0                            # looking along -Z, at the door


def _spaced(a: float, b: float) -> np.ndarray:
    """Points from a to b inclusive, evenly spaced no further apart than POST_SPACING."""
    count = int(math.ceil(abs(b - a) / POST_SPACING - 1e-9)) + 1
    return np.linspace(a, b, count)


class Garden:
    def __init__(self):
        self.parts: list[Part] = []
        self.desc: dict = {}

    def part(self, name: str, kind: str, material: str) -> Part:
        p = Part(name, kind, material)
        self.parts.append(p)
        return p

    def ground(self) -> None:
        grass = self.part("Ground_Garden", "ground", "Grass")
        for x0, x1, z0, z1 in rect_minus(GROUND, [HOUSE_HOLE, PATH]):
            grass.meshes.append(quad_y(x0, x1, z0, z1, 0.0, MATERIALS["Grass"].tile_m))
        path = self.part("Path_Front", "path", "Paving")
        path.meshes.append(quad_y(*PATH, 0.0, MATERIALS["Paving"].tile_m))
        self.desc["ground"] = {
            "name": "Ground_Garden", "y": 0.0, "material": "Grass",
            "min": r6([GROUND[0], GROUND[2]]), "max": r6([GROUND[1], GROUND[3]]),
            "holes": [{"what": "house", "min": r6([HOUSE_HOLE[0], HOUSE_HOLE[2]]),
                       "max": r6([HOUSE_HOLE[1], HOUSE_HOLE[3]])},
                      {"what": "Path_Front", "min": r6([PATH[0], PATH[2]]),
                       "max": r6([PATH[1], PATH[3]])}],
            "texture_tile_m": MATERIALS["Grass"].tile_m,
            "path": {"name": "Path_Front", "min": r6([PATH[0], 0.0, PATH[2]]),
                     "max": r6([PATH[1], 0.0, PATH[3]]), "material": "Paving"},
        }

    def fence(self) -> None:
        x0, x1, z0, z1 = FENCE
        # Runs in order around the garden: (name, along, fixed coordinate, start, end).
        runs = [("South_West", "x", z1, x0, -GATE_HALF), ("South_East", "x", z1, GATE_HALF, x1),
                ("East", "z", x1, z1, z0), ("North", "x", z0, x1, x0), ("West", "z", x0, z0, z1)]
        centres: list[tuple[float, float]] = []
        for _, along, fixed, a, b in runs:
            for t in _spaced(a, b):
                c = (float(t), fixed) if along == "x" else (fixed, float(t))
                if not any(abs(c[0] - q[0]) < 1e-9 and abs(c[1] - q[1]) < 1e-9 for q in centres):
                    centres.append(c)
        posts = []
        half = POST_W / 2
        for i, (cx, cz) in enumerate(centres, start=1):
            p = self.part(f"Fence_Post_{i:02d}", "fence_post", "Fence_Wood")
            lo, hi = [cx - half, 0.0, cz - half], [cx + half, POST_H, cz + half]
            p.add_box(lo, hi)
            posts.append({"name": p.name, **box_json(lo, hi)})
        rails = []
        for run, along, fixed, a, b in runs:
            lo_u, hi_u = min(a, b), max(a, b)
            for label, yc in RAIL_LEVELS:
                p = self.part(f"Fence_Rail_{run}_{label}", "fence_rail", "Fence_Wood")
                ya, yb = yc - RAIL_H / 2, yc + RAIL_H / 2
                if along == "x":
                    lo, hi = [lo_u, ya, fixed - RAIL_T / 2], [hi_u, yb, fixed + RAIL_T / 2]
                else:
                    lo, hi = [fixed - RAIL_T / 2, ya, lo_u], [fixed + RAIL_T / 2, yb, hi_u]
                p.add_box(lo, hi)
                rails.append({"name": p.name, **box_json(lo, hi)})
        self.desc["fence"] = {
            "height_m": POST_H, "post_width_m": POST_W, "material": "Fence_Wood",
            "centre_lines": {"x": [x0, x1], "z": [z0, z1]},
            "posts": posts, "rails": rails,
            "gate": {"centre": r6([0.0, 0.0, z1]), "axis": "z",
                     "clear_width_m": r6(2 * GATE_HALF - POST_W)},
        }

    def trees(self) -> None:
        rng = np.random.default_rng(TREE_SEED)
        out = []
        for i, (tx, tz) in enumerate(TREES, start=1):
            trunk_r = 0.14 + 0.06 * rng.random()
            trunk_h = 2.4 + 0.6 * rng.random()
            trunk = self.part(f"Tree_{i}_Trunk", "tree_trunk", "Bark")
            trunk.meshes.append(cylinder_y((tx, tz), 0.0, trunk_h, trunk_r, 8,
                                           MATERIALS["Bark"].tile_m))
            crown = self.part(f"Tree_{i}_Crown", "tree_crown", "Leaves")
            crown_r = 1.1 + 0.4 * rng.random()
            for k in range(3):
                ang = 2.0 * math.pi * (k / 3.0 + 0.1 * rng.random())
                off = 0.45 * crown_r
                cx = tx + (off * math.cos(ang) if k else 0.0)
                cz = tz + (off * math.sin(ang) if k else 0.0)
                cy = trunk_h + (0.6 * crown_r if k == 0 else 0.35 * crown_r)
                r = crown_r * (1.0 if k == 0 else 0.75)
                crown.meshes.append(icosphere((cx, cy, cz), r, 1, MATERIALS["Leaves"].tile_m))
            lo, hi = crown.bounds()
            out.append({"name": f"Tree_{i}", "trunk": trunk.name, "crown": crown.name,
                        "base": r6([tx, 0.0, tz]), "trunk_radius_m": r6(trunk_r),
                        "trunk_height_m": r6(trunk_h), "crown_min": r6(lo), "crown_max": r6(hi)})
        self.desc["trees"] = out

    def build(self) -> "Garden":
        self.ground()
        self.fence()
        self.trees()
        self.desc["spawn"] = {
            "node": "spawn", "eye": r6(list(SPAWN_EYE)), "yaw_deg": SPAWN_YAW_DEG,
            "pitch_deg": 0.0, "looking_at": "Door_Front",
            "ground_y": 0.0, "eye_height_m": r6(SPAWN_EYE[1]),
            "node_matrix_note": "the spawn node's matrix is translation(eye) times a rotation "
                                "about +Y by -yaw_deg; its local -Z is the view direction",
        }
        return self

"""The building of the sample house: walls with door and window openings, floors, ceilings, the
stair, railings, the gable roof and a table.  File frame: metres, +Y up, ground at y = 0, the
front of the house faces +Z (south).

Plan (x east, z south; interior faces of the exterior walls at x = +-5.2, z = +-4.2):

    ground floor                              upper floor
    +------------+--------+----------+        +------------+--------+----------+
    | Dining     | Hall   | Kitchen  |        | Bedroom2   |Landing | Bathroom |
    |  (table)   |   stair| (tiles)  |        |            | well   | (tiles)  |
    +----door----+  runs  +---door---+        +------------+  rail  +----------+
    | Living     |  north | Study    |        | Bedroom1   |        | Bedroom3 |
    +------------+-front--+----------+        +------------+--------+----------+
                  door at x = 0, z = 4.5

Every number below is used both for the geometry and for house.json, so they cannot disagree.
"""

from __future__ import annotations

import math

import numpy as np

try:  # imported as archwalk.assets.house_plan
    from .house_geom import hexahedron, prism_x, wall_pieces
    from .house_layout import (
        EXT_T, LINING_T, X_OUT, Z_OUT, X_IN, Z_IN, HALL_EAST_X, CROSS_Z, RISE_M,
        GOING_M, RISERS, UPPER_Y, GROUND_SLAB_BOTTOM, CEILING_GROUND_Y, UPPER_BOARDS_Y,
        CEILING_UPPER_Y, EAVES_Y, LEVELS, DOOR_W, DOOR_H, DOORS, WINDOWS, GLASS_T,
        ROOMS, STAIR_X, STAIR_BOTTOM_Z, STEPS, STAIR_TOP_Z, WELL, RAIL_H, RAIL_BAR,
        BALUSTER, ROOF_PITCH_DEG, ROOF_T, EAVE_OVERHANG, GABLE_OVERHANG, INTERIOR_WALLS,
        EXTERIOR_SIDES, ROOMS_BY_SIDE, exterior_wall_name)
    from .house_parts import MATERIALS, Part, box_json, r6, rect_minus
except ImportError:  # run as a script: python assets/make_house.py
    from house_geom import hexahedron, prism_x, wall_pieces
    from house_layout import (
        EXT_T, LINING_T, X_OUT, Z_OUT, X_IN, Z_IN, HALL_EAST_X, CROSS_Z, RISE_M,
        GOING_M, RISERS, UPPER_Y, GROUND_SLAB_BOTTOM, CEILING_GROUND_Y, UPPER_BOARDS_Y,
        CEILING_UPPER_Y, EAVES_Y, LEVELS, DOOR_W, DOOR_H, DOORS, WINDOWS, GLASS_T,
        ROOMS, STAIR_X, STAIR_BOTTOM_Z, STEPS, STAIR_TOP_Z, WELL, RAIL_H, RAIL_BAR,
        BALUSTER, ROOF_PITCH_DEG, ROOF_T, EAVE_OVERHANG, GABLE_OVERHANG, INTERIOR_WALLS,
        EXTERIOR_SIDES, ROOMS_BY_SIDE, exterior_wall_name)
    from house_parts import MATERIALS, Part, box_json, r6, rect_minus


def _colour(material: str) -> list[float]:
    return r6(MATERIALS[material].base_color[:3])


class Building:
    """Builds the parts and their description; ``parts`` in a fixed order, ``desc`` for JSON."""

    def __init__(self):
        self.parts: list[Part] = []
        self.desc = {"walls": [], "doors": [], "windows": [], "railings": [], "furniture": []}

    def part(self, name: str, kind: str, material: str) -> Part:
        p = Part(name, kind, material)
        self.parts.append(p)
        return p

    # --- walls -----------------------------------------------------------------------------
    def _openings_for(self, wall: str, level: int):
        """(ua, ub, ya, yb) rectangles of the doors and windows of ``wall``, y absolute."""
        floor_y = LEVELS[level]["y_top"]
        ops = [(u - DOOR_W / 2, u + DOOR_W / 2, floor_y, floor_y + DOOR_H)
               for (_, w, u, _) in DOORS if w == wall]
        ops += [(u - width / 2, u + width / 2, floor_y + sill, floor_y + head)
                for (_, _, w, u, width, sill, head) in WINDOWS if w == wall]
        return ops

    def wall(self, name: str, level: int, along: str, layers, y_range, rooms_neg, rooms_pos,
             kind: str) -> None:
        """One wall of one or more layers: ``layers`` = [(object name, material, across range,
        along range)] from the - side to the + side of the wall's normal axis."""
        openings = self._openings_for(name, level)
        pieces = []
        for obj, material, n_range, u_range in layers:
            p = self.part(obj, "wall", material)
            for lo, hi in wall_pieces(u_range, y_range, n_range, openings, along):
                p.add_box(lo, hi)
                pieces.append({"object": obj, **box_json(lo, hi)})
        lo = np.min([pc["min"] for pc in pieces], axis=0)
        hi = np.max([pc["max"] for pc in pieces], axis=0)
        normal = "z" if along == "x" else "x"
        ax = 0 if normal == "x" else 2
        main = "Plaster" if kind == "interior" else "Render"
        self.desc["walls"].append({
            "name": name, "level": level, "kind": kind, "objects": [layer[0] for layer in layers],
            **box_json(lo, hi), "thickness_m": r6(hi[ax] - lo[ax]), "normal_axis": normal,
            "material": main, "base_color_linear": _colour(main),
            "face_neg": r6(lo[ax]), "face_pos": r6(hi[ax]),
            "material_neg": layers[0][1], "material_pos": layers[-1][1],
            "base_color_neg": _colour(layers[0][1]), "base_color_pos": _colour(layers[-1][1]),
            "rooms_neg": rooms_neg, "rooms_pos": rooms_pos,
            "openings": [d[0] for d in DOORS if d[1] == name]
                        + [self._window_name(w) for w in WINDOWS if w[2] == name],
            "pieces": pieces,
        })

    def exterior_walls(self) -> None:
        for level, spec in enumerate(LEVELS):
            y_range = spec["exterior_wall_y"]
            for side, (along, sign) in EXTERIOR_SIDES.items():
                name = exterior_wall_name(side, level)
                outer = X_OUT if along == "z" else Z_OUT
                render_n = (sign * (outer - EXT_T + LINING_T), sign * outer)
                lining_n = (sign * (outer - EXT_T), sign * (outer - EXT_T + LINING_T))
                if along == "x":   # south/north: full width
                    render_u, lining_u = (-X_OUT, X_OUT), (-X_IN - LINING_T, X_IN + LINING_T)
                else:              # east/west: between the south and north walls
                    render_u, lining_u = (-Z_IN - LINING_T, Z_IN + LINING_T), (-Z_IN, Z_IN)
                render = (name, "Render", tuple(sorted(render_n)), render_u)
                lining = (name + "_Lining", "Plaster", tuple(sorted(lining_n)), lining_u)
                inside = ROOMS_BY_SIDE[level][side]
                if sign > 0:   # outside is on the + side
                    self.wall(name, level, along, [lining, render], y_range, inside, ["Outside"],
                              "exterior")
                else:
                    self.wall(name, level, along, [render, lining], y_range, ["Outside"], inside,
                              "exterior")

    def interior_walls(self) -> None:
        for name, (level, along, n_range, u_range, neg, pos) in INTERIOR_WALLS.items():
            y_range = (LEVELS[level]["y_top"], LEVELS[level]["ceiling_y"])
            self.wall(name, level, along, [(name, "Plaster", n_range, u_range)], y_range, neg, pos,
                      "interior")

    # --- doors and windows ----------------------------------------------------------------
    @staticmethod
    def _window_name(w) -> str:
        room, side = w[0], w[1]
        same = [x for x in WINDOWS if x[0] == room and x[1] == side]
        return f"Window_Glass_{room}_{side}_{same.index(w) + 1}"

    def _wall_entry(self, name: str) -> dict:
        return next(w for w in self.desc["walls"] if w["name"] == name)

    def doors(self) -> None:
        for name, wall, u, rooms in DOORS:
            entry = self._wall_entry(wall)
            level = entry["level"]
            across = 0.5 * (entry["face_neg"] + entry["face_pos"])
            axis = entry["normal_axis"]
            centre = [across, LEVELS[level]["y_top"], u] if axis == "x" else \
                [u, LEVELS[level]["y_top"], across]
            self.desc["doors"].append({
                "name": name, "wall": wall, "level": level, "centre": r6(centre),
                "width_m": DOOR_W, "height_m": DOOR_H, "axis": axis,
                "rooms": list(rooms), "leaf": None,
            })

    def windows(self) -> None:
        for w in WINDOWS:
            room, side, wall, u, width, sill, head = w
            entry = self._wall_entry(wall)
            level = entry["level"]
            floor_y = LEVELS[level]["y_top"]
            axis = entry["normal_axis"]
            across = 0.5 * (entry["face_neg"] + entry["face_pos"])
            y0, y1 = floor_y + sill, floor_y + head
            n0, n1 = across - GLASS_T / 2, across + GLASS_T / 2
            if axis == "z":
                lo, hi = [u - width / 2, y0, n0], [u + width / 2, y1, n1]
                centre = [u, 0.5 * (y0 + y1), across]
            else:
                lo, hi = [n0, y0, u - width / 2], [n1, y1, u + width / 2]
                centre = [across, 0.5 * (y0 + y1), u]
            name = self._window_name(w)
            self.part(name, "glass", "Glass").add_box(lo, hi)
            self.desc["windows"].append({
                "name": name, "wall": wall, "level": level, "room": room, "side": side,
                "centre": r6(centre), "width_m": width, "sill_y": r6(y0), "head_y": r6(y1),
                "normal_axis": axis, "material": "Glass", "glass": box_json(lo, hi),
            })

    # --- floors, ceilings -------------------------------------------------------------------
    def slabs(self) -> None:
        interior = (-X_IN, X_IN, -Z_IN, Z_IN)
        # Tiles run under the kitchen/study wall to its centre line, so the floor has no seam.
        kitchen = (HALL_EAST_X[1], X_IN, -Z_IN, 0.0)
        bathroom = (HALL_EAST_X[1], X_IN, -Z_IN, 0.0)
        spec = [
            ("Floor_Ground", "floor", "Wood_Floor", rect_minus(interior, [kitchen]), (GROUND_SLAB_BOTTOM, 0.0)),
            ("Floor_Kitchen", "floor", "Tiles", [kitchen], (GROUND_SLAB_BOTTOM, 0.0)),
            ("Ceiling_Ground", "ceiling", "Plaster", rect_minus(interior, [WELL]), (CEILING_GROUND_Y, UPPER_BOARDS_Y)),
            ("Floor_Upper", "floor", "Wood_Floor", rect_minus(interior, [WELL, bathroom]), (UPPER_BOARDS_Y, UPPER_Y)),
            ("Floor_Bathroom", "floor", "Tiles", [bathroom], (UPPER_BOARDS_Y, UPPER_Y)),
            ("Ceiling_Upper", "ceiling", "Plaster", [interior], (CEILING_UPPER_Y, EAVES_Y)),
        ]
        self.desc["slabs"] = []
        for name, kind, material, rects, (y0, y1) in spec:
            p = self.part(name, kind, material)
            for x0, x1, z0, z1 in rects:
                p.add_box([x0, y0, z0], [x1, y1, z1])
            self.desc["slabs"].append({"name": name, "kind": kind, "material": material,
                                       "top_y": r6(y1), "bottom_y": r6(y0),
                                       "boxes": [box_json(lo, hi) for lo, hi in p.boxes]})

    # --- stair and railings -----------------------------------------------------------------
    @staticmethod
    def pitch_y(z: float) -> float:
        """Height of the stair's pitch line (through the nosings) above point z on the flight."""
        return RISE_M + (STAIR_BOTTOM_Z - z) * RISE_M / GOING_M

    def stair(self) -> None:
        steps = []
        for k in range(1, STEPS + 1):
            z0 = STAIR_BOTTOM_Z - k * GOING_M
            lo, hi = [STAIR_X[0], 0.0, z0], [STAIR_X[1], k * RISE_M, z0 + GOING_M]
            name = f"Stair_Step_{k:02d}"
            self.part(name, "step", "Wood_Floor").add_box(lo, hi)
            steps.append({"name": name, **box_json(lo, hi), "top_y": r6(k * RISE_M)})
        x_mid = 0.5 * (STAIR_X[0] + STAIR_X[1])
        self.desc["stairs"] = {
            "name": "Stair", "steps": steps, "rise_m": RISE_M, "going_m": GOING_M,
            "risers": RISERS, "width_m": r6(STAIR_X[1] - STAIR_X[0]),
            "direction": [0.0, 0.0, -1.0], "direction_axis": "-z",
            "bottom": {"level": 0, "y": 0.0, "first_riser_z": STAIR_BOTTOM_Z,
                       "foot": r6([x_mid, 0.0, STAIR_BOTTOM_Z + 0.6])},
            "top": {"level": 1, "y": r6(UPPER_Y), "last_riser_z": r6(STAIR_TOP_Z),
                    "arrival": r6([x_mid, UPPER_Y, STAIR_TOP_Z - 0.6])},
            "well": {"min": r6([WELL[0], CEILING_GROUND_Y, WELL[2]]),
                     "max": r6([WELL[1], UPPER_Y, WELL[3]])},
        }

    def railings(self) -> None:
        # Stair handrail on the open (west) side: a sloped bar 1.0 m above the pitch line, with two
        # balusters per step reaching 2 cm into it.
        p = self.part("Railing_Stair", "railing", "Metal_Railing")
        x0, x1 = STAIR_X[0], STAIR_X[0] + RAIL_BAR
        za, zb = STAIR_BOTTOM_Z, STAIR_TOP_Z
        corners = [[(x0, x1)[i], self.pitch_y((za, zb)[k]) + RAIL_H - RAIL_BAR * (1 - j), (za, zb)[k]]
                   for i in (0, 1) for j in (0, 1) for k in (0, 1)]
        p.meshes.append(hexahedron(corners, MATERIALS[p.material].tile_m))
        xc = 0.5 * (x0 + x1)
        for k in range(1, STEPS + 1):
            for frac in (0.25, 0.75):
                zc = STAIR_BOTTOM_Z - (k - 1 + frac) * GOING_M
                top = self.pitch_y(zc) + RAIL_H - 0.03
                p.add_box([xc - BALUSTER / 2, k * RISE_M, zc - BALUSTER / 2],
                          [xc + BALUSTER / 2, top, zc + BALUSTER / 2])
        self._railing_entry(p, "stair", 0, "z")
        # Around the well on the upper floor: west side (z) and south side (x).
        y0, y1 = UPPER_Y, UPPER_Y + RAIL_H
        west = (WELL[0] - RAIL_BAR, WELL[0])
        south = (WELL[3], WELL[3] + RAIL_BAR)
        self._straight_railing("Railing_Well_West", "z", west, (WELL[2], south[1]), y0, y1)
        self._straight_railing("Railing_Well_South", "x", south, (WELL[0], WELL[1]), y0, y1)

    def _straight_railing(self, name, along, n_range, u_range, y0, y1, spacing=0.12) -> None:
        """A top rail on balusters standing on the floor at y0; top of the rail at y1."""
        p = self.part(name, "railing", "Metal_Railing")

        def put(u_lo, u_hi, n_lo, n_hi, ya, yb):
            if along == "z":
                p.add_box([n_lo, ya, u_lo], [n_hi, yb, u_hi])
            else:
                p.add_box([u_lo, ya, n_lo], [u_hi, yb, n_hi])

        put(u_range[0], u_range[1], n_range[0], n_range[1], y1 - RAIL_BAR, y1)
        nc = 0.5 * (n_range[0] + n_range[1])
        first, last = u_range[0] + 0.03, u_range[1] - 0.03
        count = int(math.ceil((last - first) / spacing)) + 1
        for uc in np.linspace(first, last, count):
            put(uc - BALUSTER / 2, uc + BALUSTER / 2, nc - BALUSTER / 2, nc + BALUSTER / 2,
                y0, y1 - RAIL_BAR + 0.01)
        self._railing_entry(p, "well", 1, along)

    def _railing_entry(self, p: Part, kind: str, level: int, along: str) -> None:
        lo, hi = p.bounds()
        self.desc["railings"].append({
            "name": p.name, "kind": kind, "level": level, "along": along, **box_json(lo, hi),
            "height_m": RAIL_H, "top_y": r6(hi[1]), "material": p.material,
        })

    # --- roof ------------------------------------------------------------------------------
    def roof(self) -> None:
        slope = math.tan(math.radians(ROOF_PITCH_DEG))
        ridge_y = EAVES_Y + Z_OUT * slope          # underside of the roof at the ridge
        thick_y = ROOF_T / math.cos(math.radians(ROOF_PITCH_DEG))

        def under(z):  # the roof's underside passes through the walls' outer top edges
            return EAVES_Y + (Z_OUT - abs(z)) * slope

        x0, x1 = -X_OUT - GABLE_OVERHANG, X_OUT + GABLE_OVERHANG
        ze = Z_OUT + EAVE_OVERHANG
        for name, sign in (("Roof_South", +1), ("Roof_North", -1)):
            poly = [(0.0, ridge_y), (sign * ze, under(ze)), (sign * ze, under(ze) + thick_y),
                    (0.0, ridge_y + thick_y)]
            self.part(name, "roof", "Roof_Tiles").meshes.append(
                prism_x(x0, x1, poly, MATERIALS["Roof_Tiles"].tile_m))
        for name, (g0, g1) in (("Wall_Gable_West", (-X_OUT, -X_IN)), ("Wall_Gable_East", (X_IN, X_OUT))):
            poly = [(-Z_OUT, EAVES_Y), (Z_OUT, EAVES_Y), (0.0, ridge_y)]
            self.part(name, "gable", "Render").meshes.append(
                prism_x(g0, g1, poly, MATERIALS["Render"].tile_m))
        self.desc["roof"] = {
            "objects": ["Roof_South", "Roof_North", "Wall_Gable_West", "Wall_Gable_East"],
            "pitch_deg": ROOF_PITCH_DEG, "eaves_y": r6(EAVES_Y), "ridge_underside_y": r6(ridge_y),
            "ridge_top_y": r6(ridge_y + thick_y), "thickness_m": ROOF_T,
            "eave_overhang_m": EAVE_OVERHANG, "gable_overhang_m": GABLE_OVERHANG,
            "ridge_axis": "x", "material": "Roof_Tiles",
        }

    # --- furniture -------------------------------------------------------------------------
    def table(self) -> None:
        x0, x1, z0, z1, top0, top1, leg = -4.1, -2.5, -3.05, -2.15, 0.72, 0.76, 0.06
        p = self.part("Table_Dining", "furniture", "Wood_Table")
        p.add_box([x0, top0, z0], [x1, top1, z1])
        inset = 0.05
        for lx in (x0 + inset, x1 - inset - leg):
            for lz in (z0 + inset, z1 - inset - leg):
                p.add_box([lx, 0.0, lz], [lx + leg, top0, lz + leg])
        lo, hi = p.bounds()
        self.desc["furniture"].append({"name": p.name, "room": "Dining", "level": 0,
                                       **box_json(lo, hi), "material": p.material})

    def build(self) -> "Building":
        self.exterior_walls()
        self.interior_walls()
        self.doors()
        self.windows()
        self.slabs()
        self.stair()
        self.railings()
        self.roof()
        self.table()
        self.desc["rooms"] = [{"name": n, "level": lv,
                               "min": r6([x0, LEVELS[lv]["y_top"], z0]),
                               "max": r6([x1, LEVELS[lv]["ceiling_y"], z1])}
                              for n, (lv, x0, x1, z0, z1) in ROOMS.items()]
        self.desc["floors"] = [
            {"name": LEVELS[0]["name"], "level": 0, "y_top": 0.0, "ceiling_y": CEILING_GROUND_Y,
             "objects": ["Floor_Ground", "Floor_Kitchen"]},
            {"name": LEVELS[1]["name"], "level": 1, "y_top": r6(UPPER_Y),
             "ceiling_y": CEILING_UPPER_Y, "objects": ["Floor_Upper", "Floor_Bathroom"]},
        ]
        return self


def head_on_views() -> list[dict]:
    """Eye/target pairs from which a plain-coloured wall fills the middle of a 60 deg view: every
    ray within ``clear_half_angle_deg`` of the view axis meets that wall's face first (the asset
    test checks this by ray casting).  (wall, object seen, side, eye, target)."""
    views = [
        ("Wall_Ext_East", "Wall_Ext_East", "pos", [9.0, 1.5, 0.0], [X_OUT, 1.5, 0.0]),
        ("Wall_Ext_North", "Wall_Ext_North", "neg", [-1.1, 1.5, -7.5], [-1.1, 1.5, -Z_OUT]),
        ("Wall_Living_North", "Wall_Living_North", "pos", [-1.7, 1.4, 3.0], [-1.7, 1.4, CROSS_Z[1]]),
        ("Wall_Kitchen_South", "Wall_Kitchen_South", "pos", [4.6, 1.4, 3.0], [4.6, 1.4, CROSS_Z[1]]),
        ("Wall_Ext_West", "Wall_Ext_West_Lining", "pos", [-2.6, 1.5, -0.7], [-X_IN, 1.5, -0.7]),
    ]
    out = []
    for wall, obj, side, eye, target in views:
        material = "Render" if obj.startswith("Wall_Ext") and not obj.endswith("_Lining") else "Plaster"
        out.append({"wall": wall, "object": obj, "side": side, "material": material,
                    "base_color_linear": _colour(material), "eye": r6(eye), "target": r6(target),
                    "fov_y_deg": 60.0, "clear_half_angle_deg": 10.0})
    return out

"""A small two-storey IFC house authored with ``ifcopenshell.api``, for the IFC loader tests.

Everything here is in IFC's frame (X east, Y north, Z up) and in metres before ``unit_per_m``
scales it to the file's length unit.  What is authored (the tests check the loader against it):

* site at ``SITE_LAT_DEG`` / ``SITE_LON_DEG``, true north ``TRUE_NORTH_XY`` (north lies at
  ``NORTH_DEG`` clockwise from +Y seen from above);
* storeys "Ground floor" at 0 m and "Upper floor" at ``UPPER_M`` (3 m), both
  ``FOOTPRINT_M`` (10 x 6 m) with 0.2 m exterior walls 3 m high;
* a ground slab (top at z = 0), a terrace slab in front of the door (x 3..7, y -3..0, top
  at z = 0) and an upper slab (top at z = 3) with a stair hole cut by an
  IfcOpeningElement over the stair;
* a front door opening 1 m wide, 2.1 m high in the south wall at x 4.5..5.5, filled by an
  IfcDoor whose leaf stands open (a thin panel at right angles to the wall, inside);
* windows: two with a transparent "Glass" style (transparency 0.7), one with no style at all;
* a stair (IfcStair) of 15 risers of 0.2 m and treads of 0.3 m along +X at y 4.6..5.8 from
  x = 3 to 7.5, the last tread level with the upper floor;
* spaces: "G01" "Living room" (whole ground floor), "101" "Bedroom" (upper, x < 5) and
  "102" "Landing" (upper, x > 5), each 2.8 m high.
"""

from __future__ import annotations

import math

import numpy as np

SITE_LAT_DEG = 46.0569     # Ljubljana
SITE_LON_DEG = 14.5058
NORTH_DEG = 30.0
TRUE_NORTH_XY = (math.sin(math.radians(NORTH_DEG)), math.cos(math.radians(NORTH_DEG)))
UPPER_M = 3.0
FOOTPRINT_M = (10.0, 6.0)
WALL_M = 0.2
DOOR_X_M = (4.5, 5.5)
DOOR_HEIGHT_M = 2.1
STAIR_Y_M = (4.6, 5.8)
STAIR_X0_M = 3.0
RISERS, RISER_M, TREAD_M = 15, 0.2, 0.3
SPACES = (("G01", "Living room", 0, (0.2, 9.8)), ("101", "Bedroom", 1, (0.2, 5.0)),
          ("102", "Landing", 1, (5.0, 9.8)))
WALLS_PER_STOREY = 4
TERRACE_X_M, TERRACE_DEPTH_M = (3.0, 7.0), 3.0
ELEMENT_COUNTS = {"IfcWall": 8, "IfcSlab": 3, "IfcDoor": 1, "IfcWindow": 3, "IfcStair": 1}


def dms(value_deg: float) -> list[int]:
    """IfcCompoundPlaneAngleMeasure (degrees, minutes, seconds, millionths of a second)."""
    sign = -1 if value_deg < 0 else 1
    micro = round(abs(value_deg) * 3600e6)
    d, rest = divmod(micro, 3600 * 10**6)
    m, rest = divmod(rest, 60 * 10**6)
    s, u = divmod(rest, 10**6)
    return [sign * int(d), sign * int(m), sign * int(s), sign * int(u)]


class HouseBuilder:
    """Authors the house into a fresh ``ifcopenshell.file`` (``schema`` IFC4 or IFC2X3)."""

    def __init__(self, schema: str = "IFC4", unit_per_m: float = 1.0, site: bool = True):
        import ifcopenshell
        import ifcopenshell.api.aggregate
        import ifcopenshell.api.context
        import ifcopenshell.api.root
        import ifcopenshell.api.unit

        self.api = ifcopenshell.api
        self.offset_m = (0.0, 0.0)   # (x, y) added to every placement: copies side by side
        self.k = float(unit_per_m)
        self.f = f = ifcopenshell.file(schema=schema)
        if schema == "IFC2X3":
            self._owner_history_settings()
        self.project = ifcopenshell.api.root.create_entity(f, ifc_class="IfcProject",
                                                           name="House")
        prefix = {1.0: None, 1000.0: "MILLI"}[self.k]
        length = ifcopenshell.api.unit.add_si_unit(f, unit_type="LENGTHUNIT", prefix=prefix)
        ifcopenshell.api.unit.assign_unit(f, units=[length])
        model = ifcopenshell.api.context.add_context(f, context_type="Model")
        self.body = ifcopenshell.api.context.add_context(
            f, context_type="Model", context_identifier="Body", target_view="MODEL_VIEW",
            parent=model)
        if site:
            model.TrueNorth = f.createIfcDirection(TRUE_NORTH_XY)
        self.site = ifcopenshell.api.root.create_entity(f, ifc_class="IfcSite", name="Site")
        if site:
            self.site.RefLatitude = dms(SITE_LAT_DEG)
            self.site.RefLongitude = dms(SITE_LON_DEG)
        self.building = ifcopenshell.api.root.create_entity(f, ifc_class="IfcBuilding",
                                                            name="House")
        ifcopenshell.api.aggregate.assign_object(f, products=[self.site],
                                                 relating_object=self.project)
        ifcopenshell.api.aggregate.assign_object(f, products=[self.building],
                                                 relating_object=self.site)
        self.storeys = []
        for i, name in enumerate(("Ground floor", "Upper floor")):
            storey = ifcopenshell.api.root.create_entity(f, ifc_class="IfcBuildingStorey",
                                                         name=name)
            storey.Elevation = i * UPPER_M * self.k
            ifcopenshell.api.aggregate.assign_object(f, products=[storey],
                                                     relating_object=self.building)
            self._place(storey, (0.0, 0.0, i * UPPER_M))
            self.storeys.append(storey)
        self.glass = self._style("Glass", (0.6, 0.8, 0.9), 0.7)
        self.plaster = self._style("Plaster", (0.9, 0.9, 0.85), 0.0)

    def _owner_history_settings(self) -> None:
        """IFC2X3 requires an owner history on every rooted entity: a made-up author."""
        import ifcopenshell.api.owner.settings

        f = self.f
        person = f.createIfcPerson(None, "Tester")
        org = f.createIfcOrganization(None, "archwalk tests")
        user = f.createIfcPersonAndOrganization(person, org)
        app = f.createIfcApplication(org, "1", "archwalk tests", "archwalk-tests")
        ifcopenshell.api.owner.settings.get_user = lambda file: user
        ifcopenshell.api.owner.settings.get_application = lambda file: app

    # -- building blocks ---------------------------------------------------------------------
    def _place(self, product, xyz_m) -> None:
        import ifcopenshell.api.geometry

        matrix = np.eye(4)
        matrix[:3, 3] = np.add(xyz_m, (*self.offset_m, 0.0))
        ifcopenshell.api.geometry.edit_object_placement(self.f, product=product, matrix=matrix,
                                                        is_si=True)

    def _style(self, name, rgb, transparency):
        import ifcopenshell.api.style

        style = ifcopenshell.api.style.add_style(self.f, name=name)
        ifcopenshell.api.style.add_surface_style(
            self.f, style=style, ifc_class="IfcSurfaceStyleRendering",
            attributes={"SurfaceColour": {"Name": None, "Red": rgb[0], "Green": rgb[1],
                                          "Blue": rgb[2]},
                        "Transparency": transparency, "ReflectanceMethod": "NOTDEFINED"})
        return style

    def box(self, lo_m, hi_m):
        """An IfcExtrudedAreaSolid filling the box lo..hi (metres, element-local)."""
        f, k = self.f, self.k
        (x0, y0, z0), (x1, y1, z1) = lo_m, hi_m
        centre = f.createIfcAxis2Placement2D(
            f.createIfcCartesianPoint((k * (x0 + x1) / 2, k * (y0 + y1) / 2)))
        profile = f.createIfcRectangleProfileDef("AREA", None, centre, k * (x1 - x0),
                                                 k * (y1 - y0))
        position = f.createIfcAxis2Placement3D(f.createIfcCartesianPoint((0.0, 0.0, k * z0)))
        return f.createIfcExtrudedAreaSolid(profile, position,
                                            f.createIfcDirection((0.0, 0.0, 1.0)), k * (z1 - z0))

    def element(self, ifc_class, name, storey, boxes, style=None, z_m=None):
        """An element of ``ifc_class`` in storey ``storey`` (placed at the storey's height, or
        at ``z_m``) whose body is the union of ``boxes`` ([(lo, hi)], metres)."""
        import ifcopenshell.api.root
        import ifcopenshell.api.spatial
        import ifcopenshell.api.style

        f = self.f
        product = ifcopenshell.api.root.create_entity(f, ifc_class=ifc_class, name=name)
        self._place(product, (0.0, 0.0, storey * UPPER_M if z_m is None else z_m))
        items = [self.box(lo, hi) for lo, hi in boxes]
        rep = f.createIfcShapeRepresentation(self.body, "Body", "SweptSolid", items)
        product.Representation = f.createIfcProductDefinitionShape(None, None, [rep])
        if style is not None:
            ifcopenshell.api.style.assign_representation_styles(
                f, shape_representation=rep, styles=[style])
        if ifc_class == "IfcSpace":
            import ifcopenshell.api.aggregate

            ifcopenshell.api.aggregate.assign_object(f, products=[product],
                                                     relating_object=self.storeys[storey])
        elif ifc_class != "IfcOpeningElement":
            ifcopenshell.api.spatial.assign_container(
                f, products=[product], relating_structure=self.storeys[storey])
        return product

    def opening(self, host, storey, lo_m, hi_m, filling=None):
        import ifcopenshell.api.feature

        hole = self.element("IfcOpeningElement", f"hole in {host.Name}", storey, [(lo_m, hi_m)])
        ifcopenshell.api.feature.add_feature(self.f, feature=hole, element=host)
        if filling is not None:
            ifcopenshell.api.feature.add_filling(self.f, opening=hole, element=filling)
        return hole

    # -- the house ---------------------------------------------------------------------------
    def build(self):
        w, (lx, ly) = WALL_M, FOOTPRINT_M
        self.walls = []
        for s in range(2):
            h = UPPER_M
            for name, lo, hi in (("south", (0, 0, 0), (lx, w, h)), ("north", (0, ly - w, 0), (lx, ly, h)),
                                 ("west", (0, w, 0), (w, ly - w, h)),
                                 ("east", (lx - w, w, 0), (lx, ly - w, h))):
                self.walls.append(self.element("IfcWall", f"{name} wall {s}", s, [(lo, hi)],
                                               self.plaster))
        south0, south1 = self.walls[0], self.walls[4]
        self.element("IfcSlab", "ground slab", 0, [((0, 0, -w), (lx, ly, 0))], self.plaster)
        self.element("IfcSlab", "terrace", 0, [((TERRACE_X_M[0], -TERRACE_DEPTH_M, -w),
                                                (TERRACE_X_M[1], 0, 0))], self.plaster)
        upper = self.element("IfcSlab", "upper slab", 1, [((w, w, -w), (lx - w, ly - w, 0))],
                             self.plaster)
        self.opening(upper, 1, (STAIR_X0_M, STAIR_Y_M[0], -1.0),
                     (STAIR_X0_M + RISERS * TREAD_M, STAIR_Y_M[1], 1.0))
        # The door's leaf stands open: a 4 cm panel at right angles to the wall, inside.
        door = self.element("IfcDoor", "front door", 0,
                            [((DOOR_X_M[0], w, 0), (DOOR_X_M[0] + 0.04, w + 0.9, DOOR_HEIGHT_M))])
        self.opening(south0, 0, (DOOR_X_M[0], -0.1, 0.0), (DOOR_X_M[1], w + 0.1, DOOR_HEIGHT_M),
                     door)
        for storey, wall, (x0, x1), style in ((0, south0, (1.5, 3.0), self.glass),
                                              (0, south0, (7.0, 8.5), None),
                                              (1, south1, (1.5, 3.0), self.glass)):
            window = self.element("IfcWindow", f"window {storey} {x0}", storey,
                                  [((x0, 0.09, 0.9), (x1, 0.11, 2.1))], style)
            self.opening(wall, storey, (x0, -0.1, 0.9), (x1, w + 0.1, 2.1), window)
        steps = [((STAIR_X0_M + TREAD_M * i, STAIR_Y_M[0], 0.0),
                  (STAIR_X0_M + TREAD_M * (i + 1), STAIR_Y_M[1], RISER_M * (i + 1)))
                 for i in range(RISERS)]
        self.element("IfcStair", "stair", 0, steps, self.plaster)
        self.spaces = []
        for name, long_name, storey, (x0, x1) in SPACES:
            space = self.element("IfcSpace", name, storey, [((x0, w, 0), (x1, ly - w, 2.8))])
            space.LongName = long_name
            self.spaces.append(space)
        return self.f


def write_house(path, schema: str = "IFC4", unit_per_m: float = 1.0, site: bool = True) -> str:
    """Author the house and write it to ``path``; returns the path as a string."""
    builder = HouseBuilder(schema, unit_per_m, site)
    builder.build().write(str(path))
    return str(path)

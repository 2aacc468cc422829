"""The sample house's layout in numbers: shell, heights, rooms, walls, doors, windows, stair,
roof.  File frame: metres, +Y up, ground at y = 0, the front of the house faces +Z (south);
x runs east.  `house_plan` builds the geometry and the description from these numbers only, so
the two cannot disagree.
"""

from __future__ import annotations

# --- the shell -------------------------------------------------------------------------------
EXT_T = 0.30                      # exterior wall: 0.28 m render layer + 0.02 m plaster lining
LINING_T = 0.02
X_OUT, Z_OUT = 5.5, 4.5           # outer faces
X_IN, Z_IN = X_OUT - EXT_T, Z_OUT - EXT_T
INT_T = 0.15                      # interior walls
HALL_WEST_X = (-0.85, -0.70)      # the hall's side walls (both storeys)
HALL_EAST_X = (1.70, 1.85)
CROSS_Z = (-0.075, 0.075)         # walls between the north and south rooms

# --- heights ---------------------------------------------------------------------------------
RISE_M, GOING_M, RISERS = 0.17, 0.28, 17
UPPER_Y = RISE_M * RISERS         # 2.89: upper finished floor = 17 risers
GROUND_SLAB_BOTTOM = -0.10
CEILING_GROUND_Y = 2.64           # underside of the upper slab
UPPER_BOARDS_Y = 2.86             # wood boards 2.86..2.89 over a plaster-faced slab 2.64..2.86
CEILING_UPPER_Y = 5.39
EAVES_Y = 5.49                    # top of the upper walls and of the attic floor
LEVELS = [
    {"level": 0, "name": "Ground floor", "y_top": 0.0, "ceiling_y": CEILING_GROUND_Y,
     "exterior_wall_y": (GROUND_SLAB_BOTTOM, UPPER_Y)},
    {"level": 1, "name": "Upper floor", "y_top": UPPER_Y, "ceiling_y": CEILING_UPPER_Y,
     "exterior_wall_y": (UPPER_Y, EAVES_Y)},
]

# --- openings --------------------------------------------------------------------------------
DOOR_W, DOOR_H = 0.9, 2.1
# (door name, wall, centre along the wall, (room on the - side, room on the + side))
DOORS = [
    ("Door_Front", "Wall_Ext_South", 0.0, ("Hall", "Outside")),
    ("Door_Hall_Living", "Wall_Hall_West", 2.0, ("Living", "Hall")),
    ("Door_Hall_Dining", "Wall_Hall_West", -2.8, ("Dining", "Hall")),
    ("Door_Living_Dining", "Wall_Living_North", -3.0, ("Dining", "Living")),
    ("Door_Hall_Kitchen", "Wall_Hall_East", -2.8, ("Hall", "Kitchen")),
    ("Door_Kitchen_Study", "Wall_Kitchen_South", 3.5, ("Kitchen", "Study")),
    ("Door_Landing_Bedroom1", "Wall_Landing_West", 1.5, ("Bedroom1", "Landing")),
    ("Door_Landing_Bedroom2", "Wall_Landing_West", -2.8, ("Bedroom2", "Landing")),
    ("Door_Landing_Bathroom", "Wall_Landing_East", -2.8, ("Landing", "Bathroom")),
    ("Door_Landing_Bedroom3", "Wall_Landing_East", 3.6, ("Landing", "Bedroom3")),
]
# (room, side, wall, centre along the wall, width, sill and head above the storey's floor)
WINDOWS = [
    ("Living", "South", "Wall_Ext_South", -3.0, 1.4, 0.9, 2.1),
    ("Study", "South", "Wall_Ext_South", 3.5, 1.4, 0.9, 2.1),
    ("Dining", "North", "Wall_Ext_North", -3.0, 1.4, 0.9, 2.1),
    ("Hall", "North", "Wall_Ext_North", 0.5, 0.8, 0.9, 2.1),
    ("Kitchen", "North", "Wall_Ext_North", 3.5, 1.2, 1.0, 2.1),
    ("Living", "West", "Wall_Ext_West", 2.1, 1.4, 0.9, 2.1),
    ("Dining", "West", "Wall_Ext_West", -2.1, 1.4, 0.9, 2.1),
    ("Study", "East", "Wall_Ext_East", 2.1, 1.4, 0.9, 2.1),
    ("Kitchen", "East", "Wall_Ext_East", -2.1, 1.4, 1.0, 2.1),
    ("Bedroom1", "South", "Wall_Ext_Upper_South", -3.0, 1.4, 0.9, 2.1),
    ("Landing", "South", "Wall_Ext_Upper_South", 0.0, 0.8, 0.9, 2.1),
    ("Bedroom3", "South", "Wall_Ext_Upper_South", 3.5, 1.4, 0.9, 2.1),
    ("Bedroom2", "North", "Wall_Ext_Upper_North", -3.0, 1.4, 0.9, 2.1),
    ("Landing", "North", "Wall_Ext_Upper_North", 0.5, 0.8, 0.9, 2.1),
    ("Bathroom", "North", "Wall_Ext_Upper_North", 3.5, 0.8, 1.2, 2.1),
    ("Bedroom1", "West", "Wall_Ext_Upper_West", 2.1, 1.4, 0.9, 2.1),
    ("Bedroom2", "West", "Wall_Ext_Upper_West", -2.1, 1.4, 0.9, 2.1),
    ("Bedroom3", "East", "Wall_Ext_Upper_East", 2.1, 1.4, 0.9, 2.1),
    ("Bathroom", "East", "Wall_Ext_Upper_East", -2.1, 0.8, 1.2, 2.1),
]
GLASS_T = 0.01

# --- rooms: name -> (level, x0, x1, z0, z1) ----------------------------------------------------
ROOMS = {
    "Hall": (0, HALL_WEST_X[1], HALL_EAST_X[0], -Z_IN, Z_IN),
    "Living": (0, -X_IN, HALL_WEST_X[0], CROSS_Z[1], Z_IN),
    "Dining": (0, -X_IN, HALL_WEST_X[0], -Z_IN, CROSS_Z[0]),
    "Kitchen": (0, HALL_EAST_X[1], X_IN, -Z_IN, CROSS_Z[0]),
    "Study": (0, HALL_EAST_X[1], X_IN, CROSS_Z[1], Z_IN),
    "Landing": (1, HALL_WEST_X[1], HALL_EAST_X[0], -Z_IN, Z_IN),
    "Bedroom1": (1, -X_IN, HALL_WEST_X[0], CROSS_Z[1], Z_IN),
    "Bedroom2": (1, -X_IN, HALL_WEST_X[0], -Z_IN, CROSS_Z[0]),
    "Bathroom": (1, HALL_EAST_X[1], X_IN, -Z_IN, CROSS_Z[0]),
    "Bedroom3": (1, HALL_EAST_X[1], X_IN, CROSS_Z[1], Z_IN),
}

# --- stair: runs north (-z) along the hall's east wall ------------------------------------------
STAIR_X = (0.70, 1.70)
STAIR_BOTTOM_Z = 3.0              # the first riser
STEPS = RISERS - 1                # treads; the last riser steps onto the upper floor
STAIR_TOP_Z = STAIR_BOTTOM_Z - STEPS * GOING_M   # -1.48, the last riser (edge of the slab)
WELL = (STAIR_X[0], STAIR_X[1], STAIR_TOP_Z, STAIR_BOTTOM_Z)  # hole in the upper slab (x0,x1,z0,z1)
RAIL_H = 1.0                      # handrail top above the pitch line / the floor
RAIL_BAR = 0.05                   # handrail and top rail cross-section
BALUSTER = 0.03

# --- roof ------------------------------------------------------------------------------------
ROOF_PITCH_DEG = 30.0
ROOF_T = 0.15
EAVE_OVERHANG = 0.4
GABLE_OVERHANG = 0.3

# --- interior walls: name -> (level, along, across range, along range, rooms -, rooms +) --------
INTERIOR_WALLS = {
    "Wall_Hall_West": (0, "z", HALL_WEST_X, (-Z_IN, Z_IN), ["Living", "Dining"], ["Hall"]),
    "Wall_Hall_East": (0, "z", HALL_EAST_X, (-Z_IN, Z_IN), ["Hall"], ["Kitchen", "Study"]),
    "Wall_Living_North": (0, "x", CROSS_Z, (-X_IN, HALL_WEST_X[0]), ["Dining"], ["Living"]),
    "Wall_Kitchen_South": (0, "x", CROSS_Z, (HALL_EAST_X[1], X_IN), ["Kitchen"], ["Study"]),
    "Wall_Landing_West": (1, "z", HALL_WEST_X, (-Z_IN, Z_IN), ["Bedroom1", "Bedroom2"], ["Landing"]),
    "Wall_Landing_East": (1, "z", HALL_EAST_X, (-Z_IN, Z_IN), ["Landing"], ["Bathroom", "Bedroom3"]),
    "Wall_Bedroom1_North": (1, "x", CROSS_Z, (-X_IN, HALL_WEST_X[0]), ["Bedroom2"], ["Bedroom1"]),
    "Wall_Bathroom_South": (1, "x", CROSS_Z, (HALL_EAST_X[1], X_IN), ["Bathroom"], ["Bedroom3"]),
}
# Exterior walls: side -> (along, outward sign).  Render layers of the south/north walls run the
# full width; east/west ones fit between them; linings likewise, so corners are solid and no two
# boxes overlap.
EXTERIOR_SIDES = {"South": ("x", +1), "North": ("x", -1), "East": ("z", +1), "West": ("z", -1)}
ROOMS_BY_SIDE = {
    0: {"South": ["Living", "Hall", "Study"], "North": ["Dining", "Hall", "Kitchen"],
        "West": ["Living", "Dining"], "East": ["Study", "Kitchen"]},
    1: {"South": ["Bedroom1", "Landing", "Bedroom3"], "North": ["Bedroom2", "Landing", "Bathroom"],
        "West": ["Bedroom1", "Bedroom2"], "East": ["Bedroom3", "Bathroom"]},
}


def exterior_wall_name(side: str, level: int) -> str:
    return f"Wall_Ext_{side}" if level == 0 else f"Wall_Ext_Upper_{side}"

"""Where the visitor starts, and why (`find_spawn`).  Rules, first that applies:

1. **A node named "spawn" (or "Camera")**, case-insensitive (`Scene.find_object`).  Its
   ``world_transform`` (file frame) gives the position (translation) and the facing (the node's
   -Z axis, as for glTF cameras; only its horizontal part sets the yaw, the start is level).
   A marker *clearly at floor level* — a floor within `FLOOR_LEVEL_TOLERANCE_M` below it — is a
   floor point, and the eye goes ``eye_height_m`` above that floor; otherwise it is the eye.
2. **Outside the main entrance**: of the building's exterior doors (`archwalk.walk.entrances`:
   openings of door size at ground level through which rays enter an enclosed space), the
   widest; within `WIDTH_TIE_M`, the one whose facade faces most to the south (+Z, the side
   the default exterior view and the default sun face).  The visitor stands up to 3 m outside
   it, on the ground, facing the door square-on.
3. **No exterior door, ground around the building**: outside the middle of its longest facade,
   facing it.
4. **No exterior door and no ground around it, or that standing point itself enclosed** (an
   interior-only model): inside, in the largest room (`archwalk.walk.rooms`).
5. An empty scene: the file frame's origin at eye height, facing north.

Every `Spawn` says which rule chose it (``reason``, one line) and lists the exterior doors
found (``entrances``, each with its own standing pose), whatever the rule.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from archwalk.walk.entrances import find_openings, yaw_of

FLOOR_LEVEL_TOLERANCE_M = 0.25   # a marker this close above a floor stands on it
WIDTH_TIE_M = 0.1                # doors this close in width are equally wide
COMPASS = ("north", "north-east", "east", "south-east", "south", "south-west", "west",
           "north-west")


def compass(yaw_deg: float) -> str:
    """The compass word of a yaw (0 north = -Z, 90 east = +X, 180 south = +Z)."""
    return COMPASS[int(round((yaw_deg % 360.0) / 45.0)) % 8]


@dataclass(frozen=True, eq=False)   # identity: numpy fields do not compare to one bool
class Entrance:
    """An exterior door, file frame: ``door_m`` the middle of its opening at threshold level,
    ``width_m`` and ``height_m`` clear, ``facade`` the compass word its facade faces, and the
    pose standing ``standoff_m`` outside it: ``eye_m``, ``yaw_deg`` (facing the door)."""

    door_m: np.ndarray
    width_m: float
    height_m: float
    facade: str
    eye_m: np.ndarray
    yaw_deg: float
    standoff_m: float

    def label(self) -> str:
        return f"{self.width_m:.2f} m wide, {self.facade} facade"

    def to_json(self) -> dict:
        return {"door_m": [float(v) for v in self.door_m], "width_m": float(self.width_m),
                "height_m": float(self.height_m), "facade": self.facade,
                "eye_m": [float(v) for v in self.eye_m], "yaw_deg": float(self.yaw_deg) + 0.0,
                "standoff_m": float(self.standoff_m)}


@dataclass(frozen=True, eq=False)
class Spawn:
    """Where the visitor starts: ``eye_m`` (3,) file frame metres, ``yaw_deg`` (0 looks north
    along -Z, 90 east along +X), ``rule`` ("marker", "entrance", "facade", "room", "empty"),
    ``reason`` (one line for people) and ``entrances`` (the exterior doors found, main first)."""

    eye_m: np.ndarray
    yaw_deg: float
    rule: str
    reason: str
    entrances: tuple = field(default=())

    def to_json(self) -> dict:
        return {"eye_m": [float(v) for v in self.eye_m], "yaw_deg": float(self.yaw_deg) + 0.0,
                "facing": compass(self.yaw_deg), "rule": self.rule, "reason": self.reason,
                "entrances": [e.to_json() for e in self.entrances]}


def _ground_below(caster, point_scene, reach_m: float) -> float | None:
    """Scene-frame y of the first surface straight below ``point_scene`` within ``reach_m``."""
    dist, tri, _ = caster.cast_batch(np.asarray(point_scene, float)[None, :],
                                     np.array([[0.0, -1.0, 0.0]]), reach_m)
    if tri[0] < 0:
        return None
    return float(point_scene[1] - dist[0])


def _marker_pose(scene, marker, caster, eye_h: float):
    m = np.asarray(marker.world_transform, dtype=np.float64)
    if m.shape != (4, 4) or not np.all(np.isfinite(m)):
        return None
    pos_file = m[:3, 3].copy()
    yaw = yaw_of(-m[:3, 2])
    above = scene.to_scene_frame(pos_file) + np.array([0.0, 0.05, 0.0])
    floor = _ground_below(caster, above, FLOOR_LEVEL_TOLERANCE_M + 0.05)
    where = "the eye"
    if floor is not None:
        pos_file[1] = floor + scene.origin_m[1] + eye_h
        where = "on the floor"
    return pos_file, (0.0 if yaw is None else yaw), where


def _entrances(scene, openings) -> list[Entrance]:
    """File-frame entrances in the order of the main-entrance rule (widest, then southmost)."""
    ents = [Entrance(scene.to_file_frame(o.centre_m), o.width_m, o.height_m,
                     compass(yaw_of(o.normal) or 0.0), scene.to_file_frame(o.eye_m),
                     float(o.yaw_deg), float(o.standoff_m)) for o in openings]
    south = {id(e): float(o.normal[2]) for e, o in zip(ents, openings)}
    ents.sort(key=lambda e: -e.width_m)
    ordered = []
    while ents:   # widest first; among those within WIDTH_TIE_M of it, the southmost
        ties = [e for e in ents if e.width_m >= ents[0].width_m - WIDTH_TIE_M]
        pick = max(ties, key=lambda e: (south[id(e)], -e.door_m[0]))
        ordered.append(pick)
        ents = [e for e in ents if e is not pick]
    return ordered


def find_spawn(scene, options, caster=None) -> Spawn:
    """The `Spawn` of ``scene`` by the module's rules.  ``options``: `WalkOptions` (eye and
    step height, body radius); ``caster``: a `RayCaster` over the scene (scene frame; built if
    None)."""
    eye_h = float(options.eye_height_m)
    if scene.triangle_count == 0:
        return Spawn(scene.to_file_frame(np.array([0.0, eye_h, 0.0])), 0.0, "empty",
                     "the model is empty: at the origin, facing north")
    if caster is None:
        from archwalk.walk.raycast import RayCaster

        caster = RayCaster.from_scene(scene)
    openings, facade = find_openings(scene, caster, options)
    ents = tuple(_entrances(scene, openings))
    marker = scene.find_object("spawn", "Camera")
    pose = _marker_pose(scene, marker, caster, eye_h) if marker is not None else None
    if pose is not None:
        eye, yaw, where = pose
        return Spawn(eye, yaw, "marker", f'at the model\'s "{marker.name}" marker ({where}), '
                                         f"facing {compass(yaw)}", ents)
    if ents:
        main = ents[0]
        others = f", the widest of {len(ents)} exterior doors" if len(ents) > 1 else ""
        return Spawn(main.eye_m, main.yaw_deg, "entrance",
                     f"outside the main door ({main.label()}), {main.standoff_m:g} m out, "
                     f"facing {compass(main.yaw_deg)}{others}", ents)
    return _without_door(scene, caster, facade, eye_h)


def _without_door(scene, caster, facade, eye_h: float) -> Spawn:
    from archwalk.walk.entrances import building_box, enclosed
    from archwalk.walk.rooms import largest_room

    outside_ok = facade is not None and facade.grounded and not enclosed(
        caster, facade.eye_m - np.array([0.0, eye_h - 1.2, 0.0]))
    if not outside_ok:
        box = building_box(scene)
        room = largest_room(caster, *box, eye_h) if box is not None else None
        if room is not None:
            eye, yaw, area = room
            why = ("no door to the outside and no ground around the model" if facade is None
                   or not facade.grounded else "the model's outside is enclosed")
            return Spawn(scene.to_file_frame(eye), yaw, "room",
                         f"{why}: inside, in the largest room (about {area:.0f} square metres), "
                         f"facing {compass(yaw)}")
    if facade is None:
        lo, hi = scene.bounds_scene()
        c = 0.5 * (lo + hi)
        return Spawn(scene.to_file_frame(np.array([c[0], lo[1] + eye_h, hi[2] + 3.0])), 0.0,
                     "facade", "nothing stands above the ground: south of the model, facing north")
    side = compass(yaw_of(facade.normal) or 0.0)
    return Spawn(scene.to_file_frame(facade.eye_m), facade.yaw_deg, "facade",
                 f"no exterior door found: outside the longest facade ({facade.length_m:.1f} m, "
                 f"{side}), {facade.standoff_m:g} m out, facing {compass(facade.yaw_deg)}")


def spawn_pose(scene, options, caster=None) -> tuple[np.ndarray, float]:
    """(eye (3,) file frame metres, yaw degrees) of `find_spawn`."""
    spawn = find_spawn(scene, options, caster)
    return spawn.eye_m, spawn.yaw_deg

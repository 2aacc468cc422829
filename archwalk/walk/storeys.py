"""Storeys and rooms for the visitor (IFC models): where to stand on a storey ("Go to storey"
in the panel) and the name of the room under the visitor, pure numpy on the CPU ray caster.

A storey's standing point is searched from inside its rooms first: a ray straight down from
each room's centroid at the storey's elevation + `PROBE_ABOVE_M` must meet a walkable floor
within `FLOOR_TOLERANCE_M` of the elevation, with room for the body there.  Storeys without
rooms, or whose room centroids fall on a stair hole or a wall, are searched on a grid over the
building's bounds.
"""

from __future__ import annotations

import math

import numpy as np

from archwalk.walk.room_lookup import room_at

PROBE_ABOVE_M = 1.5        # rays start this far above the storey's elevation
FLOOR_TOLERANCE_M = 0.5    # a floor this close to the elevation belongs to the storey
GRID_CELLS = 12            # the fallback grid over the building's bounds: cells per side
ROOM_PROBE_ABOVE_FEET_M = 0.5   # rooms are looked up this far above the feet
ROOM_LOOKUP_EVERY_S = 0.25      # the on-screen room line: looked up at most 4 times a second


def _room_centroids(scene, storey_name: str) -> list[np.ndarray]:
    """(x, z) scene-frame centroids of the vertices of the storey's rooms, in file order."""
    out = []
    for room in scene.rooms:
        if room.storey == storey_name and len(room.triangles):
            centre = np.asarray(room.triangles, dtype=np.float64).reshape(-1, 3).mean(axis=0)
            out.append(centre[[0, 2]])
    return out


def _grid_points(scene) -> list[np.ndarray]:
    """(x, z) scene-frame cell centres of a GRID_CELLS x GRID_CELLS grid over the scene's
    bounds, those nearest the middle first."""
    lo, hi = scene.bounds_scene()
    t = (np.arange(GRID_CELLS) + 0.5) / GRID_CELLS
    xs, zs = np.meshgrid(lo[0] + t * (hi[0] - lo[0]), lo[2] + t * (hi[2] - lo[2]))
    pts = np.stack([xs.ravel(), zs.ravel()], axis=1)
    mid = 0.5 * (lo[[0, 2]] + hi[[0, 2]])
    order = np.argsort(np.linalg.norm(pts - mid, axis=1), kind="stable")
    return list(pts[order])


def _floor_below(caster, x: float, z: float, elevation_scene_m: float, options) -> float | None:
    """Scene-frame y of a walkable floor under (x, z) within FLOOR_TOLERANCE_M of
    ``elevation_scene_m`` where the body (``options``: `WalkOptions`) fits, or None."""
    top = elevation_scene_m + PROBE_ABOVE_M
    origin = np.array([[x, top, z]])
    dist, tri, normal = caster.cast_batch(origin, np.array([[0.0, -1.0, 0.0]]),
                                          PROBE_ABOVE_M + FLOOR_TOLERANCE_M)
    if tri[0] < 0:
        return None
    floor = top - float(dist[0])
    if abs(floor - elevation_scene_m) > FLOOR_TOLERANCE_M:
        return None
    if normal[0, 1] < math.cos(math.radians(options.max_slope_deg)) - 1e-9:
        return None
    radius = float(options.body_radius_m)
    # The capsule standing there, lifted by the step height (a floor step may touch its foot).
    a = np.array([x, floor + float(options.step_height_m) + radius, z])
    b = np.array([x, floor + max(float(options.body_height_m) - radius, a[1] - floor), z])
    tris, _, _, _ = caster.capsule_contacts(a, b, radius)
    return floor if len(tris) == 0 else None


def storey_eye(scene, caster, storey, options) -> np.ndarray | None:
    """Eye position (3,) file frame, metres, standing on a floor of ``storey``
    (`archwalk.scene.Storey`) with room for the body, or None when none was found.

    ``caster``: a `RayCaster` over the scene (scene frame); ``options``: `WalkOptions` (eye
    height, body size, steepest floor).  Tried first: the centroids of the storey's rooms, then
    a grid over the building's bounds."""
    elevation = float(storey.elevation_m) - float(scene.origin_m[1])
    for x, z in _room_centroids(scene, storey.name) + _grid_points(scene):
        floor = _floor_below(caster, float(x), float(z), elevation, options)
        if floor is not None:
            # 1 cm above the floor, as a clicked teleport: the body settles onto it.
            eye = np.array([x, floor + float(options.eye_height_m) + 0.01, z])
            return scene.to_file_frame(eye)
    return None


def room_text(scene, eye_file_m, eye_height_m: float) -> str:
    """"Kitchen — Ground floor": the room (`archwalk.scene.Room.label`) holding the point
    ``ROOM_PROBE_ABOVE_FEET_M`` above the visitor's feet (``eye_file_m`` file frame, metres,
    less ``eye_height_m``), then its storey; "" outside every room."""
    rooms = scene.rooms
    if not rooms:
        return ""
    point = np.asarray(eye_file_m, dtype=np.float64).reshape(3).copy()
    point[1] += ROOM_PROBE_ABOVE_FEET_M - float(eye_height_m)
    index = room_at(rooms, scene.to_scene_frame(point))
    if index is None:
        return ""
    room = rooms[index]
    return f"{room.label} — {room.storey}" if room.storey else room.label


class RoomLine:
    """The room under the visitor, looked up at most every ``every_s`` seconds (not every
    frame: the lookup tests the rooms' triangles)."""

    def __init__(self, every_s: float = ROOM_LOOKUP_EVERY_S):
        self.every_s = float(every_s)
        self.text = ""
        self._scene = None
        self._next_s = -math.inf

    def update(self, scene, eye_file_m, eye_height_m: float, now_s: float) -> bool:
        """Look the room up again if ``every_s`` has passed (or the scene changed); True when
        the text changed.  ``now_s``: a monotonic clock in seconds."""
        if scene is self._scene and now_s < self._next_s:
            return False
        self._scene, self._next_s = scene, now_s + self.every_s
        text = room_text(scene, eye_file_m, eye_height_m)
        changed, self.text = text != self.text, text
        return changed

    def clear(self) -> bool:
        """No room shown (walking is off); True when a text was shown."""
        changed, self.text, self._scene = bool(self.text), "", None
        return changed

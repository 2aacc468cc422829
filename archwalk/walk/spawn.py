"""Where the visitor starts: a marker node in the model, or the ground in front of the entrance.

1. **A node named "spawn" (or "Camera")**, case-insensitive (`Scene.find_object`).  Its
   ``world_transform`` (file frame) gives the position (translation) and the facing (the node's
   -Z axis, as for glTF cameras; only its horizontal part sets the yaw, the start is level).
   Modellers place such a marker either at eye height or on the floor; a marker that is
   *clearly at floor level* — a floor within `FLOOR_LEVEL_TOLERANCE_M` below it (a ray cast
   down from just above it) — is a floor point, and the eye goes ``eye_height_m`` above that
   floor.  Otherwise the marker is taken as the eye itself.
2. **Otherwise, the entrance side.**  Each side of the building's box (``archwalk.views``'
   building bounds, so a big ground plane does not count) is probed with a row of horizontal
   rays at 1.0 m above the ground, aimed inward from outside.  A ray through a door opening
   runs far past the facade; the side whose best ray runs deepest is the entrance side (ties:
   the south side, +Z, the default exterior view's side).  The visitor stands
   `ENTRANCE_STANDOFF_M` outside that side, on the ground found by a ray cast down, facing
   the building square-on through the opening.
"""

from __future__ import annotations

import math

import numpy as np

FLOOR_LEVEL_TOLERANCE_M = 0.25   # a marker this close above a floor stands on it
ENTRANCE_STANDOFF_M = 3.0        # how far outside the facade the visitor starts
PROBE_HEIGHT_M = 1.0             # door handle height: below lintels, above thresholds
PROBE_SPACING_M = 0.1


def _caster(scene, caster):
    if caster is not None:
        return caster
    from archwalk.walk.raycast import RayCaster

    return RayCaster.from_scene(scene)


def _yaw_of(direction) -> float | None:
    d = np.asarray(direction, dtype=np.float64)
    h = math.hypot(d[0], d[2])
    if not math.isfinite(h) or h < 1e-9:
        return None
    return math.degrees(math.atan2(d[0], -d[2]))


def _ground_below(caster, point_scene, reach_m: float) -> float | None:
    """Scene-frame y of the first surface straight below ``point_scene`` within ``reach_m``."""
    dist, tri, _ = caster.cast_batch(np.asarray(point_scene, float)[None, :],
                                     np.array([[0.0, -1.0, 0.0]]), reach_m)
    if tri[0] < 0:
        return None
    return float(point_scene[1] - dist[0])


def spawn_pose(scene, options, caster=None) -> tuple[np.ndarray, float]:
    """(eye position (3,) file frame metres, yaw in degrees) where a visitor starts.

    ``options``: `WalkOptions` (for ``eye_height_m``).  ``caster``: a `RayCaster` over the
    scene (built if None)."""
    eye_h = float(options.eye_height_m)
    marker = scene.find_object("spawn", "Camera")
    if marker is not None:
        m = np.asarray(marker.world_transform, dtype=np.float64)
        if m.shape == (4, 4) and np.all(np.isfinite(m)):
            pos_file = m[:3, 3].copy()
            yaw = _yaw_of(-m[:3, 2])
            c = _caster(scene, caster)
            above = scene.to_scene_frame(pos_file) + np.array([0.0, 0.05, 0.0])
            floor = _ground_below(c, above, FLOOR_LEVEL_TOLERANCE_M + 0.05)
            if floor is not None:
                pos_file[1] = floor + scene.origin_m[1] + eye_h
            return pos_file, (0.0 if yaw is None else yaw)
    return _entrance_pose(scene, _caster(scene, caster), eye_h)


def _entrance_pose(scene, caster, eye_h: float) -> tuple[np.ndarray, float]:
    from archwalk.views import building_bounds_scene

    if scene.triangle_count == 0:
        return scene.to_file_frame(np.array([0.0, eye_h, 0.0])), 0.0
    lo, hi, ground = building_bounds_scene(scene)
    y = ground + PROBE_HEIGHT_M
    outside = 1.0
    best = None  # (depth, order, origin of the best ray, inward direction)
    # Sides in tie-break order: south (+Z) first, the default exterior view's side.
    sides = [((0.0, 0.0, -1.0), 2, hi[2] + outside, 0), ((0.0, 0.0, 1.0), 2, lo[2] - outside, 0),
             ((-1.0, 0.0, 0.0), 0, hi[0] + outside, 2), ((1.0, 0.0, 0.0), 0, lo[0] - outside, 2)]
    for order, (inward, axis, coord, lateral) in enumerate(sides):
        span_lo, span_hi = lo[lateral], hi[lateral]
        count = max(2, int((span_hi - span_lo) / PROBE_SPACING_M))
        lat = np.linspace(span_lo + 0.05, span_hi - 0.05, count)
        origins = np.zeros((count, 3))
        origins[:, axis] = coord
        origins[:, lateral] = lat
        origins[:, 1] = y
        dirs = np.tile(np.asarray(inward), (count, 1))
        depth_box = hi[axis] - lo[axis] + 2 * outside
        dist, tri, _ = caster.cast_batch(origins, dirs, depth_box)
        dist = np.where(tri >= 0, dist, depth_box)
        # Depth past the facade (the first hit along the row marks where the facade is).
        facade = float(dist.min())
        run = dist - facade
        k = int(np.argmax(run))
        score = float(run[k])
        if best is None or score > best[0] + 1e-6:
            best = (score, order, origins[k].copy(), np.asarray(inward, dtype=float), facade)
    _, _, origin, inward, facade = best
    spot = origin + inward * (facade - ENTRANCE_STANDOFF_M)
    top = np.array([spot[0], hi[1] + 10.0, spot[2]])
    floor = _ground_below(caster, top, hi[1] - ground + 20.0)
    if floor is None or floor > ground + 2.0:
        floor = ground  # nothing (or a roof) below the spot: stand at the lowest level
    eye_scene = np.array([spot[0], floor + eye_h, spot[2]])
    return scene.to_file_frame(eye_scene), _yaw_of(inward) or 0.0

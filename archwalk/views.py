"""Default viewpoints and far planes chosen from a scene's geometry (CPU only, no GL).

The default exterior view stands on the ground *south* of the building (+Z of the file frame,
since -Z is north) at eye height and looks north (-Z, yaw 0, the camera's natural forward) at
it, level.  South because the default sun (azimuth 135 deg, south-east) then lights the facade
the viewer sees.  "The building" is the largest cluster of touching objects standing more than
``BUILDING_MIN_HEIGHT_M`` above the lowest point (`building_bounds_scene`), so a huge flat
ground plane, a garden, its trees and fences do not push the camera kilometres away; the
distance from its south face is the one where its width and its height above the eye fit the
field of view.
"""

from __future__ import annotations

import math

import numpy as np

from archwalk.camera import Camera
from archwalk.scene import Scene, point_bounds

BUILDING_MIN_HEIGHT_M = 0.2
CLUSTER_GAP_M = 0.05     # boxes closer than this count as touching (one building)
MIN_STANDOFF_M = 1.0     # never closer than this to the building's front face
FIT = 0.9                # the building spans at most this share of the half field of view
FAR_MARGIN = 1.25        # far plane = farthest scene corner * this + 1 m


def _tall_boxes(scene: Scene, ground: float) -> tuple[np.ndarray, np.ndarray]:
    """Per object, the (min, max) box of its vertices more than BUILDING_MIN_HEIGHT_M above
    ``ground``; objects with none are left out.  A primitive wholly above that height or
    wholly below it needs no pass over its vertices: its box (`Scene.primitive_bounds`,
    kept from the upload) says so."""
    los, his = [], []
    for obj in scene.objects:
        lo = np.full(3, np.inf)
        hi = np.full(3, -np.inf)
        for prim in obj.primitives:
            p = prim.positions
            if len(p) == 0:
                continue
            box_lo, box_hi = scene.primitive_bounds(prim)
            # the vertices' own comparison (their dtype), on the lowest and the highest
            above = np.array([box_lo[1], box_hi[1]], p.dtype) > ground + BUILDING_MIN_HEIGHT_M
            if above[0]:
                p_lo, p_hi = box_lo, box_hi              # every vertex is above
            elif not above[1]:
                continue                                 # none is
            else:
                p_lo, p_hi = point_bounds(p, p[:, 1] > ground + BUILDING_MIN_HEIGHT_M)
            lo, hi = np.minimum(lo, p_lo), np.maximum(hi, p_hi)
        if np.all(np.isfinite(lo)):
            los.append(lo)
            his.append(hi)
    return np.array(los, np.float64).reshape(-1, 3), np.array(his, np.float64).reshape(-1, 3)


def building_bounds_scene(scene: Scene) -> tuple[np.ndarray, np.ndarray, float]:
    """(min, max, ground_y) in the scene frame (metres).

    ground_y is the lowest vertex.  The building is found among the objects' "tall" boxes (their
    vertices more than BUILDING_MIN_HEIGHT_M above the ground, so flat ground planes, paths and
    lawns drop out): start from the largest box and keep adding every box that touches the
    union (within CLUSTER_GAP_M) — walls, roof, furniture inside — while free-standing garden
    things (trees, fences, a shed) that do not touch the building stay out.  Falls back to all
    geometry when nothing stands above the ground."""
    lo, hi = scene.bounds_scene()
    ground = float(lo[1])
    los, his = _tall_boxes(scene, ground)
    if len(los) == 0:
        return lo, hi, ground
    volume = np.prod(np.maximum(his - los, 0.1), axis=1)
    seed = int(np.argmax(volume))
    blo, bhi = los[seed].copy(), his[seed].copy()
    members = np.zeros(len(los), dtype=bool)
    members[seed] = True
    while True:
        touching = ~members & np.all(los <= bhi + CLUSTER_GAP_M, axis=1) \
            & np.all(his >= blo - CLUSTER_GAP_M, axis=1)
        if not touching.any():
            break
        members |= touching
        blo = np.minimum(blo, los[touching].min(axis=0))
        bhi = np.maximum(bhi, his[touching].max(axis=0))
    blo[1] = ground     # the building stands on the ground
    return blo, bhi, ground


def default_exterior_camera(scene: Scene, fov_y_deg: float = 60.0,
                            eye_height_m: float = 1.7) -> Camera:
    """A Camera (file frame) standing south of the building at ``eye_height_m`` above the lowest
    geometry, looking level (pitch 0, so verticals stay vertical as in an architectural photo)
    north along -Z through the building's centre line, far enough back from its south face that
    the building's width and height fit ``FIT`` of the vertical field of view (the horizontal
    one is at least as wide for landscape images)."""
    blo, bhi, ground = building_bounds_scene(scene)
    centre = 0.5 * (blo + bhi)
    half_fov = math.radians(min(max(fov_y_deg, 1.0), 170.0)) / 2.0
    reach = math.tan(half_fov) * FIT
    eye_y = ground + eye_height_m
    half_width = 0.5 * float(bhi[0] - blo[0])
    above_eye = max(float(bhi[1]) - eye_y, 0.0)
    standoff = max(half_width / reach, above_eye / reach, eye_height_m / reach, MIN_STANDOFF_M)
    eye_scene = np.array([centre[0], eye_y, float(bhi[2]) + standoff])
    camera = Camera(position_m=scene.to_file_frame(eye_scene), yaw_deg=0.0, pitch_deg=0.0,
                    fov_y_deg=fov_y_deg)
    camera.far_m = far_plane_for(scene, camera)
    return camera


def far_plane_for(scene: Scene, camera: Camera) -> float:
    """Far-plane distance (metres) that keeps the whole scene in view from ``camera``: the
    distance to the farthest corner of the scene's bounds, with a margin; at least 10 m."""
    lo, hi = scene.bounds_file()
    return far_plane_for_bounds(lo, hi, camera.position_m)


def far_plane_for_bounds(lo_file, hi_file, eye_file) -> float:
    """`far_plane_for` from precomputed bounds (file frame, metres) and an eye position."""
    lo, hi = np.asarray(lo_file, np.float64), np.asarray(hi_file, np.float64)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])], dtype=np.float64)
    farthest = float(np.max(np.linalg.norm(corners - np.asarray(eye_file, np.float64), axis=1)))
    if not math.isfinite(farthest):
        return 1000.0
    return max(10.0, farthest * FAR_MARGIN + 1.0)

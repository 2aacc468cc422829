"""A first-person camera: position in the file frame (float64 metres) plus yaw and pitch.

Conventions (right-handed, +Y up, metres):
* yaw 0 looks along -Z; positive yaw turns right (towards +X); wraps to [-180, 180).
* pitch 0 is level, positive looks up; clamped to +-``PITCH_LIMIT_DEG``.
* ``fov_y_deg`` is the vertical field of view.

Matrices are built in float64 *relative to the camera* (camera-relative rendering): the view
matrix holds only the rotation, and geometry is translated by ``origin - eye`` in float64 before
it meets float32, so a model at 1e6 m renders as precisely as one at the origin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

PITCH_LIMIT_DEG = 89.0


def wrap_yaw_deg(yaw: float) -> float:
    """Wrap an angle into [-180, 180) without accumulating drift."""
    return (float(yaw) + 180.0) % 360.0 - 180.0


@dataclass
class Camera:
    position_m: np.ndarray = field(default_factory=lambda: np.zeros(3))  # eye, file frame
    yaw_deg: float = 0.0
    pitch_deg: float = 0.0
    fov_y_deg: float = 60.0
    near_m: float = 0.05
    far_m: float = 1000.0

    def __post_init__(self):
        self.position_m = np.asarray(self.position_m, dtype=np.float64).reshape(3)
        self.set_angles(self.yaw_deg, self.pitch_deg)

    def set_angles(self, yaw_deg: float, pitch_deg: float) -> None:
        """Set yaw/pitch, wrapping yaw and clamping pitch; non-finite input is ignored."""
        if math.isfinite(yaw_deg):
            self.yaw_deg = wrap_yaw_deg(yaw_deg)
        if math.isfinite(pitch_deg):
            self.pitch_deg = float(min(PITCH_LIMIT_DEG, max(-PITCH_LIMIT_DEG, pitch_deg)))

    @classmethod
    def look_at(cls, eye, target, fov_y_deg: float = 60.0, **kw) -> "Camera":
        eye = np.asarray(eye, dtype=np.float64)
        d = np.asarray(target, dtype=np.float64) - eye
        n = np.linalg.norm(d)
        if not np.isfinite(n) or n < 1e-12:
            d = np.array([0.0, 0.0, -1.0])
        else:
            d = d / n
        yaw = math.degrees(math.atan2(d[0], -d[2]))
        pitch = math.degrees(math.asin(max(-1.0, min(1.0, d[1]))))
        return cls(position_m=eye, yaw_deg=yaw, pitch_deg=pitch, fov_y_deg=fov_y_deg, **kw)

    def forward(self) -> np.ndarray:
        """Unit view direction in the file frame."""
        y, p = math.radians(self.yaw_deg), math.radians(self.pitch_deg)
        return np.array([math.sin(y) * math.cos(p), math.sin(p), -math.cos(y) * math.cos(p)])

    def forward_flat(self) -> np.ndarray:
        """Unit horizontal walking direction (yaw only)."""
        y = math.radians(self.yaw_deg)
        return np.array([math.sin(y), 0.0, -math.cos(y)])

    def right(self) -> np.ndarray:
        y = math.radians(self.yaw_deg)
        return np.array([math.cos(y), 0.0, math.sin(y)])

    def rotation_matrix(self) -> np.ndarray:
        """float64 4x4 view rotation (world directions -> camera space, camera looks down -Z)."""
        f = self.forward()
        r = self.right()
        u = np.cross(r, f)
        m = np.eye(4)
        m[0, :3] = r
        m[1, :3] = u
        m[2, :3] = -f
        return m

    def view_matrix_relative(self, scene_origin_m) -> np.ndarray:
        """float64 4x4 view matrix taking *scene-frame* points to camera space.

        The translation is ``scene_origin - eye`` computed in float64, so it stays small when
        the camera is near the geometry however large the absolute coordinates are."""
        t = np.eye(4)
        t[:3, 3] = np.asarray(scene_origin_m, dtype=np.float64) - self.position_m
        return self.rotation_matrix() @ t


def perspective(fov_y_deg: float, aspect: float, near_m: float, far_m: float) -> np.ndarray:
    """float64 4x4 OpenGL projection (column vectors, clip z in [-w, w])."""
    f = 1.0 / math.tan(math.radians(fov_y_deg) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0] = f / max(aspect, 1e-9)
    m[1, 1] = f
    m[2, 2] = (far_m + near_m) / (near_m - far_m)
    m[2, 3] = 2.0 * far_m * near_m / (near_m - far_m)
    m[3, 2] = -1.0
    return m

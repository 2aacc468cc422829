"""Projection, culling and depth conversion on the CPU, in float64.

Two depth conventions (chosen by the renderer at start-up, see `GLExtras`):

* **reversed-Z** (preferred): clip z in [0, 1] via glClipControl, depth 1 at the near plane and
  0 at the far plane, float32 depth buffer — floating point's dense values near 0 meet the far
  distances, so the relative distance error stays ~1e-7 from 5 cm to kilometres.
* **standard**: OpenGL's default clip z in [-1, 1], depth 0 at near and 1 at far, 24-bit buffer.
  Error grows with distance squared (at near 0.05 m: ~0.1 mm at 10 m, ~12 mm at 100 m).

Matrices take *camera-relative* world offsets (point - eye, world axes) to clip space; the
translation never enters a float32 matrix (see `archwalk.camera`).
"""

from __future__ import annotations

import math

import numpy as np

from archwalk.camera import perspective


def projection_matrix(fov_y_deg: float, aspect: float, near_m: float, far_m: float,
                      reversed_z: bool) -> np.ndarray:
    """float64 4x4 projection (column vectors) for the chosen depth convention."""
    if not reversed_z:
        return perspective(fov_y_deg, aspect, near_m, far_m)
    f = 1.0 / math.tan(math.radians(fov_y_deg) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0] = f / max(aspect, 1e-9)
    m[1, 1] = f
    # z_clip / w_clip = near * (far - dist) / (dist * (far - near)): 1 at near, 0 at far.
    m[2, 2] = near_m / (far_m - near_m)
    m[2, 3] = near_m * far_m / (far_m - near_m)
    m[3, 2] = -1.0
    return m


def depth_to_distance(depth: np.ndarray, near_m: float, far_m: float, reversed_z: bool) -> np.ndarray:
    """Window depth in [0, 1] -> float64 distance along the view axis (metres); sky -> inf.

    The inverse of `projection_matrix` followed by the viewport's depth range [0, 1]."""
    d = np.asarray(depth, dtype=np.float64)
    n, f = float(near_m), float(far_m)
    with np.errstate(divide="ignore", invalid="ignore"):
        if reversed_z:
            dist = n * f / (n + d * (f - n))
            sky = d <= 0.0
        else:
            z_ndc = 2.0 * d - 1.0
            dist = 2.0 * n * f / ((f + n) - z_ndc * (f - n))
            sky = d >= 1.0
    return np.where(sky, np.inf, dist)


def box_corners(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(..., 8, 3) corners of axis-aligned boxes given (..., 3) min and max corners."""
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    pick = np.array([[i & 1, (i >> 1) & 1, (i >> 2) & 1] for i in range(8)], dtype=bool)
    return np.where(pick, hi[..., None, :], lo[..., None, :])


def boxes_outside_frustum(lo: np.ndarray, hi: np.ndarray, view_proj: np.ndarray) -> np.ndarray:
    """(K,) bool: True where box k (corners in the frame ``view_proj`` takes) is certainly
    outside the view frustum — all 8 corners beyond one of the six clip planes.

    ``view_proj`` must be a *standard* (clip z in [-w, w]) projection times the view; the test
    is conservative (a box crossing a frustum corner may be kept)."""
    if len(lo) == 0:
        return np.zeros(0, dtype=bool)
    corners = box_corners(lo, hi)                                   # (K, 8, 3)
    homo = np.concatenate([corners, np.ones(corners.shape[:-1] + (1,))], axis=-1)
    clip = homo @ view_proj.T                                       # (K, 8, 4)
    x, y, z, w = clip[..., 0], clip[..., 1], clip[..., 2], clip[..., 3]
    outside = (np.all(x > w, axis=1) | np.all(x < -w, axis=1) | np.all(y > w, axis=1)
               | np.all(y < -w, axis=1) | np.all(z > w, axis=1) | np.all(z < -w, axis=1))
    return outside

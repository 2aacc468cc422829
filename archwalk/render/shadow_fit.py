"""Where the sun's shadow map looks: an orthographic box fitted to the building, in float64.

Light space: the light "camera" looks along ``-sun_dir`` (so +Z of light space points at the
sun), with the world's +Y (or north, -Z, when the sun is near the zenith) as its up hint.
The box is fitted to the corners of every shadow-casting draw's bounds (scene frame), which is
tighter than the corners of the whole scene's box when the building is L-shaped or rotated
against the sun.  The fit depends on the scene and the sun only, never on the camera, so
walking cannot make the shadows shimmer; the window's centre is still snapped to whole texels so
that small changes of the bounds (an object added far away) move the map by whole texels.

On a site much wider than what the visitor sees close by, that one map's texels grow with the
site.  `fit_near_window` then adds a second, near map: the same light axes and depth range, a
square window ``2 * half_m`` wide around the visitor, its centre snapped to a grid of a quarter
of its side (and to whole texels), so it moves — and is drawn again — only when the visitor has
walked that far, and never shimmers in between.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from archwalk.render.projection import box_corners

# Depth margin (metres) in front of the first and behind the last caster: keeps casters exactly
# on the box's faces from being clipped by rounding.
DEPTH_MARGIN_M = 0.5
# Share of the side added around the fitted window (PCF taps at the border stay inside).
SIDE_MARGIN = 0.01


@dataclass(frozen=True)
class ShadowFit:
    """A fitted light box.  Matrices are float64, column vectors.

    rotation:   3x3 world axes -> light axes (rows: right, up, towards the sun).
    centre_m:   (3,) scene frame: light-space origin (centre of the casters' bounds).
    half_side_m: half the square window's side, metres.
    near_m, far_m: light-space depth range (distance along -sun_dir from the centre plane).
    size_px:    the map's side in texels.
    """

    rotation: np.ndarray
    centre_m: np.ndarray
    offset_xy_m: np.ndarray      # snapped window centre in light x/y, metres
    half_side_m: float
    near_m: float
    far_m: float
    size_px: int

    @property
    def texel_m(self) -> float:
        """World size of one shadow-map texel, metres."""
        return 2.0 * self.half_side_m / self.size_px

    @property
    def depth_range_m(self) -> float:
        return self.far_m - self.near_m

    def light_view(self) -> np.ndarray:
        """4x4: scene-frame point -> light space (metres)."""
        m = np.eye(4)
        m[:3, :3] = self.rotation
        m[:3, 3] = -self.rotation @ self.centre_m
        return m

    def ortho(self) -> np.ndarray:
        """4x4 orthographic projection of the window to clip space ([-1, 1]^3, GL default)."""
        m = np.eye(4)
        m[0, 0] = m[1, 1] = 1.0 / self.half_side_m
        m[0, 3] = -self.offset_xy_m[0] / self.half_side_m
        m[1, 3] = -self.offset_xy_m[1] / self.half_side_m
        # light space looks down -Z: distance = -z in [near, far] -> clip z in [-1, 1]
        m[2, 2] = -2.0 / (self.far_m - self.near_m)
        m[2, 3] = -(self.far_m + self.near_m) / (self.far_m - self.near_m)
        return m

    def scene_to_clip(self) -> np.ndarray:
        """4x4: scene-frame point -> the shadow map's clip space (what the depth pass uses)."""
        return self.ortho() @ self.light_view()

    def lookup_matrix(self, eye_scene_m) -> np.ndarray:
        """4x4: camera-relative world offset (surface - eye, metres) -> shadow texture
        coordinates (u, v, depth) in [0, 1].  ``eye_scene_m`` is the eye in the scene frame,
        computed in float64 (file-frame eye - scene origin), so the translation stays small."""
        to_scene = np.eye(4)
        to_scene[:3, 3] = np.asarray(eye_scene_m, np.float64)
        bias = np.array([[0.5, 0, 0, 0.5], [0, 0.5, 0, 0.5], [0, 0, 0.5, 0.5], [0, 0, 0, 1.0]])
        return bias @ self.scene_to_clip() @ to_scene


def light_rotation(sun_dir) -> np.ndarray:
    """3x3 rows (right, up, towards the sun) for a unit ``sun_dir`` (towards the sun, world)."""
    z = np.asarray(sun_dir, np.float64)
    z = z / np.linalg.norm(z)
    hint = np.array([0.0, 1.0, 0.0]) if abs(z[1]) < 0.99 else np.array([0.0, 0.0, -1.0])
    x = np.cross(hint, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.stack([x, y, z])


def fit_shadow_box(lo: np.ndarray, hi: np.ndarray, sun_dir, size_px: int) -> ShadowFit | None:
    """Fit the light box around boxes ``lo``/``hi`` ((K, 3) scene frame, metres) for a map of
    ``size_px`` texels a side; None when there is nothing finite to cast shadows."""
    lo = np.asarray(lo, np.float64).reshape(-1, 3)
    hi = np.asarray(hi, np.float64).reshape(-1, 3)
    keep = np.all(np.isfinite(lo), axis=1) & np.all(np.isfinite(hi), axis=1)
    lo, hi = lo[keep], hi[keep]
    if len(lo) == 0:
        return None
    rot = light_rotation(sun_dir)
    centre = 0.5 * (lo.min(axis=0) + hi.max(axis=0))
    corners = box_corners(lo, hi).reshape(-1, 3) - centre
    q = corners @ rot.T
    qmin, qmax = q.min(axis=0), q.max(axis=0)
    half = 0.5 * float(max(qmax[0] - qmin[0], qmax[1] - qmin[1], 1e-3)) * (1.0 + SIDE_MARGIN)
    half += 2.0 * half / size_px            # one texel of room on every side for the PCF taps
    texel = 2.0 * half / size_px
    offset = 0.5 * (qmin[:2] + qmax[:2])
    offset = np.round(offset / texel) * texel
    near = -float(qmax[2]) - DEPTH_MARGIN_M
    far = -float(qmin[2]) + DEPTH_MARGIN_M
    return ShadowFit(rotation=rot, centre_m=centre, offset_xy_m=offset, half_side_m=half,
                     near_m=near, far_m=far, size_px=int(size_px))


NEAR_STEPS = 4      # the near window moves in steps of its side / this


def fit_near_window(whole: ShadowFit, eye_scene_m, half_m: float) -> ShadowFit:
    """The near map's box: ``whole``'s light axes, centre and depth range, a window of half
    side ``half_m`` (metres) around the eye (``eye_scene_m``, scene frame) snapped as the module
    says.  Points outside it take the whole map (the lighting shader's lookup order)."""
    half = float(half_m) * (1.0 + SIDE_MARGIN)
    half += 2.0 * half / whole.size_px
    texel = 2.0 * half / whole.size_px
    step = max(1.0, round(2.0 * half_m / NEAR_STEPS / texel)) * texel
    eye_xy = (whole.rotation @ (np.asarray(eye_scene_m, np.float64) - whole.centre_m))[:2]
    offset = np.round(eye_xy / step) * step
    return ShadowFit(rotation=whole.rotation, centre_m=whole.centre_m, offset_xy_m=offset,
                     half_side_m=half, near_m=whole.near_m, far_m=whole.far_m,
                     size_px=whole.size_px)


def overlaps_window(fit: ShadowFit, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(K,) bool: which boxes ``lo``/``hi`` ((K, 3) scene frame) reach ``fit``'s window as
    seen from the sun (their light-space x/y extent meets it): the near map's casters."""
    corners = box_corners(np.asarray(lo, np.float64), np.asarray(hi, np.float64))
    q = (corners - fit.centre_m) @ fit.rotation.T            # (K, 8, 3) light space
    qmin, qmax = q[..., :2].min(axis=1), q[..., :2].max(axis=1)
    wmin, wmax = fit.offset_xy_m - fit.half_side_m, fit.offset_xy_m + fit.half_side_m
    return np.all((qmax >= wmin) & (qmin <= wmax), axis=1)

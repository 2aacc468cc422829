"""Camera motion blur by depth reprojection (GPU Gems 3 ch. 27).  GLSL: motion_blur.frag.glsl.

The previous frame's camera and size are a frame input (``frame.history``, a
`archwalk.render.frame.CameraHistory` the renderer keeps; `MotionBlurPass.previous_camera` sets
it for an offscreen still).  The pass has nothing to do — skipped, and the image is exactly
the un-blurred one — when there is no previous camera, the size changed, or the camera did not
move (same position, angles and field of view).  Options: ``motion_blur``,
``motion_blur_samples``, ``motion_blur_shutter``, ``motion_blur_max_px`` (clamped into range:
a bad settings file must not crash).  When FXAA is on as well this pass folds it and does FXAA
on the pixels that move less than half a pixel.

Precision: the reprojection matrix takes offsets from the *current* eye (what the depth
reconstruction gives, world axes) to the previous frame's clip space:
``P_prev @ R_prev @ T(eye_now - eye_prev)``, with ``eye_now - eye_prev`` taken in float64 on
the CPU, so the large absolute coordinates of a georeferenced model cancel before float32.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from archwalk.camera import perspective
from archwalk.render.frame import mat_bytes
from archwalk.render.options import RenderOptions
from archwalk.render.passes.base import FullscreenProgram, RenderPass


def _clamped(value, lo: float, hi: float, default: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        return default
    return default if not math.isfinite(v) else min(hi, max(lo, v))


def camera_pose(camera) -> tuple:
    """What decides the image of a static scene: position (m), yaw, pitch, fov (degrees)."""
    return (tuple(float(c) for c in camera.position_m), float(camera.yaw_deg),
            float(camera.pitch_deg), float(camera.fov_y_deg))


def reprojection_matrix(camera, previous, aspect: float) -> np.ndarray:
    """float64 4x4: offset from ``camera``'s eye (world axes, metres) -> ``previous``'s clip
    space (standard GL projection; only x/w and y/w are used).  ``aspect`` = width / height."""
    t = np.eye(4)
    t[:3, 3] = np.asarray(camera.position_m, np.float64) - np.asarray(previous.position_m, np.float64)
    near = max(float(previous.near_m), 1e-4)
    proj = perspective(previous.fov_y_deg, aspect, near, near * 1e4)
    return proj @ previous.rotation_matrix() @ t


def reprojection_from_ndc(frame, previous) -> np.ndarray:
    """float64 4x4: (ndc.x, ndc.y, 1, 1 / view depth) of a pixel of ``frame`` -> ``previous``'s
    clip space, up to a positive scale (the view depth).  The offset from the eye is the view ray
    (ndc.x / P00, ndc.y / P11, -1) times the depth z, so ``M @ (ray * z, 1)`` is z times
    ``M @ (ray, 1 / z)``: one matrix-vector product per pixel, and the sky (1 / z = 0) reprojects
    as a direction without a case of its own."""
    w, h = frame.size
    m = reprojection_matrix(frame.camera, previous, w / h)
    ray = np.diag([1.0 / frame.proj[0, 0], 1.0 / frame.proj[1, 1], -1.0])
    lift = np.eye(4)
    lift[:3, :3] = frame.camera.rotation_matrix()[:3, :3].T @ ray   # view ray -> world axes
    return m @ lift


def inverse_depth_coefficients(frame) -> tuple[float, float]:
    """(a, b) with 1 / view depth (1/m) = a + b * d for a depth-buffer value d."""
    inv_n, inv_f = 1.0 / frame.near_m, 1.0 / frame.far_m
    if frame.reversed_z:
        return inv_f, inv_n - inv_f        # d = 1 at near, 0 at far
    return inv_n, inv_f - inv_n            # GL default: d = 0 at near, 1 at far


def velocity_px(camera, previous, size, offsets: np.ndarray, uv: np.ndarray,
                shutter: float = 1.0) -> np.ndarray:
    """numpy model of the shader's velocity (pixels, x right, y up) for points at ``offsets``
    ((N, 3) from the current eye, world axes, or (N, 4) with w = 0 for directions) seen at
    ``uv`` ((N, 2) in [0, 1], origin bottom-left).  Used by tests and benchmarks."""
    w, h = size
    m = reprojection_matrix(camera, previous, w / h)
    offsets = np.asarray(offsets, np.float64)
    if offsets.shape[-1] == 3:
        offsets = np.concatenate([offsets, np.ones(offsets.shape[:-1] + (1,))], axis=-1)
    clip = offsets @ m.T
    prev_uv = clip[:, :2] / clip[:, 3:4] * 0.5 + 0.5
    return (np.asarray(uv, np.float64) - prev_uv) * np.array([w, h], np.float64) * shutter


_GRID = np.linspace(-1.0, 1.0, 17)          # ndc sample points per axis


def still_pixels_possible(frame, previous, shutter: float, max_blur_px: float) -> bool:
    """Whether any pixel of ``frame`` may move less than half a pixel since ``previous``
    (it then keeps its un-blurred, FXAA'd value).

    When only the view direction or field of view changed (the eye did not move) a pixel's
    velocity does not depend on its depth, so the shortest path is found on a 17 x 17 grid of
    the screen, less a margin of a quarter pixel plus 5 % of its length.  A moving eye gives
    velocities ~1 / depth that the CPU cannot bound: then True."""
    if not np.array_equal(np.asarray(frame.camera.position_m, np.float64),
                          np.asarray(previous.position_m, np.float64)):
        return True
    w, h = frame.size
    gx, gy = np.meshgrid(_GRID, _GRID)
    ndc = np.stack([gx.ravel(), gy.ravel(), np.ones(gx.size), np.zeros(gx.size)], axis=1)
    clip = ndc @ reprojection_from_ndc(frame, previous).T
    if np.any(clip[:, 3] <= 1e-7):
        return True
    vel = (ndc[:, :2] - clip[:, :2] / clip[:, 3:4]) * 0.5 * np.array([w, h], np.float64) * shutter
    length = np.minimum(np.linalg.norm(vel, axis=1), max_blur_px)
    return bool((length - (0.25 + 0.05 * length)).min() < 0.5)


@dataclass(frozen=True)
class BlurSettings:
    """This frame's motion-blur parameters from `RenderOptions`, clamped into range."""

    samples: int
    shutter: float
    max_blur_px: float

    @classmethod
    def of(cls, options) -> "BlurSettings":
        d = RenderOptions
        return cls(samples=int(_clamped(options.motion_blur_samples, 2, 64, d.motion_blur_samples)),
                   shutter=_clamped(options.motion_blur_shutter, 0.0, 1.0, d.motion_blur_shutter),
                   max_blur_px=_clamped(options.motion_blur_max_px, 0.0, 256.0,
                                        d.motion_blur_max_px))


def camera_moved(frame, settings: BlurSettings) -> bool:
    """Whether ``frame`` has a previous frame of the same size seen from another pose (and the
    settings blur at all)."""
    prev, prev_size = frame.history.previous_camera, frame.history.previous_size
    if prev is None or settings.shutter <= 0.0 or settings.max_blur_px <= 0.0:
        return False
    if prev_size is not None and tuple(prev_size) != tuple(frame.size):
        return False        # a resize is not a camera motion
    return camera_pose(prev) != camera_pose(frame.camera)


# 1 where a pixel keeps its un-blurred value and FXAA changes it (the FXAA draw's depth test)
STILL_EDGES = "motion_blur_still_edges"
_NOT_GIVEN = object()


class MotionBlurPass(RenderPass):
    """LDR image + ``depth`` -> the blurred LDR image; with FXAA folded in, the pixels that move
    less than half a pixel get FXAA in the same pass instead."""

    name = "motion_blur"

    def __init__(self, ctx, velocity_out: bool = False):
        """``velocity_out``: write the velocity (pixels, RGBA32F: x, y, length) instead of the
        blurred image — a debug/test variant."""
        super().__init__(ctx)
        self.velocity_out = velocity_out
        self.samples = BlurSettings.of(RenderOptions()).samples   # this frame's (after setup)
        self.fxaa_compiled_in = False     # the last frame drew with FXAA for still pixels
        self._format = "rgba32f" if velocity_out else "rgba8"
        self._given_previous = _NOT_GIVEN
        # one per (sample count, with_fxaa): the count is a compile-time constant
        self._programs: dict[tuple, FullscreenProgram] = {}
        self._fxaa = None      # FXAA for the still pixels, made on the first frame that needs it

    @property
    def previous_camera(self):
        """The camera the next frame blurs from.  Setting it (an offscreen still, a new model:
        None) replaces the renderer's history for that frame."""
        return None if self._given_previous is _NOT_GIVEN else self._given_previous

    @previous_camera.setter
    def previous_camera(self, camera) -> None:
        self._given_previous = camera

    def setup(self, frame, builder) -> None:
        if self._given_previous is not _NOT_GIVEN:
            frame.history.previous_camera = self._given_previous
            self._given_previous = _NOT_GIVEN
        settings = BlurSettings.of(frame.options)
        self.samples = settings.samples
        builder.read_chain()
        builder.read("depth")
        builder.write_chain(self._format)
        builder.write(STILL_EDGES, "depth")
        if not frame.options.motion_blur:
            builder.skip("disabled")
        elif not camera_moved(frame, settings):
            builder.skip("nothing to do this frame")
        elif not self.velocity_out:
            builder.fold("fxaa")

    def execute(self, frame, graph) -> None:
        settings = BlurSettings.of(frame.options)
        previous = frame.history.previous_camera
        declared = graph.declaration(self)
        source = graph.texture(declared.chain_source)
        fbo = graph.framebuffer([declared.chain_target])
        w, h = frame.size
        values = frame.common_uniforms()
        values.update({
            "u_reproject": mat_bytes(reprojection_from_ndc(frame, previous)),
            "u_inv_depth": inverse_depth_coefficients(frame),
            "u_size": (float(w), float(h)),
            "u_shutter": settings.shutter,
            "u_max_blur_px": settings.max_blur_px,
            "u_texel": (1.0 / w, 1.0 / h),
        })
        # FXAA's code costs its texture fetches on llvmpipe even where no pixel takes it
        with_fxaa = ("fxaa" in graph.folded_into(self) and still_pixels_possible(
            frame, previous, settings.shutter, settings.max_blur_px))
        self.fxaa_compiled_in = with_fxaa
        if with_fxaa:     # FXAA's edge walk reads between texels; the blur taps are texelFetch
            source.filter = (self.ctx.LINEAR, self.ctx.LINEAR)
        textures = {"u_source": source, "u_depth": graph.texture("depth")}
        try:
            program = self._program(settings.samples, with_fxaa)
            if not with_fxaa:
                program.draw(fbo, textures, values)
                return
            # the blur writes every pixel and marks the still ones FXAA changes (no clear
            # needed); FXAA overwrites those: the triangle's depth (0, or 0.5 without clip
            # control) is below the mark's 1 only
            fbo = graph.framebuffer([declared.chain_target], STILL_EDGES)
            program.draw(fbo, textures, values, depth_func="1", depth_write=True)
            if self._fxaa is None:
                self._fxaa = FullscreenProgram(self.ctx, "fxaa.frag.glsl")
            self._fxaa.draw(fbo, textures, values, depth_func="<")
        finally:
            source.filter = (self.ctx.NEAREST, self.ctx.NEAREST)

    def _program(self, samples: int, with_fxaa: bool) -> FullscreenProgram:
        """The program for ``samples`` taps (and FXAA on still pixels), made on first use."""
        key = (int(samples), bool(with_fxaa))
        if key not in self._programs:
            defines = {"SAMPLES": int(samples)}
            if self.velocity_out:
                defines["VELOCITY_OUT"] = 1
            if with_fxaa:
                defines["WITH_FXAA"] = 1
            self._programs[key] = FullscreenProgram(self.ctx, "motion_blur.frag.glsl", defines)
        return self._programs[key]

    def release(self) -> None:
        if self._fxaa is not None:
            self._fxaa.release()
            self._fxaa = None
        for program in self._programs.values():
            program.release()
        self._programs = {}

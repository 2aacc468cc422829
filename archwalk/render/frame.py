"""What one frame's passes share: the camera's matrices (float64 on the CPU, float32 only once
camera-relative), the visible draws after culling, the sun, and counters for `FrameStats`."""

from __future__ import annotations

import copy
import math
from dataclasses import asdict, dataclass, field

import numpy as np

from archwalk.render.projection import projection_matrix
from archwalk.render.sky import sky_uniforms


def sun_direction(azimuth_deg: float, elevation_deg: float) -> np.ndarray:
    """Unit vector towards the sun in the file frame: azimuth clockwise from north (-Z) towards
    east (+X), elevation above the horizon."""
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    return np.array([math.sin(az) * math.cos(el), math.sin(el), -math.cos(az) * math.cos(el)])


def mat_bytes(m: np.ndarray) -> bytes:
    """A row-major numpy matrix as the column-major float32 bytes GLSL expects."""
    return np.ascontiguousarray(np.asarray(m, dtype=np.float64).T, dtype=np.float32).tobytes()


def set_uniforms(program, values: dict) -> None:
    """Set the uniforms ``program`` actually has (the GLSL compiler drops unused ones)."""
    for name, value in values.items():
        if name not in program:
            continue
        if isinstance(value, bytes):
            program[name].write(value)
        else:
            program[name].value = value


def scene_ready_for_draws(frame, programs) -> bool:
    """Whether ``frame`` has a GPU scene with vertices to draw; if so, the frame's common
    uniforms (`Frame.common_uniforms`) are written to each of ``programs`` ({key: program})."""
    scene = frame.gpu_scene
    if scene is None or scene.vbo is None:
        return False
    common = frame.common_uniforms()
    for program in programs.values():
        set_uniforms(program, common)
    return True


class CameraHistory:
    """The previous frame's camera (a deep copy) and size (pixels): motion blur's input.  The
    renderer owns one and calls `remember` after each frame; `rewind` undoes that before the
    same frame is rendered again (an AOV read back later), so it gets the same blur."""

    def __init__(self):
        self.previous_camera = None
        self.previous_size: tuple[int, int] | None = None
        # frames remembered so far: a frame rendered again after `rewind` has the same number,
        # so a pass with state of its own (auto exposure) repeats it rather than advancing
        self.frame_number = 0
        self._before = None

    def remember(self, camera, size) -> None:
        self._before = (self.previous_camera, self.previous_size, self.frame_number)
        self.previous_camera = copy.deepcopy(camera)
        self.previous_size = (int(size[0]), int(size[1]))
        self.frame_number += 1

    def rewind(self) -> None:
        if self._before is not None:
            self.previous_camera, self.previous_size, self.frame_number = self._before
            self._before = None


@dataclass
class Frame:
    """Inputs of one frame, built by the renderer, read by the passes."""

    size: tuple[int, int]
    camera: object
    gpu_scene: object | None
    options: object
    reversed_z: bool
    near_m: float
    far_m: float
    sun_dir: np.ndarray
    view_rel: np.ndarray = None       # float64: scene-frame point -> view space
    proj: np.ndarray = None           # float64: for the chosen depth convention
    sky: dict = field(default_factory=dict)   # inc_sky.glsl's uniforms for sun_dir (render/sky.py)
    opaque_draws: list = field(default_factory=list)   # OPAQUE then MASK, front to back
    blend_draws: list = field(default_factory=list)    # BLEND, back to front
    # instance groups with instances in view (render.instancing; their visible buffers set)
    instanced_draws: list = field(default_factory=list)
    draw_calls: int = 0
    triangles: int = 0
    textured_draw_calls: int = 0      # draws whose program samples a texture
    shadow_draw_calls: int = 0
    shadow_triangles: int = 0
    objects_occluded: int = 0         # in the frustum but hidden behind others (render.occlusion)
    clusters_occluded: int = 0        # LOD clusters in the frustum found hidden (render.occlusion)
    history: CameraHistory = field(default_factory=CameraHistory)   # the frame before
    irradiance: object = None         # baked bounce light on the GPU (render.irradiance) or None
    # seconds since the previous frame of a live view (`Renderer.advance_time`); None: a still
    elapsed_s: float | None = None

    @classmethod
    def build(cls, size, camera, gpu_scene, options, reversed_z, near_m, far_m,
              history: CameraHistory | None = None):
        w, h = size
        frame = cls(size=(w, h), camera=camera, gpu_scene=gpu_scene, options=options,
                    reversed_z=reversed_z, near_m=near_m, far_m=far_m,
                    history=history if history is not None else CameraHistory(),
                    sun_dir=sun_direction(options.sun_azimuth_deg, options.sun_elevation_deg))
        origin = gpu_scene.origin_m if gpu_scene is not None else np.zeros(3)
        frame.view_rel = camera.view_matrix_relative(origin)
        frame.proj = projection_matrix(camera.fov_y_deg, w / h, near_m, far_m, reversed_z)
        frame.sky = sky_uniforms(frame.sun_dir)    # once per frame, not per pass
        return frame

    @property
    def clear_depth(self) -> float:
        return 0.0 if self.reversed_z else 1.0

    @property
    def depth_func(self) -> str:
        return ">=" if self.reversed_z else "<="

    def common_uniforms(self) -> dict:
        """Uniforms any pass program may declare (see inc_depth.glsl, inc_sky.glsl and
        mesh.vert.glsl)."""
        rot = self.camera.rotation_matrix()
        origin = self.gpu_scene.origin_m if self.gpu_scene is not None else np.zeros(3)
        eye_offset = np.asarray(origin, np.float64) - self.camera.position_m   # float64, small
        return {
            "u_proj_params": (1.0 / self.proj[0, 0], 1.0 / self.proj[1, 1], self.near_m, self.far_m),
            "u_reversed_z": 1 if self.reversed_z else 0,
            "u_view_to_world": mat_bytes(rot[:3, :3].T),
            "u_sun_dir": tuple(float(c) for c in self.sun_dir),
            "u_eye_offset": tuple(float(c) for c in eye_offset),
            "u_view_proj_rot": mat_bytes(self.proj @ rot),
            **self.sky,
        }


@dataclass
class FrameStats:
    """What `Renderer.render` did.

    passes_run / passes_skipped (name -> why); draw_calls and triangles submitted; objects
    visible / culled by the frustum test
    (objects_occluded: of the visible ones, those the occlusion test found hidden); cpu_ms: wall time of the call (without ``profile`` the
    GPU may still be working on the frame when it returns); pass_ms: per-pass milliseconds, only
    with ``profile=True``, measured as ``timing_method`` says: GL timer queries when the
    `gpu_timer_queries` probe (`archwalk.render.gpu_timing`) found them plausible, else
    ctx.finish() bracketing (ctx.query(time=True) reads ~0 on llvmpipe); timer_query_probe: the
    probe's numbers; reversed_z, near_m, far_m: the depth setup."""

    size: tuple[int, int]
    output: str
    passes_run: list[str]
    passes_skipped: dict[str, str]
    draw_calls: int
    triangles: int
    objects_visible: int
    objects_culled: int
    cpu_ms: float
    pass_ms: dict[str, float]
    timing_method: str
    reversed_z: bool
    near_m: float
    far_m: float
    shadow_draw_calls: int = 0        # draws into the sun's shadow map (0 when it was cached)
    textured_draw_calls: int = 0      # draws with a texture-sampling program (0: none sampled)
    shadow_triangles: int = 0
    objects_occluded: int = 0         # in the view but hidden behind others: not drawn
    clusters_occluded: int = 0        # LOD clusters in the view hidden behind others: not drawn
    timer_query_probe: str = ""     # what the gpu_timer_queries capability probe measured

    def to_dict(self) -> dict:
        d = asdict(self)
        d["size"] = list(self.size)
        return d

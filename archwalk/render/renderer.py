"""The renderer: a scene on the GPU, a frame graph of passes, AOV read-back and picking.

    renderer = Renderer(ctx, RenderOptions())
    renderer.set_scene(scene)
    stats = renderer.render(camera, (640, 360))      # into internal targets
    renderer.present(window_fbo, (0, 0, w, h))        # copy the last frame (cheap re-present)
    rgb = renderer.read_aov("beauty")

Depth convention: reversed-Z with float32 depth when glClipControl is available (and
``options.reversed_z``), else the standard projection (see `archwalk.render.projection`).
glClipControl state is set for the duration of `render` and restored afterwards, so whoever
else draws in the same context (the window's panel) sees GL's default.
The near plane is ``camera.near_m``; the far plane comes from the scene bounds
(`archwalk.views.far_plane_for_bounds`) on every frame, so geometry is never clipped by a stale
``camera.far_m`` (which is used only when there is no scene).
"""

from __future__ import annotations

import time

import numpy as np

from archwalk.render.frame import CameraHistory, Frame, FrameStats
from archwalk.render.framegraph import FrameGraph
from archwalk.render.gl_extras import GLExtras
from archwalk.render.gpu_timing import METHOD_NONE, PassTimer, probe_timer_queries
from archwalk.render.gpu_scene import GpuScene
from archwalk.render.irradiance import GpuIrradiance
from archwalk.render.instancing import visible_groups
from archwalk.render.lod import GpuLod, LodJob, fits_scene, status_text
from archwalk.render.options import RenderOptions
from archwalk.render.passes import FullscreenProgram, GBufferPass, GlassPass, LightingPass, TonemapPass
from archwalk.render.passes import AOBlurPass, AOUpsamplePass, GIIrradiancePass, SSAOPass
from archwalk.render.passes import FxaaPass, MotionBlurPass, ShadowMapPass
from archwalk.render.passes.auto_exposure import AutoExposurePass
from archwalk.render.passes.ssao import read_ao_texture
from archwalk.render.projection import boxes_outside_frustum, depth_to_distance
from archwalk.render.projection import projection_matrix
from archwalk.scene import AlphaMode
from archwalk.views import far_plane_for_bounds

AOVS = ("beauty", "albedo", "normal", "depth", "id", "ao", "ao_raw")
AO_AOVS = ("ao", "ao_raw")     # all 1 when SSAO is off (no pass runs for them)
# The passes in execution order; each frame the graph runs those the requested output needs.
# A new pass is one class + its GLSL, listed here at its place (a pass reads only what an
# earlier one wrote); an LDR post-process joins the chain, whose last running pass writes
# "beauty" (docs/architecture.md, "How to add a render pass").
PIPELINE = (ShadowMapPass, GBufferPass, GlassPass, SSAOPass, AOBlurPass, AOUpsamplePass,
            GIIrradiancePass, LightingPass, AutoExposurePass, TonemapPass, FxaaPass,
            MotionBlurPass)
MAX_SIZE = 8192


def albedo_to_srgb8(stored: np.ndarray) -> np.ndarray:
    """The G-buffer's albedo bytes (sqrt of the linear value) as 8-bit sRGB."""
    lin = (stored.astype(np.float64) / 255.0) ** 2
    enc = np.where(lin <= 0.0031308, lin * 12.92, 1.055 * np.power(lin, 1.0 / 2.4) - 0.055)
    return np.round(np.clip(enc, 0.0, 1.0) * 255.0).astype(np.uint8)


# After the buffers' fill, how long the first frame still waits for cached levels: a fill that
# took their order has ended their job; one that did not leaves them gathering (not waited for).
_AFTER_FILL_WAIT_S = 0.05


class Renderer:
    """Owns every GL object it creates; `release` frees them all."""

    def __init__(self, ctx, options: RenderOptions | None = None, pipeline=PIPELINE, *,
                 scene=None, live: bool = False):
        """``pipeline``: the pass classes in execution order, each made as ``cls(ctx)``;
        ``scene`` / ``live``: `set_scene` first, so that a live view's buffers are filled in
        the background while the passes compile their shaders."""
        self.ctx = ctx
        self.options = options or RenderOptions()
        self.gpu_scene: GpuScene | None = None
        self._last: tuple | None = None      # (camera copy, size, reversed_z, near, far, sinks)
        self.lod_job: LodJob | None = None    # levels of detail in the making (render.lod)
        self._live_scene = False     # the scene was uploaded for a live view (set_scene)
        self.graph = None            # (made below, once the upload is under way)
        if scene is not None:
            self.set_scene(scene, live=live)
        self._extras = GLExtras.load(ctx)
        self.reversed_z_available = self._extras is not None
        self.graph = FrameGraph(ctx, float_depth=self._float_depth if self._extras else None)
        for cls in pipeline:
            self.graph.add_pass(cls(ctx))
        self._tell_shadow_pass()
        self._present = FullscreenProgram(ctx, "present.frag.glsl")
        self.camera_history = CameraHistory()     # motion blur's input: the frame before
        self.irradiance: GpuIrradiance | None = None    # baked bounce light (set_irradiance)
        self._graph_reversed_z = self._uses_reversed_z()
        self._timer: PassTimer | None = None    # made (and probed) by the first profiled frame
        self.timer_probe = "not probed (no profiled frame yet)"
        self.frame_s: float | None = None     # live view: seconds per frame (advance_time)
        # the passes the last frame ran, and those it kept the cached output of (a shadow
        # pass keeping its first, coarse map still asks for the frame that replaces it)
        self._last_passes: list = []

    def _float_depth(self, texture) -> None:
        if self._uses_reversed_z():
            self._extras.make_depth_float32(texture)

    def _uses_reversed_z(self) -> bool:
        return bool(self.options.reversed_z and self._extras is not None)

    def pass_named(self, name: str):
        return next(p for p in self.graph.passes if p.name == name)

    @property
    def shadow_pass(self):
        """The sun's shadow-map pass (owner of the imported ``shadow_map`` resource)."""
        return self.pass_named("shadow_map")

    # -- scene ---------------------------------------------------------------------------
    def set_scene(self, scene, live: bool = False) -> None:
        """Upload ``scene`` (releasing the previous one); None clears it.  ``live``: a view
        that will be drawn frame after frame (the viewer), whose levels of detail start being
        made (or read from the cache) on a thread before the upload, and whose buffers are
        filled on another (`GpuScene` ``background``) until the first draw needs them."""
        if self.gpu_scene is not None:
            self.gpu_scene.release()
            self.gpu_scene = None
        self._last = None
        self.lod_job = None
        self._live_scene = bool(live and scene is not None)
        self._tell_shadow_pass()
        if scene is not None:
            if live and self.options.lod_pixel_error > 0.0:
                # the buffers' background fill answers whether it writes the levels' order
                self.lod_job = LodJob(scene, fill_answers=True)
            self.gpu_scene = GpuScene(self.ctx, scene, anisotropy=self.options.anisotropy,
                                      background=live, cluster_order=self.lod_job)

    def _tell_shadow_pass(self) -> None:
        """A live view's first frame of a scene draws a coarse whole shadow map and the
        full one on the next frame (`ShadowMapPass.coarse_first_map`), or once levels of
        detail being made are attached (``levels_pending``); a still never does."""
        for p in self.graph.passes if self.graph is not None else ():
            if p.name == "shadow_map":
                p.coarse_first_map = self._live_scene
                p.levels_pending = self._levels_pending

    def _levels_pending(self) -> bool:
        """Whether levels of detail are being made for a live view's scene and none are
        attached yet (the shadow pass's ``levels_pending``)."""
        job, scene = self.lod_job, self.gpu_scene
        return bool(self._live_scene and job is not None and not job.done
                    and scene is not None and scene.lod is None)

    def _update_lod(self, start: bool) -> None:
        """Attach the levels of detail once made; with ``start``, start making them (a
        background thread, `render.lod.LodJob`) if not yet started.  A live view starts them
        on its first frame; a still (never `advance_time`d) only through `wait_for_lod`, as
        making them costs more than one frame."""
        scene = self.gpu_scene
        if scene is None or scene.vbo is None or self.options.lod_pixel_error <= 0.0:
            return
        if self.lod_job is None:
            if not start:
                return
            self.lod_job = LodJob(scene.scene)
        elif self._attach_lod():
            self._last = None

    def _attach_lod(self) -> bool:
        """Attach the finished job's levels to the GPU scene (once), in place of interim
        levels (whose buffers are released), or else the job's interim levels once they
        are made; whether it attached some."""
        scene, job = self.gpu_scene, self.lod_job
        interim = scene.lod is not None and scene.lod.interim
        if scene.lod is not None and not interim:
            return False
        if not (job.done and job.result is not None):
            return not interim and self._attach_interim_lod()
        result, job.result = job.result, None    # attached once
        reordered, job.reordered = job.reordered, None
        if not len(result.lo) or not fits_scene(scene, result):
            return False             # none (a scene of small primitives), or another scene's
        if interim:
            # their buffer goes before the full levels' is made (both at once were a first
            # open's peak); the index buffer keeps their clusters' order, the full ones' too
            scene.lod.release()
            scene.lod = None
        scene.lod = GpuLod(scene, result, reordered, in_order=interim)
        return True

    def _attach_interim_lod(self) -> bool:
        """Attach the job's interim levels when it has just made them; whether it did."""
        taken = self.lod_job.take_interim()
        if taken is None:
            return False
        try:
            self.gpu_scene.lod = GpuLod(self.gpu_scene, *taken, interim=True)
        except ValueError:
            return False
        return True

    def attach_lod(self) -> bool:
        """Between frames (a live view, every loop step): attach levels of detail that became
        ready since the last render, so that their job's arrays (the triangles in cluster
        order, 12 bytes a triangle of the LOD primitives, and the level rows) are freed now and
        not at the next render, which a still view may not do for a long while (a 10 M model's
        collision structure is built meanwhile).  The image shown stays as it is; the next
        render draws the levels.  True when they were attached by this call."""
        scene = self.gpu_scene
        if (scene is None or scene.vbo is None or self.lod_job is None
                or self.options.lod_pixel_error <= 0.0):
            return False
        return self._attach_lod()

    def wait_for_cached_lod(self, timeout_s: float) -> bool:
        """A live view's first frame: when its levels of detail are being read from the cache
        (not built), wait for them (at most ``timeout_s`` seconds) and attach them, since a
        full-detail frame of a big model costs more than that read.  Whether they are
        attached."""
        if self.lod_job is None or self.gpu_scene is None:
            return False
        job = self.lod_job
        done = job.wait_if_cached(timeout_s)
        if not done and job.cache_hit and self.gpu_scene.uploading:
            # the frame waits for the buffers' fill anyway, and a fill that takes the levels'
            # order ends their job with its answer (`LodJob.levels_for_fill`)
            self.gpu_scene.finish_upload()
            done = job.wait_if_cached(_AFTER_FILL_WAIT_S)
        if done:
            self._update_lod(start=False)
        return self.gpu_scene.lod is not None

    def lod_status(self) -> str:
        """One line on the levels of detail (`render.lod.status_text`)."""
        gpu_lod = self.gpu_scene.lod if self.gpu_scene is not None else None
        return status_text(self.lod_job, gpu_lod, self.options.lod_pixel_error)

    def wait_for_lod(self, timeout_s: float | None = None) -> bool:
        """Make (or read from the cache) and attach the levels of detail now; whether they
        are attached (False with ``lod_pixel_error`` 0, or without meshoptimizer)."""
        self._update_lod(start=True)
        if self.lod_job is None or not self.lod_job.wait(timeout_s):
            return False
        self._update_lod(start=False)
        return self.gpu_scene is not None and self.gpu_scene.lod is not None

    def set_irradiance(self, grid) -> None:
        """Use the baked bounce light ``grid`` (an `archwalk.gi.probes.ProbeGrid` in the current
        scene's frame, baked for the sun the options give) in place of the hemisphere ambient;
        None goes back to the ambient.  The previous grid's textures are released."""
        if self.irradiance is not None:
            self.irradiance.release()
            self.irradiance = None
        self._last = None
        if grid is not None:
            self.irradiance = GpuIrradiance(self.ctx, grid)

    # -- frame ---------------------------------------------------------------------------
    def _cull(self, frame: Frame) -> tuple[int, int]:
        """Fill frame.opaque_draws / blend_draws; (objects visible, objects culled)."""
        scene = self.gpu_scene
        if scene is None or not scene.draws:
            return 0, 0
        has = scene.object_has_geometry
        visible = has.copy()
        if self.options.frustum_culling:
            # culling uses a standard-depth projection whatever the buffer uses
            std = projection_matrix(frame.camera.fov_y_deg, frame.size[0] / frame.size[1],
                                    frame.near_m, frame.far_m, reversed_z=False)
            idx = np.flatnonzero(has)
            outside = boxes_outside_frustum(scene.object_lo[idx], scene.object_hi[idx],
                                            std @ frame.view_rel)
            visible[idx[outside]] = False
        groups = visible_groups(scene, std @ frame.view_rel if self.options.frustum_culling
                                else None)
        glass = [g for g in groups
                 if scene.materials[g.source.material_index].alpha_mode == AlphaMode.BLEND]
        glass_groups = {id(g) for g in glass}
        frame.instanced_draws = [g for g in groups if id(g) not in glass_groups]
        # instanced glass goes with the other glass, one item per instance in the frustum, so
        # that the sort below orders its copies too (the glass pass draws runs of one group's
        # items as one instanced draw)
        glass_shown = {id(d) for g in glass for d, shown in zip(g.items, g.in_frustum) if shown}
        opaque, blend = [], []
        for d in scene.draws:
            if not visible[d.object_index]:
                continue
            if d.instanced is None:
                m = scene.materials[d.material_index]
                (blend if m.alpha_mode == AlphaMode.BLEND else opaque).append(d)
            elif id(d) in glass_shown:
                blend.append(d)
        # Front to back (nearest point of each primitive's box to the eye), opaque before alpha
        # MASK: early depth then rejects hidden fragments before shading — llvmpipe shades every
        # fragment that passes, and program / state changes cost little next to overdraw.
        eye_scene = np.asarray(frame.camera.position_m, np.float64) - scene.origin_m
        masked = {i for i, m in enumerate(scene.materials) if m.alpha_mode == AlphaMode.MASK}
        if opaque:    # vectorised: thousands of draws must not cost milliseconds of Python
            lo = np.array([d.lo for d in opaque])
            hi = np.array([d.hi for d in opaque])
            dist = np.linalg.norm(eye_scene - np.clip(eye_scene, lo, hi), axis=1)
            is_masked = np.array([d.material_index in masked for d in opaque])
            opaque = [opaque[i] for i in np.lexsort((dist, is_masked))]
        if blend:
            eye_scene = frame.camera.position_m - scene.origin_m
            with np.errstate(invalid="ignore"):   # objects without geometry: inf - inf
                centre = 0.5 * (scene.object_lo + scene.object_hi)
            dist = np.linalg.norm(centre - eye_scene, axis=1)
            blend.sort(key=lambda d: -dist[d.object_index])    # back to front
        frame.opaque_draws, frame.blend_draws = opaque, blend
        n_visible = int(np.count_nonzero(visible))
        return n_visible, int(np.count_nonzero(has)) - n_visible

    def advance_time(self, frame_s: float) -> None:
        """A live view (the viewer) gives each loop step's real (or replayed) duration in
        seconds: what adapts over time (auto exposure) uses it.  A renderer never advanced
        renders stills."""
        self.frame_s = float(frame_s)

    def needs_another_frame(self) -> bool:
        """True while a pass of the last frame still changes the image of an unchanged view
        (auto exposure adapting): a live view renders again until it is False."""
        return any(p.wants_another_frame() for p in self._last_passes)

    def near_far(self, camera) -> tuple[float, float]:
        """(near, far) planes in metres the next frame from ``camera`` will use."""
        near = float(camera.near_m) if np.isfinite(camera.near_m) and camera.near_m > 0 else 0.05
        scene = self.gpu_scene
        if scene is not None and scene.bounds_scene is not None:
            lo, hi = scene.bounds_scene
            far = far_plane_for_bounds(lo + scene.origin_m, hi + scene.origin_m, camera.position_m)
        else:
            far = float(camera.far_m)
        return near, max(far, near * 10.0)

    def render(self, camera, size: tuple[int, int], output: str = "beauty",
               profile: bool = False, extra_outputs: tuple[str, ...] = ()) -> FrameStats:
        """Render ``camera`` (file frame) at ``size`` = (width, height) pixels into internal
        targets, producing ``output`` (an AOV name) and ``extra_outputs``.

        With ``profile`` each pass is bracketed by ctx.finish() and timed with perf_counter."""
        t0 = time.perf_counter()
        w, h = int(size[0]), int(size[1])
        if not (1 <= w <= MAX_SIZE and 1 <= h <= MAX_SIZE):
            raise ValueError(f"frame size {w}x{h} outside 1..{MAX_SIZE}")
        sinks = tuple(dict.fromkeys((output,) + tuple(extra_outputs)))
        for s in sinks:
            if s not in AOVS:
                raise ValueError(f"unknown output {s!r} (one of {', '.join(AOVS)})")
        reversed_z = self._uses_reversed_z()
        if reversed_z != self._graph_reversed_z:
            self.graph.invalidate()    # the depth texture's storage differs: reallocate
            self._graph_reversed_z = reversed_z
        if not self.options.ssao:       # no pass produces AO: read_aov gives all-1 images
            sinks = tuple(s for s in sinks if s not in AO_AOVS) or ("beauty",)
        self.graph.set_size((w, h))
        self._update_lod(start=self.frame_s is not None)
        near, far = self.near_far(camera)
        frame = Frame.build((w, h), camera, self.gpu_scene, self.options, reversed_z,
                            near, far, history=self.camera_history)
        frame.irradiance = self.irradiance
        frame.elapsed_s = self.frame_s
        n_visible, n_culled = self._cull(frame)
        plan = self.graph.compile(sinks, frame)
        self._probe_ms = 0.0
        timer = self._pass_timer() if profile else None    # (probes GL before clip control)
        probe_ms = self._probe_ms
        timings = self.graph.execute(
            plan, frame, profile=profile, timer=timer,
            clip_zero_to_one=self._extras.clip_zero_to_one if reversed_z else None)
        self.camera_history.remember(camera, (w, h))
        self._last_passes = list(plan.run) + [
            p for p in self.graph.passes if plan.declarations[p.name].cached]
        passes_run = [p.name for p in plan.run]
        skipped = dict(plan.skipped)
        self._last = (_copy_camera(camera), (w, h), reversed_z, near, far, sinks)
        return FrameStats(
            size=(w, h), output=output, passes_run=passes_run,
            passes_skipped=skipped, draw_calls=frame.draw_calls, triangles=frame.triangles,
            objects_visible=n_visible, objects_culled=n_culled,
            cpu_ms=(time.perf_counter() - t0) * 1000.0 - probe_ms, pass_ms=timings,
            timing_method=self._timer.method if profile else METHOD_NONE,
            timer_query_probe=self.timer_probe,
            reversed_z=reversed_z, near_m=near, far_m=far,
            shadow_draw_calls=frame.shadow_draw_calls, shadow_triangles=frame.shadow_triangles,
            textured_draw_calls=frame.textured_draw_calls,
            objects_occluded=frame.objects_occluded,
            clusters_occluded=frame.clusters_occluded)

    def _pass_timer(self) -> PassTimer:
        """The per-pass timer; the first call runs the `gpu_timer_queries` capability probe."""
        if self._timer is None:
            t0 = time.perf_counter()
            ok, self.timer_probe = probe_timer_queries(self.ctx)
            self._probe_ms = (time.perf_counter() - t0) * 1000.0   # not the frame's CPU time
            self._timer = PassTimer(self.ctx, use_queries=ok)
        return self._timer

    def _ensure(self, name: str) -> None:
        """Make sure resource ``name`` holds the last frame's value (re-render if it was culled)."""
        if self._last is None:
            raise RuntimeError("nothing rendered yet")
        if name not in self.graph.produced:
            camera, size, _, _, _, sinks = self._last
            self.camera_history.rewind()    # the same frame again, the same blur
            self.render(camera, size, output=name, extra_outputs=sinks)

    # -- output --------------------------------------------------------------------------
    def present(self, framebuffer, viewport: tuple[int, int, int, int] | None = None) -> None:
        """Draw the last beauty image into ``framebuffer`` (scaled to ``viewport`` =
        (x, y, width, height) in its pixels, default all of it)."""
        self._ensure("beauty")
        if viewport is None:
            viewport = (0, 0, framebuffer.width, framebuffer.height)
        beauty = self.graph.texture("beauty")
        beauty.filter = (self.ctx.LINEAR, self.ctx.LINEAR)
        self._present.draw(framebuffer, {"u_image": beauty}, viewport=viewport)
        beauty.filter = (self.ctx.NEAREST, self.ctx.NEAREST)

    def read_aov(self, name: str) -> np.ndarray:
        """The last frame's AOV, rows top-first:
        beauty (H,W,3) uint8 sRGB; albedo (H,W,3) uint8 sRGB-encoded base colour (0 = sky);
        normal (H,W,3) float32 world-space unit normals (0 = sky); depth (H,W) float32 metres
        along the view axis (inf = sky); id (H,W) uint32 object index + 1 (0 = sky);
        ao (H,W) float32 blurred ambient occlusion in [0, 1], 1 = unoccluded (all 1 with SSAO
        off); ao_raw the same before the blur, at half width and height with ssao_half_res."""
        if name not in AOVS:
            raise ValueError(f"unknown AOV {name!r} (one of {', '.join(AOVS)})")
        if name in AO_AOVS and not self.options.ssao:
            if self._last is None:
                raise RuntimeError("nothing rendered yet")
            w, h = self._last[1]
            return np.ones((h, w), np.float32)
        self._ensure(name)
        if name in AO_AOVS:
            return read_ao_texture(self.graph.texture(name))
        w, h = self._last[1]
        tex = self.graph.texture(name)
        if name in ("beauty", "albedo"):
            img = np.frombuffer(tex.read(alignment=1), np.uint8).reshape(h, w, 4)[..., :3]
            if name == "albedo":      # stored as sqrt(linear albedo): to sRGB
                img = albedo_to_srgb8(img)
        elif name == "normal":
            raw = np.frombuffer(tex.read(alignment=1), np.uint8).reshape(h, w, 4)[..., :3]
            img = (raw.astype(np.float32) - 128.0) / 127.0           # stored as 128 + 127 n
            img[~raw.any(axis=-1)] = 0.0                            # sky: cleared to 0
        elif name == "id":
            img = np.frombuffer(tex.read(), np.uint32).reshape(h, w)
        else:
            raw = np.frombuffer(tex.read(), np.float32).reshape(h, w)
            _, _, reversed_z, near, far, _ = self._last
            img = depth_to_distance(raw, near, far, reversed_z).astype(np.float32)
        return np.ascontiguousarray(img[::-1])

    def object_at(self, x_px: int, y_px: int) -> int | None:
        """Index of the object under pixel (x, y) of the last frame (y from the top), or None
        for sky or a pixel outside the frame."""
        self._ensure("id")
        w, h = self._last[1]
        if not (0 <= x_px < w and 0 <= y_px < h):
            return None
        fbo = self.graph.framebuffer(["id"])
        raw = fbo.read(viewport=(int(x_px), h - 1 - int(y_px), 1, 1), components=1, dtype="u4")
        value = int(np.frombuffer(raw, np.uint32)[0])
        return value - 1 if value > 0 else None

    def release(self) -> None:
        """Free every GL object the renderer created (scene, passes, textures, framebuffers)."""
        if self.gpu_scene is not None:
            self.gpu_scene.release()
            self.gpu_scene = None
        if self.irradiance is not None:
            self.irradiance.release()
            self.irradiance = None
        self.graph.release()
        self._last_passes = []
        if self._timer is not None:
            self._timer.release()
            self._timer = None
        if self._present is not None:
            self._present.release()
            self._present = None
        self._last = None


def _copy_camera(camera):
    import copy

    return copy.deepcopy(camera)

"""Sun shadow map: one depth-only orthographic view of the whole building from the sun.

* **Fit**: `archwalk.render.shadow_fit` — tight around the shadow casters' bounds as seen from
  the sun, independent of the camera (no shimmer when walking), centre snapped to texels.
* **Casters**: OPAQUE and MASK draws.  BLEND materials (glass) cast no shadow, so sunlight
  comes through windows and draws their shapes on the floors.  MASK materials with a texture
  cut their holes (alpha test); the rest is drawn as merged index ranges (few draw calls).
* **Culling is off**: architectural models are full of single-sided planes (a floor slab, a
  roof quad) whose sun-facing side must cast; front-face culling would let light through them.
  Acne is handled in the lookup instead (normal offset + slope-scaled bias, lighting shader).
* **Imported resource**: the map is not frame-sized, so the pass owns its texture and declares
  it to the frame graph as the imported resource ``shadow_map`` with a cache key — the GPU
  scene object, the sun direction, the map size.  The graph re-runs the pass only when the key
  changes (a frame that reuses the map reports it "cached: sun and scene unchanged"); the
  lighting pass reads it optionally and gets a `ShadowLookup` from `ShadowMapPass.lookup`.
  Options: ``shadows``, ``shadow_map_size``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from archwalk.render.frame import mat_bytes
from archwalk.render.passes.base import RenderPass
from archwalk.render.shaders import build_program
from archwalk.render.shadow_fit import ShadowFit, fit_shadow_box
from archwalk.scene import AlphaMode

SHADOW_MAP_SIZES = (512, 1024, 2048, 4096)
# Below this sun elevation (sin) the sun contributes nothing (render/sky.py: sun_radiance fades
# out by sin = -0.02), so no shadow map is needed.
SUN_SET_SIN = -0.02
RESOURCE = "shadow_map"
CACHED = "cached: sun and scene unchanged"


def shadow_map_size(value) -> int:
    """The supported map side nearest to ``value`` (texels); 2048 for nonsense (a bad settings
    file must not crash or allocate a gigabyte)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        return 2048
    if not np.isfinite(v):
        return 2048
    return min(SHADOW_MAP_SIZES, key=lambda s: abs(np.log2(s) - np.log2(max(v, 1.0))))


@dataclass
class ShadowLookup:
    """What the lighting pass needs to sample the map for this frame.

    texture:   depth texture with compare mode (sampler2DShadow), LINEAR (2x2 hardware PCF).
    matrix:    float32 column-major bytes: camera-relative world offset -> (u, v, depth) in [0, 1].
    texel_m:   world size of one texel (metres), for the normal offset and the bias.
    depth_range_m: metres spanned by depth 0..1 (to turn a bias in metres into depth units).
    """

    texture: object
    matrix: bytes
    texel_m: float
    depth_range_m: float
    size_px: int


class ShadowMapPass(RenderPass):
    name = "shadow_map"
    gl_default_clip = True      # the fit's projection is made for GL's default depth range

    def __init__(self, ctx):
        super().__init__(ctx)
        self.size_px = 2048           # of the texture it holds (set each frame in setup)
        self.programs = {
            False: build_program(ctx, "shadow_map.vert.glsl", "shadow_map.frag.glsl"),
            True: build_program(ctx, "shadow_map.vert.glsl", "shadow_map.frag.glsl",
                                {"ALPHA_MASK": 1}),
        }
        self.texture = None
        self.fbo = None
        self.fit: ShadowFit | None = None
        self._groups_for = None       # the GpuScene the caster groups were made for
        self._ranges: list[tuple[int, int, int]] = []   # (first, count, triangles), merged
        self._masked: list = []       # DrawItems of textured MASK materials
        self.renders = 0              # how many times the map was drawn (tests, stats)

    # -- casters -------------------------------------------------------------------------
    def _group(self, scene) -> None:
        """Merge the casters' index ranges once per scene (draws are contiguous in upload order)."""
        if self._groups_for is scene:
            return
        ranges, masked = [], []
        for d in sorted(scene.draws, key=lambda d: d.first):
            m = scene.materials[d.material_index]
            if m.alpha_mode == AlphaMode.BLEND:
                continue
            if m.alpha_mode == AlphaMode.MASK:
                if m.textured:
                    masked.append(d)
                    continue
                if m.base_color[3] < m.alpha_cutoff:
                    continue          # every fragment would be discarded
            if ranges and ranges[-1][0] + ranges[-1][1] == d.first:
                f, c, t = ranges[-1]
                ranges[-1] = (f, c + d.count, t + d.triangles)
            else:
                ranges.append((d.first, d.count, d.triangles))
        self._ranges, self._masked = ranges, masked
        self._groups_for = scene

    def _caster_bounds(self, scene) -> tuple[np.ndarray, np.ndarray]:
        items = [d for d in scene.draws
                 if scene.materials[d.material_index].alpha_mode != AlphaMode.BLEND]
        if not items:
            return np.zeros((0, 3)), np.zeros((0, 3))
        return np.array([d.lo for d in items]), np.array([d.hi for d in items])

    # -- per frame -----------------------------------------------------------------------
    def setup(self, frame, builder) -> None:
        self.size_px = shadow_map_size(frame.options.shadow_map_size)
        scene = frame.gpu_scene
        key = (scene, tuple(float(c) for c in frame.sun_dir), self.size_px)
        builder.write_imported(RESOURCE, self, key, CACHED)
        if not frame.options.shadows:
            builder.skip("disabled")
        elif scene is None or scene.vbo is None:
            builder.skip("no scene")
        elif frame.sun_dir[1] < SUN_SET_SIN:
            builder.skip("sun below the horizon")

    def _ensure_target(self) -> None:
        if self.texture is not None and self.texture.size == (self.size_px, self.size_px):
            return
        self._release_target()
        ctx = self.ctx
        self.texture = ctx.depth_texture((self.size_px, self.size_px))
        self.texture.compare_func = "<="          # sampler2DShadow: 1 = lit
        self.texture.filter = (ctx.LINEAR, ctx.LINEAR)   # 2x2 hardware PCF per tap
        self.texture.repeat_x = self.texture.repeat_y = False
        self.fbo = ctx.framebuffer(depth_attachment=self.texture)

    def execute(self, frame, graph) -> None:
        """Draw the casters into the map (GL default clip control must be active)."""
        ctx = self.ctx
        scene = frame.gpu_scene
        self._ensure_target()
        self._group(scene)
        lo, hi = self._caster_bounds(scene)
        self.fit = fit_shadow_box(lo, hi, frame.sun_dir, self.size_px)
        self.fbo.depth_mask = True
        self.fbo.use()
        self.fbo.clear(depth=1.0)
        self.renders += 1
        if self.fit is None:
            return
        mvp = mat_bytes(self.fit.scene_to_clip())
        ctx.enable(ctx.DEPTH_TEST)
        ctx.disable(ctx.CULL_FACE | ctx.BLEND)
        ctx.depth_func = "<"
        program = self.programs[False]
        program["u_light_mvp"].write(mvp)
        vao = scene.vertex_array(program, textured=False)
        for first, count, triangles in self._ranges:
            vao.render(ctx.TRIANGLES, vertices=count, first=first)
            frame.shadow_draw_calls += 1
            frame.shadow_triangles += triangles
        if self._masked:
            program = self.programs[True]
            program["u_light_mvp"].write(mvp)
            vao = scene.vertex_array(program, textured=True)
            for d in self._masked:
                m = scene.materials[d.material_index]
                m.texture.use(location=0)
                program["u_base_texture"].value = 0
                program["u_base_alpha"].value = float(m.base_color[3])
                program["u_alpha_cutoff"].value = float(m.alpha_cutoff)
                vao.render(ctx.TRIANGLES, vertices=d.count, first=d.first)
                frame.shadow_draw_calls += 1
                frame.shadow_triangles += d.triangles
        ctx.disable(ctx.DEPTH_TEST)

    def lookup(self, frame) -> ShadowLookup | None:
        """The map and this camera's lookup matrix (camera-relative, float64 on the CPU)."""
        if self.fit is None or self.texture is None:
            return None
        origin = frame.gpu_scene.origin_m
        eye_scene = np.asarray(frame.camera.position_m, np.float64) - origin
        return ShadowLookup(texture=self.texture, matrix=mat_bytes(self.fit.lookup_matrix(eye_scene)),
                            texel_m=self.fit.texel_m, depth_range_m=self.fit.depth_range_m,
                            size_px=self.size_px)

    def _release_target(self) -> None:
        if self.fbo is not None:
            self.fbo.release()
            self.fbo = None
        if self.texture is not None:
            self.texture.release()
            self.texture = None
        self.fit = None

    def release(self) -> None:
        self._release_target()
        for program in self.programs.values():
            program.release()
        self.programs = {}
        self._groups_for = None

"""G-buffer pass: opaque and alpha-MASK geometry into

* ``albedo``  RGBA8 holding the square root of the linear albedo (`gbuffer_albedo` in
              inc_depth.glsl squares it): near black as fine as sRGB's 8 bits, and on llvmpipe
              7-11 ms cheaper a 720p frame than an sRGB target, which encodes every fragment
              it writes; alpha 1 = covered.  The AOV converts it to sRGB;
* ``normal``  RGBA8, world-space (file-frame axes) unit normal facing the viewer's side,
              stored as 128 + 127 n levels (`gbuffer_normal` in inc_depth.glsl decodes; 0 and
              +-1 are exact, as in an SNORM format).  8 bits a component is within half a
              degree; half floats or RGB10_A2 cost ~6 ms more a 720p frame on llvmpipe, and
              SNORM targets render clamped to [0, 1] there;
* ``id``      R32UI, object index + 1 (0 = nothing = sky), only on frames that read it;
* ``depth``   depth texture (float32 with reversed-Z, else 24-bit);
* ``emissive`` RGBA16F, linear emitted radiance (`Material.emissive_rgb` x its texture), 0 where
              nothing glows — declared only for scenes that draw an emissive material
              (``frame.gpu_scene.has_emission``) and attached only on frames whose lighting
              reads it, so a scene without emission renders exactly as before at no cost.

Two program variants: with and without ``HAS_TEXTURE`` (untextured materials never sample).
Single-sided materials cull back faces; double-sided ones do not and flip the normal.
With ``occlusion_culling`` objects hidden behind others are not drawn (`render.occlusion`;
with levels of detail, clusters one by one).
With levels of detail attached (`render.lod`) and ``lod_pixel_error`` > 0, distant clusters are
drawn simplified, and clusters outside the view frustum not at all, and each instance of an
instance group takes its own level (`render.instancing`), except on frames writing object ids
(picking always sees full detail).
"""

from __future__ import annotations

import numpy as np

from archwalk.render.frame import scene_ready_for_draws, set_uniforms
from archwalk.render.framegraph import ResourceDesc
from archwalk.render import occlusion
from archwalk.render.instancing import draw_instanced, instanced_items
from archwalk.render.lod import NOT_DRAWN, instance_levels_for_view, levels_for_view
from archwalk.render.projection import boxes_outside_frustum, projection_matrix
from archwalk.render.passes.base import RenderPass
from archwalk.render.shaders import build_program
from archwalk.scene import AlphaMode

GL_FRAMEBUFFER_SRGB = 0x8DB9


def draw_scene_items(ctx, frame, programs, items, material_uniforms, program_key=None,
                     lod_levels=None) -> None:
    """Draw ``items`` (DrawItems) with ``programs[program_key(material)]`` (default: the
    material's ``textured``); shared by G-buffer and glass.  ``lod_levels``: (clusters,) level
    per cluster of ``frame.gpu_scene.lod`` (`archwalk.render.lod`), None = full detail."""
    if not scene_ready_for_draws(frame, programs):
        return
    scene = frame.gpu_scene
    cull = None
    for item in items:
        material = scene.materials[item.material_index]
        program = programs[program_key(material) if program_key else material.textured]
        vao = scene.vertex_array(program, material.textured)
        if cull != (not material.double_sided):
            cull = not material.double_sided
            if cull:
                ctx.enable(ctx.CULL_FACE)
                ctx.cull_face = "back"
            else:
                ctx.disable(ctx.CULL_FACE)
        material.bind_textures(program)
        set_uniforms(program, material_uniforms(item, material))
        if lod_levels is not None and scene.lod.has(item):
            _draw_lod_ranges(frame, scene, vao, item, lod_levels)
        else:
            scene.draw(vao, item.first, item.count)
            frame.draw_calls += 1
            frame.triangles += item.triangles
        frame.textured_draw_calls += 1 if material.textured else 0
    ctx.disable(ctx.CULL_FACE)


def _draw_lod_ranges(frame, scene, vao, item, levels) -> None:
    """Draw ``item``'s clusters at ``levels`` (full detail from the scene's index buffer,
    coarser levels from the levels' own), in their order: each run of consecutive ranges in
    one buffer as one multi-draw."""
    ranges = scene.lod.ranges(item, levels)
    start = 0
    for end in range(1, len(ranges) + 1):
        if end < len(ranges) and ranges[end][0] == ranges[start][0]:
            continue
        source = scene.lod if ranges[start][0] else scene
        source.draw(vao, [r[1] for r in ranges[start:end]], [r[2] for r in ranges[start:end]])
        start = end
    for _, _, count in ranges:
        frame.draw_calls += 1
        frame.triangles += count // 3


def view_lod_levels(frame, with_id: bool):
    """(clusters,) levels for this frame's G-buffer, or None for full detail: no levels
    attached, ``render.lod_pixel_error`` 0, or a frame writing object ids (picking sees full
    detail)."""
    lod = frame.gpu_scene.lod
    threshold = float(frame.options.lod_pixel_error)
    if lod is None or threshold <= 0.0 or with_id:
        return None
    eye = np.asarray(frame.camera.position_m, np.float64) - frame.gpu_scene.origin_m
    levels = levels_for_view(lod, eye, frame.camera.fov_y_deg, frame.size[1], frame.near_m,
                             threshold)
    if frame.options.frustum_culling:
        # a flattened site's primitive spans the whole site: its clusters are culled one by one
        std = projection_matrix(frame.camera.fov_y_deg, frame.size[0] / frame.size[1],
                                frame.near_m, frame.far_m, reversed_z=False)
        levels[boxes_outside_frustum(*lod.boxes(), std @ frame.view_rel)] = NOT_DRAWN
    return levels


def view_instance_levels(frame):
    """``levels_of(group)``: (K,) LOD level of each instance of an instance group for this
    frame's view, or None where its source has no levels; each group's computed once a frame
    (the occlusion phases ask twice).  Only for frames that `view_lod_levels` gives levels."""
    lod = frame.gpu_scene.lod
    eye = np.asarray(frame.camera.position_m, np.float64) - frame.gpu_scene.origin_m
    threshold = float(frame.options.lod_pixel_error)
    known: dict = {}

    def levels_of(group):
        if id(group) not in known:
            known[id(group)] = instance_levels_for_view(lod, group, eye, frame.camera.fov_y_deg,
                                                        frame.size[1], frame.near_m, threshold)
        return known[id(group)]

    return levels_of


class GBufferPass(RenderPass):
    name = "gbuffer"
    reads = ()
    writes = (ResourceDesc("albedo", "rgba8"), ResourceDesc("normal", "rgba8"),
              ResourceDesc("id", "r32ui"), ResourceDesc("depth", "depth"))

    def __init__(self, ctx):
        super().__init__(ctx)
        # {with_id: {(textured, alpha MASK): program}}: only MASK variants may discard (early
        # depth for the rest); the object-id target is written only on frames that read it
        # (picking, the id AOV): one render target less to fill on every other frame
        self.variants = {}
        for with_id in (False, True):
            programs = self.variants[with_id] = {}
            for textured in (False, True):
                for masked in (False, True):
                    defines = {} if with_id else {"NO_ID": 1}
                    if textured:
                        defines["HAS_TEXTURE"] = 1
                    if masked:
                        defines["ALPHA_MASK"] = 1
                    programs[(textured, masked)] = build_program(
                        ctx, "mesh.vert.glsl", "gbuffer.frag.glsl", defines)
        self.occlusion = occlusion.OcclusionCuller(ctx)
        # {with_id: {(textured, alpha MASK, emissive texture): program}} writing the emissive
        # target too, compiled on the first frame of a scene that gives off light
        self.emission_variants: dict[bool, dict] = {}

    def setup(self, frame, builder) -> None:
        super().setup(frame, builder)
        if frame.gpu_scene is not None and frame.gpu_scene.has_emission:
            builder.write("emissive", "rgba16f")

    def _emission_programs(self, with_id: bool, materials) -> dict:
        """The program variants that also write the emissive target, each compiled the first
        time one of ``materials`` needs it (all before drawing: `draw_scene_items` sets the
        common uniforms on the programs it is given)."""
        if with_id not in self.emission_variants:
            self.emission_variants[with_id] = _EmissionPrograms(self.ctx, with_id)
        programs = self.emission_variants[with_id]
        programs.compile({self._emission_key(m) for m in materials})
        return programs

    @staticmethod
    def _program_key(material) -> tuple[bool, bool]:
        return (material.textured, material.alpha_mode == AlphaMode.MASK)

    @staticmethod
    def _emission_key(material) -> tuple[bool, bool, bool]:
        return (material.textured, material.alpha_mode == AlphaMode.MASK,
                material.emissive_texture is not None)

    @staticmethod
    def _material_uniforms(item, material) -> dict:
        cutoff = material.alpha_cutoff if material.alpha_mode == AlphaMode.MASK else -1.0
        return {"u_base_color": material.base_color, "u_alpha_cutoff": cutoff,
                "u_object_id": item.object_index + 1}

    @classmethod
    def _emission_uniforms(cls, item, material) -> dict:
        values = cls._material_uniforms(item, material)
        values["u_emissive"] = material.emissive
        return values

    def execute(self, frame, graph) -> None:
        ctx = self.ctx
        with_id = graph.output_needed(self, "id")
        with_emission = graph.output_needed(self, "emissive")
        fbo = graph.framebuffer(["albedo", "normal"] + (["id"] if with_id else [])
                                + (["emissive"] if with_emission else []), "depth")
        fbo.depth_mask = True
        fbo.use()
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=frame.clear_depth)
        if frame.gpu_scene is None or not (frame.opaque_draws or frame.instanced_draws):
            return
        ctx.enable(ctx.DEPTH_TEST)
        ctx.disable(ctx.BLEND)
        ctx.depth_func = frame.depth_func
        programs, program_key = self.variants[with_id], self._program_key
        material_uniforms = self._material_uniforms
        if with_emission:
            programs = self._emission_programs(with_id, frame.gpu_scene.materials)
            program_key, material_uniforms = self._emission_key, self._emission_uniforms
        items = frame.opaque_draws
        levels = view_lod_levels(frame, with_id)
        levels_of = view_instance_levels(frame) if levels is not None else None
        instanced = frame.instanced_draws
        try:
            if not (frame.options.occlusion_culling
                    and sum(d.triangles for d in items)
                    + sum(g.source.triangles * int(g.in_frustum.sum()) for g in instanced)
                    >= occlusion.MIN_TRIANGLES):
                self.occlusion.reset()
                draw_instanced(ctx, frame, programs, material_uniforms, program_key,
                               levels_of=levels_of)
                draw_scene_items(ctx, frame, programs, items, material_uniforms,
                                 program_key, levels)
                return
            # Two phases (render/occlusion.py): last frame's visible objects or clusters, then
            # the box test against their depth, then those it found that phase 1 did not draw.
            # Instances in the frustum take part as their members' DrawItems (by object).
            def resume():
                fbo.use()
                ctx.enable(ctx.DEPTH_TEST)
                ctx.depth_func = frame.depth_func

            def draw(part, part_levels):
                draw_instanced(ctx, frame, programs, material_uniforms, program_key,
                               [d for d in part if d.instanced is not None], levels_of)
                draw_scene_items(ctx, frame, programs, [d for d in part if d.instanced is None],
                                 material_uniforms, program_key, part_levels)

            occlusion.draw_visible(self.occlusion, frame, items + instanced_items(instanced),
                                   levels, draw, graph.framebuffer([], "depth"), resume)
        finally:
            ctx.disable(ctx.DEPTH_TEST)

    def release(self) -> None:
        self.occlusion.release()
        for programs in list(self.variants.values()) + list(self.emission_variants.values()):
            for program in programs.values():
                program.release()
        self.variants = {}
        self.emission_variants = {}


class _EmissionPrograms(dict):
    """G-buffer programs writing the emissive target, keyed (textured, alpha MASK, emissive
    texture), each compiled when a scene's materials first need it."""

    def __init__(self, ctx, with_id: bool):
        super().__init__()
        self.ctx = ctx
        self.with_id = with_id

    def compile(self, keys) -> None:
        for key in keys:
            if key not in self:
                self[key] = self._build(*key)

    def _build(self, textured: bool, masked: bool, emissive_texture: bool):
        # the emissive target follows albedo, normal and (when attached) id
        defines = {"HAS_EMISSION": 1, "EMISSION_LOCATION": 3 if self.with_id else 2}
        if not self.with_id:
            defines["NO_ID"] = 1
        if textured:
            defines["HAS_TEXTURE"] = 1
        if masked:
            defines["ALPHA_MASK"] = 1
        if emissive_texture:
            defines["HAS_EMISSIVE_TEXTURE"] = 1
        return build_program(self.ctx, "mesh.vert.glsl", "gbuffer.frag.glsl", defines)

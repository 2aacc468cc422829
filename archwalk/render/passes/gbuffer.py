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
* ``depth``   depth texture (float32 with reversed-Z, else 24-bit).

Two program variants: with and without ``HAS_TEXTURE`` (untextured materials never sample).
Single-sided materials cull back faces; double-sided ones do not and flip the normal.
With ``occlusion_culling`` objects hidden behind others are not drawn (`render.occlusion`).
"""

from __future__ import annotations

import numpy as np

from archwalk.render.frame import set_uniforms
from archwalk.render.framegraph import ResourceDesc
from archwalk.render import occlusion
from archwalk.render.passes.base import RenderPass
from archwalk.render.shaders import build_program
from archwalk.scene import AlphaMode

GL_FRAMEBUFFER_SRGB = 0x8DB9


def draw_scene_items(ctx, frame, programs, items, material_uniforms, program_key=None) -> None:
    """Draw ``items`` (DrawItems) with ``programs[program_key(material)]`` (default: the
    material's ``textured``); shared by G-buffer and glass."""
    scene = frame.gpu_scene
    if scene is None or scene.vbo is None:
        return
    common = frame.common_uniforms()
    for program in programs.values():
        set_uniforms(program, common)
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
        if material.textured:
            material.texture.use(location=0)
            program["u_base_texture"].value = 0
        set_uniforms(program, material_uniforms(item, material))
        vao.render(ctx.TRIANGLES, vertices=item.count, first=item.first)
        frame.draw_calls += 1
        frame.triangles += item.triangles
        frame.textured_draw_calls += 1 if material.textured else 0
    ctx.disable(ctx.CULL_FACE)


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

    @staticmethod
    def _program_key(material) -> tuple[bool, bool]:
        return (material.textured, material.alpha_mode == AlphaMode.MASK)

    @staticmethod
    def _material_uniforms(item, material) -> dict:
        cutoff = material.alpha_cutoff if material.alpha_mode == AlphaMode.MASK else -1.0
        return {"u_base_color": material.base_color, "u_alpha_cutoff": cutoff,
                "u_object_id": item.object_index + 1}

    def execute(self, frame, graph) -> None:
        ctx = self.ctx
        with_id = graph.output_needed(self, "id")
        fbo = graph.framebuffer(["albedo", "normal"] + (["id"] if with_id else []), "depth")
        fbo.depth_mask = True
        fbo.use()
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=frame.clear_depth)
        if frame.gpu_scene is None or not frame.opaque_draws:
            return
        ctx.enable(ctx.DEPTH_TEST)
        ctx.disable(ctx.BLEND)
        ctx.depth_func = frame.depth_func
        programs = self.variants[with_id]
        items = frame.opaque_draws
        try:
            if not (frame.options.occlusion_culling
                    and sum(d.triangles for d in items) >= occlusion.MIN_TRIANGLES):
                self.occlusion.reset()
                draw_scene_items(ctx, frame, programs, items, self._material_uniforms,
                                 self._program_key)
                return
            # Two phases (render/occlusion.py): last frame's visible objects, then the box test
            # against their depth, then the objects it found that phase 1 did not draw.
            before = self.occlusion.first_phase(frame)
            first = items if before is None else [d for d in items if before[d.object_index]]
            draw_scene_items(ctx, frame, programs, first, self._material_uniforms,
                             self._program_key)
            objects = np.unique(np.fromiter((d.object_index for d in items), np.int64,
                                            len(items)))
            visible = self.occlusion.test(frame, graph.framebuffer([], "depth"), objects)
            rest = [] if before is None else [
                d for d in items if visible[d.object_index] and not before[d.object_index]]
            frame.objects_occluded = int(objects.size - np.count_nonzero(visible[objects]))
            if rest:
                fbo.use()
                ctx.enable(ctx.DEPTH_TEST)
                ctx.depth_func = frame.depth_func
                draw_scene_items(ctx, frame, programs, rest, self._material_uniforms,
                                 self._program_key)
        finally:
            ctx.disable(ctx.DEPTH_TEST)

    def release(self) -> None:
        self.occlusion.release()
        for programs in self.variants.values():
            for program in programs.values():
                program.release()
        self.variants = {}

"""Glass pass: alpha-BLEND materials drawn forward, before lighting, into ``glass_over``.

Back to front by object distance (the renderer sorts ``frame.blend_draws``; instanced glass
is drawn in that order too, `draw_in_order`), depth-tested
against the G-buffer depth without writing it, lit by the same sun + sky (inc_sky.glsl).
Glass shading does not depend on what lies behind it, so the layers are composited over
nothing: ``glass_over`` (cleared to 0) ends as the layers' premultiplied HDR colour C and their
opacity A (each layer of alpha a: C <- c a + C (1 - a), A <- a + A (1 - a)).  The lighting
pass then writes C + (1 - A) x (what it lit), which is exactly the straight-alpha "over" of
each layer in turn onto the lit image — so the tone map still sees the blended HDR image but
folds into lighting, with no HDR target or tone-map pass.  The target is 8-bit sRGB (the GPU
blends in linear and encodes on write, as for the G-buffer's albedo) holding C / GLASS_RANGE
(inc_sky.glsl): a quarter of the bytes of half floats, which on llvmpipe took ~10 ms off a
720p frame; the encoding keeps the 8-bit steps below half a display level.
Inactive — and skipped — in frames with no visible BLEND draw.

Emission (`Material.emissive_rgb` x its texture) is added to each layer's shaded colour, so it
is blended by the layer's opacity like the rest of the layer (glTF's and three.js's meaning) and,
as all of ``glass_over``, stored up to GLASS_RANGE.
"""

from __future__ import annotations

from archwalk.render.framegraph import ResourceDesc
from archwalk.render.passes.base import RenderPass
from archwalk.render.frame import scene_ready_for_draws
from archwalk.render.instancing import draw_group
from archwalk.render.passes.gbuffer import GL_FRAMEBUFFER_SRGB, draw_scene_items
from archwalk.render.shaders import build_program


class GlassPass(RenderPass):
    name = "glass"
    reads = ("depth",)
    writes = (ResourceDesc("glass_over", "srgba8"),)

    def __init__(self, ctx):
        super().__init__(ctx)
        # {(textured, emissive texture): program}; the emissive-texture one made on first use
        self.programs = {
            (False, False): build_program(ctx, "mesh.vert.glsl", "glass.frag.glsl"),
            (True, False): build_program(ctx, "mesh.vert.glsl", "glass.frag.glsl",
                                         {"HAS_TEXTURE": 1}),
        }

    @staticmethod
    def _program_key(material) -> tuple[bool, bool]:
        return (material.textured, material.emissive_texture is not None)

    def active(self, frame) -> bool:
        return bool(frame.blend_draws)

    def execute(self, frame, graph) -> None:
        ctx = self.ctx
        fbo = graph.framebuffer(["glass_over"], "depth")
        fbo.depth_mask = False
        fbo.use()
        fbo.clear(0.0, 0.0, 0.0, 0.0)      # no colour yet, nothing opaque
        ctx.enable(ctx.DEPTH_TEST | ctx.BLEND)
        ctx.depth_func = frame.depth_func
        # colour: c a + C (1 - a); opacity: a + A (1 - a)
        ctx.blend_func = (ctx.SRC_ALPHA, ctx.ONE_MINUS_SRC_ALPHA, ctx.ONE, ctx.ONE_MINUS_SRC_ALPHA)
        ctx.enable_direct(GL_FRAMEBUFFER_SRGB)     # blend in linear, store sRGB-encoded
        if (True, True) not in self.programs and frame.gpu_scene is not None and any(
                frame.gpu_scene.materials[d.material_index].emissive_texture is not None
                for d in frame.blend_draws):
            self.programs[(True, True)] = build_program(
                ctx, "mesh.vert.glsl", "glass.frag.glsl",
                {"HAS_TEXTURE": 1, "HAS_EMISSIVE_TEXTURE": 1})
        try:
            draw_in_order(ctx, frame, self.programs, frame.blend_draws,
                          lambda item, m: {"u_base_color": m.base_color,
                                           "u_emissive": m.emissive}, self._program_key)
        finally:
            ctx.disable_direct(GL_FRAMEBUFFER_SRGB)
            ctx.disable(ctx.DEPTH_TEST | ctx.BLEND)

    def release(self) -> None:
        for program in self.programs.values():
            program.release()
        self.programs = {}


def draw_in_order(ctx, frame, programs, items, material_uniforms, program_key=None) -> None:
    """Draw ``items`` (DrawItems, some of them instance group members) in their order, as
    ``draw_scene_items`` would draw them expanded: each run of consecutive members of one group
    is one instanced draw of those instances in that order.
    GL draws the instances of one draw one after the other, so blending (the glass pass, back
    to front) sees the same sequence of layers."""
    if not scene_ready_for_draws(frame, programs):
        return
    scene = frame.gpu_scene
    start = 0
    while start < len(items):
        group = items[start].instanced
        end = start + 1
        while end < len(items) and items[end].instanced is group:
            end += 1
        run = items[start:end]
        if group is None:
            draw_scene_items(ctx, frame, programs, run, material_uniforms, program_key)
        else:
            member = {id(d): k for k, d in enumerate(group.items)}
            group.set_order([member[id(d)] for d in run])
            draw_group(ctx, frame, scene, group, programs, material_uniforms, program_key,
                       [("visible", None)])
            ctx.disable(ctx.CULL_FACE)
        start = end

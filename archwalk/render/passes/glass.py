"""Glass pass: alpha-BLEND materials drawn forward over ``hdr`` after lighting.

Back to front by object distance (the renderer sorts ``frame.blend_draws``), depth-tested
against the G-buffer depth without writing it, lit by the same sun + sky (inc_sky.glsl).
Inactive — and skipped — in frames with no visible BLEND draw.
"""

from __future__ import annotations

from archwalk.render.framegraph import ResourceDesc
from archwalk.render.passes.base import RenderPass
from archwalk.render.passes.gbuffer import draw_scene_items
from archwalk.render.shaders import build_program


class GlassPass(RenderPass):
    name = "glass"
    reads = ("hdr", "depth")
    writes = (ResourceDesc("hdr", "rgba16f"),)

    def __init__(self, ctx):
        super().__init__(ctx)
        self.programs = {
            False: build_program(ctx, "mesh.vert.glsl", "glass.frag.glsl"),
            True: build_program(ctx, "mesh.vert.glsl", "glass.frag.glsl", {"HAS_TEXTURE": 1}),
        }

    def active(self, frame) -> bool:
        return bool(frame.blend_draws)

    def render(self, frame, graph) -> None:
        ctx = self.ctx
        fbo = graph.framebuffer(["hdr"], "depth")
        fbo.depth_mask = False
        fbo.use()
        ctx.enable(ctx.DEPTH_TEST | ctx.BLEND)
        ctx.depth_func = frame.depth_func
        ctx.blend_func = ctx.SRC_ALPHA, ctx.ONE_MINUS_SRC_ALPHA
        draw_scene_items(ctx, frame, self.programs, frame.blend_draws,
                         lambda item, m: {"u_base_color": m.base_color})
        ctx.disable(ctx.DEPTH_TEST | ctx.BLEND)

    def release(self) -> None:
        for program in self.programs.values():
            program.release()
        self.programs = {}

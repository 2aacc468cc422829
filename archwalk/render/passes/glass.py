"""Glass pass: alpha-BLEND materials drawn forward, before lighting, into ``glass_over``.

Back to front by object distance (the renderer sorts ``frame.blend_draws``), depth-tested
against the G-buffer depth without writing it, lit by the same sun + sky (inc_sky.glsl).
Glass shading does not depend on what lies behind it, so the layers are composited over
nothing: ``glass_over`` (RGBA16F, cleared to (0, 0, 0, 1)) ends as the layers' premultiplied
HDR colour C and the transmittance T left after them (each layer of alpha a: C <- c a +
C (1 - a), T <- T (1 - a)).  The lighting pass then writes C + T x (what it lit), which is
exactly the straight-alpha "over" of each layer in turn onto the lit image — so the tone map
still sees the blended HDR image but folds into lighting, with no HDR target or tone-map pass.
Inactive — and skipped — in frames with no visible BLEND draw.
"""

from __future__ import annotations

from archwalk.render.framegraph import ResourceDesc
from archwalk.render.passes.base import RenderPass
from archwalk.render.passes.gbuffer import draw_scene_items
from archwalk.render.shaders import build_program


class GlassPass(RenderPass):
    name = "glass"
    reads = ("depth",)
    writes = (ResourceDesc("glass_over", "rgba16f"),)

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
        fbo = graph.framebuffer(["glass_over"], "depth")
        fbo.depth_mask = False
        fbo.use()
        fbo.clear(0.0, 0.0, 0.0, 1.0)      # no colour yet, everything transmitted
        ctx.enable(ctx.DEPTH_TEST | ctx.BLEND)
        ctx.depth_func = frame.depth_func
        # colour: c a + C (1 - a); transmittance: T (1 - a)
        ctx.blend_func = (ctx.SRC_ALPHA, ctx.ONE_MINUS_SRC_ALPHA, ctx.ZERO, ctx.ONE_MINUS_SRC_ALPHA)
        draw_scene_items(ctx, frame, self.programs, frame.blend_draws,
                         lambda item, m: {"u_base_color": m.base_color})
        ctx.disable(ctx.DEPTH_TEST | ctx.BLEND)

    def release(self) -> None:
        for program in self.programs.values():
            program.release()
        self.programs = {}

"""FXAA 3.11 pass (quality preset 12, subpixel 0.75, edge thresholds 0.166 / 0.0833) on the
tone-mapped LDR image, before any UI.  GLSL: fxaa.frag.glsl.

A pass of the LDR chain (`archwalk.render.framegraph`: the last chain pass that runs writes
"beauty"), so a disabled FXAA costs nothing and the final image keeps its name.  When motion
blur runs too, it does FXAA on its still pixels and folds this pass.

Two draws (GL >= 4.5, or any context with ``split_edges``): a cheap one copies the image and
marks the pixels FXAA would change in a depth target (``fxaa_edges``, FXAA's own step 1: local
contrast above the thresholds); the full FXAA then runs depth-tested against the mark and
overwrites only those pixels.  Unmarked pixels are what FXAA returns for them anyway (itself,
exactly), so the image is the one-draw FXAA's; on llvmpipe, where a failed depth test is the
one thing that skips a block's shading, the full shader then runs on the ~20 % of 4x4 blocks
that hold an edge pixel instead of on every pixel.
"""

from __future__ import annotations

from archwalk.render.framegraph import ResourceDesc
from archwalk.render.passes.base import FullscreenProgram, RenderPass


EDGES = ResourceDesc("fxaa_edges", "depth")     # 1 where FXAA changes the pixel, else 0


class FxaaPass(RenderPass):
    name = "fxaa"

    def __init__(self, ctx):
        super().__init__(ctx)
        self.fullscreen = FullscreenProgram(ctx, "fxaa.frag.glsl")
        self.edge_mask = FullscreenProgram(ctx, "fxaa.frag.glsl", {"EDGE_MASK": 1})
        self.split_edges = True

    def setup(self, frame, builder) -> None:
        builder.read_chain()
        builder.write_chain("rgba8")
        builder.write(EDGES.name, EDGES.format)
        if not frame.options.fxaa:
            builder.skip("disabled")

    def execute(self, frame, graph) -> None:
        declared = graph.declaration(self)
        source = graph.texture(declared.chain_source)
        target = declared.chain_target
        w, h = source.size
        textures, values = {"u_source": source}, {"u_texel": (1.0 / w, 1.0 / h)}
        # the edge walk and the final re-sample read between texels
        source.filter = (self.ctx.LINEAR, self.ctx.LINEAR)
        try:
            if not self.split_edges:
                self.fullscreen.draw(graph.framebuffer([target]), textures, values)
                return
            fbo = graph.framebuffer([target], EDGES.name)
            # every pixel written, its mark too: no clear needed
            self.edge_mask.draw(fbo, textures, values, depth_func="1", depth_write=True)
            # the triangle's depth (0, or 0.5 without clip control) is below the mark's 1 only
            self.fullscreen.draw(fbo, textures, values, depth_func="<")
        finally:
            source.filter = (self.ctx.NEAREST, self.ctx.NEAREST)

    def release(self) -> None:
        self.fullscreen.release()
        self.edge_mask.release()

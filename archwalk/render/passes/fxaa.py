"""FXAA 3.11 pass (quality preset 12, subpixel 0.75, edge thresholds 0.166 / 0.0833) on the
tone-mapped LDR image, before any UI.  GLSL: fxaa.frag.glsl.

Its input and output names are set per frame by `archwalk.render.postchain.wire_post_chain`
(tone map -> FXAA -> motion blur, the last one that runs writes "beauty"), so a disabled FXAA
costs nothing and the final image keeps its name.
"""

from __future__ import annotations

from archwalk.render.framegraph import ResourceDesc
from archwalk.render.passes.base import FullscreenProgram, RenderPass


class FxaaPass(RenderPass):
    name = "fxaa"
    chain_output = "ldr_aa"     # what it writes when a later pass reads it

    def __init__(self, ctx):
        super().__init__(ctx)
        self.reads = ("ldr",)
        self.writes = (ResourceDesc(self.chain_output, "rgba8"),)
        self.fullscreen = FullscreenProgram(ctx, "fxaa.frag.glsl")

    def configure(self, options) -> None:
        """Follow `RenderOptions.fxaa` (called by the renderer before each frame)."""
        self.enabled = bool(options.fxaa)

    def set_io(self, source: str, target: str) -> None:
        """Read LDR image ``source``, write ``target`` (both RGBA8 frame-sized resources)."""
        self.reads = (source,)
        self.writes = (ResourceDesc(target, "rgba8"),)

    def render(self, frame, graph) -> None:
        source = graph.texture(self.reads[0])
        fbo = graph.framebuffer([self.writes[0].name])
        w, h = source.size
        # the edge walk and the final re-sample read between texels
        source.filter = (self.ctx.LINEAR, self.ctx.LINEAR)
        try:
            self.fullscreen.draw(fbo, {"u_source": source}, {"u_texel": (1.0 / w, 1.0 / h)})
        finally:
            source.filter = (self.ctx.NEAREST, self.ctx.NEAREST)

    def release(self) -> None:
        self.fullscreen.release()

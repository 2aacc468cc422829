"""Tone-map pass: exposure, ACES fitted curve, sRGB encoding: ``hdr`` -> the LDR chain's first
image (RGBA8).  Runs only with ``fold_tonemap`` off (and always while automatic exposure runs):
otherwise the lighting pass does its work and folds it ("folded into lighting").

When the auto_exposure pass made its 1x1 texture available this frame (an optional read), the
AUTO_EXPOSURE variant multiplies ``exposure`` by 2^(its adapted EV), read on the GPU."""

from __future__ import annotations

from archwalk.render.passes.auto_exposure import RESOURCE as AUTO_EXPOSURE
from archwalk.render.passes.base import FullscreenPass, FullscreenProgram


class TonemapPass(FullscreenPass):
    name = "tonemap"
    fragment = "tonemap.frag.glsl"

    def __init__(self, ctx):
        super().__init__(ctx)
        self._auto: FullscreenProgram | None = None     # the AUTO_EXPOSURE variant, on first use

    def setup(self, frame, builder) -> None:
        builder.read("hdr")
        builder.read_optional(AUTO_EXPOSURE)
        builder.write_chain("rgba8")

    def uniforms(self, frame) -> dict:
        return {"u_exposure": float(frame.options.exposure)}

    def execute(self, frame, graph) -> None:
        if not graph.available(AUTO_EXPOSURE):
            super().execute(frame, graph)
            return
        if self._auto is None:
            self._auto = FullscreenProgram(self.ctx, self.fragment, {"AUTO_EXPOSURE": 1})
        d = graph.declaration(self)
        textures = {"u_hdr": graph.texture("hdr"),
                    "u_auto_exposure": graph.imported(AUTO_EXPOSURE).texture}
        self._auto.draw(graph.framebuffer([d.chain_target]), textures, self.uniforms(frame))

    def release(self) -> None:
        super().release()
        if self._auto is not None:
            self._auto.release()
            self._auto = None

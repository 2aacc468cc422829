"""Lighting pass: sun (Lambert) + sky-hemisphere ambient on the G-buffer, sky background with
the sun's disc, into the linear HDR image ``hdr`` (RGBA16F).  The model is inc_sky.glsl.
The ambient (sky) term is multiplied by ``ao`` when an SSAO pass produced it this frame; the
sun term by the sun's shadow-map visibility when ``frame.shadow`` is set (shadow_map pass).

With ``fold_tonemap`` set (by the renderer, when no glass pass runs this frame) the pass also
tone-maps and writes the RGBA8 LDR image the tone-map pass would have written (``set_io``):
on llvmpipe a full-screen pass boundary costs more than the tone map's arithmetic."""

from __future__ import annotations

from archwalk.render.framegraph import ResourceDesc
from archwalk.render.passes.base import FullscreenPass, FullscreenProgram


class LightingPass(FullscreenPass):
    name = "lighting"
    reads = ("albedo", "normal", "depth")
    writes = (ResourceDesc("hdr", "rgba16f"),)
    fragment = "lighting.frag.glsl"
    optional_reads = ("ao",)

    def __init__(self, ctx):
        super().__init__(ctx)
        # the shadowed variant (HAS_SHADOWS) runs while `frame.shadow` holds the sun's map
        self.shadowed = FullscreenProgram(ctx, self.fragment, {"HAS_SHADOWS": 1})
        # the same two with the tone map folded in (TONEMAP), keyed by "shadowed"
        self.folded = {False: FullscreenProgram(ctx, self.fragment, {"TONEMAP": 1}),
                       True: FullscreenProgram(ctx, self.fragment, {"HAS_SHADOWS": 1, "TONEMAP": 1})}
        self.fold_tonemap = False

    def set_fold(self, target: str | None) -> None:
        """Write the tone-mapped LDR image ``target`` (RGBA8) instead of ``hdr``; None: HDR."""
        self.fold_tonemap = target is not None
        self.writes = ((ResourceDesc(target, "rgba8"),) if target is not None
                       else type(self).writes)

    def set_io(self, source, target: str) -> None:
        """As the head of the post chain (`archwalk.render.postchain`): write ``target``."""
        self.set_fold(target)

    def uniforms(self, frame) -> dict:
        return {"u_exposure": float(frame.options.exposure)} if self.fold_tonemap else {}

    def render(self, frame, graph) -> None:
        fbo = graph.framebuffer([d.name for d in self.writes])
        textures = {f"u_{name}": graph.texture(name) for name in self.reads}
        shadow = getattr(frame, "shadow", None)
        has_ao = graph.available("ao")
        if has_ao:
            textures["u_ao"] = graph.texture("ao")
        values = frame.common_uniforms()
        values.update(self.uniforms(frame))
        values["u_has_ao"] = 1 if has_ao else 0
        if shadow is None:
            program = self.folded[False] if self.fold_tonemap else self.fullscreen
            program.draw(fbo, textures, values)
            return
        textures["u_shadow_map"] = shadow.texture
        if not has_ao:
            values["u_ao"] = 0   # a stale unit could alias the shadow map's (a GL error)
        values["u_shadow_matrix"] = shadow.matrix
        values["u_shadow_params"] = (shadow.texel_m, 1.0 / shadow.depth_range_m, 1.0 / shadow.size_px)
        (self.folded[True] if self.fold_tonemap else self.shadowed).draw(fbo, textures, values)

    def release(self) -> None:
        super().release()
        self.shadowed.release()
        for program in self.folded.values():
            program.release()
        self.folded = {}

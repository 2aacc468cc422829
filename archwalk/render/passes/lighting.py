"""Lighting pass: sun (Lambert) + sky-hemisphere ambient on the G-buffer, sky background with
the sun's disc, into the linear HDR image ``hdr`` (RGBA16F).  The model is inc_sky.glsl.
The ambient (sky) term is multiplied by ``ao`` when an SSAO pass produced it this frame; the
sun term by the sun's shadow-map visibility when ``frame.shadow`` is set (shadow_map pass)."""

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
            self.fullscreen.draw(fbo, textures, values)
            return
        textures["u_shadow_map"] = shadow.texture
        if not has_ao:
            values["u_ao"] = 0   # a stale unit could alias the shadow map's (a GL error)
        values["u_shadow_matrix"] = shadow.matrix
        values["u_shadow_params"] = (shadow.texel_m, 1.0 / shadow.depth_range_m, 1.0 / shadow.size_px)
        self.shadowed.draw(fbo, textures, values)

    def release(self) -> None:
        super().release()
        self.shadowed.release()

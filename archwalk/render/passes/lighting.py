"""Lighting pass: sun (Lambert) + sky-hemisphere ambient on the G-buffer, sky background with
the sun's disc, and the glass in front composited over it (``glass_over``, when the glass pass
drew: premultiplied colour + (1 - opacity) x what was lit), into the linear HDR image ``hdr``
(RGBA16F) or, tone map folded in, the LDR image.  The model is inc_sky.glsl.

The ambient (sky) term is multiplied by the SSAO result when an SSAO pass produced it this
frame: full-size ``ao``, or at half resolution ``ao_half`` / ``ao_raw``, which this pass
upsamples depth-aware itself (four fetches; see `archwalk.render.passes.ao_blur`).  The sun term
is multiplied by the sun's shadow-map visibility when ``frame.shadow`` is set (shadow_map pass).

With the tone map folded in (``set_fold``; the renderer does so unless ``fold_tonemap`` is off)
the pass also tone-maps and writes the RGBA8 LDR image the tone-map pass would have written: on
llvmpipe a full-screen pass boundary costs more than the tone map's arithmetic.

Sky and surfaces are two draws (GL >= 4.5, where reading a depth texture that is attached but
not written is well defined): each full-screen triangle lies at the far plane and is
depth-tested against the G-buffer's depth, so the surface shader runs only where something was
drawn and the sky shader only where nothing was.  On llvmpipe a branch does not save its texture
fetches (every pixel pays for both sides) but a failed depth test skips a block's shading.

Program variants (shadows, tone map, AO source, glass, sky / surfaces / both) are compiled on
first use and kept."""

from __future__ import annotations

from archwalk.render.framegraph import ResourceDesc
from archwalk.render.passes.ao_blur import DEPTH_TOLERANCE, lighting_ao_source
from archwalk.render.passes.base import FullscreenProgram, RenderPass


class LightingPass(RenderPass):
    name = "lighting"
    reads = ("albedo", "normal", "depth")
    fragment = "lighting.frag.glsl"

    def __init__(self, ctx):
        super().__init__(ctx)
        self.writes = (ResourceDesc("hdr", "rgba16f"),)
        self.optional_reads = ("glass_over",)
        self.fold_tonemap = False
        self.ao_source: str | None = None
        self._programs: dict[tuple, FullscreenProgram] = {}
        self.split_sky = ctx.version_code >= 450
        self._program()       # the plain variant: a bad shader fails early

    def configure(self, options) -> None:
        """Which AO resource to read (a `RenderOptions`; called before each frame's plan)."""
        self.ao_source = lighting_ao_source(options)
        # With SSAO off "ao" stays wanted, so the frame graph reports the SSAO pass "disabled"
        # (it declares "ao" while disabled) rather than "output not needed".
        self.optional_reads = (self.ao_source or "ao", "glass_over")

    def set_fold(self, target: str | None) -> None:
        """Write the tone-mapped LDR image ``target`` (RGBA8) instead of ``hdr``; None: HDR."""
        self.fold_tonemap = target is not None
        self.writes = ((ResourceDesc(target, "rgba8"),) if target is not None
                       else (ResourceDesc("hdr", "rgba16f"),))

    def set_io(self, source, target: str) -> None:
        """As the head of the post chain (`archwalk.render.postchain`): write ``target``."""
        self.set_fold(target)

    def _program(self, *defines: str) -> FullscreenProgram:
        """The variant compiled with ``defines`` (names of lighting.frag.glsl's switches)."""
        key = frozenset(defines)
        if key not in self._programs:
            self._programs[key] = FullscreenProgram(self.ctx, self.fragment, dict.fromkeys(key, 1))
        return self._programs[key]

    def render(self, frame, graph) -> None:
        targets = [d.name for d in self.writes]
        textures = {f"u_{name}": graph.texture(name) for name in self.reads}
        values = frame.common_uniforms()
        if self.fold_tonemap:
            values["u_exposure"] = float(frame.options.exposure)
        has_ao = self.ao_source is not None and graph.available(self.ao_source)
        ao_half = has_ao and self.ao_source != "ao"
        values["u_has_ao"] = 1 if has_ao else 0
        if has_ao:
            textures["u_ao"] = graph.texture(self.ao_source)
            if ao_half:
                values["u_ao_tolerance"] = DEPTH_TOLERANCE
        shadow = getattr(frame, "shadow", None)
        if shadow is not None:
            textures["u_shadow_map"] = shadow.texture
            if not has_ao:
                values["u_ao"] = 0   # a stale unit could alias the shadow map's (a GL error)
            values["u_shadow_matrix"] = shadow.matrix
            values["u_shadow_params"] = (shadow.texel_m, 1.0 / shadow.depth_range_m,
                                         1.0 / shadow.size_px)
        glass = graph.available("glass_over")
        if glass:
            textures["u_glass_over"] = graph.texture("glass_over")
        switches = [name for name, on in (("HAS_SHADOWS", shadow is not None),
                                          ("TONEMAP", self.fold_tonemap), ("AO_HALF", ao_half),
                                          ("GLASS", glass)) if on]
        if not self.split_sky:
            self._program(*switches).draw(graph.framebuffer(targets), textures, values)
            return
        # the far plane's depth is the sky's (the G-buffer's clear value): a fragment there
        # passes "nearer than stored" only over a surface, "not nearer" only over the sky
        fbo = graph.framebuffer(targets, "depth")
        values["u_far_clip_z"] = 0.0 if frame.reversed_z else 1.0
        nearer, not_nearer = ("<", ">=") if frame.reversed_z else (">", "<=")
        self._program(*switches, "SURFACES_ONLY").draw(fbo, textures, values, depth_func=nearer)
        sky = {k: textures[k] for k in ("u_glass_over",) if k in textures}
        self._program(*[d for d in switches if d in ("TONEMAP", "GLASS")], "SKY_ONLY").draw(
            fbo, sky, values, depth_func=not_nearer)

    def release(self) -> None:
        for program in self._programs.values():
            program.release()
        self._programs = {}

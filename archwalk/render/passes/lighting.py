"""Lighting pass: sun (Lambert) + sky-hemisphere ambient on the G-buffer, sky background with
the sun's disc, and the glass in front composited over it (``glass_over``, when the glass pass
drew: premultiplied colour + (1 - opacity) x what was lit), into the linear HDR image ``hdr``
(RGBA16F) or, tone map folded in, the LDR image.  The model is inc_sky.glsl.

The ambient (sky) term is multiplied by the SSAO result when an SSAO pass produced it this
frame: full-size ``ao``, or at half resolution ``ao_half`` / ``ao_raw``, which this pass
upsamples depth-aware itself (four fetches; see `archwalk.render.passes.ao_blur`).  The sun term
is multiplied by the sun's shadow-map visibility when the shadow_map pass made the imported
resource ``shadow_map`` available.

With baked bounce light (``frame.irradiance``, a `archwalk.render.irradiance.GpuIrradiance` the
renderer holds after `Renderer.set_irradiance`) the program variant HAS_GI replaces the
hemisphere ambient by the probes' irradiance at each pixel's surface, which SSAO multiplies
instead: one fetch of the full-size ``gi_irradiance`` the gi_irradiance pass made (at half or
quarter resolution, upsampled, cached while the view stands still; while the view moves this
pass upsamples the low-resolution pair itself: `archwalk.render.passes.gi_irradiance`);
without a grid the shader is the same as before, bit for bit.

With the tone map folded in (``options.fold_tonemap``, the default) the pass also tone-maps,
heads the LDR chain and folds the tonemap pass: on llvmpipe a full-screen pass boundary costs
more than the tone map's arithmetic.

Sky and surfaces are two draws (GL >= 4.5, where reading a depth texture that is attached but
not written is well defined): each full-screen triangle lies at the far plane and is
depth-tested against the G-buffer's depth, so the surface shader runs only where something was
drawn and the sky shader only where nothing was.  On llvmpipe a branch does not save its texture
fetches (every pixel pays for both sides) but a failed depth test skips a block's shading.

Emission: when the G-buffer wrote ``emissive`` this frame (a scene with an emissive material),
the variant HAS_EMISSION adds that radiance to each surface pixel's lit colour — after the
shadow, SSAO and sun terms, which it does not pass through (it is light leaving the surface),
and before the glass in front and the tone map.  Other scenes read nothing more.

Program variants (shadows, tone map, AO source, glass, emission, sky / surfaces / both) are
compiled on first use and kept."""

from __future__ import annotations

from archwalk.render.passes.ao_blur import DEPTH_TOLERANCE, lighting_ao_source
from archwalk.render.passes.auto_exposure import auto_exposure_active
from archwalk.render.passes.base import FullscreenProgram, RenderPass
from archwalk.render.passes.gi_irradiance import RESOURCE as GI_IRRADIANCE
from archwalk.render.passes.shadow_map import RESOURCE as SHADOW_MAP

G_BUFFER = ("albedo", "normal", "depth")     # read as u_albedo, u_normal, u_depth


class LightingPass(RenderPass):
    name = "lighting"
    fragment = "lighting.frag.glsl"

    def __init__(self, ctx):
        super().__init__(ctx)
        self._programs: dict[tuple, FullscreenProgram] = {}
        self.split_sky = ctx.version_code >= 450
        self._program()       # the plain variant: a bad shader fails early

    def setup(self, frame, builder) -> None:
        for name in G_BUFFER:
            builder.read(name)
        builder.read_optional(lighting_ao_source(frame.options))
        builder.read_optional("glass_over")
        if frame.gpu_scene is not None and frame.gpu_scene.has_emission:
            builder.read_optional("emissive")      # what the G-buffer declares for it
        builder.read_optional(SHADOW_MAP)
        builder.read_optional(GI_IRRADIANCE)      # written only while a grid is set
        # Automatic exposure measures the HDR image first, so the tone map cannot fold in.
        live = frame.elapsed_s is not None
        if frame.options.fold_tonemap and not auto_exposure_active(frame.options, live):
            builder.write_chain("rgba8")
            builder.fold("tonemap")
        else:
            builder.write("hdr", "rgba16f")

    def _program(self, *defines: str) -> FullscreenProgram:
        """The variant compiled with ``defines`` (names of lighting.frag.glsl's switches)."""
        key = frozenset(defines)
        if key not in self._programs:
            self._programs[key] = FullscreenProgram(self.ctx, self.fragment, dict.fromkeys(key, 1))
        return self._programs[key]

    def execute(self, frame, graph) -> None:
        declared = graph.declaration(self)
        targets = [d.name for d in declared.writes]
        fold_tonemap = declared.chain_format is not None
        textures = {f"u_{name}": graph.texture(name) for name in G_BUFFER}
        values = frame.common_uniforms()
        if fold_tonemap:
            values["u_exposure"] = float(frame.options.exposure)
        ao_source = lighting_ao_source(frame.options)
        has_ao = graph.available(ao_source)
        ao_half = has_ao and ao_source != "ao"
        values["u_has_ao"] = 1 if has_ao else 0
        if has_ao:
            textures["u_ao"] = graph.texture(ao_source)
            if ao_half:
                values["u_ao_tolerance"] = DEPTH_TOLERANCE
        shadow = graph.imported(SHADOW_MAP).lookup(frame) if graph.available(SHADOW_MAP) else None
        if shadow is not None:
            textures["u_shadow_map"] = shadow.texture
            if not has_ao:
                values["u_ao"] = 0   # a stale unit could alias the shadow map's (a GL error)
            values["u_shadow_matrix"] = shadow.matrix
            values["u_shadow_params"] = (shadow.texel_m, 1.0 / shadow.depth_range_m,
                                         1.0 / shadow.size_px)
            near = shadow.near
            if near is not None:          # a wide site: the near map around the visitor
                textures["u_shadow_near_map"] = near.texture
                values["u_shadow_near_matrix"] = near.matrix
                values["u_shadow_near_params"] = (near.texel_m, 1.0 / near.depth_range_m,
                                                  1.0 / near.size_px)
        glass = graph.available("glass_over")
        if glass:
            textures["u_glass_over"] = graph.texture("glass_over")
        emission = graph.available("emissive")
        if emission:
            textures["u_emissive"] = graph.texture("emissive")
        baked = graph.available(GI_IRRADIANCE)
        gi_half = gi_quarter = False
        if baked:
            gi = graph.imported(GI_IRRADIANCE)
            gi_half = not gi.full_ready(frame)
            gi_quarter = gi_half and gi.scale == 4
            if gi_half:
                textures["u_gi_half_key"], textures["u_gi_half_irradiance"] = gi.half_textures
            else:
                textures["u_gi_irradiance"] = gi.texture
        near_map = shadow is not None and shadow.near is not None
        switches = [name for name, on in (("HAS_SHADOWS", shadow is not None),
                                          ("HAS_NEAR_SHADOWS", near_map),
                                          ("TONEMAP", fold_tonemap), ("AO_HALF", ao_half),
                                          ("GLASS", glass), ("HAS_GI", baked),
                                          ("GI_HALF", gi_half), ("GI_QUARTER", gi_quarter),
                                          ("HAS_EMISSION", emission)) if on]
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

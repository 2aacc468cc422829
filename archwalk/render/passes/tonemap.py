"""Tone-map pass: exposure, ACES fitted curve, sRGB encoding: ``hdr`` -> the LDR chain's first
image (RGBA8).  Runs only with ``fold_tonemap`` off: otherwise the lighting pass does its work
and folds it ("folded into lighting")."""

from __future__ import annotations

from archwalk.render.passes.base import FullscreenPass


class TonemapPass(FullscreenPass):
    name = "tonemap"
    fragment = "tonemap.frag.glsl"

    def setup(self, frame, builder) -> None:
        builder.read("hdr")
        builder.write_chain("rgba8")

    def uniforms(self, frame) -> dict:
        return {"u_exposure": float(frame.options.exposure)}

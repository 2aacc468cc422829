"""Tone-map pass: exposure, ACES fitted curve, sRGB encoding: ``hdr`` -> ``beauty`` (RGBA8)."""

from __future__ import annotations

from archwalk.render.framegraph import ResourceDesc
from archwalk.render.passes.base import FullscreenPass


class TonemapPass(FullscreenPass):
    name = "tonemap"
    reads = ("hdr",)
    writes = (ResourceDesc("beauty", "rgba8"),)
    fragment = "tonemap.frag.glsl"

    def uniforms(self, frame) -> dict:
        return {"u_exposure": float(frame.options.exposure)}

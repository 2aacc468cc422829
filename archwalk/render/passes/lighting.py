"""Lighting pass: sun (Lambert) + sky-hemisphere ambient on the G-buffer, sky background with
the sun's disc, into the linear HDR image ``hdr`` (RGBA16F).  The model is inc_sky.glsl."""

from __future__ import annotations

from archwalk.render.framegraph import ResourceDesc
from archwalk.render.passes.base import FullscreenPass


class LightingPass(FullscreenPass):
    name = "lighting"
    reads = ("albedo", "normal", "depth")
    writes = (ResourceDesc("hdr", "rgba16f"),)
    fragment = "lighting.frag.glsl"

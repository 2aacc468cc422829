"""Render passes, one small class each (see base.py for the interface)."""

from archwalk.render.passes.base import FullscreenPass, FullscreenProgram, RenderPass
from archwalk.render.passes.gbuffer import GBufferPass
from archwalk.render.passes.glass import GlassPass
from archwalk.render.passes.lighting import LightingPass
from archwalk.render.passes.tonemap import TonemapPass

__all__ = ["RenderPass", "FullscreenPass", "FullscreenProgram", "GBufferPass", "LightingPass",
           "GlassPass", "TonemapPass"]

"""Render passes, one small class each (see base.py for the interface)."""

from archwalk.render.passes.base import FullscreenPass, FullscreenProgram, RenderPass
from archwalk.render.passes.gbuffer import GBufferPass
from archwalk.render.passes.gi_irradiance import GIIrradiancePass
from archwalk.render.passes.glass import GlassPass
from archwalk.render.passes.lighting import LightingPass
from archwalk.render.passes.tonemap import TonemapPass
from archwalk.render.passes.ssao import SSAOPass
from archwalk.render.passes.ao_blur import AOBlurPass, AOUpsamplePass
from archwalk.render.passes.fxaa import FxaaPass
from archwalk.render.passes.motion_blur import MotionBlurPass
from archwalk.render.passes.shadow_map import ShadowMapPass

__all__ = ["RenderPass", "FullscreenPass", "FullscreenProgram", "GBufferPass", "LightingPass",
           "GlassPass", "TonemapPass", "SSAOPass", "AOBlurPass",
           "AOUpsamplePass", "GIIrradiancePass", "FxaaPass", "MotionBlurPass",
           "ShadowMapPass"]

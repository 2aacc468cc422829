"""AO blur pass: ``ao_raw`` (full or half size) + ``depth`` -> ``ao`` (full size, R8).

A depth-aware 4x4 blur matched to SSAO's 4x4 noise tile (every output pixel averages all 16
kernel rotations), whose weights fall to 0 for taps off the centre pixel's surface plane, so AO
never bleeds across a depth edge; at half resolution the same pass upsamples, choosing taps by
depth, so there are no halos around a door frame seen against the far wall (see
ssao_blur.frag.glsl).  With ``ssao_blur`` off it runs only when SSAO is at half size, as a
depth-aware 2x2 upsample; at full size SSAO then writes ``ao`` itself and this pass is disabled.
"""

from __future__ import annotations

from archwalk.render.framegraph import ResourceDesc
from archwalk.render.passes.base import FullscreenProgram, RenderPass

# Relative depth difference (|dz| / z, after following the centre pixel's plane) at which a
# tap's weight reaches 0.  A door frame 3 m in front of a wall 6 m away differs by 0.5; taps
# on the same plane differ by float rounding only.
DEPTH_TOLERANCE = 0.03


class AOBlurPass(RenderPass):
    name = "ssao_blur"
    reads = ("ao_raw", "depth")
    writes = (ResourceDesc("ao", "r8", "full"),)

    def __init__(self, ctx):
        super().__init__(ctx)
        self.half_res = True
        self.blur = True
        # the 4x4 blur and the 2x2 upsample-only variant (constant loops unroll on llvmpipe)
        self.programs = {
            True: FullscreenProgram(ctx, "ssao_blur.frag.glsl", {"TAP_LO": -1, "TAP_HI": 2}),
            False: FullscreenProgram(ctx, "ssao_blur.frag.glsl", {"TAP_LO": 0, "TAP_HI": 1}),
        }

    def configure(self, options) -> None:
        """Take ``ssao``, ``ssao_half_res`` and ``ssao_blur`` from a `RenderOptions`."""
        ssao = bool(options.ssao)
        self.half_res = bool(options.ssao_half_res)
        self.blur = bool(options.ssao_blur)
        self.enabled = ssao and (self.blur or self.half_res)

    def render(self, frame, graph) -> None:
        fbo = graph.framebuffer(["ao"])
        values = frame.common_uniforms()
        values.update({"u_step": 2 if self.half_res else 1, "u_tolerance": DEPTH_TOLERANCE})
        textures = {"u_ao_raw": graph.texture("ao_raw"), "u_depth": graph.texture("depth")}
        self.programs[self.blur].draw(fbo, textures, values)

    def release(self) -> None:
        for program in self.programs.values():
            program.release()
        self.programs = {}

"""AO blur and upsample passes: ``ao_raw`` (SSAO's output) -> what lighting and the AO AOV read.

The blur is depth-aware over a 4x4 window matched to SSAO's 4x4 noise tile (every output pixel
averages all 16 kernel rotations); weights fall to 0 for taps off the centre pixel's surface
plane, so AO never bleeds across a depth edge (inc_ao_gather.glsl).  Where each pass runs:

==============  =========================================  ==================================
SSAO size/blur  ``ssao_blur`` pass                          the lighting pass reads
==============  =========================================  ==================================
half, blur      half grid: ao_raw -> ``ao_half`` (RGBA16F)  ao_half, upsampled depth-aware
half, no blur   disabled                                    ao_raw, upsampled depth-aware
full, blur      full size: ao_raw -> ``ao`` (R8)            ao
full, no blur   disabled (SSAO writes ``ao`` itself)        ao
==============  =========================================  ==================================

At half size no full-size AO image exists unless something asks for it: the ``ao_upsample``
pass makes ``ao`` (the ``--aov ao`` image) with the same 2x2 depth-aware upsample the lighting
pass does, and the frame graph drops it on every frame that only wants the beauty image.  On
llvmpipe that is one full-size pass less per frame, and the blur runs on a quarter of the pixels
(1280x720: 29 -> ~8 ms, benchmarks/bench_frame.py).
"""

from __future__ import annotations

from archwalk.render.framegraph import ResourceDesc
from archwalk.render.passes.base import FullscreenProgram, RenderPass
from archwalk.render.passes.ssao import SKY_MASK

# Relative depth difference (|dz| / z, after following the centre pixel's plane) at which a
# tap's weight reaches 0.  A door frame 3 m in front of a wall 6 m away differs by 0.5; taps
# on the same plane differ by float rounding only.
DEPTH_TOLERANCE = 0.03


def lighting_ao_source(options) -> str | None:
    """The AO resource the lighting pass reads under ``options`` (None: SSAO off)."""
    if not options.ssao:
        return None
    if not options.ssao_half_res:
        return "ao"
    return "ao_half" if options.ssao_blur else "ao_raw"


class AOBlurPass(RenderPass):
    """``ao_raw`` -> ``ao_half`` (half grid) or full-size ``ao``: the output is cleared to the
    sky's value, then the blur draws depth-tested against SSAO's sky mark (same size as both)."""

    name = "ssao_blur"
    reads = ("ao_raw", SKY_MASK)

    def __init__(self, ctx):
        super().__init__(ctx)
        self.half_res = True
        self.programs = {
            True: FullscreenProgram(ctx, "ssao_blur.frag.glsl",
                                    {"HALF_GRID": 1, "TAP_LO": -1, "TAP_HI": 2}),
            False: FullscreenProgram(ctx, "ssao_blur.frag.glsl", {"TAP_LO": -1, "TAP_HI": 2}),
        }

    def configure(self, options) -> None:
        """Take ``ssao``, ``ssao_half_res`` and ``ssao_blur`` from a `RenderOptions`."""
        self.half_res = bool(options.ssao_half_res)
        self.enabled = bool(options.ssao) and bool(options.ssao_blur)

    @property
    def writes(self) -> tuple:
        # disabled it declares "ao", so a frame wanting AO reports it "disabled", not unneeded
        if self.half_res and self.enabled:
            return (ResourceDesc("ao_half", "rgba16f", "half"),)
        return (ResourceDesc("ao", "r8", "full"),)

    def render(self, frame, graph) -> None:
        out = self.writes[0].name
        fbo = graph.framebuffer([out], SKY_MASK)
        fbo.use()
        fbo.depth_mask = False            # the mark stays; the colour gets the sky's value
        fbo.clear(1.0, 0.0, 0.0, 0.0)     # (AO 1, no depth plane), as the shader writes it
        values = frame.common_uniforms()
        values.update({"u_step": 2 if self.half_res else 1, "u_tolerance": DEPTH_TOLERANCE})
        textures = {"u_src": graph.texture("ao_raw")}
        if not self.half_res:
            textures["u_depth"] = graph.texture("depth")
        self.programs[self.half_res].draw(fbo, textures, values, depth_func="<")

    def release(self) -> None:
        for program in self.programs.values():
            program.release()
        self.programs = {}


class AOUpsamplePass(RenderPass):
    """``ao_half`` (or ``ao_raw`` with the blur off) + ``depth`` -> full-size ``ao`` (R8), only
    for frames that ask for the AO AOV while SSAO runs at half size."""

    name = "ao_upsample"
    writes = (ResourceDesc("ao", "r8", "full"),)

    def __init__(self, ctx):
        super().__init__(ctx)
        self.source = "ao_half"
        self.reads = (self.source, "depth")
        self.program = FullscreenProgram(ctx, "ssao_blur.frag.glsl", {"TAP_LO": 0, "TAP_HI": 1})

    def configure(self, options) -> None:
        source = lighting_ao_source(options)
        self.enabled = source in ("ao_half", "ao_raw")
        self.source = source if self.enabled else "ao_half"
        self.reads = (self.source, "depth")

    def render(self, frame, graph) -> None:
        values = frame.common_uniforms()
        values.update({"u_step": 2, "u_tolerance": DEPTH_TOLERANCE})
        self.program.draw(graph.framebuffer(["ao"]),
                          {"u_src": graph.texture(self.source), "u_depth": graph.texture("depth")},
                          values)

    def release(self) -> None:
        self.program.release()

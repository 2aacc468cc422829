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

from archwalk.render.passes.base import FullscreenProgram, RenderPass
from archwalk.render.passes.ssao import SKY_MASK

# Relative depth difference (|dz| / z, after following the centre pixel's plane) at which a
# tap's weight reaches 0.  A door frame 3 m in front of a wall 6 m away differs by 0.5; taps
# on the same plane differ by float rounding only.
DEPTH_TOLERANCE = 0.03


def lighting_ao_source(options) -> str:
    """The AO resource the lighting pass reads (when produced) under ``options``' SSAO size and
    blur; with ``ssao`` off no pass produces it."""
    if not options.ssao_half_res:
        return "ao"
    return "ao_half" if options.ssao_blur else "ao_raw"


class AOBlurPass(RenderPass):
    """``ao_raw`` -> ``ao_half`` (half grid) or full-size ``ao``: the output is cleared to the
    sky's value, then the blur draws depth-tested against SSAO's sky mark (same size as both)."""

    name = "ssao_blur"

    def __init__(self, ctx):
        super().__init__(ctx)
        self.programs = {
            True: FullscreenProgram(ctx, "ssao_blur.frag.glsl",
                                    {"HALF_GRID": 1, "TAP_LO": -1, "TAP_HI": 2}),
            False: FullscreenProgram(ctx, "ssao_blur.frag.glsl", {"TAP_LO": -1, "TAP_HI": 2}),
        }

    def setup(self, frame, builder) -> None:
        options = frame.options
        builder.read("ao_raw")
        builder.read(SKY_MASK)
        if options.ssao_half_res:
            builder.write("ao_half", "rgba16f", "half")
        else:
            builder.read("depth")
            builder.write("ao", "r8", "full")
        if not (options.ssao and options.ssao_blur):
            builder.skip("disabled")

    def execute(self, frame, graph) -> None:
        half_res = bool(frame.options.ssao_half_res)
        out = graph.declaration(self).writes[0].name
        fbo = graph.framebuffer([out], SKY_MASK)
        fbo.use()
        fbo.depth_mask = False            # the mark stays; the colour gets the sky's value
        fbo.clear(1.0, 0.0, 0.0, 0.0)     # (AO 1, no depth plane), as the shader writes it
        values = frame.common_uniforms()
        values.update({"u_step": 2 if half_res else 1, "u_tolerance": DEPTH_TOLERANCE})
        textures = {"u_src": graph.texture("ao_raw")}
        if not half_res:
            textures["u_depth"] = graph.texture("depth")
        self.programs[half_res].draw(fbo, textures, values, depth_func="<")

    def release(self) -> None:
        for program in self.programs.values():
            program.release()
        self.programs = {}


class AOUpsamplePass(RenderPass):
    """``ao_half`` (or ``ao_raw`` with the blur off) + ``depth`` -> full-size ``ao`` (R8), only
    for frames that ask for the AO AOV while SSAO runs at half size."""

    name = "ao_upsample"

    def __init__(self, ctx):
        super().__init__(ctx)
        self.program = FullscreenProgram(ctx, "ssao_blur.frag.glsl", {"TAP_LO": 0, "TAP_HI": 1})

    def setup(self, frame, builder) -> None:
        options = frame.options
        if not options.ssao_half_res:
            return            # SSAO or its blur writes the full-size "ao": nothing to declare
        builder.read(lighting_ao_source(options))
        builder.read("depth")
        builder.write("ao", "r8", "full")
        if not options.ssao:
            builder.skip("disabled")

    def execute(self, frame, graph) -> None:
        values = frame.common_uniforms()
        values.update({"u_step": 2, "u_tolerance": DEPTH_TOLERANCE})
        source = graph.declaration(self).reads[0]
        self.program.draw(graph.framebuffer(["ao"]),
                          {"u_src": graph.texture(source), "u_depth": graph.texture("depth")},
                          values)

    def release(self) -> None:
        self.program.release()

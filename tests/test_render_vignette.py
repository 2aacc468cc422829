"""A pass added from outside the package (the worked example of docs/architecture.md, "How to
add a render pass"): a vignette with one option is the pass class, its shader
(tests/shaders/vignette.frag.glsl), one registration line and one options field.  It joins the
LDR chain after motion blur, so it writes ``beauty`` and FXAA's image gets an intermediate
name; with strength 0 it skips itself and the image is the pipeline's own."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

import imgcheck
from imgcheck import quad, scene_of
from archwalk.camera import Camera
from archwalk.render.options import RenderOptions
from archwalk.render.passes.base import FullscreenPass
from archwalk.render.renderer import PIPELINE, Renderer
from archwalk.scene import Material

W, H = 96, 64
CAMERA = Camera(position_m=[0.0, 1.6, 0.0], pitch_deg=-10.0)


@dataclass
class VignetteOptions(RenderOptions):
    """RenderOptions with the example's one field.

    vignette_strength:  darkening at the image corners, 0 (off) .. 1.  Default 0."""

    vignette_strength: float = 0.0


class VignettePass(FullscreenPass):
    name = "vignette"
    fragment = Path(__file__).with_name("shaders") / "vignette.frag.glsl"

    def setup(self, frame, builder) -> None:
        builder.read_chain()
        builder.write_chain("rgba8")
        if frame.options.vignette_strength <= 0.0:
            builder.skip("disabled")

    def uniforms(self, frame) -> dict:
        return {"u_strength": float(frame.options.vignette_strength),
                "u_size": (float(frame.size[0]), float(frame.size[1]))}


WITH_VIGNETTE = PIPELINE + (VignettePass,)       # the registration line


def room():
    materials = [Material("grey", (0.6, 0.6, 0.6, 1)), Material("red", (0.8, 0.2, 0.2, 1))]
    return scene_of([("floor", [quad((0, 0, -6), (8, 0, 0), (0, 0, -8), 0, uv=False)]),
                     ("wall", [quad((0, 2, -9), (8, 0, 0), (0, 2, 0), 1, uv=False)])], materials)


def render(ctx, pipeline, options, output="beauty"):
    r = Renderer(ctx, options, pipeline=pipeline)
    try:
        r.set_scene(room())
        stats = r.render(CAMERA, (W, H), output=output)
        image = r.read_aov("beauty").astype(np.float64)
        names = {p.name: r.graph.declaration(p) for p in r.graph.passes}
        return stats, image, names
    finally:
        r.release()


def vignette_factor(strength: float) -> np.ndarray:
    """(H, W) 1 - strength * r^2 at the pixel centres, rows top-first (analytic)."""
    x = (np.arange(W) + 0.5) / W * 2.0 - 1.0
    y = ((np.arange(H) + 0.5) / H * 2.0 - 1.0)[::-1]
    return 1.0 - strength * 0.5 * (x[None, :] ** 2 + y[:, None] ** 2)


def test_the_added_pass_runs_last_and_darkens_by_the_analytic_factor(ctx):
    _, plain, _ = render(ctx, PIPELINE, RenderOptions())
    stats, image, decl = render(ctx, WITH_VIGNETTE, VignetteOptions(vignette_strength=0.8))
    assert stats.passes_run[-2:] == ["fxaa", "vignette"], stats.passes_run
    assert decl["vignette"].chain_target == "beauty"
    assert decl["fxaa"].chain_target == "ldr_fxaa" and decl["vignette"].chain_source == "ldr_fxaa"
    assert stats.passes_skipped["motion_blur"] == "disabled"
    expected = plain * vignette_factor(0.8)[..., None]
    assert plain[:2, :2].mean() > 40      # the corners have something to darken
    imgcheck.assert_close(image, expected, 1.0, "vignette_factor")


def test_strength_zero_skips_it_and_leaves_the_image_unchanged(ctx):
    _, plain, _ = render(ctx, PIPELINE, RenderOptions())
    stats, image, decl = render(ctx, WITH_VIGNETTE, VignetteOptions(vignette_strength=0.0))
    assert stats.passes_skipped["vignette"] == "disabled"
    assert decl["fxaa"].chain_target == "beauty"
    imgcheck.assert_close(image, plain, 0.0, "vignette_off")
    depth_only, _, _ = render(ctx, WITH_VIGNETTE, VignetteOptions(vignette_strength=0.8),
                              output="depth")
    assert depth_only.passes_skipped["vignette"] == "output not needed"
    assert depth_only.passes_run == ["gbuffer"]

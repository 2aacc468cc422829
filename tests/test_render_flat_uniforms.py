"""Full-screen passes get their uniforms as flat varyings (`archwalk.render.shaders.flat_uniforms`):
the same values bit for bit, the same names for callers, the same file:line in error logs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import imgcheck
from archwalk.camera import Camera
from archwalk.loaders import load_scene
from archwalk.loaders.options import LoadOptions
from archwalk.render import shaders
from archwalk.render.options import RenderOptions
from archwalk.render.passes.base import FullscreenProgram
from archwalk.render.renderer import Renderer
from archwalk.views import default_exterior_camera

W, H = 64, 48
HOUSE = Path(__file__).resolve().parents[1] / "assets" / "house.glb"

FRAGMENT = """
uniform float u_a;            // a comment after the declaration stays
uniform vec3 u_b;
uniform int u_c;
uniform mat3 u_m3;
uniform mat4 u_m4;
uniform vec2 u_list[3];       // an array: not a varying type here, stays a uniform
uniform bool u_flag;          // bool cannot be a varying: stays a uniform
out vec4 out_color;

void main() {
    vec2 p = gl_FragCoord.xy;
    vec3 v = u_m3 * vec3(p, u_a) + u_b * float(u_c);
    vec4 w = u_m4 * vec4(v, 1.0);
    w.xy += u_list[int(p.x) % 3];
    out_color = u_flag ? w : -w;
}
"""
VALUES = {"u_a": 0.3711, "u_b": (1.25, -2.5, 0.1), "u_c": 3,
          "u_m3": tuple(np.linspace(-1.1, 1.3, 9)), "u_m4": tuple(np.linspace(0.7, -2.9, 16)),
          "u_list": [(0.1, 0.2), (-0.3, 0.4), (0.5, -0.6)], "u_flag": True}


def _files(monkeypatch, files: dict) -> None:
    real = shaders.read_shader_file
    monkeypatch.setattr(shaders, "read_shader_file",
                        lambda name: files[name] if name in files else real(name))


def _draw(ctx, flat: bool) -> np.ndarray:
    prog = shaders.build_program(ctx, "fullscreen.vert.glsl", "test.frag.glsl", flat=flat)
    target = ctx.texture((W, H), 4, dtype="f4")
    fbo = ctx.framebuffer([target])
    vao = ctx.vertex_array(prog, [])
    try:
        for name, value in VALUES.items():
            prog[name].value = value      # the names are the program's either way
        fbo.use()
        vao.render(vertices=3)
        return np.frombuffer(target.read(), np.float32).reshape(H, W, 4).copy()
    finally:
        for o in (vao, fbo, target, prog):
            o.release()


def test_moved_uniforms_give_the_same_values_bit_for_bit(ctx, monkeypatch):
    _files(monkeypatch, {"test.frag.glsl": FRAGMENT})
    plain, flat = _draw(ctx, False), _draw(ctx, True)
    assert np.abs(plain).max() > 1.0          # the values reach the image
    assert np.array_equal(plain, flat)
    vs, fs = shaders.flat_uniforms(*(shaders.load_source(n)[0]
                                     for n in ("fullscreen.vert.glsl", "test.frag.glsl")))
    for name in ("u_a", "u_b", "u_c", "u_m3", "u_m4"):
        assert f"flat in" in fs and f" vf_{name};" in fs and f"vf_{name} = {name};" in vs
    assert "uniform vec2 u_list[3];" in fs and "uniform bool u_flag;" in fs
    assert "vf_u_list" not in vs and "vf_u_flag" not in vs
    # a vertex shader whose main it cannot find: nothing is moved
    odd_vs = "#version 330 core\nvoid main()\n{\n    gl_Position = vec4(0.0);\n}\n"
    plain_fs = shaders.load_source("test.frag.glsl")[0]
    assert shaders.flat_uniforms(odd_vs, plain_fs) == (odd_vs, plain_fs)


def test_uniforms_beyond_the_varying_budget_stay_uniforms(ctx, monkeypatch):
    many = "".join(f"uniform vec4 u_v{i};\n" for i in range(40))
    body = " + ".join(f"u_v{i}" for i in range(40))
    _files(monkeypatch, {"many.frag.glsl": many + f"out vec4 c;\nvoid main() {{ c = {body}; }}\n"})
    vs, fs = shaders.flat_uniforms(shaders.load_source("fullscreen.vert.glsl")[0],
                                   shaders.load_source("many.frag.glsl")[0])
    assert fs.count("flat in vec4") == shaders.FLAT_LOCATIONS
    assert fs.count("uniform vec4") == 40 - shaders.FLAT_LOCATIONS
    # it links (the budget follows the context's varying limit) and every value arrives
    prog = shaders.build_program(ctx, "fullscreen.vert.glsl", "many.frag.glsl", flat=True)
    assert 0 < shaders._flat_budget(ctx) <= ctx.info["GL_MAX_VARYING_VECTORS"] - 1
    target = ctx.texture((4, 4), 4, dtype="f4")
    fbo = ctx.framebuffer([target])
    vao = ctx.vertex_array(prog, [])
    try:
        for i in range(40):
            prog[f"u_v{i}"].value = (float(i), 1.0, 0.0, 0.5)
        fbo.use()
        vao.render(vertices=3)
        got = np.frombuffer(target.read(), np.float32).reshape(4, 4, 4)
        assert np.allclose(got, (sum(range(40)), 40.0, 0.0, 20.0))
    finally:
        for o in (vao, fbo, target, prog):
            o.release()


def test_compile_errors_keep_their_file_and_line(ctx, monkeypatch):
    _files(monkeypatch, {"broken.frag.glsl": (
        '#include "inc_depth.glsl"\nuniform float u_x;\nuniform vec2 u_y;\nout vec4 c;\n'
        'void main() {\n    c = vec4(u_x, u_y, undefined_thing);\n}\n')})
    with pytest.raises(shaders.ShaderError) as info:
        shaders.build_program(ctx, "fullscreen.vert.glsl", "broken.frag.glsl", flat=True)
    assert "broken.frag.glsl:6" in str(info.value)


def test_the_pipeline_renders_the_same_image_with_flat_uniforms(ctx):
    """Every full-screen pass of a frame with all effects on, motion blur included (a turn),
    built both ways: the images are identical."""
    house = load_scene(str(HOUSE), LoadOptions(use_cache=False))
    camera = default_exterior_camera(house)
    previous = Camera(position_m=camera.position_m.copy(), yaw_deg=camera.yaw_deg + 0.5,
                      pitch_deg=camera.pitch_deg, fov_y_deg=camera.fov_y_deg)
    images = []
    for flat in (False, True):
        FullscreenProgram.FLAT_UNIFORMS = flat
        r = Renderer(ctx, RenderOptions(motion_blur=True))
        try:
            r.set_scene(house)
            r.render(previous, (160, 90))
            r.render(camera, (160, 90))
            r.pass_named("motion_blur").previous_camera = previous
            stats = r.render(camera, (160, 90))
            images.append(r.read_aov("beauty").astype(np.int32))
        finally:
            FullscreenProgram.FLAT_UNIFORMS = True
            r.release()
        assert {"ssao", "ssao_blur", "lighting", "motion_blur"} <= set(stats.passes_run)
    imgcheck.assert_close(images[1], images[0], 0, "flat_uniforms_pipeline")


@pytest.mark.parametrize("fragment, defines", [
    ("lighting.frag.glsl", {"HAS_SHADOWS": 1, "TONEMAP": 1, "AO_HALF": 1, "GLASS": 1,
                            "SURFACES_ONLY": 1}),
    ("motion_blur.frag.glsl", {"SAMPLES": 16, "WITH_FXAA": 1}),
    ("ssao.frag.glsl", None), ("ssao_blur.frag.glsl", {"HALF_GRID": 1, "TAP_LO": -1, "TAP_HI": 2}),
    ("fxaa.frag.glsl", None)])
def test_the_shipped_passes_link_within_the_smallest_varying_budget(ctx, fragment, defines):
    """GL 3.3 promises 15 varying vec4s: with 11 of them for moved uniforms every full-screen
    shader still links (the rest stay uniforms)."""
    vs, fs = shaders.flat_uniforms(shaders.load_source("fullscreen.vert.glsl", defines)[0],
                                   shaders.load_source(fragment, defines)[0], budget=11)
    assert "flat in" in fs
    ctx.program(vertex_shader=vs, fragment_shader=fs).release()

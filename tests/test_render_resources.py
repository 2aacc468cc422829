"""GL object ownership, the frame graph's culling and ordering, shader includes and errors,
context creation errors."""

from __future__ import annotations

import numpy as np
import pytest

import imgcheck
from imgcheck import quad, scene_of
from archwalk.camera import Camera
from archwalk.errors import EnvironmentProblem
from archwalk.render import context as context_module
from archwalk.render import shaders
from archwalk.render.framegraph import FrameGraph, ResourceDesc
from archwalk.render.options import RenderOptions
from archwalk.render.passes.base import RenderPass
from archwalk.render.renderer import Renderer
from archwalk.scene import AlphaMode, Material, Texture

FACTORIES = ("buffer", "texture", "depth_texture", "framebuffer", "program", "vertex_array",
             "simple_vertex_array", "renderbuffer", "depth_renderbuffer", "sampler")



class Recorder:
    """Wraps the context's factory methods and records every object they create."""

    def __init__(self, ctx, monkeypatch):
        self.created = []
        for name in FACTORIES:
            original = getattr(ctx, name)

            def wrapper(*args, _original=original, **kwargs):
                obj = _original(*args, **kwargs)
                self.created.append(obj)
                return obj
            monkeypatch.setattr(ctx, name, wrapper)

    def alive(self):
        import moderngl

        return [o for o in self.created if not isinstance(o.mglo, moderngl.InvalidObject)]


def busy_scene():
    tex = Texture("t", np.full((8, 8, 4), 200, np.uint8))
    return scene_of([
        ("ground", [quad((0, 0, 0), (50, 0, 0), (0, 0, -50), 0)]),
        ("poster", [quad((0, 1, -5), (1, 0, 0), (0, 1, 0), 1)]),
        ("glass", [quad((0, 1, -3), (1, 0, 0), (0, 1, 0), 2, uv=False)]),
    ], [Material("g", (0.3, 0.3, 0.3, 1)), Material("p", (1, 1, 1, 1), base_color_texture=tex),
        Material("glass", (0.5, 0.6, 0.7, 0.3), alpha_mode=AlphaMode.BLEND)])


def test_every_gl_object_is_released(ctx, monkeypatch):
    rec = Recorder(ctx, monkeypatch)
    for _ in range(2):
        r = Renderer(ctx, RenderOptions())
        r.set_scene(busy_scene())
        r.render(Camera(position_m=[0, 1.7, 0]), (96, 64))
        r.set_scene(busy_scene())                 # replacing a scene frees the old one
        r.render(Camera(position_m=[0, 1.7, 0]), (64, 48), profile=True)
        for name in ("beauty", "depth", "id", "normal", "albedo"):
            r.read_aov(name)
        r.render(Camera(position_m=[0, 1.7, 0]), (80, 60), output="id")
        r.object_at(1, 1)
        assert len(rec.alive()) > 10              # it did create objects ...
        r.release()
        leaked = rec.alive()
        assert not leaked, f"not released: {[type(o).__name__ for o in leaked]}"
    kinds = {type(o).__name__ for o in rec.created}
    assert {"Buffer", "Texture", "Framebuffer", "Program", "VertexArray"} <= kinds


def test_set_scene_releases_the_previous_scene(ctx, monkeypatch):
    r = Renderer(ctx, RenderOptions())
    rec = Recorder(ctx, monkeypatch)
    try:
        r.set_scene(busy_scene())
        first = list(rec.alive())
        assert first
        r.set_scene(busy_scene())
        import moderngl
        assert all(isinstance(o.mglo, moderngl.InvalidObject) for o in first)
        r.set_scene(None)
        assert not rec.alive()
    finally:
        r.release()


class _Probe(RenderPass):
    def __init__(self, ctx, name, reads, writes, log, active=True):
        super().__init__(ctx)
        self.name, self.reads, self.writes, self.log, self._active = name, reads, writes, log, active

    def active(self, frame):
        return self._active

    def render(self, frame, graph):
        for d in self.writes:
            graph.texture(d.name)
        self.log.append(self.name)


def test_frame_graph_culls_orders_and_sizes(ctx):
    log = []
    g = FrameGraph(ctx)
    g.add_pass(_Probe(ctx, "a", (), (ResourceDesc("x", "rgba16f"),), log))
    g.add_pass(_Probe(ctx, "b", ("x",), (ResourceDesc("half", "r8", "half"),), log))
    g.add_pass(_Probe(ctx, "c", ("x",), (ResourceDesc("y", "rgba8"),), log))
    g.add_pass(_Probe(ctx, "d", ("y",), (ResourceDesc("y", "rgba8"),), log, active=False))
    g.add_pass(_Probe(ctx, "e", ("y", "x"), (ResourceDesc("y", "rgba8"),), log))
    try:
        g.set_size((101, 51))
        plan = g.compile(["y"], frame=None)
        assert [p.name for p in plan.run] == ["a", "c", "e"]
        assert plan.skipped == {"b": "output not needed", "d": "nothing to do this frame"}
        g.execute(plan, None)
        assert log == ["a", "c", "e"] and g.produced == {"x", "y"}
        plan = g.compile(["half"], frame=None)
        assert [p.name for p in plan.run] == ["a", "b"]
        g.execute(plan, None)
        assert g.texture("half").size == (51, 26)   # rounded up
        tex = g.texture("x")
        assert g.texture("x") is tex                  # kept across frames
        g.set_size((64, 64))
        assert g.texture("x") is not tex and g.texture("x").size == (64, 64)
        g.passes[2].enabled = False
        with pytest.raises(ValueError, match="producing pass is disabled"):
            g.compile(["y"], frame=None)
        with pytest.raises(ValueError, match="no pass writes"):
            g.compile(["nothing"], frame=None)
        # optional reads: used when produced, no error when not
        opt = _Probe(ctx, "g", (), (ResourceDesc("z", "rgba8"),), log)
        opt.optional_reads = ("ao",)
        g.add_pass(opt)
        plan = g.compile(["z"], frame=None)
        assert [p.name for p in plan.run] == ["g"]
        g.passes.insert(len(g.passes) - 1, _Probe(ctx, "ssao", ("x",), (ResourceDesc("ao", "r8", "half"),), log))
        plan = g.compile(["z"], frame=None)
        assert [p.name for p in plan.run] == ["a", "ssao", "g"]
        g.passes[-2].enabled = False
        assert [p.name for p in g.compile(["z"], frame=None).run] == ["g"]
        with pytest.raises(ValueError, match="redeclares"):
            g.add_pass(_Probe(ctx, "f", (), (ResourceDesc("x", "rgba8"),), log))
            g.descs()
    finally:
        g.release()


def test_shader_includes_are_expanded_once_and_cycles_fail(monkeypatch):
    files = {"main.glsl": '#include "a.glsl"\n#include "b.glsl"\nvoid main() {}\n',
             "a.glsl": '#include "b.glsl"\nfloat a() { return b(); }\n',
             "b.glsl": "float b() { return 1.0; }\n",
             "loop.glsl": '#include "loop2.glsl"\n', "loop2.glsl": '#include "loop.glsl"\n'}

    def fake_read(name):
        if name not in files:
            raise shaders.ShaderError(f"shader file {name!r} not found")
        return files[name]
    monkeypatch.setattr(shaders, "read_shader_file", fake_read)
    text, names = shaders.load_source("main.glsl", {"FOO": 1})
    assert text.startswith("#version 330 core\n#define FOO 1\n")
    assert text.count("float b()") == 1 and names == ["main.glsl", "a.glsl", "b.glsl"]
    assert text.index("float b()") < text.index("float a()") < text.index("void main")
    with pytest.raises(shaders.ShaderError, match="cycle"):
        shaders.load_source("loop.glsl")
    with pytest.raises(shaders.ShaderError, match="not found"):
        shaders.load_source("missing.glsl")


def test_compile_errors_name_the_file(ctx, monkeypatch):
    real = shaders.read_shader_file

    def fake_read(name):
        if name == "broken.frag.glsl":
            return '#include "inc_color.glsl"\nout vec4 c;\nvoid main() {\n    c = vec4(undefined_thing);\n}\n'
        return real(name)
    monkeypatch.setattr(shaders, "read_shader_file", fake_read)
    with pytest.raises(shaders.ShaderError) as info:
        shaders.build_program(ctx, "fullscreen.vert.glsl", "broken.frag.glsl")
    assert "broken.frag.glsl:4" in str(info.value)


def test_all_shipped_shaders_build(ctx):
    for frag in ("lighting.frag.glsl", "tonemap.frag.glsl", "present.frag.glsl"):
        shaders.build_program(ctx, "fullscreen.vert.glsl", frag).release()
    for frag in ("gbuffer.frag.glsl", "glass.frag.glsl", "depth_only.frag.glsl"):
        for defines in (None, {"HAS_TEXTURE": 1}):
            shaders.build_program(ctx, "mesh.vert.glsl", frag, defines).release()


def test_context_failures_become_environment_problems(monkeypatch):
    import moderngl

    def no_egl(**kwargs):
        raise Exception("eglGetDisplay failed")
    monkeypatch.setattr(moderngl, "create_standalone_context", no_egl)
    with pytest.raises(EnvironmentProblem, match="no EGL/OpenGL 3.3 driver found.*apt-get install"):
        context_module.create_offscreen_context()

    class OldContext:
        version_code = 310
        info = {"GL_VERSION": "3.1 Mesa", "GL_RENDERER": "old"}
        released = False

        def release(self):
            OldContext.released = True
    monkeypatch.setattr(moderngl, "create_standalone_context", lambda **kw: OldContext())
    with pytest.raises(EnvironmentProblem, match="older than the 3.3"):
        context_module.create_offscreen_context()
    assert OldContext.released

    def no_current(**kwargs):
        raise Exception("cannot detect OpenGL context")
    monkeypatch.setattr(moderngl, "create_context", no_current)
    with pytest.raises(EnvironmentProblem, match="window's OpenGL context"):
        context_module.wrap_current_context()


@pytest.mark.parametrize("renderer, software", [
    ("llvmpipe (LLVM 15.0.6, 256 bits)", True), ("softpipe", True),
    ("Google SwiftShader", True), ("NVIDIA H100 80GB HBM3/PCIe/SSE2", False),
    ("AMD Radeon RX 7900 XTX (radeonsi, navi31, LLVM 15.0.6)", False), ("", False)])
def test_software_rasterisers_are_told_from_gpus_by_the_renderer_string(renderer, software):
    class Info:
        info = {"GL_RENDERER": renderer}
    assert context_module.is_software_rasteriser(Info()) is software


def test_this_machines_llvmpipe_context_is_a_software_rasteriser(ctx):
    if "llvmpipe" not in ctx.info["GL_RENDERER"].lower():
        pytest.skip("not llvmpipe")
    assert context_module.is_software_rasteriser(ctx)


def window_check() -> None:
    """Runs in a child process (see below): a hidden glfw window's GLX context, wrapped,
    rendered into and presented to.  A child process, because a thread that has an EGL
    context current cannot make a GLX one current (X error BadAccess in glXMakeCurrent)."""
    import glfw

    assert glfw.init(), "glfw could not start on Xvfb"
    try:
        glfw.window_hint(glfw.VISIBLE, glfw.FALSE)
        glfw.window_hint(glfw.CONTEXT_VERSION_MAJOR, 3)
        glfw.window_hint(glfw.CONTEXT_VERSION_MINOR, 3)
        glfw.window_hint(glfw.OPENGL_PROFILE, glfw.OPENGL_CORE_PROFILE)
        glfw.window_hint(glfw.OPENGL_FORWARD_COMPAT, True)
        window = glfw.create_window(64, 48, "wrap test", None, None)
        assert window, "no GL 3.3 window on Xvfb"
        glfw.make_context_current(window)
        wrapped = context_module.wrap_current_context()
        assert wrapped.version_code >= 330
        r = Renderer(wrapped, RenderOptions())
        assert r.reversed_z_available          # glClipControl found through GLX too
        r.set_scene(busy_scene())
        r.render(Camera(position_m=[0, 1.7, 0]), (64, 48))
        r.present(wrapped.screen, (0, 0, 64, 48))
        shown = np.frombuffer(wrapped.screen.read(components=3), np.uint8).reshape(48, 64, 3)[::-1]
        imgcheck.assert_close(shown, r.read_aov("beauty"), 0, "window_present")
        r.release()
        glfw.destroy_window(window)
    finally:
        glfw.terminate()
    print("WINDOW-OK")


@pytest.mark.window
def test_wrap_current_context_adopts_a_window_context(xvfb_display, subprocess_env, repo_root):
    import subprocess
    import sys

    pytest.importorskip("glfw")
    env = dict(subprocess_env, DISPLAY=xvfb_display)
    env["PYTHONPATH"] = str(repo_root / "tests") + ":" + env["PYTHONPATH"]
    proc = subprocess.run([sys.executable, "-c", "import test_render_resources as t; t.window_check()"],
                          env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and "WINDOW-OK" in proc.stdout, proc.stdout + proc.stderr


def test_extension_lines_of_includes_come_right_after_the_version(monkeypatch):
    # GLSL wants #extension before any other code: an included file's line moves up, once
    files = {"main.glsl": 'uniform float u;\n#include "a.glsl"\n#include "b.glsl"\nvoid main() {}\n',
             "a.glsl": "#extension GL_ARB_texture_gather : enable\nfloat a() { return 1.0; }\n",
             "b.glsl": "  #extension GL_ARB_texture_gather : enable\nfloat b() { return 2.0; }\n"}
    monkeypatch.setattr(shaders, "read_shader_file", lambda name: files[name])
    text, _ = shaders.load_source("main.glsl", {"FOO": 1})
    assert text.startswith("#version 330 core\n#extension GL_ARB_texture_gather : enable\n"
                           "#define FOO 1\n")
    assert text.count("#extension") == 1
    # the line numbers of the files stay theirs: the moved line leaves an empty one
    lines = text.splitlines()
    a_start = lines.index("#line 1 1")
    assert lines[a_start + 1] == "" and lines[a_start + 2].startswith("float a()")

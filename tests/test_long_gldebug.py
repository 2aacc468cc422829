"""GL errors in debug mode (ARCHWALK_DEBUG=1): the frame graph reads the GL error flags after
every pass and raises an error naming the pass; with debug off it reads nothing."""

from __future__ import annotations

import pytest

from archwalk.camera import Camera
from archwalk.render import gldebug
from archwalk.render.framegraph import FrameGraph, ResourceDesc
from archwalk.render.options import RenderOptions
from archwalk.render.passes.base import RenderPass
from archwalk.render.renderer import Renderer
from test_render_resources import busy_scene

GL_INVALID_ENUM = "GL_INVALID_ENUM"
NOT_A_CAPABILITY = 0x1234     # glEnable of this is GL_INVALID_ENUM: no such capability



class _Clean(RenderPass):
    name = "clean"
    writes = (ResourceDesc("a", "rgba8"),)

    def render(self, frame, graph):
        fbo = graph.framebuffer(["a"])
        fbo.use()
        fbo.clear(0.1, 0.2, 0.3, 1.0)


class _Broken(RenderPass):
    """Makes a real GL error through moderngl: glEnable with an enum that is no capability."""

    name = "broken_on_purpose"
    reads = ("a",)
    writes = (ResourceDesc("b", "rgba8"),)

    def render(self, frame, graph):
        graph.framebuffer(["b"]).use()
        self.ctx.enable_direct(NOT_A_CAPABILITY)


def _graph(ctx):
    g = FrameGraph(ctx)
    g.add_pass(_Clean(ctx))
    g.add_pass(_Broken(ctx))
    g.set_size((8, 8))
    return g


def test_debug_mode_names_the_pass_that_made_the_error(ctx, monkeypatch):
    assert ctx.error == "GL_NO_ERROR"
    monkeypatch.setenv("ARCHWALK_DEBUG", "1")
    g = _graph(ctx)
    try:
        assert g.debug
        with pytest.raises(gldebug.GLError) as info:
            g.execute(g.compile(["b"], frame=None), None)
        assert info.value.where == "render pass 'broken_on_purpose'"
        assert info.value.errors == [GL_INVALID_ENUM]
        assert "GL_INVALID_ENUM" in str(info.value) and "broken_on_purpose" in str(info.value)
        assert ctx.error == "GL_NO_ERROR"     # the check read (cleared) the flag
        # the clean pass alone passes the check
        g.execute(g.compile(["a"], frame=None), None)
    finally:
        g.release()


def test_debug_mode_does_not_blame_a_pass_for_earlier_errors(ctx, monkeypatch):
    monkeypatch.setenv("ARCHWALK_DEBUG", "1")
    g = _graph(ctx)
    try:
        ctx.enable_direct(NOT_A_CAPABILITY)       # outside the graph
        with pytest.raises(gldebug.GLError) as info:
            g.execute(g.compile(["a"], frame=None), None)
        assert "before the frame graph" in info.value.where
        assert ctx.error == "GL_NO_ERROR"
    finally:
        g.release()


def test_debug_off_checks_nothing(ctx, monkeypatch):
    monkeypatch.delenv("ARCHWALK_DEBUG", raising=False)
    g = _graph(ctx)
    try:
        assert not g.debug
        g.execute(g.compile(["b"], frame=None), None)     # no exception ...
        assert ctx.error == GL_INVALID_ENUM               # ... and the flag was not read
        assert ctx.error == "GL_NO_ERROR"
        # the flag is read when the graph is made, not per frame
        monkeypatch.setenv("ARCHWALK_DEBUG", "1")
        g.execute(g.compile(["b"], frame=None), None)
        assert ctx.error == GL_INVALID_ENUM
    finally:
        g.release()


@pytest.mark.parametrize("value, on", [("1", True), ("yes", True), ("", False), ("0", False),
                                       ("off", False), ("False", False)])
def test_debug_flag_values(value, on):
    assert gldebug.debug_enabled({"ARCHWALK_DEBUG": value}) is on
    assert gldebug.debug_enabled({}) is False


def test_the_real_pipeline_is_clean_in_debug_mode(ctx, monkeypatch):
    """Every shipped pass with every effect on (and motion blur active) raises no GL error."""
    monkeypatch.setenv("ARCHWALK_DEBUG", "1")
    opts = RenderOptions(motion_blur=True, ssao=True, fxaa=True, shadows=True,
                         shadow_map_size=512)
    r = Renderer(ctx, opts)
    try:
        assert r.graph.debug
        r.set_scene(busy_scene())
        r.render(Camera(position_m=[0, 1.7, 0]), (64, 48))
        stats = r.render(Camera(position_m=[0.3, 1.7, 0], yaw_deg=5.0), (64, 48))
        assert "motion_blur" in stats.passes_run and "ssao" in stats.passes_run
        for name in ("beauty", "depth", "id", "normal", "albedo", "ao"):
            r.read_aov(name)
        gldebug.check_gl_error(ctx, "reading the AOVs back")
    finally:
        r.release()

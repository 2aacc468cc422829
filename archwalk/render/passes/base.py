"""The pass interface and the shared full-screen triangle.

A pass declares ``name``, ``reads`` (resource names), ``optional_reads`` (used when produced this
frame: check ``graph.available(name)``) and ``writes`` (`ResourceDesc`s), and implements
``render(frame, graph)`` — getting its textures and framebuffers from the graph.
``enabled`` switches it off by choice; ``active(frame)`` says whether this frame needs it.
Adding a pass = a subclass here + its GLSL file + one `FrameGraph.add_pass` call.
"""

from __future__ import annotations

from archwalk.render.frame import set_uniforms
from archwalk.render.shaders import build_program


class RenderPass:
    name: str = ""
    reads: tuple[str, ...] = ()
    optional_reads: tuple[str, ...] = ()
    writes: tuple = ()

    def __init__(self, ctx):
        self.ctx = ctx
        self.enabled = True

    def active(self, frame) -> bool:
        """False when this frame gives the pass nothing to do (it is then skipped)."""
        return True

    def set_size(self, size: tuple[int, int]) -> None:
        """Frame size changed (the graph reallocates the textures; passes keep what they own)."""

    def render(self, frame, graph) -> None:
        raise NotImplementedError

    def release(self) -> None:
        """Free what the pass itself created (programs, vertex arrays)."""


class FullscreenProgram:
    """A fragment shader run once per pixel over one oversized triangle (no vertex buffer).
    Its plain uniforms reach it as flat varyings (`archwalk.render.shaders.flat_uniforms`:
    the same values, cheaper per pixel on llvmpipe); ``FLAT_UNIFORMS = False`` before building
    turns that off (benchmarks/bench_flat_uniforms.py compares the two)."""

    FLAT_UNIFORMS = True

    def __init__(self, ctx, fragment: str, defines: dict | None = None):
        self.ctx = ctx
        self.program = build_program(ctx, "fullscreen.vert.glsl", fragment, defines,
                                     flat=self.FLAT_UNIFORMS)
        self.vao = ctx.vertex_array(self.program, [])

    def draw(self, fbo, textures: dict | None = None, uniforms: dict | None = None,
             viewport: tuple[int, int, int, int] | None = None,
             depth_func: str | None = None, depth_write: bool = False) -> None:
        """Draw into ``fbo``; ``textures`` maps sampler uniform names to textures.  With
        ``depth_func`` the triangle (at clip z ``u_far_clip_z``, default 0) is depth-tested
        against ``fbo``'s depth attachment, which it writes only with ``depth_write``."""
        fbo.use()
        if viewport is not None:
            self.ctx.viewport = viewport
        for unit, (name, tex) in enumerate((textures or {}).items()):
            tex.use(location=unit)
            if name in self.program:
                self.program[name].value = unit
        set_uniforms(self.program, uniforms or {})
        self.ctx.disable(self.ctx.DEPTH_TEST | self.ctx.CULL_FACE | self.ctx.BLEND)
        if depth_func is not None:
            fbo.depth_mask = depth_write
            self.ctx.enable(self.ctx.DEPTH_TEST)
            self.ctx.depth_func = depth_func
        self.vao.render(self.ctx.TRIANGLES, vertices=3)

    def release(self) -> None:
        self.vao.release()
        self.program.release()


class FullscreenPass(RenderPass):
    """A pass that is one `FullscreenProgram` reading ``reads`` as samplers ``u_<name>``."""

    fragment: str = ""

    def __init__(self, ctx):
        super().__init__(ctx)
        self.fullscreen = FullscreenProgram(ctx, self.fragment)

    def uniforms(self, frame) -> dict:
        return {}

    def render(self, frame, graph) -> None:
        fbo = graph.framebuffer([d.name for d in self.writes])
        textures = {f"u_{name}": graph.texture(name) for name in self.reads}
        values = frame.common_uniforms()
        values.update(self.uniforms(frame))
        self.fullscreen.draw(fbo, textures, values)

    def release(self) -> None:
        self.fullscreen.release()

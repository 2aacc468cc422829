"""The pass interface and the shared full-screen triangle.

Each frame the graph calls ``setup(frame, builder)``: the pass declares what it reads and
writes (`archwalk.render.framegraph.PassBuilder`), from ``frame`` and ``frame.options`` — a
pass keeps no copy of the options — and says ``builder.skip(reason)`` when the frame gives it
nothing to do.  If it runs, ``execute(frame, graph)`` draws, getting its textures and
framebuffers from the graph (``graph.declaration(self)`` holds what it declared, with the LDR
chain's names filled in).

A pass whose reads and writes never change may list them as ``reads``, ``optional_reads`` and
``writes`` (`ResourceDesc`s) and use ``enabled`` / ``active(frame)``: the default `setup`
declares those.  Adding a pass = a subclass + its GLSL file + one line in the renderer's
``PIPELINE`` (docs/architecture.md, "How to add a render pass").
"""

from __future__ import annotations

from archwalk.render.frame import set_uniforms
from archwalk.render.shaders import build_program


class RenderPass:
    name: str = ""
    # a pass with fixed reads and writes may list them here instead of declaring in `setup`
    reads: tuple[str, ...] = ()
    optional_reads: tuple[str, ...] = ()
    writes: tuple = ()
    # True: draws with GL's default clip depth range even while the frame uses reversed-Z
    # (the shadow map's projection is made for it)
    gl_default_clip: bool = False

    def __init__(self, ctx):
        self.ctx = ctx
        self.enabled = True

    def setup(self, frame, builder) -> None:
        """Declare this frame's reads and writes on ``builder``; the default declares the
        class's fixed lists and skips the pass when it is not ``enabled`` or not `active`."""
        for name in self.reads:
            builder.read(name)
        for name in self.optional_reads:
            builder.read_optional(name)
        for d in self.writes:
            builder.write(d.name, d.format, d.size)
        if not self.enabled:
            builder.skip("disabled")
        elif not self.active(frame):
            builder.skip("nothing to do this frame")

    def active(self, frame) -> bool:
        """For the default `setup`: False when this frame gives the pass nothing to do."""
        return True

    def wants_another_frame(self) -> bool:
        """True when the pass's output would change in another frame of the same view (its
        state still changes over time: auto exposure adapting); asked after frames it ran in."""
        return False

    def set_size(self, size: tuple[int, int]) -> None:
        """Frame size changed (the graph reallocates the textures; passes keep what they own)."""

    def execute(self, frame, graph) -> None:
        """Draw this frame (only called when the graph runs the pass); a pass may implement
        ``render(frame, graph)`` instead."""
        self.render(frame, graph)

    def render(self, frame, graph) -> None:
        raise NotImplementedError(f"pass {self.name!r} implements neither execute nor render")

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
    """A pass that is one `FullscreenProgram`: each resource it reads is sampler ``u_<name>``,
    the LDR chain's image before it ``u_source``; it writes what it declared."""

    fragment = ""      # a file of archwalk/shaders, or a pathlib.Path to one elsewhere

    def __init__(self, ctx):
        super().__init__(ctx)
        self.fullscreen = FullscreenProgram(ctx, self.fragment)

    def uniforms(self, frame) -> dict:
        return {}

    def execute(self, frame, graph) -> None:
        d = graph.declaration(self)
        fbo = graph.framebuffer([w.name for w in d.writes])
        textures = {f"u_{name}": graph.texture(name) for name in d.reads
                    if name != d.chain_source}
        if d.chain_source is not None:
            textures["u_source"] = graph.texture(d.chain_source)
        values = frame.common_uniforms()
        values.update(self.uniforms(frame))
        self.fullscreen.draw(fbo, textures, values)

    def release(self) -> None:
        self.fullscreen.release()

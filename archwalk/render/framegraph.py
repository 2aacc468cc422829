"""A small frame graph: passes declare the named resources they read and write; the graph
culls what the requested output does not need, allocates the textures, and runs the rest.

* **Order** is the order passes were added (like Filament's builder): a pass may read only what
  an earlier pass wrote, and may read *and* write a resource to modify it in place.
* **Culling** walks backwards from the sink(s): a pass runs when it is active and writes
  something still needed; what it reads becomes needed.  A pass that is disabled, inactive
  this frame (e.g. glass with no glass in the scene) or whose outputs nobody reads is skipped.
  A running pass may leave out those of its outputs nobody reads (`output_needed`: the
  G-buffer's object ids); only the outputs read count as produced.
  ``optional_reads`` are used when some pass produces them this frame (ask `available`) and are
  no error when none does — e.g. lighting reads "ao" only while an SSAO pass is enabled.
* **Resources** are textures described by a `ResourceDesc` (format + size class).  Each name keeps
  its texture across frames (no per-frame allocation) until the frame size or its description
  changes; framebuffers are cached by their attachments.  There is no aliasing between
  resources, so every texture of the last frame can be read back afterwards (AOVs).
* **Debug** (``ARCHWALK_DEBUG=1``, read once when the graph is made): the GL error flags are read
  before the first pass and after every pass, and a set flag raises `gldebug.GLError` naming the
  pass (`archwalk.render.gldebug`).  Off, nothing is checked.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from archwalk.render.gldebug import check_gl_error, debug_enabled, default_framebuffer
from archwalk.render.gldebug import release_framebuffer, unbind_released_framebuffer

# name -> (components, moderngl dtype, GL internal format or None for moderngl's default);
# "depth" is a depth texture (float32 where supported).  "srgba8" stores sRGB-encoded bytes:
# with GL_FRAMEBUFFER_SRGB enabled the GPU encodes on write (and blends in linear), and every
# fetch decodes — cheaper than pow() in a shader on llvmpipe, dearer than a plain RGBA8 target.
FORMATS = {
    "rgba8": (4, "f1", None),
    "srgba8": (4, "f1", 0x8C43),     # GL_SRGB8_ALPHA8
    "rgba16f": (4, "f2", None),
    "rgba32f": (4, "f4", None),
    "rg16f": (2, "f2", None),
    "r16f": (1, "f2", None),
    "r8": (1, "f1", None),
    "r32ui": (1, "u4", None),
    "depth": (1, "depth", None),
}
SIZE_DIVISORS = {"full": 1, "half": 2, "quarter": 4}


@dataclass(frozen=True)
class ResourceDesc:
    """A texture a pass writes: ``format`` a key of FORMATS, ``size`` "full" / "half" / "quarter"
    of the frame (rounded up)."""

    name: str
    format: str
    size: str = "full"

    def __post_init__(self):
        if self.format not in FORMATS:
            raise ValueError(f"resource {self.name!r}: unknown format {self.format!r}")
        if self.size not in SIZE_DIVISORS:
            raise ValueError(f"resource {self.name!r}: unknown size class {self.size!r}")

    def pixels(self, frame_size: tuple[int, int]) -> tuple[int, int]:
        k = SIZE_DIVISORS[self.size]
        return (max(1, -(-frame_size[0] // k)), max(1, -(-frame_size[1] // k)))


@dataclass
class Plan:
    run: list = field(default_factory=list)            # passes, in order
    skipped: dict = field(default_factory=dict)        # pass name -> why
    outputs: dict = field(default_factory=dict)        # pass name -> the writes someone reads


class FrameGraph:
    """Owns every texture and framebuffer the passes render into."""

    def __init__(self, ctx, float_depth=None):
        """``float_depth``: callable(texture) that gives a depth texture float32 storage, or None."""
        self.ctx = ctx
        self.passes: list = []
        self._float_depth = float_depth
        self._size: tuple[int, int] | None = None
        self._textures: dict[str, tuple[ResourceDesc, object]] = {}
        self._fbos: dict[tuple, object] = {}
        self.produced: set[str] = set()   # resources written by the last `execute`
        self._plan_outputs: dict = {}
        self.debug = debug_enabled()      # once: no environment lookup per frame
        # bound while a framebuffer is released (see gldebug.release_framebuffer)
        self._default_fbo = default_framebuffer(ctx)

    # -- building ------------------------------------------------------------------------
    def add_pass(self, render_pass) -> None:
        names = {p.name for p in self.passes}
        if render_pass.name in names:
            raise ValueError(f"two passes named {render_pass.name!r}")
        self.passes.append(render_pass)

    def descs(self) -> dict[str, ResourceDesc]:
        """Every resource any pass writes; a resource written twice must keep its description."""
        out: dict[str, ResourceDesc] = {}
        for p in self.passes:
            for d in p.writes:
                if d.name in out and out[d.name] != d:
                    raise ValueError(f"pass {p.name!r} redeclares {d.name!r} as {d} "
                                     f"(was {out[d.name]})")
                out[d.name] = d
        return out

    def compile(self, sinks, frame) -> Plan:
        """Which passes run this frame to produce ``sinks`` (names of resources)."""
        descs = self.descs()
        missing = [s for s in sinks if s not in descs]
        if missing:
            raise ValueError(f"no pass writes {missing} (outputs: {sorted(descs)})")
        needed = set(sinks)
        wanted = set()        # optional reads: produced if some enabled pass can
        plan = Plan()
        for p in reversed(self.passes):
            outputs = {d.name for d in p.writes}
            if not outputs & (needed | wanted):
                plan.skipped[p.name] = "output not needed"
                continue
            if not p.enabled:
                plan.skipped[p.name] = "disabled"
                continue
            if not p.active(frame):
                plan.skipped[p.name] = "nothing to do this frame"
                continue
            plan.run.append(p)
            plan.outputs[p.name] = outputs & (needed | wanted)
            needed -= outputs - set(p.reads)
            wanted -= outputs
            needed |= set(p.reads)
            wanted |= set(getattr(p, "optional_reads", ())) - needed
        if needed:
            raise ValueError(f"nothing produces {sorted(needed)} for {list(sinks)}: "
                             "a producing pass is disabled")
        plan.run.reverse()
        plan.skipped = {p.name: plan.skipped[p.name] for p in self.passes if p.name in plan.skipped}
        return plan

    def available(self, name: str) -> bool:
        """During `execute`: whether a pass that ran earlier this frame wrote ``name``."""
        return name in self.produced

    def output_needed(self, render_pass, name: str) -> bool:
        """During `execute`: whether a later pass or the frame's sinks read ``render_pass``'s
        output ``name`` — a pass may then leave it unwritten (the G-buffer's object ids)."""
        return name in self._plan_outputs.get(render_pass.name, ())

    # -- resources -----------------------------------------------------------------------
    def set_size(self, size: tuple[int, int]) -> None:
        """Frame size in pixels; a change drops every texture (reallocated on first use)."""
        size = (int(size[0]), int(size[1]))
        if size != self._size:
            self._drop_resources()
            self._size = size
            for p in self.passes:
                p.set_size(size)

    def invalidate(self) -> None:
        """Drop every texture and framebuffer (reallocated on first use)."""
        self._drop_resources()

    @property
    def size(self) -> tuple[int, int] | None:
        return self._size

    def _create(self, desc: ResourceDesc):
        w, h = desc.pixels(self._size)
        components, dtype, internal_format = FORMATS[desc.format]
        if dtype == "depth":
            tex = self.ctx.depth_texture((w, h))
            if self._float_depth is not None:
                self._float_depth(tex)
            tex.compare_func = ""     # sampled as a value, not a shadow comparison
        else:
            tex = self.ctx.texture((w, h), components, dtype=dtype, internal_format=internal_format)
        tex.filter = (self.ctx.NEAREST, self.ctx.NEAREST)
        tex.repeat_x = tex.repeat_y = False
        return tex

    def texture(self, name: str):
        """The texture of resource ``name`` at the current frame size."""
        if self._size is None:
            raise RuntimeError("FrameGraph.set_size was not called")
        desc = self.descs()[name]
        entry = self._textures.get(name)
        if entry is None or entry[0] != desc:
            if entry is not None:
                self._forget_fbos(entry[1])
                entry[1].release()
            self._textures[name] = (desc, self._create(desc))
        return self._textures[name][1]

    def framebuffer(self, color: tuple[str, ...] | list[str], depth: str | None = None):
        """A cached framebuffer with these resources attached (colour in location order)."""
        key = (tuple(color), depth)
        textures = [self.texture(n) for n in color]
        depth_tex = self.texture(depth) if depth else None
        glos = tuple(t.glo for t in textures) + ((depth_tex.glo,) if depth_tex else ())
        cached = self._fbos.get(key)
        if cached is None or cached[0] != glos:
            if cached is not None:
                release_framebuffer(self.ctx, cached[1], self._default_fbo)
            unbind_released_framebuffer(self.ctx, self._default_fbo)
            fbo = self.ctx.framebuffer(color_attachments=textures, depth_attachment=depth_tex)
            self._fbos[key] = (glos, fbo, set(glos))
        return self._fbos[key][1]

    def _forget_fbos(self, texture) -> None:
        for key in [k for k, v in self._fbos.items() if texture.glo in v[2]]:
            release_framebuffer(self.ctx, self._fbos.pop(key)[1], self._default_fbo)

    def _drop_resources(self) -> None:
        for _, fbo, _ in self._fbos.values():
            release_framebuffer(self.ctx, fbo, self._default_fbo)
        self._fbos.clear()
        for _, tex in self._textures.values():
            tex.release()
        self._textures.clear()
        self.produced = set()

    # -- running -------------------------------------------------------------------------
    def execute(self, plan: Plan, frame, profile: bool = False, timer=None) -> dict[str, float]:
        """Run the planned passes; with ``profile`` return each pass's milliseconds, measured by
        ``timer`` (a `gpu_timing.PassTimer`: GL timer queries where the capability probe found
        them working, else ctx.finish() bracketing) or, without one, by ctx.finish() before
        and after each pass (GPU timer queries do not measure on llvmpipe)."""
        timings: dict[str, float] = {}
        self.produced = set()
        self._plan_outputs = plan.outputs
        if self.debug:    # an error left by earlier work (the shadow map) is not a pass's
            check_gl_error(self.ctx, "the work before the frame graph (shadow map, uploads)")
        if profile and timer is not None:
            timer.start_frame()
        for p in plan.run:
            if profile and timer is not None:
                timer.begin(p.name)
            elif profile:
                self.ctx.finish()
                t0 = time.perf_counter()
            p.render(frame, self)
            if self.debug:
                check_gl_error(self.ctx, f"render pass {p.name!r}")
            if profile and timer is not None:
                timer.end(p.name)
            elif profile:
                self.ctx.finish()
                timings[p.name] = (time.perf_counter() - t0) * 1000.0
            self.produced |= plan.outputs[p.name]
        if profile and timer is not None:
            timings = timer.results()
        return timings

    def release(self) -> None:
        self._drop_resources()
        for p in self.passes:
            p.release()
        self.passes = []
        self._size = None

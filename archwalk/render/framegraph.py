"""A small frame graph: each frame, every pass declares what it reads and writes
(`RenderPass.setup(frame, builder)`, Filament's shape); the graph culls what the requested
output does not need, allocates the textures, and runs the rest (`RenderPass.execute`).

* **Order** is the order passes were added: a pass may read only what an earlier pass wrote,
  and may read *and* write a resource to modify it in place.
* **Declaring** (`PassBuilder`): ``read``, ``read_optional`` (used when some pass produces it
  this frame: ask `available`; no error when none does), ``write`` (a graph-owned texture,
  `ResourceDesc`), ``write_imported`` (a resource the pass owns, with a cache key: the shadow
  map), ``read_chain`` / ``write_chain`` (the LDR chain, below), ``fold`` (a later pass's work
  is done by this one) and ``skip(reason)`` (nothing to do this frame: "disabled", ...).
  A pass that skips still declares what it would read and write, so the graph can tell
  whether the frame wanted it.
* **The LDR chain**: each pass that calls ``write_chain`` writes the next LDR image and, with
  ``read_chain``, reads the one before it.  The graph names the last writer's image
  ``beauty`` (the image the window presents) and the others ``ldr_<pass>``; so adding an LDR
  post-process is one pass, and a static camera's image is exactly the un-blurred one.
* **Culling** walks backwards from the sink(s): a pass runs when it does not skip and writes
  something still needed; what it reads becomes needed.  A skipped pass is reported with its
  own reason when the frame wanted what it writes — needed, read optionally, or read by
  another skipped pass the frame wanted (SSAO off: both SSAO passes "disabled") — and as
  "output not needed" otherwise.  A running pass may leave out those of its outputs nobody
  reads (`output_needed`: the G-buffer's object ids); only the outputs read count as produced.
* **Imported resources** are owned by their pass (not frame-sized).  The graph keeps the cache
  key each was last drawn with: while the key is unchanged the pass is skipped ("cached: ...")
  and the resource stays available to its readers.
* **Resources** are textures described by a `ResourceDesc` (format + size class).  Each name keeps
  its texture across frames (no per-frame allocation) until the frame size or its description
  changes; framebuffers are cached by their attachments.  There is no aliasing between
  resources, so every texture of the last frame can be read back afterwards (AOVs).
* **Debug** (``ARCHWALK_DEBUG=1``, read once when the graph is made): the GL error flags are read
  before the first pass and after every pass, and a set flag raises `gldebug.GLError` naming the
  pass (`archwalk.render.gldebug`).  Off, nothing is checked.
"""

from __future__ import annotations

import functools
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


BEAUTY = "beauty"      # the LDR chain's last image: what the window presents


@dataclass
class Imported:
    """A resource a pass owns (not frame-sized): ``value`` is what its readers get
    (`FrameGraph.imported`), ``key`` what its content depends on."""

    name: str
    value: object
    key: object
    cached_reason: str


@dataclass
class Declaration:
    """What one pass declared for this frame; the LDR chain's names are filled in by the graph
    (``chain_source`` / ``chain_target``, also listed first in ``reads`` / ``writes``)."""

    reads: list = field(default_factory=list)            # resource names
    optional_reads: list = field(default_factory=list)
    writes: list = field(default_factory=list)           # ResourceDescs
    imports: list = field(default_factory=list)          # Imported
    skip: str | None = None
    folds: list = field(default_factory=list)            # names of later passes it does
    chain_read: bool = False
    chain_format: str | None = None                      # None: not in the LDR chain
    chain_source: str | None = None
    chain_target: str | None = None
    folded_here: list = field(default_factory=list)      # passes folded into this one
    cached: set = field(default_factory=set)             # imports valid with an unchanged key

    def outputs(self) -> set[str]:
        return {d.name for d in self.writes} | {i.name for i in self.imports}


class PassBuilder:
    """What `RenderPass.setup` declares through (one per pass and frame)."""

    def __init__(self, declaration: Declaration):
        self._d = declaration

    def read(self, name: str) -> None:
        """``name`` must be produced this frame by an earlier pass."""
        self._d.reads.append(name)

    def read_optional(self, name: str) -> None:
        """Used when an earlier pass produces ``name`` this frame (`FrameGraph.available`)."""
        self._d.optional_reads.append(name)

    def write(self, name: str, format: str, size: str = "full") -> None:
        """A graph-owned texture (`ResourceDesc`: format of FORMATS, size class)."""
        self._d.writes.append(_desc(name, format, size))

    def write_imported(self, name: str, value, key, cached_reason: str) -> None:
        """A resource the pass owns; while ``key`` equals the one it was last drawn with the
        pass is skipped with ``cached_reason`` and ``value`` stays available."""
        self._d.imports.append(Imported(name, value, key, cached_reason))

    def read_chain(self) -> None:
        """Read the LDR image the chain's previous running pass wrote."""
        self._d.chain_read = True

    def write_chain(self, format: str = "rgba8") -> None:
        """Write the LDR chain's next image (``beauty`` when no later chain pass runs)."""
        self._d.chain_format = format

    def fold(self, pass_name: str) -> None:
        """This pass does ``pass_name``'s work this frame: that pass is skipped as
        "folded into <this pass>" (unless it skips itself)."""
        self._d.folds.append(pass_name)

    def skip(self, reason: str) -> None:
        """Nothing to do this frame (reported when the frame wanted the pass's outputs)."""
        if self._d.skip is None:
            self._d.skip = reason


@dataclass
class Plan:
    run: list = field(default_factory=list)            # passes, in order
    skipped: dict = field(default_factory=dict)        # pass name -> why
    outputs: dict = field(default_factory=dict)        # pass name -> the writes someone reads
    declarations: dict = field(default_factory=dict)   # pass name -> Declaration
    cached: set = field(default_factory=set)           # imported resources valid without a pass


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
        self._descs: dict[str, ResourceDesc] = {}
        self._plan = Plan()
        self._import_keys: dict[str, object] = {}    # imported name -> key it was drawn with
        self._imported: dict[str, object] = {}
        self.debug = debug_enabled()      # once: no environment lookup per frame
        # bound while a framebuffer is released (see gldebug.release_framebuffer)
        self._default_fbo = default_framebuffer(ctx)

    # -- building ------------------------------------------------------------------------
    def add_pass(self, render_pass) -> None:
        for p in self.passes:
            if p.name == render_pass.name:
                raise ValueError(f"two passes named {render_pass.name!r}")
        _merge_descs({}, [p.writes for p in self.passes] + [render_pass.writes])   # static ones
        self.passes.append(render_pass)

    def descs(self) -> dict[str, ResourceDesc]:
        """Every texture the last compiled frame declared (a name keeps one description)."""
        return dict(self._descs)

    def declaration(self, render_pass) -> Declaration:
        """What ``render_pass`` declared for the frame compiled last (names resolved)."""
        return self._plan.declarations[render_pass.name]

    def _declare(self, frame) -> dict[str, Declaration]:
        decls: dict[str, Declaration] = {}
        for p in self.passes:
            d = decls[p.name] = Declaration()
            p.setup(frame, PassBuilder(d))
            for imp in d.imports:
                if d.skip is None and self._import_keys.get(imp.name, _NO_KEY) == imp.key:
                    d.skip = imp.cached_reason
                    d.cached.add(imp.name)
        for p in self.passes:      # (a pass that skips itself does no other pass's work)
            for name in decls[p.name].folds if decls[p.name].skip is None else ():
                other = decls.get(name)
                if other is not None and other.skip is None:
                    other.skip = f"folded into {p.name}"
                    decls[p.name].folded_here.append(name)
        self._resolve_chain(decls)
        return decls

    def _resolve_chain(self, decls: dict[str, Declaration]) -> None:
        """Name the LDR chain's images: the last running writer's is ``beauty``.  A skipped
        chain pass is shown as reading the image before it and writing ``beauty``."""
        chain = [(p, decls[p.name]) for p in self.passes if decls[p.name].chain_format]
        running = [p for p, d in chain if d.skip is None]
        source = None
        for p, d in chain:
            if d.chain_read:
                if source is None and d.skip is None:
                    raise ValueError(f"pass {p.name!r} reads the LDR chain, but no earlier "
                                     "pass writes it this frame")
                d.chain_source = source
            last = d.skip is not None or p is running[-1]
            d.chain_target = BEAUTY if last else f"ldr_{p.name}"
            if d.skip is None:
                source = d.chain_target
            if d.chain_source is not None:
                d.reads.insert(0, d.chain_source)
            d.writes.insert(0, _desc(d.chain_target, d.chain_format, "full"))

    def compile(self, sinks, frame) -> Plan:
        """Which passes run this frame to produce ``sinks`` (names of resources)."""
        decls = self._declare(frame)
        # (a skipped chain pass's "beauty" is only what the report shows)
        self._descs = _merge_descs({}, [[w for w in d.writes if d.skip is None
                                         or w.name != d.chain_target] for d in decls.values()])
        outputs_of = {name: d.outputs() for name, d in decls.items()}
        outputs_all = set().union(*outputs_of.values())
        missing = [s for s in sinks if s not in outputs_all]
        if missing:
            raise ValueError(f"no pass writes {missing} (outputs: {sorted(outputs_all)})")
        needed = set(sinks)
        wanted = set()        # optional reads: produced if some pass can
        asked = set(sinks)    # ever needed or wanted, or read by a skipped pass that was
        plan = Plan(declarations=decls)
        for p in reversed(self.passes):
            d = decls[p.name]
            outputs = outputs_of[p.name]
            if d.skip is not None:
                cached = d.cached
                if outputs & asked:
                    plan.skipped[p.name] = d.skip
                    asked |= set(d.reads) | set(d.optional_reads)
                else:
                    plan.skipped[p.name] = "output not needed"
                plan.cached |= cached & (needed | wanted)
                needed -= cached
                wanted -= cached
                continue
            if not outputs & (needed | wanted):
                plan.skipped[p.name] = "output not needed"
                continue
            plan.run.append(p)
            plan.outputs[p.name] = outputs & (needed | wanted)
            needed -= outputs - set(d.reads)
            wanted -= outputs
            needed |= set(d.reads)
            wanted |= set(d.optional_reads) - needed
            asked |= needed | wanted
        if needed:
            raise ValueError(f"nothing produces {sorted(needed)} for {list(sinks)}: "
                             "a producing pass is disabled")
        plan.run.reverse()
        plan.skipped = {p.name: plan.skipped[p.name] for p in self.passes if p.name in plan.skipped}
        return plan

    def imported(self, name: str):
        """During `execute`: the value of imported resource ``name`` (see `available`)."""
        return self._imported[name]

    def folded_into(self, render_pass) -> list[str]:
        """During `execute`: the passes whose work ``render_pass`` does this frame."""
        return self._plan.declarations[render_pass.name].folded_here

    def available(self, name: str) -> bool:
        """During `execute`: whether a pass that ran earlier this frame wrote ``name``."""
        return name in self.produced

    def output_needed(self, render_pass, name: str) -> bool:
        """During `execute`: whether a later pass or the frame's sinks read ``render_pass``'s
        output ``name`` — a pass may then leave it unwritten (the G-buffer's object ids)."""
        return name in self._plan.outputs.get(render_pass.name, ())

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
        desc = self._descs[name]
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
    def execute(self, plan: Plan, frame, profile: bool = False, timer=None,
                clip_zero_to_one=None) -> dict[str, float]:
        """Run the planned passes; with ``profile`` return each pass's milliseconds, measured by
        ``timer`` (a `gpu_timing.PassTimer`: GL timer queries where the capability probe found
        them working, else ctx.finish() bracketing) or, without one, by ctx.finish() before
        and after each pass (GPU timer queries do not measure on llvmpipe).

        ``clip_zero_to_one``: callable(bool) that switches glClipControl's [0, 1] depth range
        on or off (reversed-Z), or None to leave GL's default; it is on for every pass but those
        with ``gl_default_clip`` (the shadow map), and off again when the frame ends."""
        timings: dict[str, float] = {}
        self._plan = plan
        self.produced = set(plan.cached)
        self._imported = {i.name: i.value for d in plan.declarations.values() for i in d.imports}
        if self.debug:    # an error left by earlier work (uploads) is not a pass's
            check_gl_error(self.ctx, "the work before the frame graph (uploads)")
        if profile and timer is not None:
            timer.start_frame()
        zero_to_one = False
        try:
            for p in plan.run:
                want = clip_zero_to_one is not None and not p.gl_default_clip
                if want != zero_to_one:
                    clip_zero_to_one(want)
                    zero_to_one = want
                if profile and timer is not None:
                    timer.begin(p.name)
                elif profile:
                    self.ctx.finish()
                    t0 = time.perf_counter()
                p.execute(frame, self)
                if self.debug:
                    check_gl_error(self.ctx, f"render pass {p.name!r}")
                if profile and timer is not None:
                    timer.end(p.name)
                elif profile:
                    self.ctx.finish()
                    timings[p.name] = (time.perf_counter() - t0) * 1000.0
                self.produced |= plan.outputs[p.name]
                for imp in plan.declarations[p.name].imports:
                    self._import_keys[imp.name] = imp.key
        finally:
            if zero_to_one:
                clip_zero_to_one(False)
        if profile and timer is not None:
            timings = timer.results()
        return timings

    def forget_imported(self, name: str) -> None:
        """The imported resource ``name`` lost its content (its pass re-draws it next time)."""
        self._import_keys.pop(name, None)

    def release(self) -> None:
        self._drop_resources()
        for p in self.passes:
            p.release()
        self.passes = []
        self._size = None


_NO_KEY = object()      # no imported resource was drawn yet


@functools.lru_cache(maxsize=256)
def _desc(name: str, format: str, size: str) -> ResourceDesc:
    """The same few descriptions every frame: made (and checked) once."""
    return ResourceDesc(name, format, size)


def _merge_descs(out: dict, write_lists) -> dict:
    """``out`` updated with every `ResourceDesc` of ``write_lists``; a resource written twice
    must keep its description."""
    for writes in write_lists:
        for d in writes:
            if d.name in out and out[d.name] != d:
                raise ValueError(f"a pass redeclares {d.name!r} as {d} (was {out[d.name]})")
            out[d.name] = d
    return out

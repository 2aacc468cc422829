"""GL error checking for debug runs (``ARCHWALK_DEBUG=1``).

OpenGL reports errors only through ``glGetError`` flags that stay set until read, so an error
shows up wherever someone next looks, far from the call that caused it.  In debug mode the frame
graph reads the flags after every pass (`archwalk.render.framegraph.FrameGraph.execute`), so a
`GLError` names the pass that raised them.  Off (the default), nothing is checked: a
``glGetError`` per pass is cheap, but not free, and the flag is read once, at construction.
"""

from __future__ import annotations

import os

DEBUG_ENV = "ARCHWALK_DEBUG"
NO_ERROR = "GL_NO_ERROR"
# glGetError returns one flag per call; a driver may hold several (one per kind of error).
# Reading more than this many means the flags are not being cleared: stop rather than spin.
_MAX_FLAGS = 16


class GLError(RuntimeError):
    """An OpenGL error flag was set; ``where`` names the pass or step that set it and
    ``errors`` lists the flag names (e.g. ``["GL_INVALID_OPERATION"]``)."""

    def __init__(self, where: str, errors: list[str]):
        self.where = where
        self.errors = list(errors)
        super().__init__(f"OpenGL error {', '.join(self.errors)} after {where}")


def debug_enabled(environ=None) -> bool:
    """True when ``ARCHWALK_DEBUG`` is set to anything but "", "0", "false", "no" or "off"."""
    value = (os.environ if environ is None else environ).get(DEBUG_ENV, "")
    return value.strip().lower() not in ("", "0", "false", "no", "off")


def pending_gl_errors(ctx) -> list[str]:
    """Read (and so clear) every set GL error flag of the moderngl context ``ctx``; their
    names, oldest first, or [] when none is set."""
    errors: list[str] = []
    for _ in range(_MAX_FLAGS):
        name = ctx.error          # moderngl: one glGetError, as a name ("GL_NO_ERROR" if none)
        if name == NO_ERROR:
            break
        errors.append(name)
    return errors


def check_gl_error(ctx, where: str) -> None:
    """Raise `GLError` naming ``where`` (e.g. "pass 'ssao'") if any GL error flag is set."""
    errors = pending_gl_errors(ctx)
    if errors:
        raise GLError(where, errors)


# -- leak diagnostics (tests/test_long_*.py, benchmarks/soak.py) -----------------------------
def live_gl_objects() -> dict[str, int]:
    """How many moderngl objects (Buffer, Texture, Framebuffer, Program, ...) this process
    still references and has not released, by type name.

    This misses a GL object whose Python wrapper was dropped without ``release()`` (moderngl
    5 frees nothing on garbage collection): `gl_name_probe` catches those."""
    import gc

    import moderngl

    kinds = tuple(getattr(moderngl, n) for n in (
        "Buffer", "Texture", "Texture3D", "TextureArray", "TextureCube", "Framebuffer",
        "Renderbuffer", "Program", "VertexArray", "Query", "Sampler", "ComputeShader", "Scope")
        if hasattr(moderngl, n))
    invalid = getattr(moderngl, "InvalidObject", ())
    counts: dict[str, int] = {}
    for obj in gc.get_objects():
        if isinstance(obj, kinds):
            mglo = getattr(obj, "mglo", None)
            if mglo is None or (invalid and isinstance(mglo, invalid)):
                continue            # released (moderngl swaps in an InvalidObject)
            name = type(obj).__name__
            counts[name] = counts.get(name, 0) + 1
    return counts


def gl_name_probe(ctx) -> dict[str, int]:
    """The GL names (``.glo``) the driver hands out next for each kind of object, found by
    creating one of each and releasing it again.

    Mesa (22.x) never reuses a deleted name soon: names only grow, so the probe says how many
    names were ever made, not how many live.  `live_gl_names` counts the live ones below it.
    (Samplers and queries are left out: moderngl does not expose their names, and the
    renderer makes none.)"""
    from archwalk.render.shaders import build_program

    unbind_released_framebuffer(ctx, default_framebuffer(ctx))   # no GL error of our making
    made = {}
    made["texture"] = ctx.texture((1, 1), 4)
    made["buffer"] = ctx.buffer(reserve=4)
    made["renderbuffer"] = ctx.renderbuffer((1, 1))
    made["framebuffer"] = ctx.framebuffer(color_attachments=[made["renderbuffer"]])
    made["program"] = build_program(ctx, "fullscreen.vert.glsl", "present.frag.glsl")
    made["vertex_array"] = ctx.vertex_array(made["program"], [])
    names = {kind: int(obj.glo) for kind, obj in made.items()}
    for kind in ("vertex_array", "program", "framebuffer", "renderbuffer", "buffer", "texture"):
        made[kind].release()
    return names


# kind -> the glIs* entry point that says whether a name is a live object of that kind
_IS_FUNCTIONS = {"texture": b"glIsTexture", "buffer": b"glIsBuffer",
                 "renderbuffer": b"glIsRenderbuffer", "framebuffer": b"glIsFramebuffer",
                 "program": b"glIsProgram", "shader": b"glIsShader",
                 "vertex_array": b"glIsVertexArray"}


def live_gl_names(ctx) -> dict[str, int]:
    """How many GL objects of each kind exist in ``ctx`` (current on this thread), asked of the
    driver itself with glIsTexture, glIsBuffer, ... over every name up to the next one handed
    out (`gl_name_probe`; programs and shaders share one name space).

    Unlike `live_gl_objects` this also counts objects whose Python wrapper is gone.  Exact on
    drivers whose names only grow (Mesa); a driver that reuses names could hold live objects
    above the probed name, which this would miss.  Raises RuntimeError when the glIs* entry
    points cannot be found."""
    import ctypes

    from archwalk.render.gl_extras import _loader

    get = _loader()
    if get is None:
        raise RuntimeError("no GL loader (eglGetProcAddress / glXGetProcAddressARB)")
    upper = gl_name_probe(ctx)
    upper["shader"] = upper["program"]
    counts = {}
    for kind, symbol in _IS_FUNCTIONS.items():
        address = get(symbol)
        if not address:
            raise RuntimeError(f"{symbol.decode()} not found")
        is_object = ctypes.CFUNCTYPE(ctypes.c_ubyte, ctypes.c_uint)(address)
        counts[kind] = sum(1 for name in range(1, upper[kind]) if is_object(name))
    return counts


def rss_bytes() -> int:
    """Resident set size of this process in bytes (Linux /proc/self/statm; 0 elsewhere)."""
    try:
        with open("/proc/self/statm", encoding="ascii") as f:
            resident_pages = int(f.read().split()[1])
    except (OSError, ValueError, IndexError):
        return 0
    return resident_pages * os.sysconf("SC_PAGE_SIZE")


# -- framebuffer release without a stale binding -------------------------------------------
# moderngl remembers the bound framebuffer and binds it again after creating a new one.  If
# that framebuffer was released meanwhile, the rebind names a deleted framebuffer: harmless,
# but GL_INVALID_OPERATION, which debug mode would pin on an innocent pass.  So framebuffers
# are released with the default framebuffer bound, and a new one is made with a live binding.
_DEFAULTS: dict[int, tuple] = {}     # id(ctx) -> (ctx, wrapper of framebuffer 0)


def default_framebuffer(ctx):
    """A moderngl wrapper of framebuffer 0 (the window's, or none offscreen), one per context.
    Never release it.  First call it while the bound framebuffer is a live one (making the
    wrapper rebinds that one)."""
    if ctx.screen is not None:
        return ctx.screen
    entry = _DEFAULTS.get(id(ctx))
    if entry is None or entry[0] is not ctx:
        entry = _DEFAULTS[id(ctx)] = (ctx, ctx.detect_framebuffer(0))
    return entry[1]


def _released(fbo) -> bool:
    import moderngl

    return fbo is not None and isinstance(getattr(fbo, "mglo", None), moderngl.InvalidObject)


def release_framebuffer(ctx, fbo, default) -> None:
    """Release ``fbo``, first binding ``default`` (`default_framebuffer`) if ``fbo`` is bound."""
    if ctx.fbo is fbo:
        default.use()
    fbo.release()


def unbind_released_framebuffer(ctx, default) -> None:
    """Bind ``default`` if the framebuffer moderngl thinks is bound was released (by whoever),
    so that creating a framebuffer next does not rebind a deleted name."""
    if _released(ctx.fbo):
        default.use()

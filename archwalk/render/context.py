"""The one place OpenGL contexts are created.

* `create_offscreen_context` — a headless EGL context (``archwalk render``, tests, benchmarks).
* `wrap_current_context` — adopt a context some window library (glfw) already made current.

Both demand OpenGL 3.3 core and turn every failure into `archwalk.errors.EnvironmentProblem`
with a one-line hint, because a missing driver is a property of the machine, not a bug.
"""

from __future__ import annotations

from archwalk.errors import EnvironmentProblem

REQUIRED_GL = 330
_MESA_HINT = "install Mesa (apt-get install libegl-mesa0 libegl1 libgl1-mesa-dri)"
# glcontext's texts when EGL itself is missing (no libEGL, no vendor library, no device) versus
# when EGL works but refuses an OpenGL 3.3 core context (the driver is too old):
# "eglCreateContext failed (0x3009)" = EGL_BAD_MATCH, the version asked for is not offered.
_CONTEXT_REFUSED = "eglCreateContext"


def is_software_rasteriser(ctx) -> bool:
    """Whether ``ctx`` draws on the CPU (Mesa's llvmpipe or softpipe, SwiftShader), where a
    triangle costs tens of nanoseconds and work a GPU would not notice stalls a frame."""
    renderer = str(ctx.info.get("GL_RENDERER", "")).lower()
    return any(name in renderer for name in ("llvmpipe", "softpipe", "swiftshader"))


def _check_version(ctx, what: str):
    if ctx.version_code < REQUIRED_GL:
        version = ctx.info.get("GL_VERSION", str(ctx.version_code))
        renderer = ctx.info.get("GL_RENDERER", "unknown renderer")
        ctx.release()
        raise EnvironmentProblem(
            what, f"OpenGL {version} ({renderer}) is older than the 3.3 archwalk needs: {_MESA_HINT} "
            "or update the graphics driver")
    return ctx


def create_offscreen_context():
    """A standalone EGL context, OpenGL >= 3.3 core, no display needed.

    Raises `EnvironmentProblem` when there is no EGL/OpenGL 3.3 driver."""
    try:
        import moderngl
    except ImportError as exc:  # pragma: no cover - a dependency of the package
        raise EnvironmentProblem("moderngl", f"cannot import moderngl ({exc}): pip install moderngl") from None
    try:
        ctx = moderngl.create_standalone_context(backend="egl", require=REQUIRED_GL)
    except Exception as exc:  # glcontext raises plain Exceptions with the EGL error text
        detail = " ".join(str(exc).split()) or type(exc).__name__
        if _CONTEXT_REFUSED in detail:
            _raise_if_older(moderngl)
        raise EnvironmentProblem(
            "EGL", f"no EGL/OpenGL 3.3 driver found ({detail}): {_MESA_HINT}") from None
    return _check_version(ctx, "EGL")


def _raise_if_older(moderngl) -> None:
    """EGL refused a 3.3 core context: if it gives an older one, raise naming that version
    (the message a user can act on); otherwise return and let the caller report the refusal."""
    try:
        old = moderngl.create_standalone_context(backend="egl", require=300)
    except Exception:  # noqa: BLE001 - no context at all: the caller's message stands
        return
    _check_version(old, "EGL")     # raises when older than 3.3 (and releases it)
    old.release()


def wrap_current_context():
    """Wrap the GL context that is current on this thread (made by a window) in moderngl.

    Uses the platform's detection (GLX on Linux/X11, WGL, CGL; glcontext cannot adopt a current
    EGL context).  Raises `EnvironmentProblem` when none is current or it is older than
    OpenGL 3.3."""
    import moderngl

    try:
        ctx = moderngl.create_context(require=REQUIRED_GL)
    except Exception as exc:  # noqa: BLE001 - glcontext raises plain Exceptions
        detail = " ".join(str(exc).split()) or type(exc).__name__
        raise EnvironmentProblem(
            "OpenGL", f"cannot use the window's OpenGL context ({detail}): {_MESA_HINT} "
            "or update the graphics driver") from None
    return _check_version(ctx, "OpenGL")

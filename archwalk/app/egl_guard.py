"""Keeps an EGL context of this thread out of the window's way.

libglvnd lets a thread have either a current EGL context or a current GLX one, not both: with an
offscreen EGL context still current (moderngl's standalone contexts stay current even after
``release()``), glfw's ``glXMakeCurrent`` fails with a fatal X ``BadAccess`` error that ends the
process.  That happens whenever one process renders offscreen and then opens a window (tests, a
thumbnail before the viewer).  `EglBinding.suspend` unbinds such a context before the window's
context is made current, and `EglBinding.restore` binds it again after the window is gone, so
the offscreen context keeps working.
"""

from __future__ import annotations

import ctypes
import os
import sys

_EGL_DRAW = 0x3059
_EGL_READ = 0x305A


def _loaded_egl():
    """libEGL if this process has already loaded it (nothing can be current otherwise)."""
    if not sys.platform.startswith(("linux", "freebsd", "openbsd", "netbsd")):
        return None
    try:
        egl = ctypes.CDLL("libEGL.so.1", mode=os.RTLD_NOLOAD)
    except OSError:
        return None
    vp = ctypes.c_void_p
    egl.eglGetCurrentContext.restype = vp
    egl.eglGetCurrentDisplay.restype = vp
    egl.eglGetCurrentSurface.restype = vp
    egl.eglGetCurrentSurface.argtypes = [ctypes.c_int]
    egl.eglMakeCurrent.restype = ctypes.c_uint
    egl.eglMakeCurrent.argtypes = [vp, vp, vp, vp]
    return egl


class EglBinding:
    """The EGL binding (display, draw, read, context) current on this thread, if any."""

    def __init__(self):
        self._egl = None
        self._saved: tuple | None = None

    def suspend(self) -> bool:
        """Unbind the current EGL context, remembering it; True if there was one."""
        egl = _loaded_egl()
        if egl is None or not egl.eglGetCurrentContext():
            return False
        self._egl = egl
        display = egl.eglGetCurrentDisplay()
        self._saved = (display, egl.eglGetCurrentSurface(_EGL_DRAW),
                       egl.eglGetCurrentSurface(_EGL_READ), egl.eglGetCurrentContext())
        egl.eglMakeCurrent(display, None, None, None)
        return True

    def restore(self) -> None:
        """Bind the remembered context again (a context destroyed meanwhile is refused by EGL
        with an error code, which is ignored: there is nothing left to restore)."""
        if self._saved is not None:
            self._egl.eglMakeCurrent(*self._saved)
            self._saved = None

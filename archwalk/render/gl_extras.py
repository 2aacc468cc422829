"""The few OpenGL entry points moderngl does not expose, reached through ctypes.

* ``glClipControl`` (GL 4.5 / ARB_clip_control) — clip-space depth in [0, 1], which reversed-Z
  needs: with it a float32 depth buffer keeps ~7 significant digits of *distance* at any range.
* ``glTexImage2D`` — to give a moderngl depth texture GL_DEPTH_COMPONENT32F storage (moderngl
  always makes DEPTH_COMPONENT24).
* ``glMapBufferRange`` / ``glUnmapBuffer`` (`BufferMapper`) — a buffer's memory for a worker
  thread to fill (`render.gpu_scene`'s background upload).
* ``glMultiDrawElementsBaseVertex`` / ``glDrawElementsInstancedBaseVertex`` (`ElementDrawer`,
  GL 3.2 core) — draws of 16-bit index chunks relative to a base vertex each
  (`render.index_chunks`); moderngl's ``VertexArray.render`` has no base vertex.

Function pointers come from ``eglGetProcAddress`` when an EGL context is current, otherwise
from ``glXGetProcAddressARB``; under glvnd both return dispatch stubs that call into whichever
context is current.  `GLExtras.load` returns None when anything is missing, and the renderer
falls back to a standard projection with a 24-bit depth buffer.
"""

from __future__ import annotations

import ctypes
import ctypes.util

GL_TEXTURE_2D = 0x0DE1
GL_DEPTH_COMPONENT = 0x1902
GL_FLOAT = 0x1406
GL_DEPTH_COMPONENT32F = 0x8CAC
GL_LOWER_LEFT = 0x8CA1
GL_NEGATIVE_ONE_TO_ONE = 0x935E
GL_ZERO_TO_ONE = 0x935F


def _loader():
    """A function name(bytes) -> address(int or None) for the current context's GL."""
    try:
        egl = ctypes.CDLL(ctypes.util.find_library("EGL") or "libEGL.so.1")
        egl.eglGetCurrentContext.restype = ctypes.c_void_p
        egl.eglGetProcAddress.restype = ctypes.c_void_p
        egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
        if egl.eglGetCurrentContext():
            return egl.eglGetProcAddress
    except (OSError, AttributeError):
        pass
    try:
        gl = ctypes.CDLL(ctypes.util.find_library("GL") or "libGL.so.1")
        gl.glXGetProcAddressARB.restype = ctypes.c_void_p
        gl.glXGetProcAddressARB.argtypes = [ctypes.c_char_p]
        return gl.glXGetProcAddressARB
    except (OSError, AttributeError):
        return None


def _entry_points(prototypes: dict) -> list | None:
    """The current context's GL functions named by ``prototypes`` ({name: ctypes CFUNCTYPE}),
    in that order, or None where the loader or any entry point is missing."""
    get = _loader()
    if get is None:
        return None
    addresses = [get(name) for name in prototypes]
    if not all(addresses):
        return None
    return [prototype(address) for prototype, address in zip(prototypes.values(), addresses)]


class GLExtras:
    """ctypes wrappers bound to the current context.  Build with `load`."""

    def __init__(self, clip_control, tex_image_2d, bind_texture):
        self._clip_control = clip_control
        self._tex_image_2d = tex_image_2d
        self._bind_texture = bind_texture

    @classmethod
    def load(cls, ctx) -> "GLExtras | None":
        """The extras for ``ctx`` (which must be current), or None if clip control is missing."""
        if ctx.version_code < 450 and "GL_ARB_clip_control" not in ctx.extensions:
            return None
        u, i = ctypes.c_uint, ctypes.c_int
        functions = _entry_points({
            b"glClipControl": ctypes.CFUNCTYPE(None, u, u),
            b"glTexImage2D": ctypes.CFUNCTYPE(None, u, i, i, i, i, i, u, u, ctypes.c_void_p),
            b"glBindTexture": ctypes.CFUNCTYPE(None, u, u)})
        return None if functions is None else cls(*functions)

    def clip_zero_to_one(self, enabled: bool) -> None:
        """Depth range [0, 1] in clip space (reversed-Z) or back to GL's default [-1, 1]."""
        self._clip_control(GL_LOWER_LEFT, GL_ZERO_TO_ONE if enabled else GL_NEGATIVE_ONE_TO_ONE)

    def make_depth_float32(self, texture) -> None:
        """Re-specify a moderngl depth texture's storage as GL_DEPTH_COMPONENT32F (same size).

        moderngl allocates depth textures with mutable storage (glTexImage2D), so specifying
        level 0 again is legal; moderngl reads it back as float32 either way."""
        w, h = texture.size
        self._bind_texture(GL_TEXTURE_2D, texture.glo)
        self._tex_image_2d(GL_TEXTURE_2D, 0, GL_DEPTH_COMPONENT32F, w, h, 0,
                           GL_DEPTH_COMPONENT, GL_FLOAT, None)
        self._bind_texture(GL_TEXTURE_2D, 0)


GL_COPY_WRITE_BUFFER = 0x8F37
GL_MAP_WRITE_BIT = 0x0002


class BufferMapper:
    """glMapBufferRange / glUnmapBuffer for moderngl buffers, so that a worker thread can fill
    a buffer's memory while the window's thread goes on with other GL work (it never calls GL
    itself).  Build with `load`; map and unmap on the context's thread only."""

    def __init__(self, bind, map_range, unmap):
        self._bind, self._map_range, self._unmap = bind, map_range, unmap

    @classmethod
    def load(cls) -> "BufferMapper | None":
        """The mapper for the current context, or None where an entry point is missing."""
        u, size = ctypes.c_uint, ctypes.c_ssize_t
        functions = _entry_points({
            b"glBindBuffer": ctypes.CFUNCTYPE(None, u, u),
            b"glMapBufferRange": ctypes.CFUNCTYPE(ctypes.c_void_p, u, size, size, u),
            b"glUnmapBuffer": ctypes.CFUNCTYPE(ctypes.c_ubyte, u)})
        return None if functions is None else cls(*functions)

    def map_for_writing(self, buffer):
        """``buffer``'s whole storage as a writable (size,) uint8 numpy array, or None if the
        driver refuses; valid until `unmap`.  Callers write every byte they later draw."""
        import numpy as np

        self._bind(GL_COPY_WRITE_BUFFER, buffer.glo)
        address = self._map_range(GL_COPY_WRITE_BUFFER, 0, buffer.size, GL_MAP_WRITE_BIT)
        self._bind(GL_COPY_WRITE_BUFFER, 0)
        if not address:
            return None
        return np.ctypeslib.as_array((ctypes.c_ubyte * buffer.size).from_address(address))

    def unmap(self, buffer) -> bool:
        """Unmap ``buffer``; False if its content was lost meanwhile (GL_FALSE: write it again)."""
        self._bind(GL_COPY_WRITE_BUFFER, buffer.glo)
        ok = bool(self._unmap(GL_COPY_WRITE_BUFFER))
        self._bind(GL_COPY_WRITE_BUFFER, 0)
        return ok


GL_ELEMENT_ARRAY_BUFFER = 0x8893
GL_UNSIGNED_SHORT = 0x1403
GL_UNSIGNED_INT = 0x1405


class ElementDrawer:
    """Indexed draws with a base vertex per draw, for moderngl vertex arrays and buffers.

    Each call binds the vertex array's program, the vertex array and the index buffer, draws,
    and unbinds the vertex array again, so that no later element-buffer binding (moderngl's or
    anyone's) lands in it.  Build with `load`; call on the context's thread only."""

    def __init__(self, use_program, bind_vertex_array, bind_buffer, multi_draw, draw_instanced):
        self._use_program, self._bind_vertex_array = use_program, bind_vertex_array
        self._bind_buffer, self._multi_draw = bind_buffer, multi_draw
        self._draw_instanced = draw_instanced

    @classmethod
    def load(cls) -> "ElementDrawer | None":
        """The drawer for the current context, or None where an entry point is missing."""
        u, i, p = ctypes.c_uint, ctypes.c_int, ctypes.c_void_p
        functions = _entry_points({
            b"glUseProgram": ctypes.CFUNCTYPE(None, u),
            b"glBindVertexArray": ctypes.CFUNCTYPE(None, u),
            b"glBindBuffer": ctypes.CFUNCTYPE(None, u, u),
            b"glMultiDrawElementsBaseVertex": ctypes.CFUNCTYPE(None, u, p, u, p, i, p),
            b"glDrawElementsInstancedBaseVertex": ctypes.CFUNCTYPE(None, u, i, u, p, i, i)})
        return None if functions is None else cls(*functions)

    def draw(self, vao, index_buffer, wide: bool, mode: int, counts, byte_offsets, base_vertices,
             instances: int | None = None) -> None:
        """Draw with ``vao`` (its program) the index runs of ``index_buffer`` (uint32 when
        ``wide``, else uint16): run k has ``counts[k]`` indices from byte ``byte_offsets[k]``,
        each added to ``base_vertices[k]``; ``instances`` of each (None: not instanced).  The
        three arrays: numpy int32, intp, int32, same length."""
        n = len(counts)
        if n == 0:
            return
        gl_type = GL_UNSIGNED_INT if wide else GL_UNSIGNED_SHORT
        self._use_program(vao.program.glo)
        self._bind_vertex_array(vao.glo)
        self._bind_buffer(GL_ELEMENT_ARRAY_BUFFER, index_buffer.glo)
        try:
            if instances is None:
                self._multi_draw(mode, counts.ctypes.data, gl_type, byte_offsets.ctypes.data, n,
                                 base_vertices.ctypes.data)
            else:
                for count, offset, base in zip(counts.tolist(), byte_offsets.tolist(),
                                               base_vertices.tolist()):
                    self._draw_instanced(mode, count, gl_type, offset, instances, base)
        finally:
            self._bind_vertex_array(0)

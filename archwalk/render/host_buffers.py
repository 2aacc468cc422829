"""GL buffers whose storage is memory this process allocates (GL_AMD_pinned_memory), on the
software rasteriser only.

Why: llvmpipe clears every buffer it allocates (``glBufferData`` or ``glBufferStorage``, with
or without data: the first touch of each page and a memset), and that ran on the window's
thread before the first frame could be drawn — 1.1-1.5 s for the 560 MB of a 20 M triangle
model's vertices and indices on two busy cores.  A buffer made from our own memory costs
nothing to create; its pages are touched first by whoever fills it (the upload's worker
threads, `archwalk.render.gpu_scene`), and llvmpipe draws straight from that memory, so
there is no copy either.  On a GPU driver the same extension would make the GPU read system
memory for every draw, so `HostBuffers.load` offers it only where the renderer is llvmpipe.

The memory must outlive every GL command that reads the buffer: `release` waits for the
queued work (``ctx.finish``) before it deletes the buffer and lets the memory go.  A buffer
from here is written like any other (``write``, ``copy_buffer``, mapping); `map_for_writing`
and `unmap` give a filler its memory the way `archwalk.render.gl_extras.BufferMapper` does.
"""

from __future__ import annotations

import ctypes

import numpy as np

from archwalk.render.gl_extras import _entry_points

GL_EXTERNAL_VIRTUAL_MEMORY_BUFFER_AMD = 0x9160
GL_BUFFER_SIZE = 0x8764
GL_STATIC_DRAW = 0x88E4
PAGE_BYTES = 4096


class HostBuffers:
    """Makes and frees host-memory buffers of one context (its thread only).  Build with
    `load`."""

    def __init__(self, ctx, functions):
        self.ctx = ctx
        self._gen, self._bind, self._data, self._size_of, self._delete = functions
        self._memory: dict[int, np.ndarray] = {}    # GL name -> the buffer's (size,) uint8

    @classmethod
    def load(cls, ctx) -> "HostBuffers | None":
        """The maker for ``ctx`` (current), or None unless it is llvmpipe with
        GL_AMD_pinned_memory and every entry point is there."""
        renderer = str(ctx.info.get("GL_RENDERER", "")).lower()
        if "llvmpipe" not in renderer or "GL_AMD_pinned_memory" not in ctx.extensions:
            return None
        u, size = ctypes.c_uint, ctypes.c_ssize_t
        functions = _entry_points({
            b"glGenBuffers": ctypes.CFUNCTYPE(None, ctypes.c_int, ctypes.POINTER(u)),
            b"glBindBuffer": ctypes.CFUNCTYPE(None, u, u),
            b"glBufferData": ctypes.CFUNCTYPE(None, u, size, ctypes.c_void_p, u),
            b"glGetBufferParameteriv": ctypes.CFUNCTYPE(None, u, u, ctypes.POINTER(ctypes.c_int)),
            b"glDeleteBuffers": ctypes.CFUNCTYPE(None, ctypes.c_int, ctypes.POINTER(u))})
        return None if functions is None else cls(ctx, functions)

    def buffer(self, size_bytes: int):
        """A moderngl buffer of ``size_bytes`` whose content is undefined until written, or
        None where the driver refuses (the caller reserves an ordinary one)."""
        size_bytes = int(size_bytes)
        if size_bytes <= 0:
            return None
        # page-aligned, as the extension asks; untouched pages cost nothing yet
        block = np.empty(size_bytes + PAGE_BYTES, np.uint8)
        start = (-block.ctypes.data) % PAGE_BYTES
        memory = block[start:start + size_bytes]
        name = ctypes.c_uint(0)
        self._gen(1, ctypes.byref(name))
        target = GL_EXTERNAL_VIRTUAL_MEMORY_BUFFER_AMD
        self._bind(target, name.value)
        self._data(target, size_bytes, memory.ctypes.data, GL_STATIC_DRAW)
        made = ctypes.c_int(0)
        self._size_of(target, GL_BUFFER_SIZE, ctypes.byref(made))
        self._bind(target, 0)
        if made.value != size_bytes:
            self._delete(1, ctypes.byref(name))
            return None
        self._memory[name.value] = memory
        return self.ctx.external_buffer(name.value, size_bytes)

    def owns(self, buffer) -> bool:
        return buffer is not None and buffer.glo in self._memory

    def map_for_writing(self, buffer):
        """``buffer``'s memory as a writable (size,) uint8 array (as `BufferMapper`)."""
        return self._memory.get(buffer.glo)

    def unmap(self, buffer) -> bool:
        """Nothing to unmap: the memory is the storage (as `BufferMapper.unmap`: intact)."""
        return True

    def release(self, buffer) -> None:
        """Delete ``buffer`` (one of ours) once the queued GL work is done, then free its
        memory; other buffers are just released."""
        if not self.owns(buffer):
            buffer.release()
            return
        name = ctypes.c_uint(buffer.glo)
        buffer.release()        # (moderngl leaves an external buffer's GL object alone)
        self.ctx.finish()       # nothing queued may read the memory after it goes
        self._delete(1, ctypes.byref(name))
        del self._memory[name.value]

"""Where a finished frame goes.

A `Surface` is anything with a GL context, a size in framebuffer pixels and a framebuffer to draw
the final image into: `OffscreenSurface` here, the glfw window in ``archwalk/app/`` (its
``framebuffer()`` is ``ctx.screen`` and its ``size()`` the framebuffer size, which differs from
the window size on high-DPI screens).  `Renderer.present(surface.framebuffer(), (0, 0, w, h))`
copies the last rendered frame onto it.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np


class Surface(Protocol):
    ctx: object

    def size(self) -> tuple[int, int]:
        """(width, height) in framebuffer pixels."""

    def framebuffer(self):
        """The moderngl.Framebuffer the final image is drawn into."""


class OffscreenSurface:
    """An RGBA8 colour texture in a framebuffer, ``width`` x ``height`` pixels."""

    def __init__(self, ctx, width: int, height: int):
        self.ctx = ctx
        self._color = ctx.texture((int(width), int(height)), 4)
        self._fbo = ctx.framebuffer(color_attachments=[self._color])

    def size(self) -> tuple[int, int]:
        return self._color.size

    def framebuffer(self):
        return self._fbo

    def read_rgb(self) -> np.ndarray:
        """(H, W, 3) uint8 of what was presented, row 0 = top of the image."""
        w, h = self.size()
        data = np.frombuffer(self._fbo.read(components=3, alignment=1), dtype=np.uint8)
        return data.reshape(h, w, 3)[::-1].copy()

    def release(self) -> None:
        from archwalk.render.gldebug import default_framebuffer, release_framebuffer

        # the surface's framebuffer is usually the bound one (present() drew into it)
        release_framebuffer(self.ctx, self._fbo, default_framebuffer(self.ctx))
        self._color.release()

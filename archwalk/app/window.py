"""The glfw window: an OpenGL 3.3 core context, input callbacks and the `GlfwSurface` the renderer
draws into.

Sizes: glfw reports the *window* size in screen coordinates and the *framebuffer* size in
pixels; on HiDPI screens they differ, and everything drawn uses the framebuffer size.  A
minimised window can have a 0x0 framebuffer (Windows does this): callers must not draw then.
"""

from __future__ import annotations

import collections
import os
import sys

from archwalk.app.egl_guard import EglBinding
from archwalk.errors import EnvironmentProblem

NO_WINDOW_HINT = "use 'archwalk render FILE -o out.png' to render without a window"
NO_DISPLAY_HINT = (f"{NO_WINDOW_HINT}, or run the viewer on a virtual screen "
                   "(apt-get install xvfb; xvfb-run archwalk FILE)")
OLD_GL_HINT = ("install Mesa (apt-get install libgl1-mesa-dri libglx-mesa0) or update the "
               f"graphics driver; or {NO_WINDOW_HINT}")


def check_display() -> None:
    """Raise `EnvironmentProblem` early when no window can possibly open (Linux/BSD without
    X11 or Wayland), before any time is spent loading a model."""
    if sys.platform.startswith(("linux", "freebsd", "openbsd", "netbsd")):
        if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
            raise EnvironmentProblem(None, f"no display found (DISPLAY is not set): {NO_DISPLAY_HINT}")


def _import_glfw():
    try:
        import glfw
    except ImportError as exc:  # the wheel bundles libglfw; a source install may lack it
        raise EnvironmentProblem(None, f"cannot load the glfw library ({exc}): {NO_WINDOW_HINT}")
    return glfw


class GlfwWindow:
    """One resizable window with a current OpenGL 3.3 core, forward-compatible context.

    width, height: requested window size in screen coordinates.
    fullscreen:    use the primary monitor at its current video mode instead.
    vsync:         swap interval 1 (wait for the display refresh) or 0.
    Raises `EnvironmentProblem` (exit 2, one line) if there is no display or no GL 3.3."""

    def __init__(self, title: str, width: int, height: int, *, vsync: bool = True,
                 fullscreen: bool = False, visible: bool = True):
        check_display()
        glfw = self.glfw = _import_glfw()
        self._egl = EglBinding()
        self.handle = None
        self._errors: collections.deque[str] = collections.deque(maxlen=8)
        # Collect glfw errors with our own callback (instead of pyGLFW's warnings) so that a
        # failing step can name the reason in its one-line error.
        glfw.set_error_callback(lambda code, text: self._errors.append(
            text.decode("utf-8", "replace") if isinstance(text, bytes) else str(text)))
        if not glfw.init():
            raise EnvironmentProblem(
                None, f"cannot open a window ({self._last_error('glfw could not start')}): "
                f"{NO_WINDOW_HINT}")
        try:
            self._create(title, width, height, fullscreen, visible)
        except BaseException:
            self.close()
            raise
        glfw.swap_interval(1 if vsync else 0)

    def _last_error(self, default: str) -> str:
        return self._errors[-1] if self._errors else default

    def _create(self, title, width, height, fullscreen, visible) -> None:
        glfw = self.glfw
        glfw.default_window_hints()
        glfw.window_hint(glfw.CONTEXT_VERSION_MAJOR, 3)
        glfw.window_hint(glfw.CONTEXT_VERSION_MINOR, 3)
        glfw.window_hint(glfw.OPENGL_PROFILE, glfw.OPENGL_CORE_PROFILE)
        glfw.window_hint(glfw.OPENGL_FORWARD_COMPAT, glfw.TRUE)  # required on macOS
        glfw.window_hint(glfw.RESIZABLE, glfw.TRUE)
        glfw.window_hint(glfw.VISIBLE, glfw.TRUE if visible else glfw.FALSE)
        glfw.window_hint(glfw.SCALE_TO_MONITOR, glfw.TRUE)  # HiDPI on Windows and X11
        glfw.window_hint(glfw.COCOA_RETINA_FRAMEBUFFER, glfw.TRUE)
        glfw.window_hint(glfw.DEPTH_BITS, 0)  # the renderer draws depth in its own targets
        monitor = None
        if fullscreen:
            monitor = glfw.get_primary_monitor()
            mode = glfw.get_video_mode(monitor) if monitor else None
            if mode is not None:
                width, height = mode.size.width, mode.size.height
            else:
                monitor = None
        # glfw makes the new context current while creating it: an offscreen EGL context
        # still current on this thread would make that GLX call fail fatally.
        self._egl.suspend()
        self.handle = glfw.create_window(max(1, int(width)), max(1, int(height)), title,
                                         monitor, None)
        if not self.handle:
            raise EnvironmentProblem(
                None, "cannot create an OpenGL 3.3 core window "
                f"({self._last_error('no reason given')}): {OLD_GL_HINT}")
        glfw.make_context_current(self.handle)

    # -- queries ------------------------------------------------------------------------------
    def framebuffer_size(self) -> tuple[int, int]:
        """Drawable size in pixels (0, 0 while minimised on some systems)."""
        w, h = self.glfw.get_framebuffer_size(self.handle)
        return max(0, int(w)), max(0, int(h))

    def should_close(self) -> bool:
        return bool(self.glfw.window_should_close(self.handle))

    # -- commands -----------------------------------------------------------------------------
    def set_title(self, title: str) -> None:
        self.glfw.set_window_title(self.handle, title)

    def set_size(self, width: int, height: int) -> None:
        """Resize the window (screen coordinates).  X11 rejects a 0 size with a fatal error, so
        sizes are clamped to at least 1."""
        self.glfw.set_window_size(self.handle, max(1, int(width)), max(1, int(height)))

    def set_cursor_captured(self, on: bool) -> tuple[float, float] | None:
        """Hide and lock the cursor for mouse-look (raw motion where supported), or free it.

        Returns, when capturing, the (virtual) cursor position right after the grab, screen
        coordinates, from which later cursor callbacks continue — or None where glfw may still
        move it: an unfocused window is grabbed only when it gains focus, and a cursor outside
        the window is re-centred with a reported jump (seen on X11)."""
        glfw = self.glfw
        if on:
            x, y = glfw.get_cursor_pos(self.handle)
            w, h = glfw.get_window_size(self.handle)
            settled = (bool(glfw.get_window_attrib(self.handle, glfw.FOCUSED))
                       and 0 <= x < w and 0 <= y < h)
            glfw.set_input_mode(self.handle, glfw.CURSOR, glfw.CURSOR_DISABLED)
            if glfw.raw_mouse_motion_supported():
                glfw.set_input_mode(self.handle, glfw.RAW_MOUSE_MOTION, glfw.TRUE)
            if not settled:
                return None
            x, y = glfw.get_cursor_pos(self.handle)
            return float(x), float(y)
        else:
            if glfw.raw_mouse_motion_supported():
                glfw.set_input_mode(self.handle, glfw.RAW_MOUSE_MOTION, glfw.FALSE)
            glfw.set_input_mode(self.handle, glfw.CURSOR, glfw.CURSOR_NORMAL)
            return None

    def connect(self, collector) -> None:
        """Forward this window's key, mouse, cursor and focus callbacks to an
        `archwalk.app.input_state.InputCollector`."""
        glfw, h = self.glfw, self.handle
        # Keep references: pyGLFW holds the callbacks, but the lambdas must outlive this call.
        self._callbacks = (
            glfw.set_key_callback(h, lambda _w, key, sc, action, mods:
                                  collector.on_key(key, action, mods)),
            glfw.set_mouse_button_callback(h, lambda _w, button, action, mods:
                                           collector.on_mouse_button(button, action, mods)),
            glfw.set_cursor_pos_callback(h, lambda _w, x, y: collector.on_cursor_pos(x, y)),
            glfw.set_window_focus_callback(h, lambda _w, focused:
                                           collector.on_focus(bool(focused))),
        )
        # Optional extras of an `archwalk.app.routing.InputRouter`: text, wheel, dropped files.
        extra = []
        if hasattr(collector, "on_char"):
            extra.append(glfw.set_char_callback(h, lambda _w, cp: collector.on_char(cp)))
        if hasattr(collector, "on_scroll"):
            extra.append(glfw.set_scroll_callback(h, lambda _w, dx, dy:
                                                  collector.on_scroll(dx, dy)))
        if hasattr(collector, "on_drop"):
            extra.append(glfw.set_drop_callback(h, lambda _w, paths: collector.on_drop(paths)))
        self._callbacks += tuple(extra)

    def window_size(self) -> tuple[int, int]:
        """Window size in screen coordinates (what ImGui and cursor positions use)."""
        w, h = self.glfw.get_window_size(self.handle)
        return max(0, int(w)), max(0, int(h))

    def is_fullscreen(self) -> bool:
        return bool(self.glfw.get_window_monitor(self.handle))  # NULL pointer when windowed

    def toggle_fullscreen(self) -> bool:
        """Switch between full screen on the primary monitor (its current video mode) and the
        window size and place it had before; returns True when now full screen.  Without a
        monitor to use (some virtual displays) nothing changes."""
        glfw, h = self.glfw, self.handle
        if self.is_fullscreen():
            x, y, w, hh = getattr(self, "_windowed", (64, 64, 1280, 720))
            glfw.set_window_monitor(h, None, x, y, w, hh, 0)
            return False
        monitor = glfw.get_primary_monitor()
        mode = glfw.get_video_mode(monitor) if monitor else None
        if mode is None:
            return False
        self._windowed = (*glfw.get_window_pos(h), *glfw.get_window_size(h))
        glfw.set_window_monitor(h, monitor, 0, 0, mode.size.width, mode.size.height,
                                mode.refresh_rate)
        return True

    def poll(self, wait_s: float = 0.0) -> None:
        """Process pending window events; with ``wait_s`` > 0, sleep until an event arrives or
        that many seconds pass (an idle viewer then uses no CPU)."""
        if wait_s > 0:
            self.glfw.wait_events_timeout(wait_s)
        else:
            self.glfw.poll_events()

    def swap(self) -> None:
        self.glfw.swap_buffers(self.handle)

    def close(self) -> None:
        """Destroy the window and shut glfw down; safe to call twice."""
        if self.handle is not None:
            self.glfw.destroy_window(self.handle)
            self.handle = None
        self.glfw.terminate()
        self.glfw.set_error_callback(None)
        self._egl.restore()


class GlfwSurface:
    """The window as a render target, with the interface of `archwalk.render.surface`:
    ``ctx`` (a moderngl context on the window's GL context), ``size()`` (framebuffer pixels)
    and ``framebuffer()`` (the default framebuffer, ``ctx.screen``)."""

    def __init__(self, window: GlfwWindow):
        from archwalk.render.context import wrap_current_context

        self.window = window
        window.glfw.make_context_current(window.handle)
        self.ctx = wrap_current_context()

    def size(self) -> tuple[int, int]:
        return self.window.framebuffer_size()

    def framebuffer(self):
        return self.ctx.screen

    def release(self) -> None:
        """Release the moderngl wrapper (the GL context itself belongs to the window)."""
        if self.ctx is not None:
            self.ctx.release()
            self.ctx = None

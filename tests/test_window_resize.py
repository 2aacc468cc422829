"""The viewer loop in-process under Xvfb: resizing (down to a minimised 0x0 framebuffer) and
not re-rendering still frames."""

from __future__ import annotations

import glfw
import numpy as np
import pytest

from archwalk.app.viewer import RunOptions, Viewer
from archwalk.app.window import GlfwWindow
from archwalk.settings import Settings

pytestmark = pytest.mark.window


@pytest.fixture(scope="module")
def house_scene(repo_root):
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions

    return load_scene(repo_root / "assets" / "house.glb", LoadOptions(use_cache=False))


@pytest.fixture
def viewer(xvfb_display, monkeypatch, tmp_path, house_scene):
    monkeypatch.setenv("DISPLAY", xvfb_display)
    monkeypatch.setenv("ARCHWALK_SCREENSHOT_DIR", str(tmp_path))
    settings = Settings()
    settings.viewer.width, settings.viewer.height = 160, 120
    settings.viewer.vsync = False
    with Viewer(house_scene, settings, RunOptions(), title_name="house.glb") as v:
        yield v


def step_until(viewer, condition, max_steps=100):
    """Step frames until ``condition()``; the X server applies a resize asynchronously."""
    for _ in range(max_steps):
        assert viewer.step()
        if condition():
            return
    raise AssertionError("condition not reached")


def test_resizing_through_sizes_and_minimised(viewer, monkeypatch):
    assert viewer.step()
    assert viewer.surface.size() == (160, 120)
    assert viewer.renderer.read_aov("beauty").shape == (120, 160, 3)
    real_size = GlfwWindow.framebuffer_size
    for size in [(320, 240), (97, 61), (1, 1), (0, 0), (2, 3), (400, 300)]:
        before = viewer.stats.rendered
        if size == (0, 0):
            # X11 refuses a 0x0 window (a fatal BadValue), but Windows reports a 0x0 framebuffer
            # while minimised: emulate that report.  Nothing may be drawn or created then.
            monkeypatch.setattr(GlfwWindow, "framebuffer_size", lambda self: (0, 0))
            skipped = viewer.stats.skipped
            presented = viewer.stats.presented
            for _ in range(5):
                assert viewer.step()
            assert viewer.stats.skipped == skipped + 5
            assert viewer.stats.presented == presented
            assert viewer.stats.rendered == before
            monkeypatch.setattr(GlfwWindow, "framebuffer_size", real_size)
            continue
        viewer.window.set_size(*size)
        step_until(viewer, lambda: viewer.surface.size() == size)
        assert viewer.stats.rendered > before  # the new size was rendered
        w, h = size
        assert viewer.renderer.read_aov("beauty").shape == (h, w, 3)
    # Back at a normal size after the minimised spell: still a real picture.
    img = viewer.renderer.read_aov("beauty").astype(np.float64)
    assert img.std() > 5.0


def test_still_frames_are_presented_not_rendered(viewer):
    # Let the visitor settle (a walking body may take a few frames to stand on the floor).
    quiet = 0
    for _ in range(300):
        rendered = viewer.stats.rendered
        assert viewer.step()
        quiet = quiet + 1 if viewer.stats.rendered == rendered else 0
        if quiet >= 3:
            break
    assert quiet >= 3, "the camera never came to rest"
    rendered, presented = viewer.stats.rendered, viewer.stats.presented
    for _ in range(10):
        assert viewer.step()
    assert viewer.stats.rendered == rendered
    assert viewer.stats.presented == presented + 10
    # A look to the right is a change: exactly that frame (and one settling frame) render.
    # As after a click: the window focused, the pointer on it.
    glfw.focus_window(viewer.window.handle)
    glfw.set_cursor_pos(viewer.window.handle, 80.0, 60.0)
    assert viewer.step()
    viewer.collector.capture(True)
    x, y = glfw.get_cursor_pos(viewer.window.handle)  # where glfw's virtual cursor is now
    viewer.collector.on_cursor_pos(x + 40.0, y)  # as glfw would report 40 px to the right
    yaw = viewer.pose()["yaw_deg"]
    assert viewer.step()
    assert viewer.pose()["yaw_deg"] > yaw
    assert viewer.stats.rendered == rendered + 1
    for _ in range(5):
        assert viewer.step()
    assert viewer.stats.rendered == rendered + 2


def test_quit_and_close_end_the_loop(viewer):
    assert viewer.step()
    viewer.collector.on_key(glfw.KEY_ESCAPE, glfw.PRESS, 0)
    assert viewer.step()  # Esc only frees the mouse
    viewer.window.glfw.set_window_should_close(viewer.window.handle, True)
    assert not viewer.step()


def test_window_next_to_an_offscreen_context(xvfb_display, monkeypatch):
    """An offscreen EGL context current on this thread (a test, a thumbnail) must neither stop
    the window's GLX context (a fatal X BadAccess) nor be broken by it."""
    from archwalk.app.window import GlfwSurface
    from archwalk.render.context import create_offscreen_context

    monkeypatch.setenv("DISPLAY", xvfb_display)
    offscreen = create_offscreen_context()
    try:
        window = GlfwWindow("egl and glx", 64, 48, vsync=False)
        try:
            surface = GlfwSurface(window)
            surface.ctx.screen.use()
            surface.ctx.clear(0.0, 1.0, 0.0)
            pixel = np.frombuffer(surface.ctx.screen.read(viewport=(0, 0, 1, 1)), np.uint8)
            assert list(pixel) == [0, 255, 0]
            surface.release()
        finally:
            window.close()
        tex = offscreen.texture((4, 4), 4)
        fbo = offscreen.framebuffer(color_attachments=[tex])
        fbo.use()
        offscreen.clear(1.0, 0.0, 0.0, 1.0)
        assert list(np.frombuffer(fbo.read(components=4), np.uint8)[:4]) == [255, 0, 0, 255]
        fbo.release()
        tex.release()
    finally:
        offscreen.release()

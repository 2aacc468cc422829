"""A still frame does no GL work: no render, no present, no swap — until the window system asks
for a redraw (glfw's window-refresh callback), a panel is shown or hidden, or a screenshot is
taken.  In-process under Xvfb."""

from __future__ import annotations

import glfw
import numpy as np
import pytest

from archwalk.app.viewer import RunOptions, Viewer
from archwalk.settings import Settings

pytestmark = pytest.mark.window


@pytest.fixture
def viewer(xvfb_display, monkeypatch, tmp_path, repo_root):
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions

    monkeypatch.setenv("DISPLAY", xvfb_display)
    monkeypatch.setenv("ARCHWALK_SCREENSHOT_DIR", str(tmp_path))
    monkeypatch.setenv("ARCHWALK_CONFIG_DIR", str(tmp_path / "config"))
    scene = load_scene(repo_root / "assets" / "house.glb", LoadOptions(use_cache=False))
    settings = Settings()
    settings.viewer.width, settings.viewer.height = 160, 120
    settings.viewer.vsync = False
    with Viewer(scene, settings, RunOptions(gamepad=False), title_name="house.glb") as v:
        yield v


class Calls:
    """Counts calls of the GL-touching methods of a viewer (render, present, swap)."""

    def __init__(self, viewer, monkeypatch):
        self.counts = {"render": 0, "present": 0, "swap": 0}
        for owner, name in ((viewer.renderer, "render"), (viewer.renderer, "present"),
                            (viewer.window, "swap")):
            monkeypatch.setattr(owner, name, self._wrap(name, getattr(owner, name)))

    def _wrap(self, name, fn):
        def counted(*args, **kwargs):
            self.counts[name] += 1
            return fn(*args, **kwargs)
        return counted

    def total(self) -> int:
        return sum(self.counts.values())


def settle(v, max_steps=300):
    """Step until three frames in a row did no GL work (the visitor stands still)."""
    quiet = 0
    for _ in range(max_steps):
        kept = v.kept_frames
        assert v.step()
        quiet = quiet + 1 if v.kept_frames == kept + 1 else 0
        if quiet >= 3:
            return
    raise AssertionError("the viewer never went idle")


def test_still_frames_do_no_gl_work(viewer, monkeypatch):
    v = viewer
    settle(v)
    calls = Calls(v, monkeypatch)
    kept, gl_frames, rendered = v.kept_frames, v.gl_frames, v.stats.rendered
    for _ in range(10):
        assert v.step()
    assert calls.total() == 0, calls.counts
    assert v.kept_frames == kept + 10 and v.gl_frames == gl_frames
    assert v.stats.rendered == rendered
    # the window system asks for a redraw: one present + swap of the same image, no render
    v._on_refresh()
    assert v.step()
    assert calls.counts == {"render": 0, "present": 1, "swap": 1}
    assert v.step()
    assert calls.counts == {"render": 0, "present": 1, "swap": 1}


def test_refresh_callback_is_the_viewers(viewer):
    previous = glfw.set_window_refresh_callback(viewer.window.handle, None)
    try:
        assert previous is viewer._refresh_callback
    finally:
        glfw.set_window_refresh_callback(viewer.window.handle, previous)


def test_panel_frames_draw_and_hiding_it_draws_once_more(viewer, monkeypatch):
    v = viewer
    settle(v)
    calls = Calls(v, monkeypatch)
    v.panel_visible = True
    for _ in range(3):
        assert v.step()
    assert calls.counts["render"] == 0 and calls.counts["present"] == 3
    assert calls.counts["swap"] == 3
    v.panel_visible = False
    for _ in range(4):                 # one frame erases the panel, then nothing
        assert v.step()
    assert calls.counts["render"] == 0 and calls.counts["present"] == 4
    assert calls.counts["swap"] == 4


def test_screenshot_of_a_kept_frame_shows_the_image(viewer):
    v = viewer
    settle(v)
    v.present_every_frame = True        # as before: present + swap every still frame
    for _ in range(2):
        assert v.step()
    drawn = v._window_pixels()          # the back buffer of a frame that was drawn
    v.present_every_frame = False
    kept = v.kept_frames
    for _ in range(3):
        assert v.step()
    assert v.kept_frames == kept + 3
    again = v._window_pixels()          # drawn again on demand: the same picture
    assert drawn.std() > 5.0
    np.testing.assert_array_equal(again, drawn)

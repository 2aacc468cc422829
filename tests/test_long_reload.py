"""Reloading scenes 100 times offscreen leaves the GL objects and the process memory flat.

Each cycle: `Renderer.set_scene` with the sample house or a small textured scene (alternating),
one frame read back, and an `IdProbe` made, used and released on the same scene.  Counted after
a warm-up of 10 cycles (first-use allocations: programs compiled lazily, Python caches) and
again after 100 more:

* live GL objects per kind, asked of the driver with glIs* (`gldebug.live_gl_names`: also
  counts objects whose Python wrapper was dropped without release) — must be equal;
* live moderngl wrappers per type (`gldebug.live_gl_objects`) — must be equal;
* resident memory (/proc/self/statm) — growth under RSS_TOLERANCE_MB.  Measured on this
  machine: 0.4–4 MB over 100–400 cycles, allocator noise, with no trend.
"""

from __future__ import annotations

import gc

import numpy as np
import pytest

from imgcheck import quad, scene_of
from archwalk.camera import Camera
from archwalk.render import gldebug
from archwalk.probe.idprobe import IdProbe
from archwalk.render.options import RenderOptions
from archwalk.render.renderer import Renderer
from archwalk.scene import Material, Texture

WARMUP_CYCLES = 10
CYCLES = 100
RSS_TOLERANCE_MB = 30.0



@pytest.fixture(scope="module")
def scenes(repo_root):
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions

    house = load_scene(repo_root / "assets" / "house.glb", LoadOptions(use_cache=False))
    tex = Texture("t", np.full((16, 16, 4), 180, np.uint8))
    other = scene_of([
        ("ground", [quad((-20, 0, 20), (40, 0, 0), (0, 0, -40), 0)]),
        ("poster", [quad((0, 1, -5), (1, 0, 0), (0, 1, 0), 1)]),
    ], [Material("g", (0.3, 0.3, 0.3, 1)), Material("p", (1, 1, 1, 1), base_color_texture=tex)])
    return house, other


def _cycle(ctx, renderer, scenes, i):
    scene = scenes[i % 2]
    renderer.set_scene(scene)
    camera = Camera(position_m=[0.0, 1.7, 7.5 + 0.01 * i])   # moving: motion blur runs
    renderer.render(camera, (160, 120))
    img = renderer.read_aov("beauty")
    probe = IdProbe(ctx, scene)
    try:
        probe.pick(camera)
    finally:
        probe.release()
    return img


def test_reloading_100_times_leaves_gl_objects_and_memory_flat(ctx, scenes, monkeypatch):
    monkeypatch.setenv("ARCHWALK_DEBUG", "1")      # and no GL error in any pass of any cycle
    renderer = Renderer(ctx, RenderOptions(motion_blur=True, shadow_map_size=512))
    try:
        assert renderer.graph.debug
        for i in range(WARMUP_CYCLES):
            _cycle(ctx, renderer, scenes, i)
        gc.collect()
        names_before = gldebug.live_gl_names(ctx)
        wrappers_before = gldebug.live_gl_objects()
        rss_before = gldebug.rss_bytes()
        assert sum(names_before.values()) > 20          # the count sees the renderer's objects
        for i in range(WARMUP_CYCLES, WARMUP_CYCLES + CYCLES):
            img = _cycle(ctx, renderer, scenes, i)
            assert ctx.error == "GL_NO_ERROR", f"cycle {i}"
        assert img.std() > 1.0                          # still drawing real pictures
        gc.collect()
        names_after = gldebug.live_gl_names(ctx)
        wrappers_after = gldebug.live_gl_objects()
        growth_mb = (gldebug.rss_bytes() - rss_before) / 2**20
        assert names_after == names_before, "GL objects leaked (driver count)"
        assert wrappers_after == wrappers_before, "moderngl objects leaked"
        assert growth_mb < RSS_TOLERANCE_MB, f"RSS grew {growth_mb:.1f} MB over {CYCLES} reloads"
    finally:
        renderer.release()


def test_the_counters_see_a_leak(ctx):
    """The counts used above do move when objects are made and not released."""
    names = gldebug.live_gl_names(ctx)
    wrappers = gldebug.live_gl_objects()
    kept = [ctx.texture((4, 4), 4) for _ in range(3)]
    ctx.buffer(reserve=64)     # dropped without release: a GL leak Python cannot see
    gc.collect()
    after = gldebug.live_gl_names(ctx)
    assert after["texture"] == names["texture"] + 3
    assert after["buffer"] == names["buffer"] + 1
    assert gldebug.live_gl_objects().get("Texture", 0) == wrappers.get("Texture", 0) + 3
    for t in kept:
        t.release()
    assert gldebug.live_gl_names(ctx)["texture"] == names["texture"]

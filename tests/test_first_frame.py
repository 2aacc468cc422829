"""A live view's first frame of a big model (issue 20): what is cut from it must never stay.

* On a first open of a big model the frames before its levels of detail are unshadowed (the
  shadow maps cleared); the first frame after them draws the coarse first map.
* The whole-site shadow map of a live view's first frame is drawn coarse (as for a moving sun:
  only this view's casters, half the side); the renderer asks for another frame, which draws
  the full map, and that frame is the still image to the last bit.
* Each primitive's vertices are passed over once for their bounds (the GPU upload's draw
  boxes, the scene's bounds, the default view's building box), where they were passed over
  three times; the default view's box is unchanged.
* On llvmpipe the geometry buffers are host memory (`render.host_buffers`, which llvmpipe does
  not clear), and the image is the one of buffers GL allocated itself.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from imgcheck import quad, scene_of
from test_gpu_scene_stream import big_scene
from test_pipeline_shadow_map import AZ, EL, H, W
from test_shadow_near import wide_site

import imgcheck
from archwalk import scene as scene_module
from archwalk import views
from archwalk.camera import Camera
from archwalk.render import host_buffers
from archwalk.render.gpu_scene import GpuScene
from archwalk.render.host_buffers import HostBuffers
from archwalk.render.options import RenderOptions
from archwalk.render.renderer import Renderer
from archwalk.scene import Material

# from the window's side across the site to the far shed, whose shadow only the whole map has
TOWARD_SHED = Camera.look_at([0.5, 5.0, 5.0], [145.0, 0.0, 145.0], fov_y_deg=60.0)


def options() -> RenderOptions:
    return RenderOptions(sun_azimuth_deg=AZ, sun_elevation_deg=EL, ssao=False, fxaa=False,
                         motion_blur=False)


def still_image(ctx, scene) -> np.ndarray:
    """The reference: a still's one frame (the whole map drawn in full at once)."""
    r = Renderer(ctx, options())
    try:
        r.set_scene(scene)
        r.render(TOWARD_SHED, (W, H))
        assert r.shadow_pass.whole.key[5] is False and not r.needs_another_frame()
        return r.read_aov("beauty").astype(np.float64)
    finally:
        r.release()


def test_a_live_views_coarse_first_shadow_map_is_replaced_by_the_full_one_next_frame(ctx):
    reference = still_image(ctx, wide_site())
    r = Renderer(ctx, options(), scene=wide_site(), live=True)
    try:
        # its primitives are too small for levels: the job ends at once with none (while it
        # runs the coarse map is kept, see the test below)
        assert r.lod_job.wait(30.0)
        shadow = r.shadow_pass
        r.render(TOWARD_SHED, (W, H))
        assert shadow.near.fit is not None, "the test needs a site wide enough for a near map"
        assert shadow.whole.key[5] is True                       # drawn coarse
        assert shadow.whole.texture.size[0] == shadow.size_px // 2
        assert r.needs_another_frame()                           # ... so another frame comes
        r.render(TOWARD_SHED, (W, H))                            # the same, still view
        assert shadow.whole.key[5] is False
        assert shadow.whole.texture.size[0] == shadow.size_px
        assert not r.needs_another_frame()
        imgcheck.assert_close(r.read_aov("beauty").astype(np.float64), reference, 0.0,
                              "first_frame_second_is_still")
        r.render(TOWARD_SHED, (W, H))
        assert shadow.renders == 2                               # and it stays drawn
    finally:
        r.release()


def test_a_model_opened_in_a_live_view_gets_a_coarse_first_map_again(ctx):
    r = Renderer(ctx, options(), scene=wide_site(), live=True)
    try:
        for _ in range(2):
            r.render(TOWARD_SHED, (W, H))
        r.set_scene(wide_site(), live=True)
        assert r.lod_job.wait(30.0)
        r.render(TOWARD_SHED, (W, H))
        assert r.shadow_pass.whole.key[5] is True and r.needs_another_frame()
    finally:
        r.release()


def held_level_builds(monkeypatch, tmp_path):
    """Level builds wait for the returned event (none cached: ``tmp_path`` is the cache)."""
    import threading

    import archwalk.render.lod as render_lod

    real_build = render_lod.build_scene_lod
    gate = threading.Event()

    def held_build(scene, on_interim=None):
        gate.wait(30.0)
        return real_build(scene, on_interim=on_interim)

    monkeypatch.setattr(render_lod, "build_scene_lod", held_build)
    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(tmp_path))
    return gate


def test_a_big_models_frames_are_unshadowed_until_levels_being_made_are_attached(
        ctx, monkeypatch, tmp_path):
    """A first open of a big model: its casters at full detail would cost each frame seconds,
    so while the levels of detail are being made the frames are drawn with both maps cleared
    (the image of an unshadowed sun) and none is asked for; the first frame after the job is
    done draws the coarse first map and asks for one more, which draws the full map.  (The
    test site is small: the threshold is lowered to its size.)"""
    from archwalk.render.passes import shadow_map
    from archwalk.render.passes.shadow_map import EMPTY

    site_triangles = sum(p.triangle_count for o in wide_site().objects for p in o.primitives)
    monkeypatch.setattr(shadow_map, "UNSHADOWED_FIRST_TRIANGLES", site_triangles)
    gate = held_level_builds(monkeypatch, tmp_path)
    unshadowed = Renderer(ctx, dataclasses.replace(options(), shadows=False))
    try:
        unshadowed.set_scene(wide_site())
        unshadowed.render(TOWARD_SHED, (W, H))
        sun_unshadowed = unshadowed.read_aov("beauty").astype(np.float64)
    finally:
        unshadowed.release()
    r = Renderer(ctx, options(), scene=wide_site(), live=True)
    try:
        shadow = r.shadow_pass
        stats = r.render(TOWARD_SHED, (W, H))
        assert shadow.whole.key[5] == EMPTY and shadow.near.key[3] == EMPTY
        assert stats.shadow_triangles == 0 and shadow.renders == 1
        imgcheck.assert_close(r.read_aov("beauty").astype(np.float64), sun_unshadowed, 1.0,
                              "first_open_big_model_unshadowed")
        assert not r.needs_another_frame()           # the levels are still being made
        turned = Camera.look_at([0.5, 5.0, 5.0], [-145.0, 0.0, 145.0], fov_y_deg=60.0)
        stats = r.render(turned, (W, H))               # a mouse-look frame meanwhile
        assert shadow.whole.key[5] == EMPTY and shadow.renders == 1   # the same map, kept
        assert stats.shadow_triangles == 0 and not r.needs_another_frame()
        gate.set()
        assert r.lod_job.wait(30.0)
        r.attach_lod()
        assert r.needs_another_frame()                 # now the first map is wanted
        r.render(turned, (W, H))
        assert shadow.whole.key[5] is True and shadow.renders == 2      # drawn coarse
        assert r.needs_another_frame()
        r.render(turned, (W, H))
        assert shadow.whole.key[5] is False and shadow.renders == 3     # then in full
        assert not r.needs_another_frame()
    finally:
        gate.set()
        r.release()


@pytest.mark.parametrize("case", ["smaller model", "big model on a GPU"])
def test_a_smaller_models_coarse_first_map_stays_until_levels_being_made_are_attached(
        ctx, monkeypatch, tmp_path, case):
    """Below `UNSHADOWED_FIRST_TRIANGLES` (or on a GPU, which draws a big model's casters in
    milliseconds), a first open: the full whole map at full detail would stall a frame, so
    while the levels of detail are being made the coarse first map is kept and no frame is
    asked for; once the job is done the next frame draws the full map."""
    from archwalk.render.passes import shadow_map

    if case == "big model on a GPU":
        monkeypatch.setattr(shadow_map, "UNSHADOWED_FIRST_TRIANGLES", 1)
    gate = held_level_builds(monkeypatch, tmp_path)
    r = Renderer(ctx, options(), scene=wide_site(), live=True)
    try:
        shadow = r.shadow_pass
        if case == "big model on a GPU":
            assert shadow.software          # llvmpipe here: the pass is told it is a GPU
            shadow.software = False
        stats = r.render(TOWARD_SHED, (W, H))
        assert shadow.whole.key[5] is True and stats.shadow_triangles > 0
        assert not r.needs_another_frame()           # the levels are still being made
        turned = Camera.look_at([0.5, 5.0, 5.0], [-145.0, 0.0, 145.0], fov_y_deg=60.0)
        r.render(turned, (W, H))                       # a mouse-look frame meanwhile
        assert shadow.whole.key[5] is True and shadow.renders == 1   # the same map, kept
        assert not r.needs_another_frame()
        gate.set()
        assert r.lod_job.wait(30.0)
        r.attach_lod()
        assert r.needs_another_frame()                 # now the full map is wanted
        r.render(turned, (W, H))
        assert shadow.whole.key[5] is False and shadow.renders == 2
        assert not r.needs_another_frame()
    finally:
        gate.set()
        r.release()


GROUND_Y, WALL_TOP = 0.0, 3.0


def house_on_ground():
    """A ground plane (wholly below the 'tall' height), a wall standing on it (partly above)
    and a roof slab (wholly above): the default view's building box is known exactly."""
    ground = quad((0.0, GROUND_Y, 0.0), (20.0, 0.0, 0.0), (0.0, 0.0, -20.0), 0, uv=False)
    wall = quad((0.0, WALL_TOP / 2, -1.0), (2.0, 0.0, 0.0), (0.0, WALL_TOP / 2, 0.0), 0,
                uv=False)
    roof = quad((0.5, WALL_TOP, -1.5), (3.0, 0.0, 0.0), (0.0, 0.0, -1.0), 0, uv=False)
    return scene_of([("ground", [ground]), ("wall", [wall]), ("roof", [roof])],
                    [Material("grey", (0.7, 0.7, 0.7, 1.0))])


def test_each_primitives_vertices_are_passed_over_once_for_the_first_frames_bounds(
        ctx, monkeypatch):
    scene = house_on_ground()
    passes = {"whole": [], "masked": []}
    real = scene_module.point_bounds

    def counting(points, where=None):
        passes["whole" if where is None else "masked"].append(id(points))
        return real(points, where)

    monkeypatch.setattr(scene_module, "point_bounds", counting)
    monkeypatch.setattr(views, "point_bounds", counting)
    import archwalk.render.gpu_scene as gpu_scene_module
    monkeypatch.setattr(gpu_scene_module, "point_bounds", counting, raising=False)
    gpu = GpuScene(ctx, scene)
    try:
        lo, hi = scene.bounds_scene()
        views.default_exterior_camera(scene)
    finally:
        gpu.release()
    prims = [p for _, p in scene.primitives()]
    assert sorted(passes["whole"]) == sorted(id(p.positions) for p in prims)
    assert passes["masked"] == [id(prims[1].positions)]            # the wall alone
    np.testing.assert_array_equal(lo, [-20.0, GROUND_Y, -20.0])
    np.testing.assert_array_equal(hi, [20.0, WALL_TOP, 20.0])
    # the building: the wall's top (above 0.2 m) and the roof touching it, on the ground
    b_lo, b_hi, ground = views.building_bounds_scene(scene)
    assert ground == GROUND_Y
    np.testing.assert_array_equal(b_lo, [-2.5, GROUND_Y, -2.5])
    np.testing.assert_array_equal(b_hi, [3.5, WALL_TOP, -0.5])
    for d, prim in zip(gpu.draws, prims):
        np.testing.assert_array_equal(d.lo, prim.positions.min(axis=0))
        np.testing.assert_array_equal(d.hi, prim.positions.max(axis=0))


def host_memory_available(ctx) -> bool:
    return HostBuffers.load(ctx) is not None


def render_big(ctx, monkeypatch, use_host: bool) -> np.ndarray:
    if not use_host:
        monkeypatch.setattr(host_buffers.HostBuffers, "load", classmethod(lambda cls, c: None))
    # levels of detail off: whether a build's interim or full levels are attached by the
    # second frame depends on the thread's timing, and the two renders must draw the same
    no_lod = options()
    no_lod.lod_pixel_error = 0.0
    r = Renderer(ctx, no_lod, scene=big_scene(), live=True)
    try:
        owns = r.gpu_scene._host is not None and all(
            r.gpu_scene._host.owns(b) for b in (r.gpu_scene.vbo, r.gpu_scene.ibo,
                                                 r.gpu_scene.uv_vbo))
        assert owns is use_host
        cam = Camera.look_at((0.0, 3.0, 9.0), (0.0, 0.5, 0.0), fov_y_deg=50.0)
        for _ in range(2):
            r.render(cam, (W, H))
        return r.read_aov("beauty").astype(np.float64)
    finally:
        r.release()
        monkeypatch.undo()


def test_host_memory_buffers_give_the_image_of_buffers_gl_allocated(ctx, monkeypatch):
    if not host_memory_available(ctx):
        pytest.skip("not llvmpipe with GL_AMD_pinned_memory")
    in_host = render_big(ctx, monkeypatch, use_host=True)
    allocated = render_big(ctx, monkeypatch, use_host=False)
    imgcheck.assert_close(in_host, allocated, 0.0, "host_buffers_same_image")


def test_a_host_buffer_is_written_read_and_freed_like_any_other(ctx):
    host = HostBuffers.load(ctx)
    if host is None:
        pytest.skip("not llvmpipe with GL_AMD_pinned_memory")
    data = np.arange(1000, dtype=np.uint32)
    buf = host.buffer(data.nbytes)
    assert host.owns(buf) and buf.size == data.nbytes
    host.map_for_writing(buf)[:] = data.view(np.uint8)
    buf.write(np.array([7], np.uint32), offset=4 * 10)
    got = np.frombuffer(buf.read(), np.uint32)
    expected = data.copy()
    expected[10] = 7
    np.testing.assert_array_equal(got, expected)
    host.release(buf)
    assert not host.owns(buf) and not host._memory


def test_the_levels_index_buffer_is_the_same_in_host_memory_and_in_gl_memory(
        ctx, monkeypatch, tmp_path):
    """The levels of detail's 16-bit index buffer, packed straight into host memory or into a
    temporary uploaded to GL (`GpuScene.buffer_filled_by`): both read back as each stored
    level range's rows offset by its cluster's base vertex."""
    if not host_memory_available(ctx):
        pytest.skip("not llvmpipe with GL_AMD_pinned_memory")
    from test_lod_interim import site

    from archwalk.lod.build import build_scene_lod

    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(tmp_path))
    levels = build_scene_lod(site())
    got = {}
    for use_host in (True, False):
        if not use_host:
            monkeypatch.setattr(host_buffers.HostBuffers, "load",
                                classmethod(lambda cls, c: None))
        r = Renderer(ctx, RenderOptions(ssao=False, lod_pixel_error=2.0))
        try:
            r.set_scene(site())
            assert r.wait_for_lod(60.0)
            lod, host = r.gpu_scene.lod, r.gpu_scene._host
            assert (host is not None and host.owns(lod.indices.buffer)) is use_host
            got[use_host] = lod.indices.absolute().astype(np.int64)
            bases = np.array([r.gpu_scene.draws[d].base_vertex for d in lod.cluster_draw])
        finally:
            r.release()
    expected = np.zeros(3 * len(levels.level_indices), np.int64)
    for c in range(len(levels.lo)):
        for k in range(levels.levels):
            f, n = int(levels.level_first[c, k]), int(levels.level_count[c, k])
            if f >= 0 and n > 0:
                expected[3 * f:3 * (f + n)] = levels.level_indices[f:f + n].reshape(-1) + bases[c]
    assert len(expected) > 0
    assert np.array_equal(got[True], expected) and np.array_equal(got[False], expected)

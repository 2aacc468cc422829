"""The live view's start-up upload (render/gpu_scene.py ``background``, render/lod.py
``wait_if_cached``): buffers filled by a worker thread hold exactly the primitives' data and end
with the same image as a synchronous upload; releasing during the fill is safe; the first frame
waits for levels of detail read from the cache, never for levels being built."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

import imgcheck
from imgcheck import scene_of
from archwalk.camera import Camera
from archwalk.render.gl_extras import BufferMapper
from archwalk.render.gpu_scene import GpuScene
from archwalk.render.options import RenderOptions
from archwalk.render.renderer import Renderer
from archwalk.render.vertex_format import VERTEX_DTYPE, octahedral_decode
from archwalk.scene import Material, Primitive

MATERIALS = [Material("grey", (0.7, 0.7, 0.7, 1.0)), Material("red", (0.8, 0.2, 0.1, 1.0))]
CAMERA = Camera.look_at((0.0, 3.0, 9.0), (0.0, 0.5, 0.0), fov_y_deg=50.0)
SIZE = (80, 60)


def grid(n: int, half_m: float, y_m: float = 0.0, uvs: bool = False, material: int = 0,
         tilt: float = 0.0) -> Primitive:
    """An (n x n)-cell square at height ``y_m``, 2 n^2 triangles facing +Y; normals tilted by
    ``tilt`` along +X and left unnormalised (the upload must normalise nothing itself)."""
    s = np.linspace(-half_m, half_m, n + 1)
    x, z = np.meshgrid(s, s, indexing="ij")
    pos = np.column_stack([x.ravel(), np.full(x.size, y_m), z.ravel()]).astype(np.float32)
    i = np.arange(n)[:, None] * (n + 1) + np.arange(n)[None, :]
    a, b, c, d = i, i + (n + 1), i + (n + 2), i + 1
    tri = np.concatenate([np.stack([a, d, c], -1).reshape(-1, 3),
                          np.stack([a, c, b], -1).reshape(-1, 3)]).astype(np.uint32)
    normals = np.tile(np.array([[tilt, 2.0, 0.0]], np.float32), (len(pos), 1))
    uv = np.column_stack([x.ravel(), z.ravel()]).astype(np.float32) if uvs else None
    return Primitive(pos, normals, uv, tri, material)


def big_scene():
    """One primitive past the background fill's 262 144-row steps (vertices and triangles),
    one with uvs, one small plane in another material."""
    return scene_of([("ground", [grid(520, 6.0)]),
                     ("slab", [grid(3, 1.0, y_m=0.5, uvs=True, material=1, tilt=0.5)]),
                     ("roof", [grid(2, 0.5, y_m=1.5, tilt=-0.3)])], MATERIALS)


def test_the_background_fill_writes_every_primitive_where_its_draw_says(ctx):
    assert BufferMapper.load() is not None, "the offscreen context must offer buffer mapping"
    scene = big_scene()
    gpu = GpuScene(ctx, scene, background=True)
    try:
        assert gpu._fill is not None            # the worker really filled them
        gpu.finish_upload()
        assert not gpu.uploading
        prims = [p for _, p in scene.primitives()]
        vertices = np.frombuffer(gpu.vbo.read(), VERTEX_DTYPE)
        indices = gpu.indices.absolute()        # 16-bit chunks decoded (render.index_chunks)
        uvs = np.frombuffer(gpu.uv_vbo.read(), np.float32).reshape(-1, 2)
        # the reference: primitives one after another, indices shifted by the vertices before
        base = np.cumsum([0] + [len(p.positions) for p in prims])
        assert len(vertices) == base[-1] and len(indices) == sum(p.indices.size for p in prims)
        first = 0
        for k, (prim, draw) in enumerate(zip(prims, gpu.draws)):
            rows = vertices[base[k]:base[k + 1]]
            assert np.array_equal(rows["position"], prim.positions)
            unit = prim.normals / np.linalg.norm(prim.normals, axis=1, keepdims=True)
            decoded = octahedral_decode(rows["normal"]).astype(np.float64)
            # the angle from the cross product (arccos of a float32 dot is 3e-4 rad coarse)
            sine = np.linalg.norm(np.cross(decoded, unit.astype(np.float64)), axis=1)
            assert np.arcsin(np.clip(sine, 0.0, 1.0)).max() < 1e-4
            assert (draw.first, draw.base_vertex) == (first, base[k])
            assert np.array_equal(indices[first:first + prim.indices.size],
                                  prim.indices.reshape(-1).astype(np.int64) + base[k])
            if prim.uvs is not None:
                assert np.array_equal(uvs[base[k]:base[k + 1]], prim.uvs)
            first += prim.indices.size
        at_once = GpuScene(ctx, scene)
        try:
            assert at_once.vbo.read() == gpu.vbo.read() and at_once.ibo.read() == gpu.ibo.read()
        finally:
            at_once.release()
    finally:
        gpu.release()


def render_beauty(ctx, scene, live: bool):
    options = RenderOptions(ssao=False, lod_pixel_error=0.0)   # no levels: the same draws
    renderer = Renderer(ctx, options, scene=scene, live=live)
    try:
        assert (renderer.gpu_scene._fill is not None) == live
        renderer.render(CAMERA, SIZE, extra_outputs=("depth",))
        return (renderer.read_aov("beauty").astype(np.float64),
                renderer.read_aov("depth").astype(np.float64))
    finally:
        renderer.release()


def test_a_streamed_upload_ends_with_the_same_image_as_an_all_at_once_one(ctx):
    scene = big_scene()
    streamed, streamed_depth = render_beauty(ctx, scene, live=True)
    at_once, at_once_depth = render_beauty(ctx, scene, live=False)
    assert np.isfinite(at_once_depth).sum() > 0.3 * at_once_depth.size    # the model is seen
    imgcheck.assert_close(streamed, at_once, 0.0, "stream_upload_beauty")
    imgcheck.assert_close(np.nan_to_num(streamed_depth, posinf=1e9),
                          np.nan_to_num(at_once_depth, posinf=1e9), 0.0, "stream_upload_depth")


def test_releasing_while_the_worker_fills_waits_for_it(ctx):
    gpu = GpuScene(ctx, big_scene(), background=True)
    gpu.release()           # would write into freed memory if it did not join the worker first
    assert gpu.vbo is None and gpu.draws == []


@pytest.fixture
def lod_cache_dir(tmp_path, monkeypatch):
    pytest.importorskip("meshoptimizer")
    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(tmp_path))
    return tmp_path


def lod_scene():
    # a fine plane simplifies well: it gets levels of detail
    return scene_of([("ground", [grid(64, 4.0)])], MATERIALS)


def test_the_first_frame_waits_for_levels_read_from_the_cache_never_for_a_build(
        ctx, lod_cache_dir, monkeypatch):
    import archwalk.render.lod as render_lod

    real_build = render_lod.build_scene_lod
    gate, builds = threading.Event(), []

    def gated_build(scene, **kwargs):
        builds.append(1)
        gate.wait(30.0)
        return real_build(scene, **kwargs)

    monkeypatch.setattr(render_lod, "build_scene_lod", gated_build)
    options = RenderOptions(ssao=False, lod_pixel_error=1.0)
    # no cache entry: the levels are built, and the first frame does not wait for them
    building = Renderer(ctx, options, scene=lod_scene(), live=True)
    try:
        t0 = time.perf_counter()
        attached = building.wait_for_cached_lod(5.0)
        waited_s = time.perf_counter() - t0
        assert not attached and building.gpu_scene.lod is None and waited_s < 2.5
        assert not building.lod_job.done and building.lod_job.cache_hit is False
        gate.set()
        assert building.wait_for_lod(60.0)        # built and stored
        assert builds == [1] and building.lod_job.from_cache is False
    finally:
        building.release()
    # an entry now: the first frame waits for its read and draws the levels
    gate.clear()
    reading = Renderer(ctx, options, scene=lod_scene(), live=True)
    try:
        assert reading.wait_for_cached_lod(30.0)
        assert reading.gpu_scene.lod is not None and reading.lod_job.cache_hit is True
        assert builds == [1]                      # read, not built again
    finally:
        reading.release()
        gate.set()


def clustered_scene():
    """Two planes of several 16 m cluster cells each (their cluster order is not the file's
    order) in two materials, and a small roof without levels between them in the buffers."""
    return scene_of([("ground", [grid(48, 20.0)]),
                     ("roof", [grid(2, 0.5, y_m=1.5, tilt=-0.3)]),
                     ("deck", [grid(40, 18.0, y_m=0.4, material=1)])], MATERIALS)


def test_the_fill_writes_cached_levels_cluster_order_and_the_image_is_the_all_at_once_one(
        ctx, lod_cache_dir, monkeypatch):
    import archwalk.render.lod as render_lod

    options = RenderOptions(ssao=False, lod_pixel_error=1.0)
    # all at once: a synchronous upload, the levels built (and stored), then attached by
    # rewriting the index ranges in cluster order
    at_once = Renderer(ctx, options, scene=clustered_scene())
    try:
        assert at_once.wait_for_lod(120.0) and at_once.lod_job.from_cache is False
        lod = at_once.gpu_scene.lod.lod
        assert lod.primitive.tolist() == [0, 2] and len(lod.lo) > 2    # several clusters
        reference_ibo = at_once.gpu_scene.ibo.read()
        at_once.render(CAMERA, SIZE, extra_outputs=("depth",))
        reference = at_once.read_aov("beauty").astype(np.float64)
        reference_depth = at_once.read_aov("depth").astype(np.float64)
    finally:
        at_once.release()
    real_gather, gathers = render_lod.cluster_ordered_rows, []
    monkeypatch.setattr(render_lod, "cluster_ordered_rows",
                        lambda prims, levels: gathers.append(1) or real_gather(prims, levels))
    live = Renderer(ctx, options, scene=clustered_scene(), live=True)
    try:
        assert live.gpu_scene._fill is not None
        assert live.wait_for_cached_lod(30.0) and live.lod_job.from_cache is True
        # the worker wrote the cluster order into the mapped buffer: nobody gathered it
        assert live.lod_job.order_to_fill and gathers == []
        assert live.gpu_scene.cluster_ordered_lod is not None and live.gpu_scene.lod is not None
        assert live.gpu_scene.ibo.read() == reference_ibo
        live.render(CAMERA, SIZE, extra_outputs=("depth",))
        image = live.read_aov("beauty").astype(np.float64)
        depth = live.read_aov("depth").astype(np.float64)
    finally:
        live.release()
    assert np.isfinite(reference_depth).sum() > 0.3 * reference_depth.size   # the model is seen
    imgcheck.assert_close(image, reference, 0.0, "stream_cluster_order_beauty")
    imgcheck.assert_close(np.nan_to_num(depth, posinf=1e9),
                          np.nan_to_num(reference_depth, posinf=1e9), 0.0,
                          "stream_cluster_order_depth")


def test_levels_that_do_not_fit_the_scene_leave_the_file_order(ctx, lod_cache_dir):
    import archwalk.render.lod as render_lod

    scene = clustered_scene()
    gpu = GpuScene(ctx, scene, background=True)
    try:
        gpu.finish_upload()
        file_order = gpu.ibo.read()
    finally:
        gpu.release()
    levels = render_lod.build_scene_lod(scene)
    levels.order_offset = levels.order_offset.copy()
    levels.order_offset[1:] -= 1          # one triangle short per primitive: another scene

    class ReadLevels:             # a LodJob that has read ``levels`` from the cache
        answers = []

        def levels_for_fill(self, timeout_s):
            self.answers.append(True)
            return levels

        def decline_fill(self):
            self.answers.append(False)

    job = ReadLevels()
    gpu = GpuScene(ctx, scene, background=True, cluster_order=job)
    try:
        gpu.finish_upload()
        assert job.answers[0] is True and gpu.cluster_ordered_lod is None
        assert gpu.ibo.read() == file_order
    finally:
        gpu.release()

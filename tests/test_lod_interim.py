"""Interim levels of detail (archwalk/lod/build.py `build_interim`, render/lod.py `LodJob`):
a build first makes cheap sloppy levels of the same clusters, the renderer draws them until the
full levels replace them (their GL buffer released), the full levels equal a one-pass build and
only they are cached; the faster cluster order and cluster vertices equal their plain numpy
definitions."""

from __future__ import annotations

import dataclasses
import threading
import time

import numpy as np
import pytest

import imgcheck
from imgcheck import scene_of
from archwalk.camera import Camera
from archwalk.render.options import RenderOptions
from archwalk.render.renderer import Renderer
from archwalk.scene import Material

pytest.importorskip("meshoptimizer")

from archwalk.lod import build as lod_build  # noqa: E402
from archwalk.lod import cache as lod_cache  # noqa: E402
from archwalk.lod.build import INTERIM_FRACTIONS, build_scene_lod, cluster_order  # noqa: E402
from test_lod import grid_plane, uv_sphere  # noqa: E402

MATERIALS = [Material("grey", (0.7, 0.7, 0.7, 1.0)), Material("red", (0.8, 0.2, 0.2, 1.0))]


def site():
    """A 40 m ground plane (9 cells of the 16 m cluster grid) and two spheres of 1 m (one
    cluster each), in two materials."""
    return scene_of([("ground", [grid_plane(60, 20.0)]),
                     ("balls", [uv_sphere(48, 96, centre=(3.0, 1.0, -4.0)),
                                uv_sphere(40, 80, centre=(-12.0, 1.0, 10.0))])], MATERIALS)


def one_pass_reference(scene):
    """The levels as the one-pass build makes them (no interim levels asked for)."""
    return build_scene_lod(scene)


def test_interim_levels_share_the_clusters_and_the_full_levels_equal_a_one_pass_build():
    scene = site()
    seen = []
    final = build_scene_lod(scene, on_interim=seen.append)
    reference = one_pass_reference(scene)
    for name in reference.__dataclass_fields__:
        assert np.array_equal(getattr(final, name), getattr(reference, name)), name
    (interim,) = seen
    assert len(final.lo) > 3                  # the ground is cut into several clusters
    for name in ("primitive", "order_offset", "order", "cluster_primitive", "lo", "hi",
                 "full_first", "full_count"):
        assert np.array_equal(getattr(interim, name), getattr(final, name)), name
    assert interim.levels == len(INTERIM_FRACTIONS) + 1
    assert np.all(np.diff(interim.level_error_m, axis=1) >= 0.0)   # coarser: never smaller
    assert interim.triangles_at(interim.levels) < 0.2 * interim.triangles_at(0)


def test_interim_sphere_levels_report_an_error_that_bounds_the_real_one():
    prim = uv_sphere(64, 128)                  # ~16k triangles, radius 1 m, one cluster
    seen = []
    build_scene_lod(scene_of([("ball", [prim])], MATERIALS), on_interim=seen.append)
    (interim,) = seen
    rng = np.random.default_rng(3)
    for level in range(1, interim.levels + 1):
        f, n = interim.level_first[0, level - 1], interim.level_count[0, level - 1]
        assert f >= 0 and n < 0.5 * prim.triangle_count
        tri = interim.level_indices[f:f + n]
        w = rng.dirichlet((1.0, 1.0, 1.0), size=(len(tri), 8))
        points = np.einsum("tsk,tkd->tsd", w, prim.positions[tri].astype(np.float64))
        deviation = np.abs(np.linalg.norm(points, axis=-1) - 1.0).max()
        # plus the full detail's own chord sag, 1 - cos(pi / 128) = 0.3 mm
        assert deviation <= interim.level_error_m[0, level - 1] + 3.1e-4


def test_cluster_order_equals_the_cells_of_the_corners_mean():
    rng = np.random.default_rng(5)
    # corners on a 4 m lattice plus small offsets: many centroids close to the 16 m borders
    positions = (rng.integers(-20, 20, (3000, 3)) * 4.0
                 + rng.normal(0.0, 1e-3, (3000, 3))).astype(np.float32)
    triangles = rng.integers(0, 3000, (20000, 3)).astype(np.uint32)
    centroid = positions[triangles].mean(axis=1, dtype=np.float64)
    cell = np.floor((centroid - centroid.min(axis=0)) / 16.0).astype(np.int64)
    dims = cell.max(axis=0) + 1
    key = (cell[:, 0] * dims[1] + cell[:, 1]) * dims[2] + cell[:, 2]
    expected = np.argsort(key, kind="stable")
    order, starts = cluster_order(positions, triangles, 16.0)
    assert np.array_equal(order, expected)
    k = key[expected]
    assert np.array_equal(starts, np.r_[np.flatnonzero(np.r_[True, k[1:] != k[:-1]]), len(k)])


def test_cluster_vertices_equal_np_unique_and_leave_no_marks():
    rng = np.random.default_rng(7)
    vertices_of = lod_build._ClusterVertices(5000)
    for lo, hi, n in ((0, 5000, 900), (4000, 4100, 300), (17, 18, 2), (0, 5000, 4000)):
        cluster = rng.integers(lo, hi, (n, 3))
        used, local = vertices_of(cluster)
        expected_used, inverse = np.unique(cluster.reshape(-1), return_inverse=True)
        assert np.array_equal(used, expected_used)
        assert np.array_equal(local, inverse.reshape(-1, 3))
        assert not vertices_of.mark.any()


CAMERA = Camera.look_at((0.0, 6.0, 30.0), (0.0, 0.0, -10.0), fov_y_deg=50.0)
SIZE = (96, 64)


@pytest.fixture
def lod_cache_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(tmp_path))
    return tmp_path


def test_interim_levels_are_drawn_first_then_the_full_ones_replace_them(
        ctx, lod_cache_dir, monkeypatch):
    import archwalk.render.lod as render_lod

    real_build = render_lod.build_scene_lod
    gate = threading.Event()

    def build_held_after_the_interim(scene, on_interim=None):
        def offered(interim):
            on_interim(interim)
            gate.wait(30.0)          # the full levels wait until the test has drawn the interim

        return real_build(scene, on_interim=offered)

    monkeypatch.setattr(render_lod, "build_scene_lod", build_held_after_the_interim)
    options = RenderOptions(ssao=False, lod_pixel_error=2.0)
    building = Renderer(ctx, options, scene=site(), live=True)
    reading = None
    try:
        deadline_s = time.perf_counter() + 30.0
        while building.gpu_scene.lod is None and time.perf_counter() < deadline_s:
            building.render(CAMERA, SIZE)
            time.sleep(0.02)
        interim = building.gpu_scene.lod
        assert interim is not None and interim.interim and not building.lod_job.done
        assert "interim" in building.lod_status()
        coarse = building.render(CAMERA, SIZE)
        building.options.lod_pixel_error = 0.0          # full detail, for comparison
        full = building.render(CAMERA, SIZE)
        building.options.lod_pixel_error = 2.0
        assert coarse.triangles < 0.5 * full.triangles
        interim_buffer = interim.indices.buffer
        gate.set()
        assert building.lod_job.wait(60.0)
        final_stats = building.render(CAMERA, SIZE)
        final = building.gpu_scene.lod
        assert final is not None and not final.interim
        assert interim.indices is None                       # released ...
        assert type(interim_buffer.mglo).__name__ == "InvalidObject"   # ... on the GPU too
        final_img = building.read_aov("beauty").astype(np.float64)
        # only the full levels are cached, and they are the one-pass build's
        entries = sorted(lod_cache_dir.glob("lod-*.npz"))
        assert len(entries) == 1
        stored = lod_cache.load(lod_cache.lod_key(building.gpu_scene.scene))
        reference = one_pass_reference(site())
        for name in reference.__dataclass_fields__:
            assert np.array_equal(getattr(stored, name), getattr(reference, name)), name
        assert np.array_equal(final.error_m[:, 1:], reference.level_error_m)
        # the same image as the levels read from the cache on a fresh view
        monkeypatch.setattr(render_lod, "build_scene_lod", real_build)
        reading = Renderer(ctx, options, scene=site(), live=True)
        assert reading.wait_for_cached_lod(30.0) and reading.lod_job.from_cache
        cached_stats = reading.render(CAMERA, SIZE)
        assert cached_stats.triangles == final_stats.triangles
        imgcheck.assert_close(final_img, reading.read_aov("beauty").astype(np.float64), 0.0,
                              "lod_interim_final_vs_cached")
    finally:
        gate.set()
        building.release()
        if reading is not None:
            reading.release()


def test_levels_fit_only_the_scene_they_were_made_for(ctx):
    from archwalk.render.gpu_scene import GpuScene
    from archwalk.render.lod import fits_scene

    levels = build_scene_lod(site())
    gpu = GpuScene(ctx, site())
    try:
        assert fits_scene(gpu, levels)
        shifted = dataclasses.replace(levels, order_offset=levels.order_offset.copy())
        shifted.order_offset[1:] -= 1          # one triangle short per primitive
        assert not fits_scene(gpu, shifted)
    finally:
        gpu.release()


def test_the_interim_levels_buffer_is_freed_before_the_full_levels_are_made(
        ctx, lod_cache_dir, monkeypatch):
    """Both level buffers at once were a first open's peak: when the full levels replace the
    interim ones, the interim buffer is released first."""
    import archwalk.render.lod as render_lod
    import archwalk.render.renderer as renderer_module

    real_build, real_gpu_lod = render_lod.build_scene_lod, renderer_module.GpuLod
    gate = threading.Event()
    interim_freed_at_full_build = []

    def build_held_after_the_interim(scene, on_interim=None):
        def offered(interim):
            on_interim(interim)
            gate.wait(30.0)
        return real_build(scene, on_interim=offered)

    def recording_gpu_lod(gpu_scene, lod, *args, interim=False, **kwargs):
        if not interim:
            interim_freed_at_full_build.append(gpu_scene.lod is None and held[0].indices is None)
        return real_gpu_lod(gpu_scene, lod, *args, interim=interim, **kwargs)

    monkeypatch.setattr(render_lod, "build_scene_lod", build_held_after_the_interim)
    monkeypatch.setattr(renderer_module, "GpuLod", recording_gpu_lod)
    r = Renderer(ctx, RenderOptions(ssao=False, lod_pixel_error=2.0), scene=site(), live=True)
    try:
        deadline_s = time.perf_counter() + 30.0
        while r.gpu_scene.lod is None and time.perf_counter() < deadline_s:
            r.render(CAMERA, SIZE)
            time.sleep(0.02)
        held = [r.gpu_scene.lod]
        assert held[0] is not None and held[0].interim
        gate.set()
        assert r.lod_job.wait(60.0)
        r.render(CAMERA, SIZE)
        assert r.gpu_scene.lod is not None and not r.gpu_scene.lod.interim
        assert interim_freed_at_full_build == [True]
    finally:
        gate.set()
        r.release()

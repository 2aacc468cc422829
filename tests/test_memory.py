"""What stays resident once a model is shown and walkable (docs/benchmarks.md, "Memory"): arrays
that nothing reads again are released, and per-triangle arrays are not copied wider."""

from __future__ import annotations

import gc
import weakref

import numpy as np
import pytest

from archwalk.walk.collide import RayCollider
from archwalk.walk.raycast import RayCaster
from archwalk.walk.shapes import quad_triangles


def _floor(x0: float, x1: float, z0: float, z1: float) -> np.ndarray:
    """Two triangles of the y = 0 floor over [x0, x1] x [z0, z1], facing +Y (scene frame, m)."""
    return quad_triangles([x0, 0.0, z0], [x0, 0.0, z1], [x1, 0.0, z1], [x1, 0.0, z0])


def test_ray_collider_uses_the_casters_int32_object_ids_without_a_copy():
    # floor of object 7 under the feet, floor of object 3 far away
    tris = np.concatenate([_floor(-1.0, 1.0, -1.0, 1.0), _floor(10.0, 12.0, -1.0, 1.0)])
    ids = np.array([7, 7, 3, 3], np.int32)
    caster = RayCaster(tris, ids)
    collider = RayCollider(caster)
    assert np.shares_memory(collider.object_ids, caster.object_ids)
    assert collider.object_ids.nbytes == 4 * len(ids)
    hit = collider.ground(np.array([0.0, 0.1, 0.0]), 0.25, 0.5, 1.0)
    assert hit is not None and hit.object_index == 7 and abs(hit.height_m) < 1e-6
    far = collider.ground(np.array([11.0, 0.1, 0.0]), 0.25, 0.5, 1.0)
    assert far is not None and far.object_index == 3
    # a capsule standing on the first floor touches only object 7's triangles
    objects, _, _, _ = collider.contacts(np.array([0.0, 0.2, 0.0]), np.array([0.0, 1.5, 0.0]),
                                         0.25)
    assert objects.dtype == np.int64 and len(objects) and set(objects.tolist()) == {7}
    assert collider._objects(np.array([-1, 2])).tolist() == [-1, 3]   # -1: no triangle


def test_levels_of_detail_release_their_triangle_order_and_rows_once_on_the_gpu(ctx):
    pytest.importorskip("meshoptimizer")
    from test_lod import one_primitive_scene, uv_sphere

    from archwalk.lod.build import build_scene_lod
    from archwalk.render.lod import GpuLod
    from archwalk.render.renderer import Renderer

    scene = one_primitive_scene(uv_sphere(64, 128))
    lod = build_scene_lod(scene)
    assert len(lod.order) and len(lod.level_indices)
    order, rows = weakref.ref(lod.order), weakref.ref(lod.level_indices)
    renderer = Renderer(ctx)
    try:
        renderer.set_scene(scene)
        gpu_lod = GpuLod(renderer.gpu_scene, lod)
        del lod
        gc.collect()
        # no view of them is kept (a slice [:0] would keep the whole array alive)
        assert order() is None and rows() is None
        assert gpu_lod.lod.order.base is None and gpu_lod.lod.level_indices.base is None
        assert gpu_lod.lod.order.size == 0 and gpu_lod.lod.level_indices.size == 0
        assert gpu_lod.lod.level_indices.shape == (0, 3)     # (K, 3) rows, none kept
    finally:
        renderer.release()



def _two_door_scene():
    """Walls with two doorways; door "Door" is one primitive of its leaf and a frame (which
    stays static), door "Tür" a leaf alone, the floor last (rows after both doors)."""
    from archwalk.walk.shapes import SceneBuilder, box_triangles

    b = SceneBuilder()
    b.box("Wall_left", (-3.0, 0.0, -0.1), (0.0, 2.5, 0.1))
    b.box("Wall_mid", (0.92, 0.0, -0.1), (2.0, 2.5, 0.1))
    b.box("Wall_right", (2.92, 0.0, -0.1), (5.0, 2.5, 0.1))
    b.box("Lintels", (0.0, 2.05, -0.1), (2.92, 2.5, 0.1))
    frame = np.concatenate([box_triangles((-0.05, 0.0, 0.1), (0.0, 2.05, 0.15)),
                            box_triangles((0.92, 0.0, 0.1), (0.97, 2.05, 0.15))])
    b.add("Door", np.concatenate([frame[:12], box_triangles((0.005, 0.01, -0.02),
                                                            (0.905, 2.01, 0.02)), frame[12:]]))
    b.box("Tür", (2.005, 0.01, -0.02), (2.905, 2.01, 0.02))
    b.floor("Floor", -3.0, 5.0, -3.0, 3.0)
    return b.build()


def test_door_leaves_are_found_without_the_scenes_triangle_soup(monkeypatch):
    from archwalk.scene import Scene
    from archwalk.walk.doors import find_leaves

    scene = _two_door_scene()
    reference = find_leaves(scene, soup=scene.triangle_soup())
    assert [leaf.name for leaf in reference] == ["Door", "Tür"]

    def no_soup(self):
        raise AssertionError("the whole scene's float64 soup was made")

    monkeypatch.setattr(Scene, "triangle_soup", no_soup)
    found = find_leaves(scene)
    assert [leaf.name for leaf in found] == ["Door", "Tür"]
    # the leaf of "Door" is its rows 12..23 (after 4 boxes of 12), "Tür" the 12 after "Door"
    assert found[0].rows.tolist() == list(range(48 + 12, 48 + 24))
    assert found[1].rows.tolist() == list(range(48 + 36, 48 + 48))
    for a, b in zip(found, reference):
        assert np.array_equal(a.rows, b.rows) and np.array_equal(a.triangles, b.triangles)
        assert a.hinge_end == b.hinge_end and a.hinge_rule == b.hinge_rule
        assert np.array_equal(a.centre, b.centre) and a.width_m == b.width_m


def test_the_static_caster_of_a_door_scene_is_built_without_a_soup_and_equals_the_soups(
        monkeypatch):
    import archwalk.walk.raycast as raycast
    from archwalk.walk.door_caster import DoorCaster, walk_caster
    from archwalk.walk.doors import find_leaves, leaf_rows
    from archwalk.walk.options import WalkOptions

    scene = _two_door_scene()
    tris, ids = raycast.scene_triangles(scene)       # the reference: the masked soup
    keep = np.ones(len(tris), bool)
    keep[leaf_rows(find_leaves(scene))] = False
    reference = RayCaster(tris[keep], ids[keep])

    def no_soup(*_args):
        raise AssertionError("a soup of the scene was made for the static caster")

    monkeypatch.setattr(raycast, "_soup", no_soup)
    caster = walk_caster(scene, WalkOptions())
    assert isinstance(caster, DoorCaster)
    static = caster.static
    assert static.triangle_count == int(keep.sum()) == len(tris) - 24
    assert np.array_equal(static.object_ids, reference.object_ids)
    # bit for bit (empty child slots hold NaN boxes: compared as bits)
    assert np.array_equal(static.bvh.nodes.view(np.uint32), reference.bvh.nodes.view(np.uint32))
    assert np.array_equal(static.bvh.triangles, reference.bvh.triangles)
    assert np.array_equal(static.bvh.slot_to_input, reference.bvh.slot_to_input)
    assert caster.object_ids.dtype == np.int32
    assert caster.object_ids[static.triangle_count:].tolist() == [4] * 12 + [5] * 12


@pytest.mark.window
def test_a_still_viewer_attaches_levels_made_after_its_first_frame_and_frees_their_arrays(
        xvfb_display, monkeypatch, tmp_path):
    """Levels of detail that are ready only after the first frame are attached by the next
    loop step, with no render (the picture stays as it was), and the job lets go of its
    cluster-ordered triangles; the next render draws the levels."""
    pytest.importorskip("meshoptimizer")
    import threading

    from test_lod import one_primitive_scene, uv_sphere

    from archwalk.app.viewer import RunOptions, Viewer
    from archwalk.render.lod import LodJob
    from archwalk.settings import Settings

    monkeypatch.setenv("DISPLAY", xvfb_display)
    monkeypatch.setenv("ARCHWALK_CONFIG_DIR", str(tmp_path / "config"))
    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(tmp_path / "cache"))
    levels_gate = threading.Event()      # holds the levels until the first frames are shown
    run_levels = LodJob._run

    def held(job, use_cache):
        levels_gate.wait()
        run_levels(job, use_cache)

    monkeypatch.setattr(LodJob, "_run", held)
    settings = Settings()
    settings.viewer.width, settings.viewer.height = 160, 120
    settings.viewer.vsync = False
    collision_gate = threading.Event()   # no walking needed here
    run = RunOptions(gamepad=False, ui=False, wait_for_walking=False,
                     collision_gate=collision_gate)
    scene = one_primitive_scene(uv_sphere(64, 128))
    with Viewer(scene, settings, run) as v:
        for _ in range(3):
            assert v.step()
        renderer = v.renderer
        assert renderer.gpu_scene.lod is None and v.stats.rendered == 1
        before = renderer.read_aov("beauty")
        levels_gate.set()
        assert renderer.lod_job.wait(60.0)
        assert renderer.lod_job.reordered is not None    # what the job holds until attached
        assert v.step()
        assert renderer.gpu_scene.lod is not None
        assert renderer.lod_job.result is None and renderer.lod_job.reordered is None
        assert v.stats.rendered == 1                     # attached without a render
        assert np.array_equal(renderer.read_aov("beauty"), before)
        v.invalidate()
        assert v.step() and v.stats.rendered == 2
        assert v.last_frame_stats.triangles < scene.triangle_count   # drawn from the levels
        collision_gate.set()


def test_release_free_heap_gives_back_blocks_freed_below_a_live_one():
    """64 MiB of 64 KiB blocks from the heap, freed with one live block above them: glibc keeps
    them resident (only the heap's top is returned) until `release_free_heap`."""
    import ctypes
    import os
    import sys

    from archwalk.app import heap

    if heap._TRIM is None:
        assert not heap.release_free_heap()
        pytest.skip("no glibc malloc_trim here")
    libc = ctypes.CDLL("libc.so.6")
    libc.malloc.restype = ctypes.c_void_p
    libc.malloc.argtypes = [ctypes.c_size_t]
    libc.free.argtypes = [ctypes.c_void_p]

    def rss_mib():
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20

    block = 64 << 10                       # under glibc's smallest mmap threshold (128 KiB)
    blocks = [libc.malloc(block) for _ in range(1024)]
    for b in blocks:
        ctypes.memset(b, 1, block)         # resident
    top = libc.malloc(block)               # a live block above them keeps the heap's top
    for b in blocks:
        libc.free(b)
    freed = rss_mib()
    assert sys.platform.startswith("linux") and heap.release_free_heap()
    after = rss_mib()
    libc.free(top)
    assert freed - after > 48.0, (freed, after)

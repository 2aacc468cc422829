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


def _held_arrays(obj) -> list:
    """The numpy arrays among ``obj``'s attributes (one level deep into tuples)."""
    out = []
    for value in vars(obj).values():
        for v in (value if isinstance(value, tuple) else (value,)):
            if isinstance(v, np.ndarray):
                out.append(v)
    return out


def test_ray_collider_and_caster_hold_no_per_triangle_object_ids():
    # floor of object 7 under the feet, floor of object 3 far away
    tris = np.concatenate([_floor(-1.0, 1.0, -1.0, 1.0), _floor(10.0, 12.0, -1.0, 1.0)])
    ids = np.array([7, 7, 3, 3], np.int32)
    caster = RayCaster(tris, ids)
    collider = RayCollider(caster)
    # the ids are two runs (7 from triangle 0, 3 from triangle 2): nothing of length 4 holds them
    for arr in _held_arrays(caster) + _held_arrays(collider):
        assert not (arr.ndim == 1 and len(arr) == len(ids) and arr.dtype.kind in "iu"), arr
    assert caster.object_ids.tolist() == ids.tolist()
    assert caster.objects_of([3, -1, 0, 2, 1]).tolist() == [3, -1, 7, 3, 7]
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


def test_the_door_caster_numbers_objects_by_runs_as_the_soup_does():
    """Every triangle's object from the `DoorCaster` of a two-door scene equals the soup's
    numbering (the static rows in soup order, then each leaf's), without a (T,) id array held
    by the caster, its static part or a `RayCollider` over it."""
    from archwalk.walk.door_caster import DoorCaster, walk_caster
    from archwalk.walk.doors import find_leaves, leaf_rows
    from archwalk.walk.options import WalkOptions
    from archwalk.walk.raycast import scene_triangles

    scene = _two_door_scene()
    _, ids = scene_triangles(scene)
    leaves = find_leaves(scene)
    keep = np.ones(len(ids), bool)
    keep[leaf_rows(leaves)] = False
    expected = np.concatenate([ids[keep]] + [np.full(len(leaf.rows), leaf.object_index)
                                             for leaf in leaves])
    caster = walk_caster(scene, WalkOptions())
    assert isinstance(caster, DoorCaster) and caster.triangle_count == len(expected)
    every = np.arange(len(expected))
    assert caster.objects_of(every).tolist() == expected.tolist()
    assert [caster.object_index(t) for t in every] == expected.tolist()
    assert caster.object_ids.tolist() == expected.tolist()
    collider = RayCollider(caster)
    for holder in (caster, caster.static, collider):
        for arr in _held_arrays(holder):
            assert not (arr.ndim == 1 and len(arr) >= len(ids) // 2 and arr.dtype.kind in "iu")
    # a ray down onto the floor (the last object) names it, through cast and the collider
    floor = len(scene.objects) - 1
    hit = caster.cast(np.array([-2.0, 1.0, 2.0]), np.array([0.0, -1.0, 0.0]))
    assert hit is not None and hit.object_index == floor
    ground = collider.ground(np.array([-2.0, 0.1, 2.0]), 0.25, 0.5, 1.0)
    assert ground is not None and ground.object_index == floor


def test_cast_names_the_object_of_the_hit_triangle_from_the_runs():
    """`RayCaster.cast` (the single-ray kernel) over three floors of objects 5, 9, 5 at
    x = 0, 10, 20: each ray straight down hits its floor's triangles, and names its object."""
    tris = np.concatenate([_floor(x - 1.0, x + 1.0, -1.0, 1.0) for x in (0.0, 10.0, 20.0)])
    caster = RayCaster(tris, np.array([5, 5, 9, 9, 5, 5]))
    for x, obj, rows in ((0.0, 5, {0, 1}), (10.0, 9, {2, 3}), (20.0, 5, {4, 5})):
        hit = caster.cast(np.array([x + 0.3, 1.0, 0.2]), np.array([0.0, -2.0, 0.0]))
        assert hit is not None and hit.object_index == obj and hit.triangle in rows
        assert hit.distance_m == 1.0 and np.allclose(hit.point, [x + 0.3, 0.0, 0.2])
    assert caster.cast(np.array([5.0, 1.0, 0.0]), np.array([0.0, -1.0, 0.0])) is None


def test_released_rows_of_a_mapped_array_read_as_zeros_and_the_rest_stays():
    from archwalk.walk._bvh4 import aligned_empty
    from archwalk.walk.bvh import _release_rows

    boxes = aligned_empty((1 << 18, 6), np.float32)          # 6 MiB: a mapping of its own
    boxes.fill(1.0)
    _release_rows(boxes, 100_000)
    page_rows = 4096 // 24 + 1
    assert not boxes[page_rows:100_000 - page_rows].any()     # whole pages inside: given back
    assert (boxes[100_000:] == 1.0).all()
    small = np.ones((100, 6), np.float32)                    # on the heap: left alone
    _release_rows(small, 100)
    assert (small == 1.0).all()


def test_the_frontier_is_built_in_rounds_that_give_back_their_boxes(monkeypatch):
    """The parallel build's deferred subtrees run in rounds, each followed by the release of
    the boxes before the next pending one, ending with all of them; the tree is bit for bit
    the one built in a single round."""
    import archwalk.walk.bvh as bvh

    rng = np.random.default_rng(9)
    n = bvh._PARALLEL_MIN * 2
    centres = rng.uniform(0.0, 50.0, size=(n, 1, 3))
    tris = (centres + rng.normal(scale=0.2, size=(n, 3, 3))).astype(np.float32)
    released = []
    release = bvh._release_rows

    def recorded(array, rows):
        released.append((len(array), rows))
        release(array, rows)

    monkeypatch.setattr(bvh, "_release_rows", recorded)
    rounds = bvh.build_bvh(tris).bvh
    assert len(released) >= 4
    assert [r for _, r in released] == sorted(r for _, r in released)
    assert released[-1] == (n, n)
    monkeypatch.setattr(bvh, "_FRONTIER_BATCHES", 1)
    released.clear()
    single = bvh.build_bvh(tris).bvh
    assert len(released) == 1
    np.testing.assert_array_equal(rounds.nodes.view(np.uint32), single.nodes.view(np.uint32))
    np.testing.assert_array_equal(rounds.slots, single.slots)


def _random_soup(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    centres = rng.uniform(0.0, 50.0, size=(n, 1, 3))
    return (centres + rng.normal(scale=0.2, size=(n, 3, 3))).astype(np.float32)


def _zero_pages(array: np.ndarray, first_row: int, stop_row: int) -> bool:
    """Whether every whole page of array[first_row:stop_row] (on a page-aligned mapping) reads
    as zeros."""
    import mmap

    raw = array.reshape(-1).view(np.uint8)
    row_bytes = array.nbytes // len(array)
    start = -(-first_row * row_bytes // mmap.PAGESIZE) * mmap.PAGESIZE
    stop = stop_row * row_bytes // mmap.PAGESIZE * mmap.PAGESIZE
    return stop <= start or not raw[start:stop].any()


def test_the_binary_tree_is_given_back_region_by_region_during_the_collapse(monkeypatch):
    """The parallel build's subtrees, each in a slot region of its own, are given back once the
    collapse has read the last node of theirs, while it goes on with the others: every region
    of both tree arrays once, most of them before the collapse's last step, their whole pages
    reading as zeros afterwards.  The wide nodes are bit for bit those of a collapse that gives
    nothing back, so no node is read after its region went."""
    import archwalk.walk._bvh4 as bvh4
    import archwalk.walk.bvh as bvh

    tris = _random_soup(bvh._PARALLEL_MIN * 2, 11)
    events, trees = [], []
    step, binary_tree, release = bvh4.collapse, bvh._binary_tree, bvh._release_range

    def counted_step(*args):
        events.append("step")
        return step(*args)

    def kept_tree(boxes):
        built = binary_tree(boxes)
        trees.append(built)
        return built

    def recorded(array, first, stop):
        for name, tree_array in zip("nb ni".split(), trees[-1][:2] if trees else ()):
            if array is tree_array:
                events.append((name, first, stop))
        release(array, first, stop)

    monkeypatch.setattr(bvh4, "collapse", counted_step)
    monkeypatch.setattr(bvh, "_binary_tree", kept_tree)
    monkeypatch.setattr(bvh, "_release_range", recorded)
    released = bvh.build_bvh(tris).bvh
    nb, ni, _, _, _, regions = trees[-1]
    first, used, reserved = regions
    assert len(first) >= 8 and np.all(np.diff(first) > 0) and np.all(used <= reserved)
    expected = sorted(zip(first.tolist(), (first + reserved).tolist()))
    for name, array in (("nb", nb), ("ni", ni)):
        got = [(a, b) for e, a, b in (x for x in events if x != "step") if e == name]
        assert sorted(got) == expected
        assert all(_zero_pages(array, a, b) for a, b in got)
    last_step = len(events) - 1 - events[::-1].index("step")
    assert events.count("step") >= 4
    assert sum(1 for x in events[:last_step] if x != "step" and x[0] == "nb") > len(first) // 2
    monkeypatch.setattr(bvh, "_release_range", lambda array, first, stop: None)
    kept = bvh.build_bvh(tris).bvh
    np.testing.assert_array_equal(released.nodes.view(np.uint32), kept.nodes.view(np.uint32))
    np.testing.assert_array_equal(released.slots, kept.slots)
    assert released.depth == kept.depth


def test_the_indexed_slot_rows_are_made_while_the_build_order_is_given_back(monkeypatch):
    """An indexed build moves the slots' input rows into the slot rows a step at a time, giving
    the build order's pages back behind it, and scatters the vertex rows through inverses of a
    few input-row ranges, each made once and in order: no whole inverse of the input rows.  The
    slot rows are the input triangles' corners, as `scene_triangles` gives them."""
    import archwalk.walk.bvh as bvh
    from archwalk.scene import Material, Primitive, Scene, SceneObject
    from archwalk.walk.raycast import scene_triangles

    # 4 bytes a triangle of build order: over 1 MiB, so on a mapping of its own
    soup = _random_soup((1 << 18) + 5000, 12).reshape(-1, 3)
    split = 3 * 100_000                                 # two primitives, one over a range end
    prims = [Primitive(rows, np.zeros_like(rows), None,
                       np.arange(len(rows), dtype=np.uint32).reshape(-1, 3), 0)
             for rows in (soup[:split], soup[split:])]
    scene = Scene([SceneObject("s", prims)], [Material("m")])
    moved, inverted = [], []
    release, invert = bvh._release_range, bvh._invert_rows

    def recorded(array, first, stop):
        if array.dtype == np.int32 and array.ndim == 1:
            moved.append((first, stop, array))
        release(array, first, stop)

    def recorded_invert(slots, first_row, inverse, masks, bits):
        inverted.append((first_row, len(inverse)))
        invert(slots, first_row, inverse, masks, bits)

    monkeypatch.setattr(bvh, "_MOVE_ROWS", 4096)
    monkeypatch.setattr(bvh, "_release_range", recorded)
    monkeypatch.setattr(bvh, "_invert_rows", recorded_invert)
    caster = RayCaster.from_scene(scene)
    count = scene.triangle_count
    assert bvh._mapped(moved[0][2])
    assert [(a, b) for a, b, _ in moved] == [(a, min(a + 4096, count))
                                             for a in range(0, count, 4096)]
    assert all(_zero_pages(array, a, b) for a, b, array in moved)
    step = -(-count // bvh._INVERSE_STEPS)
    starts = [a for a, _ in inverted]
    assert all(size == step for _, size in inverted)       # 1/_INVERSE_STEPS of the rows
    # in row order, each range once, from row 0 to the last, no row left out: a range starts
    # where the second primitive does, as the first one's last range ends in its middle
    assert starts[0] == 0 and starts[-1] + step >= count and 100_000 in starts
    assert all(a < b <= a + step for a, b in zip(starts, starts[1:]))
    assert len(inverted) <= bvh._INVERSE_STEPS + len(prims)
    tris, _ = scene_triangles(scene)
    np.testing.assert_array_equal(caster.bvh.triangles, tris[caster.bvh.slot_to_input])
    np.testing.assert_array_equal(np.sort(caster.bvh.slot_to_input), np.arange(count))


def _vertex_bytes(gpu_scene) -> bytes:
    gpu_scene.finish_upload()
    return gpu_scene.vbo.read()


def test_uploaded_normals_are_dropped_but_for_the_door_candidates_and_doors_still_move(ctx):
    """After the upload, `release_uploaded_normals` leaves normals (copies) on the door's
    primitives only; its leaf then moves exactly as in a scene that kept every normal (the
    same vertex buffer bytes), and a leaf in a primitive whose normals were dropped takes
    them from the buffer (the same bytes when posed where the scene has it)."""
    from test_doors import door_scene

    from archwalk.render.moving_parts import MovingParts, release_uploaded_normals
    from archwalk.render.renderer import Renderer
    from archwalk.walk.doors import door_candidates, find_leaves

    def turned(angle_deg):
        a = np.radians(angle_deg)
        m = np.eye(4)
        m[[0, 0, 2, 2], [0, 2, 0, 2]] = [np.cos(a), np.sin(a), -np.sin(a), np.cos(a)]
        return m

    buffers = []
    for keep in ("all", "candidates", "none"):
        scene = door_scene()
        door = [i for i, o in enumerate(scene.objects) if o.name == "Door"]
        assert door_candidates(scene) == door
        leaves = find_leaves(scene)
        renderer = Renderer(ctx)
        try:
            renderer.set_scene(scene)
            gs = renderer.gpu_scene
            uploaded = _vertex_bytes(gs)
            if keep != "all":
                shared = scene.objects[door[0]].primitives[0].normals
                kept = door if keep == "candidates" else []
                assert release_uploaded_normals(gs, kept) > 0
                for i, obj in enumerate(scene.objects):
                    for prim in obj.primitives:
                        assert (prim.normals is not None) == (i in kept)
                if kept:
                    normals = scene.objects[door[0]].primitives[0].normals
                    assert not np.shares_memory(normals, shared)
                    np.testing.assert_array_equal(normals, shared)
            parts = MovingParts(gs, [leaf.rows for leaf in leaves])
            parts.set_poses({})
            at_rest = _vertex_bytes(gs)
            parts.set_poses({0: turned(90.0)})
            buffers.append((uploaded, at_rest, _vertex_bytes(gs)))
        finally:
            renderer.release()
    (up_all, rest_all, moved_all), (up_c, rest_c, moved_c), (up_n, rest_n, moved_n) = buffers
    assert up_all == up_c == up_n
    assert rest_all == up_all and rest_c == up_all and moved_c == moved_all
    assert rest_n == up_all            # the buffer's own normals, decoded and encoded again
    assert moved_n != up_all and len(moved_n) == len(moved_all)


@pytest.mark.window
def test_the_viewer_drops_the_normals_after_its_first_frame_but_the_doors(
        xvfb_display, monkeypatch, tmp_path):
    """Once the first frame is shown, the viewer's scene keeps vertex normals only on the door
    candidates' primitives, before walking's preparation starts, which still finds the leaf."""
    import threading

    from test_doors import door_scene

    from archwalk.app.viewer import RunOptions, Viewer
    from archwalk.settings import Settings

    monkeypatch.setenv("DISPLAY", xvfb_display)
    monkeypatch.setenv("ARCHWALK_CONFIG_DIR", str(tmp_path / "config"))
    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(tmp_path / "cache"))
    settings = Settings()
    settings.viewer.width, settings.viewer.height = 160, 120
    settings.viewer.vsync = False
    settings.walk.door_opening = "key"
    collision_gate = threading.Event()
    run = RunOptions(gamepad=False, ui=False, wait_for_walking=False,
                     collision_gate=collision_gate)
    scene = door_scene()
    with Viewer(scene, settings, run) as v:
        assert all(p.normals is not None for o in scene.objects for p in o.primitives)
        assert v.step()
        assert v.first_frame_s is not None and v.collision_job is not None
        for obj in scene.objects:
            for prim in obj.primitives:
                assert (prim.normals is not None) == (obj.name == "Door"), obj.name
        collision_gate.set()
        # a cold numba cache (a fresh clone) compiles the collision kernels here first
        assert v.collision_job.wait(300.0), "collision was not ready in 300 s"
        while not v.walkable:
            assert v.step()
        assert len(v.controller.doors) == 1       # the leaf, found after the drop


def test_a_scene_whose_normals_were_dropped_uploads_again_with_the_loaders_normals(ctx):
    """A second upload of a scene after `release_uploaded_normals` (another renderer of the
    same scene) gets each vertex's angle-weighted normal over its own triangles: for a box
    split at its hard edges, as the loader splits it, exactly the faces' normals, so the
    vertex buffer is byte-equal to the first upload's."""
    from archwalk.render.moving_parts import release_uploaded_normals
    from archwalk.render.renderer import Renderer
    from archwalk.scene import Material, Primitive, Scene, SceneObject
    from archwalk.walk.shapes import box_triangles

    tris = box_triangles((0.0, 0.0, 0.0), (2.0, 1.0, 3.0)).astype(np.float32)   # (12, 3, 3)
    positions = tris.reshape(-1, 3)
    indices = np.arange(len(positions), dtype=np.uint32).reshape(-1, 3)
    e1, e2 = tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    face = np.cross(e1, e2)
    face /= np.linalg.norm(face, axis=1, keepdims=True)
    normals = np.repeat(face, 3, axis=0).astype(np.float32)
    scene = Scene(objects=[SceneObject("Box", [Primitive(positions, normals, None, indices, 0)])],
                  materials=[Material("white")])
    bytes_of = []
    for _ in range(2):
        renderer = Renderer(ctx)
        try:
            renderer.set_scene(scene)
            bytes_of.append(_vertex_bytes(renderer.gpu_scene))
            release_uploaded_normals(renderer.gpu_scene, [])
        finally:
            renderer.release()
    assert scene.objects[0].primitives[0].normals is None
    assert bytes_of[0] == bytes_of[1]

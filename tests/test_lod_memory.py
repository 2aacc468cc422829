"""What a first open's level-of-detail build holds (archwalk/lod/build.py, lod/cache.py,
render/lod.py): a primitive's indices are viewed, not widened; the full levels' triangle order
is the array the interim levels made, not a concatenation of it; the cache writes the levels'
own arrays; the interim levels offered to the renderer carry their gathered rows but not the
order they were gathered in; attaching levels frees each primitive's gathered rows once
written."""

from __future__ import annotations

import gc
import threading
import weakref

import numpy as np
import pytest

pytest.importorskip("meshoptimizer")

from archwalk.lod import build as lod_build  # noqa: E402
from archwalk.lod import cache as lod_cache  # noqa: E402
from archwalk.lod.build import build_scene_lod, drawable_primitives  # noqa: E402
from archwalk.render import lod as render_lod  # noqa: E402
from test_lod_interim import site  # noqa: E402


def _rows_in_order(scene, lod, p: int) -> np.ndarray:
    """LOD primitive ``p``'s triangles (T, 3) in ``lod``'s cluster order, from the scene's
    own indices (the definition of the gather)."""
    prim = drawable_primitives(scene)[lod.primitive[p]]
    order = lod.order[lod.order_offset[p]:lod.order_offset[p + 1]]
    return np.asarray(prim.indices).reshape(-1, 3)[order]


def test_a_primitives_indices_reach_the_cluster_order_as_a_view_not_a_wider_copy(monkeypatch):
    scene = site()
    seen = []
    real = lod_build.cluster_order

    def recording(positions, triangles, cell_m=lod_build.CELL_M):
        seen.append(triangles)
        return real(positions, triangles, cell_m)

    monkeypatch.setattr(lod_build, "cluster_order", recording)
    build_scene_lod(scene, on_interim=lambda interim: None)
    indices = [p.indices for p in drawable_primitives(scene)]
    assert len(seen) == len(indices)          # the ground and the two spheres, once each
    for triangles, own in zip(seen, indices):
        assert np.shares_memory(triangles, own)
        assert triangles.dtype == np.asarray(own).dtype


def test_the_full_levels_order_is_the_interim_levels_array_with_the_one_pass_values():
    scene = site()
    interims = []
    final = build_scene_lod(scene, on_interim=interims.append)
    (interim,) = interims
    assert np.shares_memory(final.order, interim.order)     # no second copy at the end
    reference = build_scene_lod(scene)
    assert final.order.dtype == reference.order.dtype == np.int32
    assert np.array_equal(final.order, reference.order)
    assert np.array_equal(final.level_indices, reference.level_indices)


def test_the_cache_writes_the_levels_own_arrays_not_copies(monkeypatch, tmp_path):
    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(tmp_path))
    lod = build_scene_lod(site())
    written = {}

    def capture(target, arrays):
        written.update(arrays)
        return None                     # as for a folder that is not writable

    monkeypatch.setattr(lod_cache, "write_npz", capture)
    lod_cache.store("k", lod)
    assert set(written) == set(lod.__dataclass_fields__)
    for name, array in written.items():
        assert array is getattr(lod, name), name


def test_offered_interim_levels_carry_their_gathered_rows_but_not_their_order(monkeypatch):
    scene = site()
    start, taken = threading.Event(), {}
    real = render_lod.build_scene_lod

    def build(scene, on_interim=None):
        start.wait(10.0)

        def offer(interim):
            on_interim(interim)
            taken["interim"] = taken["job"].take_interim()    # the renderer's first poll

        return real(scene, on_interim=offer)

    monkeypatch.setattr(render_lod, "build_scene_lod", build)
    job = render_lod.LodJob(scene, use_cache=False)
    taken["job"] = job
    start.set()
    assert job.wait(60.0) and job.error is None
    interim, reordered = taken["interim"]
    final = job.result
    assert interim.order.size == 0 and interim.order.dtype == np.int32
    assert len(reordered) == len(final.primitive) == 3
    for p, rows in enumerate(reordered):          # the full levels have the same clusters
        assert np.array_equal(rows, _rows_in_order(scene, final, p))


def test_attaching_levels_frees_each_primitives_gathered_rows_once_it_is_written(ctx):
    from archwalk.render.renderer import Renderer

    scene = site()
    lod = build_scene_lod(scene)
    prims = drawable_primitives(scene)
    reordered = render_lod.cluster_ordered_rows(prims, lod)
    refs = [weakref.ref(rows) for rows in reordered]
    renderer = Renderer(ctx)
    try:
        renderer.set_scene(scene)
        gpu_scene = renderer.gpu_scene
        gpu_scene.finish_upload()
        alive_at_write = []
        real_write = gpu_scene.indices.write_segment

        def write(key, rows, *args):
            gc.collect()
            alive_at_write.append([ref() is not None for ref in refs])
            real_write(key, rows, *args)

        gpu_scene.indices.write_segment = write
        render_lod.GpuLod(gpu_scene, lod, reordered)
        # at the k-th write, the rows of the primitives before it are gone already
        assert alive_at_write == [[j >= k for j in range(len(refs))] for k in range(len(refs))]
        del write
        gpu_scene.indices.write_segment = real_write
    finally:
        renderer.release()


def test_the_level_rows_are_written_into_one_reserved_array_not_concatenated(monkeypatch):
    """The level rows of both builds are a view of one array reserved for the most they can
    be (each level of a cluster at most its triangles), not chunks joined at the end."""
    joins = []
    real_concatenate = np.concatenate

    def counting(arrays, *args, **kwargs):
        arrays = list(arrays)
        if arrays and all(getattr(a, "ndim", 0) == 2 and a.shape[1:] == (3,)
                          and a.dtype == np.uint32 for a in arrays):
            joins.append(len(arrays))
        return real_concatenate(arrays, *args, **kwargs)

    monkeypatch.setattr(lod_build.np, "concatenate", counting)
    seen = []
    scene = site()
    final = build_scene_lod(scene, on_interim=seen.append)
    lod_triangles = sum(drawable_primitives(scene)[d].triangle_count for d in final.primitive)
    for lod in (seen[0], final):
        reserved = lod.level_indices.base
        assert reserved is not None and reserved.dtype == np.uint32
        assert reserved.shape == (lod.levels * lod_triangles, 3)
        assert len(lod.level_indices) < len(reserved)
    assert joins == []          # no (K, 3) uint32 row chunks concatenated

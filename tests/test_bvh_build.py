"""The BVH build (`archwalk.walk.bvh.build_bvh`): float32 input (a scene's triangles, no float64
copy) builds exactly the tree float64 input of the same values builds; the parallel build's tree
is valid (every triangle in exactly one leaf, boxes contain what they hold) and its hits are the
brute force's; `scene_triangles` gives the rows of ``Scene.triangle_soup()``."""

from __future__ import annotations

import numpy as np

from archwalk.walk.bvh import _PARALLEL_MIN
from archwalk.walk.raycast import RayCaster, scene_triangles

from test_raycast_queries import _brute_force


def _float32_scene(n_tris: int, seed: int, size_m: float = 0.05) -> np.ndarray:
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-5.0, 5.0, size=(n_tris, 1, 3))
    return (centres + rng.normal(scale=size_m, size=(n_tris, 3, 3))).astype(np.float32)


def _assert_valid_tree(bvh, n_input: int, skipped=()) -> None:
    """Every kept input triangle in exactly one leaf slot, the leaves tiling the slots; leaf
    boxes contain their triangles; inner children's boxes contain their own children's."""
    node, link, count, box = bvh.child_slots()
    leaf, inner = count > 0, count == 0
    kept = np.setdiff1d(np.arange(n_input), np.asarray(skipped, np.int64))
    assert np.array_equal(np.sort(bvh.slot_to_input), kept)
    order = np.argsort(link[leaf])
    first, n_leaf = link[leaf][order], count[leaf][order]
    assert first[0] == 0 and np.array_equal(first[1:], (first + n_leaf)[:-1])
    assert first[-1] + n_leaf[-1] == len(kept) and np.all(n_leaf <= 4)
    # Leaf boxes against their triangles (every leaf, vectorised over its up to 4 slots).
    tris = bvh.triangles.astype(np.float64)
    for j in range(4):
        has = n_leaf > j
        t = tris[first[has] + j]                                    # (L, 3, 3)
        b = box[leaf][order][has].astype(np.float64)
        assert np.all(t.min(axis=1) >= b[:, :3]) and np.all(t.max(axis=1) <= b[:, 3:])
    # Each wide node's children against the box its parent holds for it.
    parent_box = np.full((bvh.node_count, 6), np.nan)
    parent_box[link[inner]] = box[inner]
    has_parent = ~np.isnan(parent_box[node, 0])
    assert np.count_nonzero(~has_parent) == np.count_nonzero(node == 0)   # only the root's
    pb, cb = parent_box[node[has_parent]], box[has_parent].astype(np.float64)
    assert np.all(cb[:, :3] >= pb[:, :3]) and np.all(cb[:, 3:] <= pb[:, 3:])


def test_float32_input_builds_the_float64_tree():
    tris = _float32_scene(_PARALLEL_MIN + 5000, 1)       # the parallel build
    # A tiny triangle whose normal underflows in float32 arithmetic (not in float64), a
    # non-finite one and a zero-area one: the same ones are skipped for either input dtype.
    tris[10] = [[0, 0, 20], [1e-30, 0, 20], [0, 1e-30, 20]]     # above the rest
    tris[11, 1, 2] = np.nan
    tris[12] = [[1, 1, 1], [2, 2, 2], [3, 3, 3]]
    c32 = RayCaster(tris)
    c64 = RayCaster(tris.astype(np.float64))
    assert (c32.skipped_nonfinite, c32.skipped_degenerate) == (1, 1)
    assert (c64.skipped_nonfinite, c64.skipped_degenerate) == (1, 1)
    assert c32.bvh.triangles.dtype == np.float32
    np.testing.assert_array_equal(c32.bvh.nodes, c64.bvh.nodes)
    np.testing.assert_array_equal(c32.bvh.slot_to_input, c64.bvh.slot_to_input)
    np.testing.assert_array_equal(c32.bvh.triangles, c64.bvh.triangles)
    _assert_valid_tree(c32.bvh, len(tris), skipped=[11, 12])
    h = c32.cast([2.5e-31, 2.5e-31, 10.0], [0.0, 0.0, 1.0])
    assert h is not None and h.triangle == 10 and h.distance_m == 10.0


def test_parallel_build_hits_equal_brute_force():
    tris = _float32_scene(_PARALLEL_MIN + 1000, 2, size_m=0.2)
    caster = RayCaster(tris)
    _assert_valid_tree(caster.bvh, len(tris))
    rng = np.random.default_rng(3)
    o = rng.uniform(-5.0, 5.0, size=(24, 3))
    d = rng.normal(size=(24, 3))
    dist, tri, _ = caster.cast_batch(o, d)
    tris64 = tris.astype(np.float64)
    for k in range(0, len(o), 8):                 # 8 rays at a time: (8, T, 3) temporaries
        t_ref, tri_ref, ambiguous = _brute_force(tris64, o[k:k + 8], d[k:k + 8])
        sure = ~ambiguous
        np.testing.assert_array_equal(tri[k:k + 8][sure], tri_ref[sure])
        got = dist[k:k + 8][sure & (tri_ref >= 0)]
        np.testing.assert_allclose(got, t_ref[sure & (tri_ref >= 0)], rtol=1e-9, atol=0)
    assert np.count_nonzero(tri >= 0) >= 16


def test_scene_triangles_are_the_soup_rows():
    from archwalk.scene import Material, Primitive, Scene, SceneObject

    rng = np.random.default_rng(4)

    def prim(n_vertices, n_tris, material):
        pos = rng.uniform(-1, 1, size=(n_vertices, 3)).astype(np.float32)
        idx = rng.integers(0, n_vertices, size=(n_tris, 3)).astype(np.uint32)
        return Primitive(pos, np.zeros_like(pos), None, idx, material)

    scene = Scene([SceneObject("a", [prim(10, 7, 0), prim(5, 3, 1)]), SceneObject("empty"),
                   SceneObject("b", [prim(8, 0, 0), prim(9, 4, 1)])],
                  [Material("m0"), Material("m1")])
    tris, obj = scene_triangles(scene)
    soup, soup_obj, _ = scene.triangle_soup()
    assert tris.dtype == np.float32 and tris.shape == (14, 3, 3)
    np.testing.assert_array_equal(tris.astype(np.float64), soup)
    np.testing.assert_array_equal(obj, soup_obj)
    a, b = RayCaster.from_scene(scene), RayCaster(soup, soup_obj)
    o = rng.uniform(-1, 1, size=(500, 3))
    d = rng.normal(size=(500, 3))
    for x, y in zip(a.cast_batch(o, d), b.cast_batch(o, d)):
        np.testing.assert_array_equal(x, y)
    empty = Scene([SceneObject("none")], [Material("m")])
    e_tris, e_obj = scene_triangles(empty)
    assert e_tris.shape == (0, 3, 3) and e_obj.shape == (0,)
    assert RayCaster.from_scene(empty).hittable_count == 0


def test_from_scene_builds_the_soup_tree_without_the_soup():
    """`RayCaster.from_scene` builds from the primitives' indexed vertices: the same nodes,
    triangle store, slot map and object ids as the caster over `scene_triangles`' soup, for a
    scene of one big primitive (its own arrays) and small ones (joined into one part), with a
    non-finite, a zero-area and an out-of-range (clipped) triangle, on the parallel build."""
    from archwalk.scene import Material, Primitive, Scene, SceneObject
    from archwalk.walk.raycast import _PART_MIN

    rng = np.random.default_rng(5)

    def prim(n_tris, material):
        n_vertices = max(3, n_tris)           # about as many vertices as triangles (shared)
        pos = rng.uniform(-5, 5, size=(n_vertices, 3)).astype(np.float32)
        near = rng.integers(0, n_vertices, size=(n_tris, 1))
        idx = np.minimum(near + rng.integers(0, 3, size=(n_tris, 3)), n_vertices - 1)
        return Primitive(pos, np.zeros_like(pos), None, idx.astype(np.uint32), material)

    big = prim(_PARALLEL_MIN, 0)
    big.positions[7] = [np.inf, 0.0, 0.0]
    big.indices[3] = [1, 1, 2]                               # zero area
    small = [prim(n, 1) for n in (10, 3000, _PART_MIN, 5)]
    small[0].indices[4] = [0, 1, 1_000_000]                  # clipped to the last vertex
    scene = Scene([SceneObject("a", [small[0], big]), SceneObject("none"),
                   SceneObject("b", small[1:])], [Material("m0"), Material("m1")])
    tris, obj = scene_triangles(scene)
    soup = RayCaster(tris, obj)
    indexed = RayCaster.from_scene(scene)
    assert soup.skipped_nonfinite >= 1 and soup.skipped_degenerate >= 1
    assert (indexed.skipped_nonfinite, indexed.skipped_degenerate) == (
        soup.skipped_nonfinite, soup.skipped_degenerate)
    assert indexed.triangle_count == len(tris) == scene.triangle_count
    assert indexed.bvh.triangles.dtype == np.float32
    np.testing.assert_array_equal(indexed.bvh.nodes.view(np.uint32),
                                  soup.bvh.nodes.view(np.uint32))
    np.testing.assert_array_equal(indexed.bvh.slot_to_input, soup.bvh.slot_to_input)
    np.testing.assert_array_equal(indexed.bvh.triangles, tris[soup.bvh.slot_to_input])
    np.testing.assert_array_equal(indexed.object_ids, obj)
    assert indexed.bvh.depth == soup.bvh.depth
    _assert_valid_tree(indexed.bvh, len(tris), skipped=np.flatnonzero(
        ~np.isin(np.arange(len(tris)), indexed.bvh.slot_to_input)))

"""Ray queries of the BVH caster against an independent brute-force numpy reference, and its
behaviour on bad or degenerate input."""

from __future__ import annotations

import numpy as np
import pytest

from archwalk.walk.raycast import Hit, RayCaster


def _brute_force(tris, origins, directions, eps_edge=1e-7):
    """Nearest hit per ray by Möller–Trumbore over every triangle (float64, vectorised).
    Returns (t metres along the unit direction, triangle, ambiguous) where ambiguous marks rays
    whose nearest hit lies within eps_edge (barycentric) of an edge, or whose two nearest hits are
    nearly equal — there a non-watertight test may legitimately disagree."""
    d = directions / np.linalg.norm(directions, axis=1, keepdims=True)
    v0, e1, e2 = tris[:, 0], tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    p = np.cross(d[:, None, :], e2[None, :, :])                    # (N, T, 3)
    det = np.einsum("ntk,tk->nt", p, e1)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / det
        s = origins[:, None, :] - v0[None, :, :]
        u = np.einsum("ntk,ntk->nt", s, p) * inv
        q = np.cross(s, e1[None, :, :])
        v = np.einsum("nk,ntk->nt", d, q) * inv
        t = np.einsum("ntk,tk->nt", q, e2) * inv
    ok = (np.abs(det) > 1e-300) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= 0)
    t = np.where(ok, t, np.inf)
    order = np.argsort(t, axis=1)
    best = order[:, 0]
    rows = np.arange(len(origins))
    t_best = t[rows, best]
    margin = np.minimum(np.minimum(u, v), 1 - u - v)[rows, best]
    second = t[rows, order[:, 1]]
    near_any_edge = np.any((np.abs(np.minimum(np.minimum(u, v), 1 - u - v)) < eps_edge)
                           & (t >= 0), axis=1)
    with np.errstate(invalid="ignore"):
        close_second = np.isfinite(second) & (second - t_best <= 1e-9 * t_best)
    ambiguous = (np.isfinite(t_best) & (margin < eps_edge)) | near_any_edge | close_second
    return t_best, np.where(np.isfinite(t_best), best, -1), ambiguous


def _random_scene(n_tris, seed, size=0.3, spread=2.0):
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-spread, spread, size=(n_tris, 1, 3))
    return centres + rng.normal(scale=size, size=(n_tris, 3, 3))


def test_nearest_hit_matches_brute_force():
    tris = _random_scene(300, 1)
    rng = np.random.default_rng(2)
    o = rng.uniform(-3, 3, size=(3000, 3))
    d = rng.normal(size=(3000, 3)) * rng.uniform(0.01, 100, size=(3000, 1))  # not unit length
    caster = RayCaster(tris)
    dist, tri, normal = caster.cast_batch(o, d)
    t_ref, tri_ref, ambiguous = _brute_force(tris, o, d)
    clear = ~ambiguous
    assert clear.sum() > 2500
    assert np.array_equal(tri[clear], tri_ref[clear])
    hit = clear & (tri_ref >= 0)
    assert hit.sum() > 500
    np.testing.assert_allclose(dist[hit], t_ref[hit], rtol=1e-9, atol=1e-12)
    # Normals: unit, perpendicular to the hit triangle, facing against the ray.
    du = d / np.linalg.norm(d, axis=1, keepdims=True)
    t_hit = tris[tri[hit]]
    n_ref = np.cross(t_hit[:, 1] - t_hit[:, 0], t_hit[:, 2] - t_hit[:, 0])
    n_ref /= np.linalg.norm(n_ref, axis=1, keepdims=True)
    np.testing.assert_allclose(np.abs(np.sum(normal[hit] * n_ref, axis=1)), 1.0, atol=1e-12)
    assert np.all(np.sum(normal[hit] * du[hit], axis=1) <= 0)


def test_single_cast_agrees_with_batch_and_reports_points():
    tris = _random_scene(200, 3)
    ids = np.arange(200, dtype=np.int32) % 7
    caster = RayCaster(tris, ids)
    rng = np.random.default_rng(4)
    o = rng.uniform(-3, 3, size=(300, 3))
    d = rng.normal(size=(300, 3))
    dist, tri, normal = caster.cast_batch(o, d)
    n_hits = 0
    for i in range(300):
        h = caster.cast(o[i], d[i])
        if tri[i] < 0:
            assert h is None
            continue
        n_hits += 1
        assert isinstance(h, Hit)
        assert h.triangle == tri[i] and h.distance_m == dist[i]
        assert h.object_index == ids[tri[i]] == caster.object_index(tri[i])
        np.testing.assert_array_equal(h.normal, normal[i])
        du = d[i] / np.linalg.norm(d[i])
        np.testing.assert_allclose(h.point, o[i] + dist[i] * du, rtol=0, atol=1e-12)
    assert n_hits > 30


def test_t_max_scalar_and_per_ray():
    # One big square at z = 5 (two triangles), rays straight up from z = 0.
    sq = np.array([[[-9, -9, 5], [9, -9, 5], [9, 9, 5]], [[-9, -9, 5], [9, 9, 5], [-9, 9, 5]]],
                  float)
    caster = RayCaster(sq)
    o = np.zeros((4, 3))
    o[:, 0] = [0.1, 0.2, 0.3, 0.4]
    d = np.tile([0.0, 0.0, 2.0], (4, 1))
    assert np.all(caster.cast_batch(o, d, 4.999)[1] == -1)
    assert np.all(caster.cast_batch(o, d, 5.0)[0] == 5.0)          # a hit at exactly t_max
    dist, tri, _ = caster.cast_batch(o, d, np.array([1.0, 5.0, 6.0, np.inf]))
    assert list(tri >= 0) == [False, True, True, True]
    assert caster.cast(o[0], d[0], 4.0) is None
    assert caster.cast(o[0], d[0]).distance_m == 5.0
    np.testing.assert_array_equal(caster.occluded_batch(o, d, np.array([1.0, 5.0, 6.0, 4.9])),
                                  [False, True, True, False])
    # Behind the origin is never hit; both faces are.
    assert caster.cast([0, 0, 6], [0, 0, 1]) is None
    h = caster.cast([0, 0, 6], [0, 0, -1])
    assert h.distance_m == 1.0 and h.normal[2] == 1.0


def test_occluded_matches_nearest_hit():
    tris = _random_scene(400, 5)
    caster = RayCaster(tris)
    rng = np.random.default_rng(6)
    o = rng.uniform(-3, 3, size=(10000, 3))
    d = rng.normal(size=(10000, 3))
    t_max = rng.uniform(0, 6, size=10000)
    dist, _, _ = caster.cast_batch(o, d)
    occ = caster.occluded_batch(o, d, t_max)
    assert np.array_equal(occ, dist <= t_max)
    assert 0 < occ.sum() < 10000
    # Batches this big are traced in a sorted order; answers still land on their own rays.
    # The small-batch (serial) and large-batch (parallel) paths agree.
    small = np.concatenate([caster.occluded_batch(o[i:i + 50], d[i:i + 50], t_max[i:i + 50])
                            for i in range(0, 10000, 50)])
    assert np.array_equal(small, occ)
    d_small = np.concatenate([caster.cast_batch(o[i:i + 10], d[i:i + 10])[0]
                              for i in range(0, 10000, 10)])
    assert np.array_equal(d_small, dist)


def test_nonfinite_triangles_are_skipped_and_counted():
    tris = _random_scene(100, 7)
    bad = tris.copy()
    bad[3, 1, 2] = np.nan
    bad[10, 0, 0] = np.inf
    bad[11, 2, 1] = -np.inf
    caster = RayCaster(bad)
    assert caster.skipped_nonfinite == 3
    assert caster.triangle_count == 100 and caster.hittable_count == 97
    rng = np.random.default_rng(8)
    o = rng.uniform(-3, 3, size=(2000, 3))
    d = rng.normal(size=(2000, 3))
    keep = np.setdiff1d(np.arange(100), [3, 10, 11])
    ref_dist, ref_tri, _ = RayCaster(tris[keep]).cast_batch(o, d)
    dist, tri, _ = caster.cast_batch(o, d)
    # Every other triangle still answers, under its original index.
    np.testing.assert_array_equal(dist, ref_dist)
    np.testing.assert_array_equal(tri, np.where(ref_tri >= 0, keep[ref_tri], -1))


def test_degenerate_triangles_are_never_hit():
    a = np.array([0.0, 0.0, 1.0])
    b = np.array([1.0, 0.0, 1.0])
    c = np.array([0.0, 1.0, 1.0])
    degenerate = np.array([
        [a, a, a],                       # a point
        [a, b, b],                       # repeated vertex
        [a, b, (a + b) / 2],             # collinear
        [a, b, a + 3 * (b - a)],         # collinear, outside the span
        [c, a, c],
    ])
    caster = RayCaster(degenerate)
    assert caster.skipped_degenerate == 5 and caster.triangle_count == 5
    rng = np.random.default_rng(9)
    targets = np.concatenate([degenerate.reshape(-1, 3),
                              a + rng.uniform(0, 1, size=(500, 1)) * (b - a)])
    o = rng.uniform(-1, 1, size=(len(targets), 3)) * [1, 1, 0]
    dist, tri, _ = caster.cast_batch(o, targets - o)
    assert np.all(tri == -1)
    assert caster.sphere_contacts(a, 0.5)[0].size == 0
    # Mixed with a real triangle, only the real one is hit.
    mixed = RayCaster(np.concatenate([degenerate, [[a, b, c]]]))
    h = mixed.cast([0.2, 0.2, 0.0], [0, 0, 1])
    assert h.triangle == 5 and h.distance_m == 1.0


def test_rays_in_the_plane_of_a_triangle():
    rng = np.random.default_rng(10)
    # Axis-aligned: exactly in the plane, passing through or beside the triangle: never a hit.
    tri = np.array([[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]])
    caster = RayCaster(tri)
    o = np.column_stack([rng.uniform(-2, 2, 1000), rng.uniform(-2, 2, 1000), np.zeros(1000)])
    d = np.column_stack([rng.normal(size=(1000, 2)), np.zeros(1000)])
    assert np.all(caster.cast_batch(o, d)[1] == -1)
    # Tilted planes: rays through the plane's points along in-plane directions.  Rounding puts them
    # a hair off the plane, so a hit may be reported, but only on the triangle itself.
    for seed in range(20):
        r = np.random.default_rng(seed)
        t = r.normal(size=(1, 3, 3))
        e1, e2 = t[0, 1] - t[0, 0], t[0, 2] - t[0, 0]
        s = r.uniform(-1, 2, size=(500, 2))
        o = t[0, 0] + s[:, :1] * e1 + s[:, 1:] * e2
        w = r.normal(size=(500, 2))
        d = w[:, :1] * e1 + w[:, 1:] * e2
        dist, hit_tri, _ = RayCaster(t).cast_batch(o, d)
        hit = hit_tri >= 0
        if hit.any():
            p = o[hit] + dist[hit, None] * d[hit] / np.linalg.norm(d[hit], axis=1, keepdims=True)
            n = np.cross(e1, e2)
            n /= np.linalg.norm(n)
            assert np.all(np.abs((p - t[0, 0]) @ n) < 1e-9)
            # Barycentric coordinates of the point within the triangle (plus rounding).
            m = np.stack([e1, e2], axis=1)
            uv = np.linalg.lstsq(m, (p - t[0, 0]).T, rcond=None)[0]
            assert np.all(uv >= -1e-6) and np.all(uv.sum(axis=0) <= 1 + 1e-6)


def test_bad_rays_and_empty_casters():
    caster = RayCaster(_random_scene(50, 11))
    o = np.zeros((4, 3))
    d = np.array([[0, 0, 0], [np.nan, 1, 0], [np.inf, 0, 0], [1, 0, 0]], float)
    o[3] = np.nan
    dist, tri, normal = caster.cast_batch(o, d)
    assert np.all(tri == -1) and np.all(np.isinf(dist)) and np.all(normal == 0)
    assert caster.cast([0, 0, 0], [0, 0, 0]) is None
    assert not caster.occluded_batch(o, d, 10.0).any()
    for empty in (RayCaster(np.zeros((0, 3, 3))), RayCaster(np.full((2, 3, 3), np.nan))):
        assert empty.cast([0, 0, 0], [1, 0, 0]) is None
        assert np.all(empty.cast_batch(np.zeros((3, 3)), np.ones((3, 3)))[1] == -1)
        assert not empty.occluded_batch(np.zeros((3, 3)), np.ones((3, 3)), 1.0).any()
        assert empty.capsule_contacts([0, 0, 0], [1, 0, 0], 1.0)[0].size == 0
    with pytest.raises(ValueError):
        RayCaster(np.zeros((5, 3)))
    with pytest.raises(ValueError):
        caster.cast_batch(np.zeros((3, 3)), np.zeros((2, 3)))


def test_small_batches_of_any_size_agree_with_single_casts():
    # Batches trace their rays in groups taken in turns; every batch size from 1 to 40 (one group,
    # uneven groups), with unusable rays and per-ray limits mixed in, must give each ray exactly
    # the answer of the single-ray traversal.
    tris = _random_scene(500, 14)
    caster = RayCaster(tris)
    rng = np.random.default_rng(15)
    for n in range(1, 41):
        o = rng.uniform(-3, 3, size=(n, 3))
        d = rng.normal(size=(n, 3))
        t_max = rng.choice([0.5, 2.0, np.inf], size=n)
        d[rng.random(n) < 0.15] = 0.0                   # never hits
        dist, tri, normal = caster.cast_batch(o, d, t_max)
        for i in range(n):
            h = caster.cast(o[i], d[i], t_max[i])
            if h is None:
                assert tri[i] == -1 and dist[i] == np.inf and np.all(normal[i] == 0)
            else:
                assert (tri[i], dist[i]) == (h.triangle, h.distance_m)
                np.testing.assert_array_equal(normal[i], h.normal)
    hits = caster.cast_batch(rng.uniform(-3, 3, (40, 3)), rng.normal(size=(40, 3)))[1]
    assert np.count_nonzero(hits >= 0) > 10


def test_large_build_matches_small_build():
    # Inputs large enough for the parallel build give the same answers as the reference.
    rng = np.random.default_rng(12)
    tris = _random_scene(120_000, 13, size=0.01, spread=5.0)
    caster = RayCaster(tris)
    bvh = caster.bvh
    node, link, count, box = bvh.child_slots()
    leaf, inner = count > 0, count == 0
    assert bvh.node_count < 120_000 // 2
    assert np.all(count[leaf] <= 4)
    # Every triangle appears in exactly one leaf slot, and the leaves tile the slots.
    assert np.array_equal(np.sort(bvh.slot_to_input), np.arange(120_000))
    order = np.argsort(link[leaf])
    first, n_leaf = link[leaf][order], count[leaf][order]
    assert first[0] == 0 and np.array_equal(first[1:], (first + n_leaf)[:-1])
    assert first[-1] + n_leaf[-1] == 120_000
    # Every wide node but the root is the child of exactly one node, laid out after it
    # (depth-first); nodes hold about 3 children on average (4 but where only leaves remain).
    assert np.array_equal(np.sort(link[inner]), np.arange(1, bvh.node_count))
    assert np.all(link[inner] > node[inner])
    assert len(node) > 2.5 * bvh.node_count
    o = rng.uniform(-5, 5, size=(200, 3))
    d = rng.normal(size=(200, 3))
    sub = np.unique(np.concatenate([caster.cast_batch(o, d)[1], np.arange(0, 120_000, 7)]))
    sub = sub[sub >= 0]
    dist, tri, _ = caster.cast_batch(o, d)
    ref_dist, ref_tri, _ = RayCaster(tris[sub]).cast_batch(o, d)
    # The nearest hit among a subset that contains it is the same triangle.
    np.testing.assert_array_equal(tri, np.where(ref_tri >= 0, sub[ref_tri], -1))
    np.testing.assert_array_equal(dist, ref_dist)
    # Leaf boxes contain their triangles; an inner child's box contains its children's boxes.
    box = box.astype(np.float64)
    for k in np.flatnonzero(leaf)[:: max(1, int(leaf.sum()) // 500)]:
        t = bvh.triangles[link[k]:link[k] + count[k]].reshape(-1, 3).astype(np.float64)
        assert np.all(t >= box[k, :3]) and np.all(t <= box[k, 3:])
    slot_of = {int(n): k for k, n in zip(np.flatnonzero(inner), link[inner])}
    for k in range(0, len(node), max(1, len(node) // 500)):
        parent = slot_of.get(int(node[k]))
        if parent is not None:
            assert np.all(box[k, :3] >= box[parent, :3]) and np.all(box[k, 3:] <= box[parent, 3:])


def test_from_scene_uses_the_scene_frame_and_object_indices():
    from archwalk.scene import Primitive, Scene, SceneObject, Material
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    prim = lambda z: Primitive(pos + np.float32([0, 0, z]), np.zeros((3, 3), np.float32), None,  # noqa: E731
                               np.array([[0, 1, 2]], np.uint32), 0)
    scene = Scene([SceneObject("a", [prim(1.0)]), SceneObject("empty"),
                   SceneObject("b", [prim(2.0)])], [Material("m")],
                  origin_m=np.array([5e5, 0.0, 5e6]))
    caster = RayCaster.from_scene(scene)
    assert caster.triangle_count == 2
    h = caster.cast([0.2, 0.2, 1.5], [0, 0, 1])
    assert h.object_index == 2 and h.distance_m == 0.5
    assert caster.cast([0.2, 0.2, 0.0], [0, 0, 1]).object_index == 0
    np.testing.assert_array_equal(caster.object_ids, [0, 2])

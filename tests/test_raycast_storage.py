"""Triangle storage of the BVH caster: float32 when every coordinate is a float32 number (what
the loaders produce), float64 otherwise, with float64 arithmetic either way, so both give the same
answers; and the float32 path is watertight and as exact as the float64 one."""

from __future__ import annotations

import numpy as np
import trimesh

from archwalk.walk.raycast import RayCaster

from test_raycast_queries import _brute_force
from test_raycast_watertight import _aimed_rays


def _float32_sphere(subdivisions: int, seed: int, offset=(0.0, 0.0, 0.0)):
    """A closed noisy icosphere whose coordinates are float32 numbers (as in a loaded scene)."""
    mesh = trimesh.creation.icosphere(subdivisions=subdivisions)
    rng = np.random.default_rng(seed)
    verts = mesh.vertices * rng.uniform(0.9, 1.1, size=(len(mesh.vertices), 1)) + offset
    return verts.astype(np.float32).astype(np.float64), np.asarray(mesh.faces)


def test_storage_dtype_follows_the_values():
    verts, faces = _float32_sphere(2, 1)
    tris = verts[faces]
    assert RayCaster(tris).bvh.triangles.dtype == np.float32
    nudged = tris.copy()
    nudged[7, 1, 2] += 1e-12                        # one coordinate a float32 cannot hold
    assert RayCaster(nudged).bvh.triangles.dtype == np.float64
    # Skipped (non-finite) triangles do not force float64.
    bad = tris.copy()
    bad[3, 0, 0] = np.nan
    caster = RayCaster(bad)
    assert caster.bvh.triangles.dtype == np.float32 and caster.skipped_nonfinite == 1
    # float32 vertices take half the bytes (the nudged corner may keep one vertex more)
    assert RayCaster(tris).bvh.vertices.nbytes < 0.55 * RayCaster(nudged).bvh.vertices.nbytes


def test_float32_and_float64_storage_give_identical_answers():
    # The same triangles, stored float32 in one caster and float64 in the other (a far triangle
    # no ray reaches holds a coordinate float32 cannot, forcing float64 storage).
    verts, faces = _float32_sphere(3, 2)
    tris = verts[faces]
    far = np.array([[[1e3 + 1e-9, 0.0, 0.0], [1e3, 1.0, 0.0], [1e3, 0.0, 1.0]]])
    c32 = RayCaster(tris)
    c64 = RayCaster(np.concatenate([tris, far]))
    assert c32.bvh.triangles.dtype == np.float32 and c64.bvh.triangles.dtype == np.float64
    rng = np.random.default_rng(3)
    o = rng.uniform(-1.2, 1.2, size=(20_000, 3))
    d = rng.normal(size=(20_000, 3))
    for a, b in zip(c32.cast_batch(o, d), c64.cast_batch(o, d)):
        np.testing.assert_array_equal(a, b)
    t_max = rng.uniform(0.0, 2.0, size=20_000)
    np.testing.assert_array_equal(c32.occluded_batch(o, d, t_max),
                                  c64.occluded_batch(o, d, t_max))
    k = int(np.flatnonzero(c64.cast_batch(o, d)[1] >= 0)[0])
    h32, h64 = c32.cast(o[k], d[k]), c64.cast(o[k], d[k])
    assert h32.distance_m == h64.distance_m and h32.triangle == h64.triangle
    np.testing.assert_array_equal(h32.normal, h64.normal)
    for k in range(20):
        a = rng.uniform(-1.0, 1.0, size=3)
        b = a + rng.normal(scale=0.3, size=3)
        got = c32.capsule_contacts(a, b, 0.2)
        ref = c64.capsule_contacts(a, b, 0.2)
        order_g, order_r = np.argsort(got[0]), np.argsort(ref[0])
        for x, y in zip(got, ref):
            np.testing.assert_array_equal(x[order_g], y[order_r])


def test_float32_storage_has_no_leaks_and_float64_precision():
    verts, faces = _float32_sphere(4, 4, offset=(0.25, -0.5, 0.125))
    caster = RayCaster(verts[faces])
    assert caster.bvh.triangles.dtype == np.float32
    o, d, target = _aimed_rays(verts, faces, 100_000, 5, 0.3)
    dist, tri, _ = caster.cast_batch(o, d)
    assert np.count_nonzero(tri < 0) == 0
    # Random rays against the float64 brute force: same triangle, distance within 1e-9 relative.
    rng = np.random.default_rng(6)
    small = verts[faces[:400]]
    sub = RayCaster(small)
    assert sub.bvh.triangles.dtype == np.float32
    ro = rng.uniform(-1.0, 1.0, size=(2000, 3))
    rd = rng.normal(size=(2000, 3))
    got_t, got_tri, _ = sub.cast_batch(ro, rd)
    t_ref, tri_ref, ambiguous = _brute_force(small, ro, rd)
    hit = ~ambiguous & (tri_ref >= 0)
    assert hit.sum() > 100
    assert np.array_equal(got_tri[hit], tri_ref[hit])
    np.testing.assert_allclose(got_t[hit], t_ref[hit], rtol=1e-9, atol=0)


def _cached_style_scene(rng, prims_tris=(300, 7, 1200)):
    """A scene whose primitives' positions and indices are consecutive rows of one array each,
    as `archwalk.loaders.cache` reads a scene; about 0.6 vertices a triangle."""
    from archwalk.scene import Material, Primitive, Scene, SceneObject

    counts = [max(3, int(0.6 * n)) for n in prims_tris]
    # one flat array viewed as rows, as np.load gives it
    positions = rng.uniform(-2.0, 2.0, size=3 * sum(counts)).astype(np.float32).reshape(-1, 3)
    prims, v = [], 0
    for n_tris, n_vertices in zip(prims_tris, counts):
        idx = rng.integers(0, n_vertices, size=(n_tris, 3)).astype(np.uint32)
        pos = positions[v:v + n_vertices]
        prims.append(Primitive(pos, np.zeros_like(pos), None, idx, 0))
        v += n_vertices
    scene = Scene([SceneObject("a", prims[:2]), SceneObject("b", prims[2:])], [Material("m")])
    return scene, positions


def test_the_bvh_indexes_the_scenes_positions_and_holds_no_triangle_copy():
    """A cached scene's caster keeps 16 bytes a triangle besides its nodes (the slot rows), and
    its vertices are the scene's own positions, not a copy; no array it holds is a (T, 3, 3)
    triangle store.  The old store kept 36 + 4 bytes a triangle of its own."""
    scene, positions = _cached_style_scene(np.random.default_rng(11))
    caster = RayCaster.from_scene(scene)
    bvh = caster.bvh
    p = caster.hittable_count
    assert p > 1000
    assert bvh.shares_vertices and np.shares_memory(bvh.vertices, positions)
    assert bvh.vertices.shape == positions.shape
    assert bvh.slots.shape == (p, 4) and bvh.slots.dtype == np.int32
    assert bvh.nbytes == bvh.nodes.nbytes + 16 * p
    held = [v for v in vars(bvh).values() if isinstance(v, np.ndarray)]
    assert all(a.ndim != 3 for a in held)
    own = [a for a in held if not np.shares_memory(a, positions)]
    assert sum(a.nbytes for a in own) <= bvh.nodes.nbytes + 16 * p


def test_indexed_storage_gives_the_soups_answers_and_the_brute_forces():
    """The caster over a scene's indexed vertices (shared positions, and the copy made when
    each primitive has arrays of its own) answers every query exactly as the caster over the
    same triangles as a soup, and its hits are the float64 brute force's."""
    from archwalk.scene import Primitive, Scene, SceneObject

    rng = np.random.default_rng(12)
    scene, _ = _cached_style_scene(rng)
    own = Scene([SceneObject(o.name, [Primitive(p.positions.copy(), p.normals, None,
                                                p.indices.copy(), 0) for p in o.primitives])
                 for o in scene.objects], scene.materials)
    soup, obj, _ = scene.triangle_soup()
    reference = RayCaster(soup, obj)
    shared, copied = RayCaster.from_scene(scene), RayCaster.from_scene(own)
    assert shared.bvh.shares_vertices and not copied.bvh.shares_vertices
    assert copied.bvh.vertices.shape == (sum(len(p.positions) for _, p in own.primitives()), 3)
    o = rng.uniform(-2.0, 2.0, size=(3000, 3))
    d = rng.normal(size=(3000, 3))
    t_max = rng.uniform(0.0, 3.0, size=3000)
    ref_hits = reference.cast_batch(o, d)
    for caster in (shared, copied):
        for got, want in zip(caster.cast_batch(o, d), ref_hits):
            np.testing.assert_array_equal(got, want)
        for got, want in zip(caster.cast_batch(o[:9], d[:9], 2.0),
                             reference.cast_batch(o[:9], d[:9], 2.0)):
            np.testing.assert_array_equal(got, want)
        np.testing.assert_array_equal(caster.occluded_batch(o, d, t_max),
                                      reference.occluded_batch(o, d, t_max))
        for k in range(10):
            got = caster.capsule_contacts(o[k], o[k] + d[k] * 0.2, 0.3)
            want = reference.capsule_contacts(o[k], o[k] + d[k] * 0.2, 0.3)
            for x, y in zip(got, want):
                np.testing.assert_array_equal(x, y)
        k = int(np.flatnonzero(ref_hits[1] >= 0)[0])
        hit, ref = caster.cast(o[k], d[k]), reference.cast(o[k], d[k])
        assert (hit.distance_m, hit.triangle, hit.object_index) == (
            ref.distance_m, ref.triangle, ref.object_index)
    t_ref, tri_ref, ambiguous = _brute_force(soup, o[:500], d[:500])
    hit = ~ambiguous & (tri_ref >= 0)
    assert hit.sum() > 100
    got_t, got_tri, _ = shared.cast_batch(o[:500], d[:500])
    assert np.array_equal(got_tri[hit], tri_ref[hit])
    np.testing.assert_allclose(got_t[hit], t_ref[hit], rtol=1e-9, atol=0)


def test_a_soups_equal_corners_share_vertex_rows_bit_for_bit():
    """A soup's caster merges equal corners of neighbouring slots into one vertex row (a closed
    sphere: well under the 3 rows a triangle of no merging) and gives back every triangle bit
    for bit, a corner at -0.0 kept apart from the same corner at +0.0."""
    verts, faces = _float32_sphere(3, 7)
    tris = verts[faces].astype(np.float32)
    bvh = RayCaster(tris).bvh
    assert bvh.vertices.shape[0] < 1.5 * len(tris)
    assert np.array_equal(bvh.triangles.view(np.uint32), tris[bvh.slot_to_input].view(np.uint32))
    signed = np.array([[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
                       [[-0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]], np.float32)
    bvh = RayCaster(signed).bvh
    assert bvh.vertices.shape[0] == 4
    assert np.array_equal(bvh.triangles.view(np.uint32),
                          signed[bvh.slot_to_input].view(np.uint32))

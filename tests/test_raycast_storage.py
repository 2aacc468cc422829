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
    assert RayCaster(tris).bvh.nbytes < 0.7 * RayCaster(nudged).bvh.nbytes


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

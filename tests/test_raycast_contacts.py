"""capsule_contacts / sphere_contacts against a brute-force numpy reference that minimises the
segment-triangle distance over every face of the (s, u, v) parameter domain (an active-set
enumeration, independent of the caster's Ericson-style case analysis)."""

from __future__ import annotations

import itertools

import numpy as np

from archwalk.walk.raycast import RayCaster

_TOL = 1e-12


def _constraint_sets():
    """Equality sets for the active constraints of s in [0, 1], u >= 0, v >= 0, u + v <= 1."""
    s_rows = [[], [([1, 0, 0], 0.0)], [([1, 0, 0], 1.0)]]
    u0, v0, w0 = ([0, 1, 0], 0.0), ([0, 0, 1], 0.0), ([0, 1, 1], 1.0)
    tri_rows = [[], [u0], [v0], [w0], [u0, v0], [u0, w0], [v0, w0]]
    for s_part, t_part in itertools.product(s_rows, tri_rows):
        rows = s_part + t_part
        if rows:
            c = np.array([r[0] for r in rows], float)
            g = np.array([r[1] for r in rows], float)
        else:
            c, g = np.zeros((0, 3)), np.zeros(0)
        yield c, g


def reference_segment_triangles(a, b, tris):
    """(distance (T,), closest point on triangle (T, 3), on segment (T, 3)) by brute force."""
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    t = len(tris)
    v0 = tris[:, 0]
    m = np.stack([np.broadcast_to(b - a, (t, 3)), -(tris[:, 1] - v0), -(tris[:, 2] - v0)],
                 axis=2)                                             # (T, 3, 3), columns s, u, v
    x0 = a - v0
    best = np.full(t, np.inf)
    best_y = np.zeros((t, 3))
    for c, g in _constraint_sets():
        if len(c):
            y0 = np.linalg.lstsq(c, g, rcond=None)[0]
            _, sv, vt = np.linalg.svd(c)
            null = vt[int(np.sum(sv > 1e-12)):].T                   # (3, k)
        else:
            y0, null = np.zeros(3), np.eye(3)
        r = x0 + m @ y0
        if null.shape[1]:
            mat = m @ null                                           # (T, 3, k)
            z = -np.einsum("tkj,tj->tk", np.linalg.pinv(mat), r)
            y = y0 + z @ null.T
        else:
            y = np.broadcast_to(y0, (t, 3)).copy()
        feasible = ((y[:, 0] >= -_TOL) & (y[:, 0] <= 1 + _TOL) & (y[:, 1] >= -_TOL)
                    & (y[:, 2] >= -_TOL) & (y[:, 1] + y[:, 2] <= 1 + _TOL))
        dist = np.linalg.norm(x0 + np.einsum("tij,tj->ti", m, y), axis=1)
        better = feasible & (dist < best)
        best[better] = dist[better]
        best_y[better] = y[better]
    on_seg = a + best_y[:, :1] * (b - a)
    on_tri = v0 + best_y[:, 1:2] * (tris[:, 1] - v0) + best_y[:, 2:3] * (tris[:, 2] - v0)
    return best, on_tri, on_seg


def _check_query(caster, tris, a, b, radius):
    tri, q_tri, q_seg, dist = caster.capsule_contacts(a, b, radius)
    ref_d, ref_qt, ref_qs = reference_segment_triangles(a, b, tris)
    clear = np.abs(ref_d - radius) > 1e-9
    expected = set(np.flatnonzero((ref_d <= radius) & clear))
    got = set(tri.tolist())
    assert expected <= got
    assert got - expected <= set(np.flatnonzero(~clear))
    assert len(got) == len(tri)                                      # no duplicates
    np.testing.assert_allclose(dist, ref_d[tri], rtol=0, atol=1e-9)
    assert np.all(dist <= radius)
    # The points realise the distance, lie on the triangle and on the segment.
    np.testing.assert_allclose(np.linalg.norm(q_tri - q_seg, axis=1), dist, atol=1e-9)
    t = tris[tri]
    e1, e2, rel = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0], q_tri - t[:, 0]
    gram = np.stack([np.stack([np.sum(e1 * e1, 1), np.sum(e1 * e2, 1)], 1),
                     np.stack([np.sum(e1 * e2, 1), np.sum(e2 * e2, 1)], 1)], 1)
    uv = np.linalg.solve(gram, np.stack([np.sum(rel * e1, 1), np.sum(rel * e2, 1)], 1)[..., None])
    uv = uv[..., 0]
    np.testing.assert_allclose(uv[:, :1] * e1 + uv[:, 1:] * e2, rel, atol=1e-9)
    assert np.all(uv >= -1e-9) and np.all(uv.sum(axis=1) <= 1 + 1e-9)
    ab = b - a
    if ab @ ab > 0:
        s = (q_seg - a) @ ab / (ab @ ab)
        assert np.all(s >= -1e-12) and np.all(s <= 1 + 1e-12)
        np.testing.assert_allclose(a + s[:, None] * ab, q_seg, atol=1e-9)
    else:
        np.testing.assert_allclose(q_seg, np.broadcast_to(a, q_seg.shape), atol=0)
    # Where the reference's closest pair is unique (not touching, not parallel), points agree.
    unique = dist > 1e-6
    if unique.any():
        np.testing.assert_allclose(q_tri[unique], ref_qt[tri[unique]], atol=1e-6)
        np.testing.assert_allclose(q_seg[unique], ref_qs[tri[unique]], atol=1e-6)
    return len(tri)


def test_capsule_contacts_match_brute_force():
    rng = np.random.default_rng(1)
    tris = rng.uniform(-2, 2, size=(400, 1, 3)) + rng.normal(scale=0.4, size=(400, 3, 3))
    caster = RayCaster(tris)
    found = 0
    for _ in range(80):
        a = rng.uniform(-2, 2, size=3)
        b = a + rng.normal(scale=0.6, size=3)
        found += _check_query(caster, tris, a, b, float(rng.uniform(0.02, 0.8)))
    assert found > 150


def test_sphere_contacts_match_brute_force():
    rng = np.random.default_rng(2)
    tris = rng.uniform(-2, 2, size=(300, 1, 3)) + rng.normal(scale=0.4, size=(300, 3, 3))
    caster = RayCaster(tris)
    found = 0
    for _ in range(60):
        c = rng.uniform(-2, 2, size=3)
        r = float(rng.uniform(0.05, 0.8))
        got = caster.sphere_contacts(c, r)
        ref = caster.capsule_contacts(c, c.copy(), r)
        for x, y in zip(got, ref):
            np.testing.assert_array_equal(x, y)
        found += _check_query(caster, tris, c, c.copy(), r)
    assert found > 50


def test_capsule_special_cases():
    floor = np.array([[[-5, 0, -5], [5, 0, -5], [5, 0, 5]], [[-5, 0, -5], [5, 0, 5], [-5, 0, 5]]],
                     float)
    caster = RayCaster(floor)
    # A capsule core ending 0.35 m above the floor, over triangle 1, 0.5/sqrt(2) m from the
    # diagonal shared with triangle 0.
    tri, q_tri, q_seg, dist = caster.capsule_contacts([0.5, 0.35, 1.0], [0.5, 1.6, 1.0], 0.4)
    assert tri.tolist() == [1]
    np.testing.assert_allclose(dist, 0.35, atol=1e-15)
    np.testing.assert_allclose(q_tri, [[0.5, 0.0, 1.0]], atol=1e-15)
    np.testing.assert_allclose(q_seg, [[0.5, 0.35, 1.0]], atol=1e-15)
    tri, q_tri, q_seg, dist = caster.capsule_contacts([0.5, 0.35, 1.0], [0.5, 1.6, 1.0], 0.6)
    order = np.argsort(tri)
    assert tri[order].tolist() == [0, 1]
    np.testing.assert_allclose(dist[order], [np.sqrt(0.35 ** 2 + 0.125), 0.35], atol=1e-15)
    np.testing.assert_allclose(q_tri[order][0], [0.75, 0.0, 0.75], atol=1e-15)
    assert caster.capsule_contacts([0.5, 0.35, 1.0], [0.5, 1.6, 1.0], 0.3)[0].size == 0
    # Crossing the floor: distance 0, the two points coincide at the crossing.
    tri, q_tri, q_seg, dist = caster.capsule_contacts([1.0, -0.5, 2.0], [1.0, 0.5, 2.0], 0.1)
    assert 0.0 in dist
    k = int(np.argmin(dist))
    np.testing.assert_allclose(q_tri[k], [1.0, 0.0, 2.0], atol=1e-15)
    np.testing.assert_array_equal(q_tri[k], q_seg[k])
    # Lying in the floor's plane.
    assert caster.capsule_contacts([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], 0.01)[3].max() == 0.0
    # Far away: nothing; a huge radius: everything.
    assert caster.capsule_contacts([0, 10, 0], [0, 11, 0], 1.0)[0].size == 0
    assert caster.capsule_contacts([0, 10, 0], [0, 11, 0], 100.0)[0].size == 2


def test_many_contacts_grow_the_buffer():
    # More triangles in reach than the initial buffer holds.
    rng = np.random.default_rng(3)
    tris = rng.uniform(-0.5, 0.5, size=(2000, 1, 3)) + rng.normal(scale=0.05, size=(2000, 3, 3))
    caster = RayCaster(tris)
    tri, _, _, dist = caster.capsule_contacts([0, -1, 0], [0, 1, 0], 2.0)
    assert sorted(tri.tolist()) == list(range(2000))
    assert caster.capsule_contacts([0, -1, 0], [0, 1, 0], 0.1)[0].size < 2000

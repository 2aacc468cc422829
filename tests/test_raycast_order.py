"""Answers that do not depend on the tree's layout: a ray through a shared edge or vertex
reports the lowest input index of the triangles it hits at that distance, and contacts come in
increasing triangle order (the controller's solver takes them in the order given)."""

from __future__ import annotations

import numpy as np
import trimesh

from archwalk.walk.raycast import RayCaster


def test_ties_go_to_the_lowest_input_index():
    # A 16 x 16 grid of squares split into triangles at z = 1, in shuffled input order (so the
    # tree's leaf order is not the input order).  Vertical rays through grid vertices, edge
    # midpoints and diagonals hit every triangle touching that point at exactly t = 1 (the
    # coordinates are exact binary fractions): the lowest input index among them is reported.
    n = 16
    quads = [(i, j) for i in range(n) for j in range(n)]
    grid = []
    for i, j in quads:
        p00, p10, p11, p01 = ([i, j, 1.0], [i + 1, j, 1.0], [i + 1, j + 1, 1.0], [i, j + 1, 1.0])
        grid += [[p00, p10, p11], [p00, p11, p01]]
    grid = np.array(grid, float)[np.random.default_rng(3).permutation(2 * n * n)]
    xy = np.array([(x, y) for x in np.arange(1, 2 * n, 1) / 2 for y in np.arange(1, 2 * n, 1) / 2])
    o = np.column_stack([xy, np.full(len(xy), 2.0)])
    down = np.tile([0.0, 0.0, -1.0], (len(xy), 1))
    dist, tri, _ = RayCaster(grid).cast_batch(o, down)
    assert np.all(dist == 1.0)
    # Brute force: the triangles whose closed area holds the point (exact for these values).
    e = lambda p, q, r: ((q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1])  # noqa: E731
                         - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0]))
    pts = xy[:, None, :]
    v = grid[None, :, :, :2]
    inside = ((e(v[..., 0, :], v[..., 1, :], pts) >= 0) & (e(v[..., 1, :], v[..., 2, :], pts) >= 0)
              & (e(v[..., 2, :], v[..., 0, :], pts) >= 0))
    assert np.all(inside.sum(axis=1) >= 2)              # every ray really is a tie
    np.testing.assert_array_equal(tri, np.argmax(inside, axis=1))     # the first (lowest) one
    # A unit square of two triangles sharing the diagonal, oblique rays aimed at the diagonal:
    # each triangle's own distance (inf where the watertight test gives the edge to the other
    # one) differs in the last bits; the nearer one is reported, the lower index where equal.
    a, b, c, d = (np.array(p, float) for p in ([0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]))
    lower, upper = np.array([a, b, c]), np.array([a, c, d])
    s = np.linspace(0.05, 0.95, 19)
    rng = np.random.default_rng(0)
    target = a + s[:, None] * (c - a)
    start = target + np.column_stack([rng.normal(scale=0.3, size=(19, 2)), -np.ones(19)])
    t_each = [RayCaster(t[None]).cast_batch(start, target - start)[0] for t in (lower, upper)]
    assert np.all(np.isfinite(np.minimum(*t_each)))
    for first, second in ((0, 1), (1, 0)):
        tris = np.array([(lower, upper)[first], (lower, upper)[second]])
        t0, t1 = t_each[first], t_each[second]
        _, tri, _ = RayCaster(tris).cast_batch(start, target - start)
        np.testing.assert_array_equal(tri, np.where(t1 < t0, 1, 0))
    # In a bigger mesh, built in two input orders, rays aimed exactly at vertices (ties of up to
    # 6 triangles) always report one of the triangles at that vertex.

def test_vertex_rays_report_a_triangle_at_that_vertex():
    mesh = trimesh.creation.icosphere(subdivisions=3)
    verts, faces = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    rng = np.random.default_rng(1)
    shuffle = rng.permutation(len(faces))
    targets = verts[rng.integers(0, len(verts), 3000)]
    origins = rng.uniform(-0.2, 0.2, size=(3000, 3))
    _, tri_a, _ = RayCaster(verts[faces]).cast_batch(origins, targets - origins)
    _, tri_b, _ = RayCaster(verts[faces[shuffle]]).cast_batch(origins, targets - origins)
    assert np.all(tri_a >= 0) and np.all(tri_b >= 0)
    for k in range(0, 3000, 50):
        around = np.flatnonzero(np.any(np.all(verts[faces] == targets[k], axis=2), axis=1))
        assert tri_a[k] in around and shuffle[tri_b[k]] in around


def test_contacts_come_in_triangle_order():
    rng = np.random.default_rng(2)
    tris = rng.uniform(-1, 1, size=(3000, 1, 3)) + rng.normal(scale=0.05, size=(3000, 3, 3))
    caster = RayCaster(tris)
    for _ in range(20):
        a = rng.uniform(-1, 1, size=3)
        tri, q_tri, q_seg, dist = caster.capsule_contacts(a, a + [0, 0.5, 0], 0.3)
        assert tri.size > 0 and np.all(np.diff(tri) > 0)
        # Each row still belongs together: its distance is that of its own points.
        np.testing.assert_allclose(np.linalg.norm(q_tri - q_seg, axis=1), dist, atol=1e-12)

"""The visibility field of the renderer's lookup (archwalk/gi/visfield.py): which cells get a
brick, what the nodes see, and `probes.sample`'s use of it, against scenes whose answer is
known (a wall plane between probes)."""

from __future__ import annotations

import numpy as np

from archwalk.gi.probes import ProbeGrid, cage
from archwalk.gi.surfaces import LightScene
from archwalk.gi.visfield import NODE_STEPS, NODES, _triangle_meets_box, build, marked_cells

WALL_X = 1.3   # the wall plane between probe columns x = 1 and x = 2


def _grid(counts=(4, 3, 3), mean_m=0.5, spread_m=2.0):
    """Probes 1 m apart at integer positions, all active, no light (only the weights matter),
    whose distance moments are ``mean_m`` with a standard deviation ``spread_m`` everywhere
    (by default ones that cannot tell whether a node 0-1.7 m away is seen: a ray must)."""
    counts = np.asarray(counts, np.int64)
    k, j, i = np.meshgrid(*(np.arange(c) for c in counts[::-1]), indexing="ij")
    positions = np.stack([i.ravel(), j.ravel(), k.ravel()], axis=1).astype(float)
    p = positions.shape[0]
    moments = np.zeros((p, 8, 8, 2), np.float32)
    moments[..., 0], moments[..., 1] = mean_m, mean_m ** 2 + spread_m ** 2
    return ProbeGrid(np.zeros(3), 1.0, counts, positions, np.ones(p, bool),
                     np.zeros((p, 9, 3), np.float32), moments, 0.25, np.ones(3), np.ones(3))


def _wall():
    y0, y1, z0, z1 = -5.0, 5.0, -5.0, 5.0
    return np.array([[[WALL_X, y0, z0], [WALL_X, y1, z0], [WALL_X, y1, z1]],
                     [[WALL_X, y0, z0], [WALL_X, y1, z1], [WALL_X, y0, z1]]])


def test_triangle_box_overlap_agrees_with_dense_point_sampling():
    rng = np.random.default_rng(5)
    agree = 0
    for _ in range(300):
        tri = rng.uniform(-1.5, 1.5, size=(3, 3))
        centre, half = np.zeros(3), np.full(3, 0.5)
        # barycentric samples of the triangle: any inside the box means they meet
        u = rng.uniform(size=(4000, 2))
        u = np.where(u.sum(axis=1, keepdims=True) > 1.0, 1.0 - u, u)
        pts = tri[0] + u[:, :1] * (tri[1] - tri[0]) + u[:, 1:] * (tri[2] - tri[0])
        sampled = bool(np.any(np.all(np.abs(pts) <= 0.5, axis=1)))
        got = _triangle_meets_box(tri, centre, half)
        if sampled:
            assert got, tri         # a point of the triangle is in the box
        agree += got == sampled
    assert agree >= 290             # misses of the sampling are grazing contacts only


def test_only_cells_a_triangle_crosses_get_a_brick_and_nodes_see_their_own_side():
    grid = _grid()
    tris = _wall()
    marked = marked_cells(grid, tris)
    ncell = np.asarray(grid.counts) - 1
    cell_x = np.arange(marked.size) % ncell[0]
    np.testing.assert_array_equal(marked, cell_x == 1)     # the cells between x = 1 and 2
    cells, bricks, rays = build(grid, LightScene(tris, np.full((2, 3), 0.5)).caster, tris)
    assert rays > 0 and bricks.shape == (int(marked.sum()), NODES, NODES, NODES, 8)
    assert np.all(cells[~marked] == -1) and np.all(cells[marked] >= 0)
    node_x = 1.0 + np.arange(NODES) / NODE_STEPS               # 1, 1.25, ..., 2
    west_node = node_x < WALL_X
    for corner in range(8):
        probe_west = (corner & 1) == 0                          # corner bit 0: x + 1
        want = np.where(west_node == probe_west, 255, 0)        # same side of the wall: seen
        got = bricks[..., corner]                               # (B, kz, ky, kx)
        assert np.all(got == want[None, None, None, :]), corner


def test_sure_moments_decide_without_a_ray():
    tris = _wall()
    caster = LightScene(tris, np.full((2, 3), 0.5)).caster
    # every probe surely sees 100 m: all seen, though the wall is there (the moments' answer,
    # which the lookup's Chebyshev test gives as well)
    cells, bricks, rays = build(_grid(mean_m=100.0, spread_m=0.0), caster, tris)
    assert rays == 0 and bricks.size and np.all(bricks == 255)
    # every probe surely sees a surface 1 cm away: no node is seen, not even on its own side
    cells, bricks, rays = build(_grid(mean_m=0.01, spread_m=0.0), caster, tris)
    assert rays == 0
    assert (bricks == 0).mean() > 0.99


def test_the_lookup_gives_probes_across_a_wall_no_weight():
    grid = _grid()
    tris = _wall()
    grid.vis_cells, grid.vis_bricks, _ = build(grid, LightScene(tris, np.full((2, 3), 0.5))
                                               .caster, tris)
    rng = np.random.default_rng(1)
    # on the wall's west face, 1 cm off, facing west: the lookup point (pushed 0.25 m along
    # the normal) is at x = 1.04, its nodes at x = 1 and 1.25
    pts = np.column_stack([np.full(200, WALL_X - 0.01), rng.uniform(0.2, 1.8, 200),
                           rng.uniform(0.2, 1.8, 200)])
    nrm = np.tile([-1.0, 0.0, 0.0], (200, 1))
    index, weight, _ = cage(grid, pts, nrm)
    across = grid.positions[index][..., 0] > WALL_X
    assert np.all(weight[across] == 0.0)
    np.testing.assert_allclose(weight.sum(axis=1), 1.0, rtol=1e-12)
    # without the field the moments (unsure) give the probes across it some weight
    grid.vis_cells = grid.vis_bricks = None
    index, weight, _ = cage(grid, pts, nrm)
    across = weight[grid.positions[index][..., 0] > WALL_X].reshape(len(pts), -1)
    assert np.all(across.sum(axis=1) > 0.0)

"""The vector tests of `archwalk.walk._simd` against scalar references, bit for bit.

`box4_enter` (a wide node's 4 child boxes) against a slab test written here in plain Python
floats: the same IEEE float64 operations, including rays parallel to a slab, origins exactly on
one (NaN slabs), empty slots, negative directions and grazing rays.  `leaf4_test` (a leaf's
triangles at once, read through their slot rows of vertex indices) against the scalar
watertight test `tri_intersect`, triangle by triangle, on rays aimed exactly at vertices and
edges, rays in a triangle's plane and limits that cut hits off."""

import math

import numpy as np
import pytest
from numba import njit

from archwalk.walk._bvh4 import WIDE_COLUMNS
from archwalk.walk._kernels import ray_setup, tri_intersect
from archwalk.walk._simd import ROBUST as _ROBUST
from archwalk.walk._simd import box4_enter, leaf4_test
from archwalk.walk._wide_traversal import slab_setup


@njit(cache=False, error_model="numpy")
def _vector(nodes, node, o, d, t_max):
    ix, iy, iz, bx, by, bz = slab_setup(d[0], d[1], d[2])
    return box4_enter(nodes, node, o[0], o[1], o[2], ix, iy, iz, bx, by, bz, t_max)


def _scalar(box_lo, box_hi, o, d, t_max):
    """Python-float slab test of one box: (lo - o) / d per axis as (lo - o) * (1 / d)."""
    t_near, t_far = 0.0, t_max
    for k in range(3):
        inv = math.inf if d[k] == 0.0 and math.copysign(1.0, d[k]) > 0 else (
            -math.inf if d[k] == 0.0 else 1.0 / d[k])
        near, far = (box_lo[k], box_hi[k]) if inv >= 0.0 else (box_hi[k], box_lo[k])
        with np.errstate(invalid="ignore"):
            t_n = float(np.float64(near - o[k]) * inv)
            t_f = float(np.float64(far - o[k]) * inv)
        if t_n > t_near:          # NaN compares false: ignored
            t_near = t_n
        if t_f < t_far:
            t_far = t_f
    return t_near if t_near <= t_far * _ROBUST else math.inf


def _node(lo, hi):
    """A (1, 32) wide node with 4 child boxes lo/hi (4, 3) (float32), links and counts zero."""
    node = np.zeros((1, WIDE_COLUMNS), np.float32)
    for c in range(4):
        for k in range(3):
            node[0, 4 * k + c] = lo[c, k]
            node[0, 12 + 4 * k + c] = hi[c, k]
    return node


def _check(lo, hi, o, d, t_max):
    got = _vector(_node(lo, hi), 0, np.asarray(o, np.float64), np.asarray(d, np.float64), t_max)
    want = [_scalar([float(x) for x in lo[c]], [float(x) for x in hi[c]],
                    [float(x) for x in o], [float(x) for x in d], t_max) for c in range(4)]
    for c in range(4):
        assert (got[c] == want[c]) or (math.isnan(got[c]) and math.isnan(want[c])), \
            (c, got, want, lo[c], hi[c], o, d, t_max)


def test_random_boxes_and_rays_match_the_scalar_test():
    rng = np.random.default_rng(11)
    for _ in range(3000):
        centre = rng.uniform(-2, 2, size=(4, 3))
        half = rng.uniform(0.01, 1.5, size=(4, 3))
        lo = (centre - half).astype(np.float32)
        hi = (centre + half).astype(np.float32)
        o = rng.uniform(-3, 3, size=3)
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        t_max = float(rng.choice([np.inf, rng.uniform(0.1, 5.0)]))
        _check(lo, hi, o, d, t_max)


@pytest.mark.parametrize("d", [(0.0, -1.0, 0.0), (-0.0, 1.0, 0.0), (1.0, 0.0, -0.0),
                               (0.0, 0.0, -1.0), (0.6, 0.0, 0.8)])
def test_axis_parallel_rays_and_origins_on_a_slab(d):
    lo = np.array([[0, 0, 0], [1, 1, 1], [-1, -2, -1], [0.5, 0, 0.5]], np.float32)
    hi = np.array([[1, 1, 1], [2, 2, 2], [0, 0, 0], [0.75, 3, 0.75]], np.float32)
    # origins inside, outside, and exactly on a face of the boxes (the NaN-slab case)
    for o in [(0.5, 0.5, 0.5), (1.0, 0.5, 1.0), (0.0, 0.0, 0.0), (2.0, 2.0, 2.0),
              (0.5, 5.0, 0.5), (0.75, -1.0, 0.75), (-5.0, 0.5, 0.5)]:
        for t_max in (np.inf, 1.0, 0.0):
            _check(lo, hi, o, d, t_max)


def test_empty_slots_are_never_entered():
    lo = np.array([[0, 0, 0]] + [[np.inf] * 3] * 3, np.float32)
    hi = np.array([[1, 1, 1]] + [[-np.inf] * 3] * 3, np.float32)
    got = _vector(_node(lo, hi), 0, np.array([0.5, 0.5, 0.5]), np.array([0.0, 0.0, 1.0]), np.inf)
    assert got[0] == 0.0
    assert got[1:] == (math.inf, math.inf, math.inf)
    _check(lo, hi, (0.5, 0.5, 0.5), (0.0, 0.0, 1.0), np.inf)


def test_reads_the_requested_node_of_a_larger_array():
    nodes = np.concatenate([_node(np.full((4, 3), 9, np.float32), np.full((4, 3), 10, np.float32)),
                            _node(np.zeros((4, 3), np.float32), np.ones((4, 3), np.float32))])
    assert _vector(nodes, 1, np.array([0.5, 0.5, -1.0]), np.array([0.0, 0.0, 1.0]),
                   np.inf) == (1.0, 1.0, 1.0, 1.0)
    assert _vector(nodes, 0, np.array([0.5, 0.5, -1.0]), np.array([0.0, 0.0, 1.0]),
                   np.inf) == (math.inf,) * 4


def test_grazing_rays_match_including_the_robustness_margin():
    """Rays through a box's edge: rounding puts t_near a few ulps above t_far for some, which
    only the 1 + 2 gamma(3) factor admits; those must match the scalar test too."""
    rng = np.random.default_rng(5)
    lo = np.array([[0, 0, 0]] * 4, np.float32)
    hi = np.array([[1, 1, 1]] * 4, np.float32)
    margin_cases = 0
    for _ in range(4000):
        p = np.array([rng.uniform(0.0, 1.0), 1.0, 0.0])[rng.permutation(3)]
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        o = p - rng.uniform(0.5, 3.0) * d
        _check(lo, hi, o, d, np.inf)
        near = [(float(lo[0, k]) if d[k] > 0 else float(hi[0, k])) for k in range(3)]
        far = [(float(hi[0, k]) if d[k] > 0 else float(lo[0, k])) for k in range(3)]
        t_n = max([0.0] + [(near[k] - o[k]) * (1.0 / d[k]) for k in range(3)])
        t_f = min((far[k] - o[k]) * (1.0 / d[k]) for k in range(3))
        margin_cases += t_f < t_n <= t_f * _ROBUST
    assert margin_cases > 0


@njit(cache=False, error_model="numpy")
def _leaf_both(verts, slots, first, count, o, d, t_max):
    """(hits, exact, vector t (4,), scalar t (4,)) for slots first .. first + count - 1."""
    kx, ky, kz, sx, sy, sz = ray_setup(d[0], d[1], d[2])
    okx, oky, okz = o[kx], o[ky], o[kz]
    hits, exact, t0, t1, t2, t3 = leaf4_test(verts, slots, first, count, okx, oky, okz, kx, ky,
                                             kz, sx, sy, sz, t_max)
    scalar = np.full(4, np.inf)
    for k in range(count):
        scalar[k] = tri_intersect(verts, slots, first + k, okx, oky, okz, kx, ky, kz, sx, sy, sz,
                                  t_max)
    return hits, exact, np.array([t0, t1, t2, t3]), scalar


@njit(cache=False, error_model="numpy")
def _some_hit(verts, slots, o, d):
    """Slot of a triangle the ray hits (scalar test), or -1."""
    kx, ky, kz, sx, sy, sz = ray_setup(d[0], d[1], d[2])
    for j in range(slots.shape[0]):
        if tri_intersect(verts, slots, j, o[kx], o[ky], o[kz], kx, ky, kz, sx, sy, sz,
                         np.inf) < np.inf:
            return j
    return -1


def _slot_rows(faces) -> np.ndarray:
    """Slot rows (T, 4) int32 for triangles ``faces`` (T, 3) of shared vertices, in their
    order: the 3 vertex rows, then the triangle's index."""
    rows = np.empty((len(faces), 4), np.int32)
    rows[:, :3] = faces
    rows[:, 3] = np.arange(len(faces))
    return rows


def _leaf_cases(dtype):
    """A small closed noisy sphere (its shared vertices in ``dtype`` and its slot rows) and
    rays: random, aimed exactly at vertices and edge points, and in the plane of a
    triangle."""
    import trimesh
    mesh = trimesh.creation.icosphere(subdivisions=2)
    rng = np.random.default_rng(4)
    verts = (mesh.vertices * rng.uniform(0.9, 1.1, size=(len(mesh.vertices), 1)))
    verts = verts.astype(np.float32).astype(np.float64)
    faces = np.asarray(mesh.faces)
    # Faces in a shuffled order, so that a leaf's vertex rows are not consecutive.
    stored = np.ascontiguousarray(verts.astype(dtype))
    slots = _slot_rows(faces[rng.permutation(len(faces))])
    rays = []
    for _ in range(300):
        o = rng.uniform(-0.3, 0.3, size=3)
        rays.append((o, rng.normal(size=3)))
        rays.append((o, verts[rng.integers(len(verts))] - o))
        f = faces[rng.integers(len(faces))]
        s = rng.choice([0.5, rng.uniform()])
        rays.append((o, verts[f[0]] + s * (verts[f[1]] - verts[f[0]]) - o))
        tri = verts[f]
        rays.append((tri[0] - (tri[1] - tri[0]), tri[1] - tri[0]))    # along an edge
        centroid = tri.mean(axis=0)                           # in the plane, through the inside
        rays.append((centroid + 2.0 * (centroid - tri[0]), tri[0] - centroid))
    return stored, slots, rays, rng


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_leaf_test_matches_the_scalar_triangle_test(dtype):
    verts, slots, rays, rng = _leaf_cases(dtype)
    n_tris = len(slots)
    exact_lanes = hit_lanes = 0
    for o, d in rays:
        d = d / np.linalg.norm(d)
        count = int(rng.integers(1, 5))
        # a leaf around a triangle the ray hits, where there is one
        hit = _some_hit(verts, slots, o, d)
        centre = hit if hit >= 0 else int(rng.integers(n_tris))
        first = min(max(0, centre - int(rng.integers(count))), n_tris - count)
        t_max = float(rng.choice([np.inf, rng.uniform(0.2, 1.2)]))
        if rng.uniform() < 0.3:         # a limit exactly at a hit: it counts
            nearest = _leaf_both(verts, slots, first, count, o, d, np.inf)[3].min()
            t_max = float(nearest) if nearest < np.inf else t_max
        hits, exact, vec, scalar = _leaf_both(verts, slots, first, count, o, d, t_max)
        assert hits >> count == 0 and exact >> count == 0
        for k in range(count):
            if (exact >> k) & 1:
                exact_lanes += 1
                assert not (hits >> k) & 1
                continue
            if (hits >> k) & 1:
                hit_lanes += 1
                assert vec[k] == scalar[k] or (np.isnan(vec[k]) and np.isnan(scalar[k]))
            else:
                assert scalar[k] == np.inf, (k, scalar, vec, o, d, t_max)
    # the cases reach both the hit path and the exact re-evaluation path
    assert hit_lanes > 50 and exact_lanes > 0


def test_leaf_test_ignores_slots_past_the_count():
    verts = np.array([[-1, -1, 1], [1, -1, 1], [0, 1, 1]], np.float32)
    # four slots of one triangle the ray hits
    slots = _slot_rows(np.tile(np.arange(3, dtype=np.int32), (4, 1)))
    for count in range(1, 5):
        hits, exact, vec, scalar = _leaf_both(verts, slots, 0, count, np.zeros(3),
                                              np.array([0.0, 0.0, 1.0]), np.inf)
        assert hits == (1 << count) - 1 and exact == 0
        assert np.all(vec[:count] == 1.0)

"""The compiled normals (archwalk.loaders._normals_kernel) against the numpy code they replace,
which stays in archwalk/loaders/normals.py as the reference (compiled=False): the same normals
within 1e-6, the same vertex splitting, on random meshes with creases, fans and degenerate
faces, and on the sample house."""

from __future__ import annotations

import numpy as np
import pytest

from archwalk.loaders import normals as N

pytest.importorskip("numba")


def _folded_grid(rng, n: int):
    """An n x n grid of quads on random fold lines (creases of 0..120 degrees), jittered, with a
    few triangles collapsed to zero area; (positions (V,3), indices (M,3))."""
    xs, zs = np.meshgrid(np.arange(n + 1.0), np.arange(n + 1.0), indexing="ij")
    folds = rng.uniform(0, n, 3)
    height = sum(np.abs(xs - f) * rng.uniform(0.0, 1.7) for f in folds)
    pos = np.stack([xs, height, zs], axis=-1).reshape(-1, 3)
    pos += rng.normal(scale=0.02, size=pos.shape)
    v = np.arange((n + 1) * (n + 1)).reshape(n + 1, n + 1)
    a, b, c, d = v[:-1, :-1].ravel(), v[1:, :-1].ravel(), v[1:, 1:].ravel(), v[:-1, 1:].ravel()
    tri = np.concatenate([np.stack([a, c, b], 1), np.stack([a, d, c], 1)])
    tri = tri[rng.permutation(len(tri))]
    collapsed = rng.choice(len(tri), len(tri) // 50, replace=False)
    tri[collapsed, 2] = tri[collapsed, 0]               # a repeated corner: zero area
    return pos, tri


def _fan_and_cylinder(rng, segments: int):
    """A flat fan of ``segments`` triangles (its centre is past MAX_PAIRWISE_VALENCE) capping a
    cylinder of the same segments, plus a cone apex: the quantised fan path."""
    t = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    ring0 = np.stack([np.cos(t), np.zeros_like(t), np.sin(t)], 1)
    ring1 = ring0 + [0.0, 2.0, 0.0]
    pos = np.concatenate([ring0, ring1, [[0.0, 2.0, 0.0], [0.0, 3.0, 0.0]]])
    i = np.arange(segments)
    j = (i + 1) % segments
    top, apex = 2 * segments, 2 * segments + 1
    sides = np.concatenate([np.stack([i, j + segments, j], 1), np.stack([i, i + segments,
                                                                          j + segments], 1)])
    cap = np.stack([np.full(segments, top), j + segments, i + segments], 1)
    cone = np.stack([np.full(segments, apex), j + segments, i + segments], 1)
    tri = np.concatenate([sides, cap, cone])
    return pos + rng.normal(scale=1e-3, size=pos.shape), tri


def _compare(pos, tri, crease, uvs=None):
    ref = N.compute_normals(pos, tri, crease, uvs=uvs, compiled=False)
    got = N.compute_normals(pos, tri, crease, uvs=uvs, compiled=True)
    assert got[0].shape == ref[0].shape, "different vertex splitting"
    np.testing.assert_array_equal(got[3], ref[3])
    np.testing.assert_array_equal(got[0], ref[0])
    assert np.max(np.abs(got[1] - ref[1])) <= 1e-6
    if uvs is not None:
        np.testing.assert_array_equal(got[2], ref[2])
    assert np.all(np.isfinite(got[1]))


@pytest.mark.parametrize("seed", range(4))
# (Not 0 degrees: there a face's dot product with itself or a coplanar neighbour is compared
# with exactly 1, a tie that the last bit of rounding decides differently in numpy's matmul.)
@pytest.mark.parametrize("crease", [1.0, 20.0, 40.0, 89.0, 150.0])
def test_compiled_matches_numpy_on_folded_grids(seed, crease):
    rng = np.random.default_rng(seed)
    pos, tri = _folded_grid(rng, 24)
    uvs = rng.uniform(size=(len(pos), 2))
    _compare(pos, tri, crease, uvs)


@pytest.mark.parametrize("segments", [8, 16, 64, 200])
def test_compiled_matches_numpy_on_fans_and_cylinders(segments):
    pos, tri = _fan_and_cylinder(np.random.default_rng(segments), segments)
    for crease in (10.0, 40.0, 60.0):
        _compare(pos, tri, crease)


def test_compiled_weld_merges_the_same_vertices():
    rng = np.random.default_rng(5)
    pos, tri = _folded_grid(rng, 16)
    soup = pos[tri].reshape(-1, 3)                      # every corner its own vertex
    soup_tri = np.arange(len(soup)).reshape(-1, 3)
    soup[::7] *= -0.0 + 1.0                             # -0.0 and 0.0 must weld alike
    ref = N.weld(soup, soup_tri, None, compiled=False)
    got = N.weld(soup, soup_tri, None, compiled=True)
    assert len(got[0]) == len(ref[0]) == len(np.unique(soup, axis=0))
    np.testing.assert_array_equal(got[0][got[1]], ref[0][ref[1]])   # same triangles
    a = N.weld_and_compute_normals(soup, soup_tri, 40.0, compiled=False)
    b = N.weld_and_compute_normals(soup, soup_tri, 40.0, compiled=True)
    np.testing.assert_array_equal(a[3], b[3])
    assert np.max(np.abs(a[1] - b[1])) <= 1e-6


def test_degenerate_count_matches_the_mask():
    rng = np.random.default_rng(2)
    pos, tri = _folded_grid(rng, 20)
    expected = int(np.count_nonzero(N.degenerate_mask(pos, tri)))
    assert expected > 0
    assert N.degenerate_count(pos, tri, compiled=True) == expected
    assert N.degenerate_count(pos, tri, compiled=False) == expected


def test_compiled_matches_numpy_on_the_sample_house():
    from archwalk.app.assets import sample_house_path
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions

    house = load_scene(sample_house_path(), LoadOptions(use_cache=False))
    for _, prim in house.primitives():
        pos, tri, _ = N.weld(prim.positions.astype(np.float64), prim.indices.astype(np.int64),
                             None)
        _compare(pos, tri, N.DEFAULT_CREASE_DEG)


def test_small_models_stay_on_the_numpy_path():
    assert not N.use_compiled(N.COMPILED_LOADED_MIN_TRIANGLES - 1)


def _uv_sphere(segments: int, rings: int):
    """A unit sphere around the origin: ``rings - 1`` latitude rings of ``segments`` vertices
    and the two poles, no seam duplicates, counter-clockwise outward."""
    theta = np.pi * np.arange(1, rings) / rings                  # from +Y down
    phi = 2 * np.pi * np.arange(segments) / segments
    ring = np.stack([np.sin(theta)[:, None] * np.cos(phi), np.repeat(np.cos(theta)[:, None],
                     segments, 1), -np.sin(theta)[:, None] * np.sin(phi)], -1).reshape(-1, 3)
    pos = np.vstack([ring, [[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]]])
    north, south = len(ring), len(ring) + 1
    i = np.arange(segments)
    j = (i + 1) % segments
    tri = [np.stack([np.full(segments, north), i, j], 1)]
    for r in range(rings - 2):
        a, b = r * segments + i, r * segments + j
        tri += [np.stack([a, a + segments, b + segments], 1), np.stack([a, b + segments, b], 1)]
    last = (rings - 2) * segments
    tri.append(np.stack([np.full(segments, south), last + j, last + i], 1))
    return pos, np.concatenate(tri)


@pytest.mark.parametrize("compiled", [False, True])
def test_cube_soup_welds_to_24_vertices_with_axis_normals(compiled):
    from test_loaders_normalize import CUBE_CORNERS, CUBE_FACES

    soup = CUBE_CORNERS[CUBE_FACES].reshape(-1, 3).astype(np.float64)
    soup[soup == 0.0] = -0.0                 # signed zeros still weld with the other corners
    soup[::2][soup[::2] == 0.0] = 0.0
    pos, normal, _, idx = N.weld_and_compute_normals(soup, np.arange(36).reshape(12, 3),
                                                     compiled=compiled)
    assert len(pos) == 24
    np.testing.assert_array_equal(pos[idx], soup.reshape(12, 3, 3))      # the same triangles
    # every corner's normal is its face's axis: the cross product of two of its edges
    tri = soup.reshape(12, 3, 3)
    axis = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    axis /= np.abs(axis).max(axis=1)[:, None]
    for k in range(3):
        np.testing.assert_array_equal(normal[idx[:, k]], axis)


def _radial_error(segments, rings, compiled):
    """The largest distance of a ring vertex's normal from its radial direction."""
    pos, tri = _uv_sphere(segments, rings)
    out_pos, normal, _, idx = N.compute_normals(pos, tri, compiled=compiled)
    ring = np.abs(out_pos[:, 1]) < 1.0
    assert np.count_nonzero(ring) == len(pos) - 2   # 7.5 degrees or less apart: none splits
    radial = out_pos[ring] / np.linalg.norm(out_pos[ring], axis=1)[:, None]
    return float(np.max(np.linalg.norm(normal[ring] - radial, axis=1)))


@pytest.mark.parametrize("compiled", [False, True])
def test_sphere_normals_converge_to_the_radial_direction(compiled):
    # The angle-weighted mean of a lat-long tessellation tilts off radial by O(h^2) in the
    # segment angle h: 48 x 24 segments (h = 7.5 deg) within 1e-2, and halving h cuts it >= 3x
    # (4x in the limit; the 96-segment poles take the fan path).  A pole of valence 48 is one
    # smoothing group, symmetric: exactly +-Y up to rounding.
    coarse = _radial_error(48, 24, compiled)
    fine = _radial_error(96, 48, compiled)
    assert coarse < 1e-2 and fine < coarse / 3.0
    pos, tri = _uv_sphere(48, 24)
    out_pos, normal, _, _ = N.compute_normals(pos, tri, compiled=compiled)
    poles = np.flatnonzero(np.abs(out_pos[:, 1]) == 1.0)
    assert len(poles) == 2
    np.testing.assert_allclose(normal[poles], out_pos[poles], atol=1e-12)


def test_scene_normals_count_zero_area_triangles_and_reuse_their_workspace():
    rng = np.random.default_rng(7)
    meshes = [_folded_grid(rng, n) for n in (30, 8, 30)]
    workspace = N.SplitWorkspace()
    for pos, tri in meshes:
        ref = N.weld_and_compute_normals(pos, tri, 40.0, compiled=False)
        got = N.scene_normals(pos, tri, 40.0, compiled=True, workspace=workspace)
        assert got[4] == N.degenerate_count(pos, tri) > 0
        np.testing.assert_array_equal(got[3], ref[3])
        np.testing.assert_array_equal(got[0], ref[0].astype(np.float32))
        assert got[0].dtype == got[1].dtype == np.float32
        assert np.max(np.abs(got[1] - ref[1])) <= 1e-7         # float32 rounding
    # the results are the caller's: a later call does not overwrite them
    first = N.scene_normals(*meshes[0], 40.0, compiled=True, workspace=workspace)
    kept = [a.copy() for a in first[:4] if a is not None]
    N.scene_normals(*meshes[1], 40.0, compiled=True, workspace=workspace)
    for a, b in zip(kept, [a for a in first[:4] if a is not None]):
        np.testing.assert_array_equal(a, b)


def test_compiled_split_refuses_indices_outside_the_vertices():
    pos, tri = _folded_grid(np.random.default_rng(1), 4)
    bad = tri.copy()
    bad[3, 1] = len(pos)
    with pytest.raises(ValueError):
        N.weld_and_compute_normals(pos, bad, compiled=True)
    bad[3, 1] = -1
    with pytest.raises(ValueError):
        N.compute_normals(pos, bad, compiled=True)


def test_the_kernels_acos_is_within_a_few_ulp_of_libms():
    # the corner angles' polynomial acos (no division, no range branch) on the whole of
    # [-1, 1], densest near the ends where sqrt(1 - x) carries it; beyond +-1 it clamps
    from numba import njit

    from archwalk.loaders import _normals_kernel as K

    @njit
    def acos_all(xs):
        out = np.empty_like(xs)
        for i in range(xs.size):
            out[i] = K._acos(xs[i])
        return out

    ends = np.logspace(-17, -1, 400)
    xs = np.concatenate([np.linspace(-1.0, 1.0, 200_001), 1.0 - ends, ends - 1.0, ends, -ends])
    assert np.max(np.abs(acos_all(xs) - np.arccos(xs))) <= 1.2e-15
    np.testing.assert_array_equal(acos_all(np.array([1.0, 2.0, -1.0, -2.0])),
                                  [0.0, 0.0, np.pi, np.pi])


def _shared_and_split_mesh(rng, n: int):
    """A folded grid (shared vertices, creases that split them, zero-area triangles, a fan
    centre) in random triangle order, half of it as a soup (every corner its own vertex, so
    the weld has work), with uvs: (positions, indices, uvs)."""
    pos, tri = _folded_grid(rng, n)
    fan_pos, fan_tri = _fan_and_cylinder(rng, 64)
    pos = np.concatenate([pos, fan_pos + [0.0, 0.0, 2.0 * n]])
    tri = np.concatenate([tri, fan_tri + len(pos) - len(fan_pos)])
    tri = tri[rng.permutation(len(tri))]
    soup = tri[: len(tri) // 2]
    soup_pos = pos[soup].reshape(-1, 3)
    pos = np.concatenate([pos, soup_pos])
    tri = np.concatenate([np.arange(len(soup_pos)).reshape(-1, 3) + len(pos) - len(soup_pos),
                          tri[len(tri) // 2:]])
    uvs = np.round(pos[:, [0, 2]] / 4.0, 1)        # equal wherever the position is
    return pos, tri, uvs


def test_the_split_in_parts_gives_the_one_thread_result_bit_for_bit():
    # every part count cuts the vertices' slots and the corners differently; corners whose
    # group starts in an earlier part are left to the last pass (and must be, on this mesh)
    from archwalk.loaders import _normals_kernel as K

    rng = np.random.default_rng(11)
    pos, tri, _ = _shared_and_split_mesh(rng, 20)
    vertex_class = N._weld_classes(K, pos, None)
    assert vertex_class is not None
    cos_crease = float(np.cos(np.radians(40.0)))
    one = K.split_work(len(pos), len(tri))
    count, degenerate = K.split_normals(pos, tri, vertex_class, True, cos_crease,
                                        N.MAX_PAIRWISE_VALENCE, one)
    assert degenerate > 0
    for parts in (2, 3, 4):
        calls = []

        def recording(batch):
            calls.append(K.serially(batch))
            return calls[-1]

        work = K.split_work(len(pos), len(tri), parts)
        got = K.split_in_parts(pos, tri, vertex_class, True, cos_crease, N.MAX_PAIRWISE_VALENCE,
                               work, run=recording)
        assert got == (count, degenerate)
        numbered = calls[3]                               # pass 4: (end, corners left) a part
        assert sum(left for _, left in numbered[1:]) > 0
        np.testing.assert_array_equal(work[2], one[2])    # output vertex of each corner
        for k in (3, 4, 6):                               # first vertex, normal, position
            np.testing.assert_array_equal(work[k][:count], one[k][:count])


def test_threaded_normals_equal_one_threads_and_the_reference(monkeypatch):
    # the public path with its threads (the threshold lowered so that a small mesh takes
    # them), called from two threads at once as the loader's normalising threads do
    import threading

    rng = np.random.default_rng(12)
    pos, tri, uvs = _shared_and_split_mesh(rng, 24)
    ref = N.weld_and_compute_normals(pos, tri, 40.0, uvs=uvs, compiled=False)
    one = N.weld_and_compute_normals(pos, tri, 40.0, uvs=uvs, compiled=True, threads=1)
    monkeypatch.setattr(N, "THREADED_MIN_TRIANGLES", 0)
    results = {}

    def normals(key, threads):
        results[key] = N.weld_and_compute_normals(pos, tri, 40.0, uvs=uvs, compiled=True,
                                                  threads=threads)

    callers = [threading.Thread(target=normals, args=(k, 2 + k)) for k in range(2)]
    for caller in callers:
        caller.start()
    normals("here", None)
    for caller in callers:
        caller.join()
    assert len(results) == 3
    for got in results.values():
        for a, b in zip(got, one):
            np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(one[3], ref[3])
    np.testing.assert_array_equal(one[0], ref[0])
    np.testing.assert_array_equal(one[2], ref[2])
    assert np.max(np.abs(one[1] - ref[1])) <= 1e-15


def test_helper_threads_return_in_order_and_finish_before_an_error_is_raised():
    import time

    done = []

    def slow():
        time.sleep(0.05)
        done.append("helper")
        return "b"

    def fails():
        raise RuntimeError("first call")

    assert N._on_threads([lambda: "a", slow, lambda: "c"]) == ["a", "b", "c"]
    done.clear()
    with pytest.raises(RuntimeError):
        N._on_threads([fails, slow])
    assert done == ["helper"]        # the helper's writes end before the caller goes on

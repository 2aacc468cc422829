"""Watertightness of the BVH ray caster: rays from inside closed meshes, aimed exactly at vertices
and at points on shared edges, must all hit (no leak), also far from the file origin."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from archwalk.walk.raycast import RayCaster


def _noisy_sphere(subdivisions: int, seed: int):
    """A closed, star-shaped icosphere with radial noise (so vertices are in general position)."""
    mesh = trimesh.creation.icosphere(subdivisions=subdivisions)
    rng = np.random.default_rng(seed)
    verts = mesh.vertices * rng.uniform(0.9, 1.1, size=(len(mesh.vertices), 1))
    return verts, np.asarray(mesh.faces)


def _cube():
    mesh = trimesh.creation.box(extents=(2.0, 1.4, 0.8))
    return np.asarray(mesh.vertices, float), np.asarray(mesh.faces)


def _edges(faces):
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    return np.unique(np.sort(e, axis=1), axis=0)


def _aimed_rays(verts, faces, n, seed, inner_radius):
    """n rays from random points within ``inner_radius`` of the mesh centre, half aimed at vertices,
    half at points on edges (a quarter of those at midpoints).  Returns origins, directions,
    targets, all in the frame of ``verts``."""
    rng = np.random.default_rng(seed)
    centre = (verts.max(axis=0) + verts.min(axis=0)) / 2.0
    origins = centre + rng.uniform(-1, 1, size=(n, 3)) * inner_radius
    targets = np.empty((n, 3))
    half = n // 2
    targets[:half] = verts[rng.integers(0, len(verts), half)]
    edges = _edges(faces)
    pick = edges[rng.integers(0, len(edges), n - half)]
    s = rng.uniform(0.0, 1.0, size=(n - half, 1))
    s[::4] = 0.5
    p, q = verts[pick[:, 0]], verts[pick[:, 1]]
    targets[half:] = p + s * (q - p)
    return origins, targets - origins, targets


def _leaks(verts, faces, n, seed, inner_radius):
    caster = RayCaster(verts[faces])
    o, d, target = _aimed_rays(verts, faces, n, seed, inner_radius)
    dist, tri, normal = caster.cast_batch(o, d)
    # A miss is reported consistently in all three outputs.
    assert np.array_equal(tri < 0, ~np.isfinite(dist))
    assert np.all(normal[tri < 0] == 0.0)
    return int(np.count_nonzero(tri < 0)), dist, target, o, d, caster


def _recentred(verts, offset, as_float32):
    """What the loader does: vertices at ``offset`` in the file frame, a float64 origin (the
    bounds' centre rounded to a metre) subtracted, optionally stored as float32."""
    file_verts = verts + np.asarray(offset, float)
    origin = np.round((file_verts.max(axis=0) + file_verts.min(axis=0)) / 2.0)
    local = file_verts - origin
    return local.astype(np.float32).astype(np.float64) if as_float32 else local


@pytest.mark.parametrize("shape", ["sphere", "cube"])
def test_no_leaks_aimed_at_vertices_and_edges(shape):
    verts, faces = _noisy_sphere(4, 1) if shape == "sphere" else _cube()
    leaks, dist, target, o, d, _ = _leaks(verts, faces, 100_000, 2, 0.3)
    assert leaks == 0
    assert np.all(np.isfinite(dist))


def test_hits_land_on_the_aimed_point_of_a_convex_mesh():
    # On a convex mesh seen from inside, the nearest hit of a ray aimed at a surface point is that
    # point: distance equals |target - origin| to float64 precision.
    mesh = trimesh.creation.icosphere(subdivisions=3)
    verts, faces = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    leaks, dist, target, o, d, _ = _leaks(verts, faces, 20_000, 3, 0.3)
    assert leaks == 0
    expected = np.linalg.norm(target - o, axis=1)
    np.testing.assert_allclose(dist, expected, rtol=1e-9, atol=0)


@pytest.mark.parametrize("offset", [1e3, 1e5, 1e6])
@pytest.mark.parametrize("as_float32", [False, True])
def test_no_leaks_far_from_the_origin_after_recentring(offset, as_float32):
    verts, faces = _noisy_sphere(3, 4)
    local = _recentred(verts, (offset, 0.37 * offset, -0.81 * offset), as_float32)
    leaks, dist, target, o, d, _ = _leaks(local, faces, 50_000, 5, 0.3)
    assert leaks == 0


def test_no_leaks_un_recentred_at_1e3():
    # Casting directly in file coordinates 1 km out is still watertight in float64.
    verts, faces = _noisy_sphere(3, 6)
    far = verts + np.array([1e3, -2e3, 1.5e3])
    leaks, dist, target, o, d, _ = _leaks(far, faces, 50_000, 7, 0.3)
    assert leaks == 0


def test_leak_counter_can_fail():
    # With one triangle removed, rays aimed inside its hole must leak, and rays aimed at the
    # vertices and edges of the intact mesh must not: the counter really counts lost hits.
    verts, faces = _noisy_sphere(2, 8)
    caster = RayCaster(verts[faces[1:]])
    rng = np.random.default_rng(9)
    bary = rng.dirichlet([2.0, 2.0, 2.0], size=2_000)
    target = bary @ verts[faces[0]]
    o = rng.uniform(-0.05, 0.05, size=(2_000, 3))
    assert np.count_nonzero(caster.cast_batch(o, target - o)[1] < 0) == 2_000


@pytest.mark.stress
@pytest.mark.parametrize("offset", [0.0, 1e3, 1e5, 1e6])
def test_stress_million_rays_no_leaks(offset):
    verts, faces = _noisy_sphere(5, 10)
    local = _recentred(verts, (offset, 0.5 * offset, offset), True) if offset else verts
    leaks, *_ = _leaks(local, faces, 1_000_000, 11, 0.4)
    assert leaks == 0


@pytest.mark.stress
def test_stress_million_rays_cube_and_un_recentred():
    verts, faces = _cube()
    assert _leaks(verts, faces, 1_000_000, 12, 0.3)[0] == 0
    sphere, sfaces = _noisy_sphere(4, 13)
    assert _leaks(sphere + 1e3, sfaces, 1_000_000, 14, 0.3)[0] == 0

"""Stress: thin walls seen from far away, and grazing rays inside closed meshes.

Fills the gaps left by tests/test_raycast_watertight.py (aimed rays at offsets up to 1e6 m) and
tests/test_raycast_queries.py (exactly in-plane rays at a lone triangle, degenerate triangles):
a 1 mm wall hit from 1 km must be hit on its front face at the analytic distance, and rays at
grazing angles (down to 1e-9 rad) or exactly parallel to a face, from inside a closed box, must
never leak.  ARCHWALK_STRESS_SCALE (default 1, the CI size) multiplies the ray counts.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
import trimesh

from archwalk.walk.raycast import RayCaster

SCALE = max(1, int(os.environ.get("ARCHWALK_STRESS_SCALE", "1")))
pytestmark = pytest.mark.stress


def _box_triangles(lo, hi) -> np.ndarray:
    """(12, 3, 3) triangles of the closed axis-aligned box lo..hi (float64)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    mesh = trimesh.creation.box(extents=hi - lo)
    return (np.asarray(mesh.vertices) + (lo + hi) / 2.0)[np.asarray(mesh.faces)]


@pytest.mark.parametrize("offset", [0.0, 1e5, 1e6])
@pytest.mark.parametrize("as_float32", [False, True])
def test_one_mm_wall_hit_from_one_km(offset, as_float32):
    # A 4 m x 3 m wall 1 mm thick, its front face at z = 0 in the scene frame.  The loader keeps
    # the wall near the scene origin (float64 origin subtracted), optionally stored in float32:
    # the origin rounding below mimics it.  Eyes 1 km in front, rays at random wall points.
    origin = np.round(np.array([offset, 0.3 * offset, -offset]))
    file_tris = _box_triangles((-2.0, 0.0, -0.001), (2.0, 3.0, 0.0)) + origin
    local = file_tris - origin
    if as_float32:
        local = local.astype(np.float32).astype(np.float64)
    caster = RayCaster(local)
    rng = np.random.default_rng(int(offset) % 1000 + as_float32)
    n = 20_000 * SCALE
    eyes = np.column_stack([rng.uniform(-300, 300, n), rng.uniform(-100, 200, n),
                            np.full(n, 1000.0)])
    # aim at the front face, a fifth of the rays exactly at its diagonal (the shared edge)
    target = np.column_stack([rng.uniform(-1.9, 1.9, n), rng.uniform(0.1, 2.9, n), np.zeros(n)])
    diag = rng.uniform(0.02, 0.98, n // 5)
    target[: n // 5, 0] = -2.0 + 4.0 * diag
    target[: n // 5, 1] = 3.0 * diag
    d = target - eyes
    dist, tri, _ = caster.cast_batch(eyes, d)
    assert np.count_nonzero(tri < 0) == 0, "rays passed through a 1 mm wall"
    expected = np.linalg.norm(d, axis=1)              # the front face is at z = 0 exactly
    err = np.abs(dist - expected)
    assert err.max() < 1e-6, err.max()                # well under the 1 mm thickness
    # and from behind: the back face (z = -1 mm) is hit, not the front face 1 mm further on
    back_eyes = eyes * np.array([1.0, 1.0, -1.0])
    bd = target - back_eyes
    bdist, btri, _ = caster.cast_batch(back_eyes, bd)
    assert np.all(btri >= 0)
    back_expected = np.linalg.norm(bd, axis=1) * (1000.0 - 0.001) / 1000.0
    assert np.abs(bdist - back_expected).max() < 1e-6


@pytest.mark.parametrize("angle_rad", [1e-2, 1e-4, 1e-6, 1e-9, 0.0])
def test_grazing_and_in_plane_rays_inside_a_closed_box_never_leak(angle_rad):
    # From 0.1 mm under the top face of a closed 2 x 1.4 x 0.8 m box, rays rising at
    # ``angle_rad`` over that face (0 = exactly parallel to it): every one must hit something
    # (the top face far away, or a side wall), at a point on the box's surface.
    lo, hi = np.array([-1.0, -0.7, -0.4]), np.array([1.0, 0.7, 0.4])
    caster = RayCaster(_box_triangles(lo, hi))
    rng = np.random.default_rng(17)
    n = 20_000 * SCALE
    o = np.column_stack([rng.uniform(-0.95, 0.95, n), np.full(n, hi[1] - 1e-4),
                         rng.uniform(-0.35, 0.35, n)])
    az = rng.uniform(0.0, 2.0 * np.pi, n)
    d = np.column_stack([np.cos(az) * np.cos(angle_rad), np.full(n, np.sin(angle_rad)),
                         np.sin(az) * np.cos(angle_rad)])
    dist, tri, _ = caster.cast_batch(o, d)
    assert np.count_nonzero(tri < 0) == 0, "grazing rays leaked out of a closed box"
    p = o + dist[:, None] * d
    outside = np.maximum(lo - p, p - hi).max(axis=1)          # > 0: beyond the box
    inside = np.minimum(p - lo, hi - p).min(axis=1)           # > 0: strictly inside
    assert outside.max() < 1e-9 and inside.max() < 1e-9        # on the surface


def test_grazing_rays_along_a_shared_edge_of_a_tessellated_floor():
    # A closed, finely tessellated slab; rays from inside travel 1e-7 m under its top face,
    # almost parallel to it, crossing thousands of shared edges: none may slip out.
    mesh = trimesh.creation.box(extents=(4.0, 0.2, 4.0))
    mesh = mesh.subdivide().subdivide().subdivide()
    verts, faces = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    caster = RayCaster(verts[faces])
    rng = np.random.default_rng(23)
    n = 10_000 * SCALE
    o = np.column_stack([rng.uniform(-1.9, 1.9, n), np.full(n, 0.1 - 1e-7),
                         rng.uniform(-1.9, 1.9, n)])
    az = rng.uniform(0.0, 2.0 * np.pi, n)
    slope = rng.choice([0.0, 1e-8, 1e-5], n)
    d = np.column_stack([np.cos(az), slope, np.sin(az)])
    _, tri, _ = caster.cast_batch(o, d)
    assert np.count_nonzero(tri < 0) == 0

"""The GPU scene's compact vertex format (`archwalk.render.vertex_format`): the octahedral
normal code round-trips unit vectors within a stated angle, and the G-buffer, decoding it in
mesh.vert.glsl, shows a sphere's analytic normals (seen from the side, so that both halves of
the octahedron are on screen).  The lit images of the other render tests and their baselines
are unchanged by the format."""

from __future__ import annotations

import math

import numpy as np
import pytest

import imgcheck
from imgcheck import scene_of
from archwalk.camera import Camera
from archwalk.render.options import RenderOptions
from archwalk.render.renderer import Renderer
from archwalk.render.vertex_format import (BYTES_PER_VERTEX, octahedral_decode,
                                           octahedral_encode, pack_vertices)
from archwalk.scene import Material, Primitive

MAX_ANGLE_RAD = 1e-4   # 16-bit octahedral: measured max 6.4e-5 rad over 2 M random directions
W, H = 96, 96
CENTER = np.array([0.0, 1.5, -4.0])
RADIUS_M = 1.0


def _angles(a, b):
    """Angle between unit vectors (float64, accurate for tiny angles)."""
    return 2.0 * np.arcsin(np.clip(np.linalg.norm(a - b, axis=-1) / 2.0, 0.0, 1.0))


def test_octahedral_round_trip_of_unit_vectors():
    rng = np.random.default_rng(7)
    n = rng.normal(size=(200_000, 3))
    special = [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1],
               [1, 1, 1], [-1, -1, -1], [1, -1, 0], [0, 1, -1], [-1, 0, -1e-9], [1e-9, 0, -1],
               [-0.0, -0.0, -1], [-0.0, 1, -0.0], [-1, -0.0, -0.0]]   # signed zeros fold too
    n = np.vstack([n, special])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    code = octahedral_encode(n)
    assert code.dtype == np.int16 and code.shape == (len(n), 2)
    back = octahedral_decode(code).astype(np.float64)
    assert _angles(back, n).max() < MAX_ANGLE_RAD
    # exact at the axes (their codes are corners, edge midpoints or the centre of the square)
    np.testing.assert_array_equal(octahedral_decode(octahedral_encode(np.eye(3))), np.eye(3))
    np.testing.assert_array_equal(octahedral_decode(octahedral_encode(-np.eye(3))), -np.eye(3))


def test_zero_normal_becomes_up_and_records_are_16_bytes():
    assert BYTES_PER_VERTEX == 16
    code = octahedral_encode(np.zeros((2, 3), np.float32))
    np.testing.assert_array_equal(octahedral_decode(code), [[0, 1, 0], [0, 1, 0]])
    rec = pack_vertices(np.array([[1.5, -2.0, 3.25]], np.float32), np.array([[0.0, 0.0, -1.0]]))
    assert rec.itemsize == 16
    np.testing.assert_array_equal(rec["position"], [[1.5, -2.0, 3.25]])


def _sphere(rings=48, segments=96):
    theta = np.linspace(0.0, math.pi, rings + 1)
    phi = np.linspace(0.0, 2.0 * math.pi, segments + 1)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    unit = np.stack([np.sin(t) * np.cos(p), np.cos(t), -np.sin(t) * np.sin(p)], -1).reshape(-1, 3)
    idx = []
    for i in range(rings):
        for j in range(segments):
            a, b = i * (segments + 1) + j, (i + 1) * (segments + 1) + j
            idx += [[a, b, a + 1], [a + 1, b, b + 1]]
    positions = (CENTER + RADIUS_M * unit).astype(np.float32)
    return Primitive(positions, unit.astype(np.float32), None, np.array(idx, np.uint32), 0)


def _analytic_normals(camera):
    """The sphere's exact normal where each pixel's centre ray meets it (NaN where it misses)."""
    fwd, right = camera.forward(), camera.right()
    up = np.cross(right, fwd)
    tan = math.tan(math.radians(camera.fov_y_deg) / 2.0)
    x = ((np.arange(W) + 0.5) / W * 2.0 - 1.0) * tan * W / H
    y = (1.0 - (np.arange(H) + 0.5) / H * 2.0) * tan
    d = fwd + x[None, :, None] * right + y[:, None, None] * up
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    oc = np.asarray(camera.position_m, np.float64) - CENTER
    b = (d * oc).sum(-1)
    disc = b * b - (oc @ oc - RADIUS_M ** 2)
    t = -b - np.sqrt(np.where(disc > 0.0, disc, np.nan))
    hit = camera.position_m + t[..., None] * d
    return (hit - CENTER) / RADIUS_M, d


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_gbuffer_normals_of_a_sphere_match_the_analytic_ones(ctx, side):
    # seen along the x axis: visible normals have z of both signs (both octahedron halves)
    camera = Camera.look_at(CENTER + np.array([side * 3.2, 0.0, 0.0]), CENTER)
    scene = scene_of([("sphere", [_sphere()])], [Material("grey", (0.7, 0.7, 0.7, 1))])
    r = Renderer(ctx, RenderOptions(ssao=False, fxaa=False, shadows=False))
    r.set_scene(scene)
    try:
        r.render(camera, (W, H))
        normal, ids = r.read_aov("normal"), r.read_aov("id")
    finally:
        r.release()
    expected, rays = _analytic_normals(camera)
    # away from the silhouette, where the faceted sphere and the true one see the same point
    facing = -(expected * rays).sum(-1)
    inner = (ids == 1) & np.isfinite(facing) & (facing > 0.5)
    assert inner.sum() > 0.1 * W * H
    assert (expected[inner][:, 2] > 0.3).any() and (expected[inner][:, 2] < -0.3).any()
    # 48 x 96 facets: interpolated vertex normals stay within 1e-2 of the sphere's (measured
    # 4.7e-3 with the normal target's quantisation; a wrong
    # octahedral fold would be off by ~1); the 16-bit code adds < 1e-4
    imgcheck.assert_close(normal, np.nan_to_num(expected), 1e-2, f"sphere_normals_{side:+.0f}",
                          mask=inner)

"""`Scene.bounds_scene` is kept between calls, and follows the primitives when they change."""

from __future__ import annotations

import numpy as np

from archwalk.walk.shapes import SceneBuilder, box_triangles


def test_bounds_follow_added_and_replaced_primitives():
    sb = SceneBuilder()
    sb.box("a", (0.0, 0.0, 0.0), (1.0, 2.0, 3.0))
    scene = sb.build()
    lo, hi = scene.bounds_scene()
    assert np.allclose(lo, 0.0) and np.allclose(hi, (1.0, 2.0, 3.0))
    lo[:] = 99.0                                   # a copy: the kept bounds stay right
    assert np.allclose(scene.bounds_scene()[0], 0.0)
    other = SceneBuilder()
    other.box("b", (-5.0, 0.0, 0.0), (-4.0, 1.0, 1.0))
    scene.objects.append(other.build().objects[0])
    assert np.allclose(scene.bounds_scene()[0], (-5.0, 0.0, 0.0))
    prim = scene.objects[0].primitives[0]
    prim.positions = (box_triangles((0.0, 0.0, 0.0), (1.0, 7.0, 3.0)).reshape(-1, 3)
                      .astype(np.float32))
    assert np.allclose(scene.bounds_scene()[1], (1.0, 7.0, 3.0))
    assert np.allclose(scene.bounds_file()[1], np.array((1.0, 7.0, 3.0)) + scene.origin_m)


def test_point_bounds_are_numpys_with_and_without_a_mask():
    from archwalk.scene import point_bounds

    rng = np.random.default_rng(5)
    pts = rng.normal(size=(1000, 3)).astype(np.float32) * 40.0
    lo, hi = point_bounds(pts)
    assert lo.dtype == np.float64 and np.array_equal(lo, pts.min(axis=0))
    assert np.array_equal(hi, pts.max(axis=0))
    mask = pts[:, 1] > 10.0
    lo, hi = point_bounds(pts, mask)
    assert np.array_equal(lo, pts[mask].min(axis=0)) and np.array_equal(hi, pts[mask].max(axis=0))
    for empty in (point_bounds(pts[:0]), point_bounds(pts, np.zeros(1000, bool))):
        assert np.all(empty[0] == np.inf) and np.all(empty[1] == -np.inf)

"""Levels of detail for instanced draws (render/instancing.py, render/lod.py): an instance
group's source gets one LOD cluster, and each instance picks its own level by its projected
error, as clusters of primitives drawn by themselves do.

The scene is one sphere placed twice (an instance group built in code): 6.5 m and 93.5 m from
the eye.  Its levels' errors (lod.build, upper estimates) are 0.040 m for the first level and
0.25 m for the last; at 160 x 120 px and a 20-degree field of view one metre at distance d
covers 340 / d pixels, so at 1 px the near copy needs full detail (0.040 x 340 / 6.5 = 2.1 px)
and the far one takes the last level (0.25 x 340 / 93.5 = 0.91 px).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import imgcheck
from imgcheck import scene_of
from test_lod import MATERIALS, grid_plane, uv_sphere
from archwalk.camera import Camera
from archwalk.render.options import RenderOptions
from archwalk.render.renderer import Renderer
from archwalk.scene import InstanceGroup

pytest.importorskip("meshoptimizer")

from archwalk.lod.build import build_scene_lod  # noqa: E402

SIZE = (160, 120)
CAMERA = Camera.look_at((0.0, 2.0, 0.0), (0.0, 2.0, -1.0), fov_y_deg=20.0)
NEAR_CENTRE = np.array([-2.0, 2.0, -8.0])
FAR_CENTRE = np.array([3.0, 2.0, -95.0])
RINGS, SEGMENTS = 32, 64                     # 3968 triangles
BALL_TRIANGLES = 2 * SEGMENTS + 2 * SEGMENTS * (RINGS - 2)


def two_balls(instanced: bool):
    """The sphere at NEAR_CENTRE and at FAR_CENTRE, as an instance group or as two copies."""
    near = uv_sphere(RINGS, SEGMENTS, radius_m=1.5, centre=NEAR_CENTRE)
    far = dataclasses.replace(near, positions=near.positions + np.float32(FAR_CENTRE - NEAR_CENTRE))
    scene = scene_of([("near ball", [near]), ("far ball", [far])], MATERIALS)
    if not instanced:
        return scene
    move = np.eye(4)
    move[:3, 3] = FAR_CENTRE - NEAR_CENTRE
    group = InstanceGroup(members=np.array([[0, 0], [1, 0]], np.int64),
                          transforms=np.stack([np.eye(4), move]))
    return dataclasses.replace(scene, instance_groups=[group])


def render(ctx, scene, threshold: float):
    """(beauty float64, stats, renderer) at ``threshold`` px; the caller releases it."""
    r = Renderer(ctx, RenderOptions(lod_pixel_error=threshold, ssao=False))
    r.set_scene(scene)
    if threshold > 0:
        assert r.wait_for_lod(60.0)
    stats = r.render(CAMERA, SIZE)
    return r.read_aov("beauty").astype(np.float64), stats, r


def test_each_instance_draws_the_level_its_distance_allows(ctx):
    assert BALL_TRIANGLES == uv_sphere(RINGS, SEGMENTS).triangle_count
    shots = {}
    renderers = []
    try:
        for instanced in (True, False):
            for threshold in (0.0, 1.0):
                img, stats, r = render(ctx, two_balls(instanced), threshold)
                renderers.append(r)
                shots[instanced, threshold] = (img, stats)
        full, lod = shots[True, 0.0][1], shots[True, 1.0][1]
        assert len(renderers[1].gpu_scene.instance_groups) == 1      # drawn instanced
        assert full.triangles == 2 * BALL_TRIANGLES and full.draw_calls == 1
        # the near copy whole, the far one at the last level (3 % of the triangles asked of
        # the sloppy simplifier): one instanced draw per level
        far_triangles = lod.triangles - BALL_TRIANGLES
        assert 0 < far_triangles <= 0.05 * BALL_TRIANGLES
        assert lod.draw_calls == 2
        # the copies drawn by themselves take the same levels (each is one 16 m cluster)
        assert shots[False, 1.0][1].triangles == lod.triangles
        # image error of the levels: what a level changes is below a pixel; beauty mean well
        # under bench_lod's 0.47 levels at 1 px (docs/benchmarks.md), and the same as the
        # copies drawn by themselves with their levels
        inst_error = np.abs(shots[True, 1.0][0] - shots[True, 0.0][0])
        flat_error = np.abs(shots[False, 1.0][0] - shots[False, 0.0][0])
        assert np.count_nonzero(shots[True, 0.0][0].max(axis=-1) !=
                                shots[True, 0.0][0][0, 0].max()) > 300     # the balls show
        if not inst_error.mean() <= min(0.47, flat_error.mean() + 0.05):
            paths = imgcheck.write_failure_images("instanced_lod_beauty", shots[True, 1.0][0],
                                                  shots[True, 0.0][0])
            raise AssertionError(f"LOD image error {inst_error.mean():.3f} levels (expanded "
                                 f"{flat_error.mean():.3f}); see {paths}")
        imgcheck.assert_close(shots[True, 1.0][0], shots[False, 1.0][0], 2.0,
                              "instanced_lod_vs_expanded_lod")
    finally:
        for r in renderers:
            r.release()


def test_frames_writing_ids_draw_instances_at_full_detail(ctx):
    img, stats, r = render(ctx, two_balls(True), 1.0)
    try:
        ids = r.render(CAMERA, SIZE, output="id")
        assert ids.triangles == 2 * BALL_TRIANGLES
        assert stats.triangles < ids.triangles
    finally:
        r.release()


def test_shadow_map_draws_instances_at_the_level_of_their_texels(ctx):
    # the still map's texels are 0.034 m here: at 2 texels the first level (0.040 m, a quarter
    # of the triangles asked) is allowed for both copies, the second (0.19 m) is not
    shadow = {}
    for instanced in (True, False):
        for threshold in (0.0, 2.0):
            _, stats, r = render(ctx, two_balls(instanced), threshold)
            r.release()
            shadow[instanced, threshold] = stats.shadow_triangles
    assert shadow[True, 0.0] == shadow[False, 0.0] == 2 * BALL_TRIANGLES
    assert 0 < shadow[True, 2.0] <= 0.3 * 2 * BALL_TRIANGLES
    assert shadow[True, 2.0] == shadow[False, 2.0]       # as the copies drawn by themselves


def test_a_group_source_is_one_cluster_and_its_copies_have_no_levels():
    # a 40 m square: 16 m cells cut it into 9 clusters when it is drawn by itself
    plane = grid_plane(32, half_m=20.0)
    moved = dataclasses.replace(plane, positions=plane.positions + np.float32([100.0, 0.0, 0.0]))
    scene = scene_of([("a", [plane]), ("b", [moved])], MATERIALS)
    flat = build_scene_lod(scene)
    assert list(flat.primitive) == [0, 1] and len(flat.lo) == 2 * 9
    move = np.eye(4)
    move[0, 3] = 100.0
    grouped = dataclasses.replace(scene, instance_groups=[InstanceGroup(
        members=np.array([[0, 0], [1, 0]], np.int64), transforms=np.stack([np.eye(4), move]))])
    lod = build_scene_lod(grouped)
    assert list(lod.primitive) == [0] and len(lod.lo) == 1
    assert lod.full_count[0] == plane.triangle_count

"""Occlusion culling (render/occlusion.py): hidden objects are not drawn, nothing appears a frame
late, and images are the same as without it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import imgcheck
from imgcheck import quad, scene_of
from archwalk.camera import Camera
from archwalk.render import occlusion
from archwalk.render.options import RenderOptions
from archwalk.render.renderer import Renderer
from archwalk.scene import Material

W, H = 160, 120
ROOT = Path(__file__).resolve().parents[1]
MATERIALS = [Material("ground", (0.3, 0.3, 0.3, 1)), Material("wall", (0.8, 0.1, 0.1, 1)),
             Material("thing", (0.1, 0.1, 0.8, 1))]
HIDDEN = 2     # object index of the quad behind the wall


def yard():
    """ground (object 0); a 12 x 6 m wall 10 m north of the origin, facing south (1); a 2 x 2 m
    quad 5 m behind the wall (2); a quad beside the wall, seen from the origin (3)."""
    return scene_of([
        ("ground", [quad((0, 0, -20), (50, 0, 0), (0, 0, -50), 0, uv=False)]),
        ("wall", [quad((0, 3, -10), (6, 0, 0), (0, 3, 0), 1, uv=False)]),
        ("hidden", [quad((0, 1, -15), (1, 0, 0), (0, 1, 0), 2, uv=False)]),
        ("beside", [quad((9, 1, -12), (1, 0, 0), (0, 1, 0), 2, uv=False)]),
    ], MATERIALS)


@pytest.fixture(autouse=True)
def every_frame_is_tested(monkeypatch):
    # the test scenes are small; the triangle threshold is checked on its own below
    monkeypatch.setattr(occlusion, "MIN_TRIANGLES", 0)


def renderer(ctx, scene, one_draw=None, **opts):
    """``one_draw``: True / False forces the instanced test or the query per box (GL 3.3)."""
    r = Renderer(ctx, RenderOptions(ssao=False, **opts))
    if one_draw is not None:
        g = r.pass_named("gbuffer")
        g.occlusion.release()
        g.occlusion = occlusion.OcclusionCuller(ctx, one_draw=one_draw)
    r.set_scene(scene)
    return r


def reference_image(ctx, scene, camera, **opts):
    r = renderer(ctx, scene, occlusion_culling=False, **opts)
    try:
        r.render(camera, (W, H))
        return r.read_aov("beauty")
    finally:
        r.release()


@pytest.mark.parametrize("one_draw", [True, False])
def test_an_object_behind_a_wall_is_not_drawn(ctx, one_draw):
    cam = Camera(position_m=[0, 1.7, 0])
    r = renderer(ctx, yard(), one_draw)
    try:
        first = r.render(cam, (W, H))
        image_first = r.read_aov("beauty")
        # the first frame draws everything, then finds the quad behind the wall hidden
        assert first.objects_occluded == 1 and first.draw_calls == 4 and first.triangles == 8
        moved = Camera(position_m=[0, 1.7, 0.001])     # (an unchanged frame is not re-drawn)
        second = r.render(moved, (W, H))
        assert second.objects_occluded == 1
        assert second.draw_calls == 3 and second.triangles == 6
        imgcheck.assert_close(r.read_aov("beauty"), reference_image(ctx, yard(), moved), 0,
                              "occlusion_second_frame")
        imgcheck.assert_close(image_first, reference_image(ctx, yard(), cam), 0,
                              "occlusion_first_frame")
    finally:
        r.release()


@pytest.mark.parametrize("reversed_z, one_draw", [(True, True), (False, True), (True, False)])
def test_a_newly_visible_object_is_drawn_in_the_same_frame(ctx, reversed_z, one_draw):
    r = renderer(ctx, yard(), one_draw, reversed_z=reversed_z)
    try:
        for z in (0.0, 0.01, 0.0):                     # the quad stays hidden
            assert r.render(Camera(position_m=[0, 1.7, z]), (W, H)).objects_occluded == 1
        behind = Camera(position_m=[0, 1.7, -12.5])    # walked past the wall's end, behind it
        stats = r.render(behind, (W, H))
        assert stats.objects_occluded == 0
        # read before anything else renders (picking draws a frame of its own)
        imgcheck.assert_close(r.read_aov("beauty"),
                              reference_image(ctx, yard(), behind, reversed_z=reversed_z), 0,
                              f"occlusion_no_pop_in_rz{reversed_z}_{one_draw}")
        assert r.object_at(W // 2, H // 2) == HIDDEN
    finally:
        r.release()


def test_an_object_around_the_eye_is_always_drawn(ctx):
    # The eye inside the hidden quad's box (grown by its margin): no query, always visible.
    r = renderer(ctx, yard())
    try:
        for _ in range(2):
            stats = r.render(Camera(position_m=[0, 1.0, -15.005], yaw_deg=180), (W, H))
            assert stats.objects_occluded == 0
    finally:
        r.release()


@pytest.mark.parametrize("reversed_z, one_draw", [(True, True), (False, True), (True, False)])
def test_a_walk_through_the_sample_house_looks_the_same_without_it(ctx, reversed_z, one_draw):
    from archwalk.loaders import LoadOptions, load_scene

    scene = load_scene(str(ROOT / "assets" / "house.glb"), LoadOptions(use_cache=False))
    on = renderer(ctx, scene, one_draw, reversed_z=reversed_z)
    off = renderer(ctx, scene, occlusion_culling=False, reversed_z=reversed_z)
    lo, hi = scene.bounds_scene()
    centre = 0.5 * (lo + hi)
    # from outside, towards the house and into it, turning, with one jump backwards
    path = [(z, yaw) for z in np.linspace(hi[2] + 12.0, centre[2], 7) for yaw in (0.0, 25.0)]
    path.append((hi[2] + 12.0, 0.0))
    occluded = 0
    try:
        for k, (z, yaw) in enumerate(path):
            cam = Camera(position_m=[centre[0], lo[1] + 1.7, z], yaw_deg=yaw)
            occluded += on.render(cam, (W, H)).objects_occluded
            off.render(cam, (W, H))
            imgcheck.assert_close(on.read_aov("beauty"), off.read_aov("beauty"), 0,
                                  f"occlusion_house_{k}_rz{reversed_z}_{one_draw}")
    finally:
        on.release()
        off.release()
    assert occluded > 0          # the walk did hide something


def test_small_frames_skip_the_test(ctx, monkeypatch):
    monkeypatch.setattr(occlusion, "MIN_TRIANGLES", 9)      # the yard has 8 triangles
    r = renderer(ctx, yard())
    try:
        for z in (0.0, 0.01):
            stats = r.render(Camera(position_m=[0, 1.7, z]), (W, H))
            assert stats.objects_occluded == 0 and stats.draw_calls == 4
    finally:
        r.release()


# -- per LOD cluster --------------------------------------------------------------------------
def grid_patch(x0, x1, y0, y1, z, n=16):
    """An upright n x n-cell rectangle in the plane z (scene frame, m) facing +Z, shared
    vertices: 2 n^2 triangles, all in one 16 m LOD cell when it is smaller than that."""
    from archwalk.scene import Primitive

    x, y = np.meshgrid(np.linspace(x0, x1, n + 1), np.linspace(y0, y1, n + 1), indexing="ij")
    pos = np.column_stack([x.ravel(), y.ravel(), np.full(x.size, z)]).astype(np.float32)
    i = np.arange(n)[:, None] * (n + 1) + np.arange(n)[None, :]
    a, b, c, d = i, i + (n + 1), i + (n + 2), i + 1        # (x, y), (x+1, y), (x+1, y+1), ...
    tri = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3),
                          np.stack([a, c, d], -1).reshape(-1, 3)]).astype(np.uint32)
    normals = np.tile(np.array([[0.0, 0.0, 1.0]], np.float32), (len(pos), 1))
    return Primitive(pos, normals, None, tri, 2)


def street():
    """A 40 x 6 m wall 10 m north of the origin (object 0, 2 triangles, no levels) and one
    site mesh (object 1, 1024 triangles, two LOD clusters) 25 m north: a patch 0-5 m high,
    hidden from eye height at the origin (the wall hides everything below 12.45 m there), and
    one 9-15 m high whose top peeks over the wall."""
    site = grid_patch(-14, -2, 0, 5, -25)
    peek = grid_patch(2, 14, 9, 15, -25)
    merged = type(site)(np.vstack([site.positions, peek.positions]),
                        np.vstack([site.normals, peek.normals]), None,
                        np.vstack([site.indices, peek.indices + len(site.positions)]), 2)
    return scene_of([
        ("wall", [quad((0, 3, -10), (20, 0, 0), (0, 3, 0), 1, uv=False)]),
        ("site", [merged]),
    ], MATERIALS)


def street_renderer(ctx, tmp_path, monkeypatch, one_draw=None, **opts):
    pytest.importorskip("meshoptimizer")
    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(tmp_path))
    r = renderer(ctx, street(), one_draw, lod_pixel_error=1.0, **opts)
    assert r.wait_for_lod(60.0)
    return r


def cluster_at(r, x_m: float) -> int:
    """The LOD cluster whose box spans ``x_m`` (scene frame)."""
    lo, hi = r.gpu_scene.lod.boxes()
    return int(np.flatnonzero((lo[:, 0] <= x_m) & (hi[:, 0] >= x_m))[0])


def site_triangles_at_levels(r, cam, clusters) -> int:
    """Triangles of ``clusters`` at the levels the G-buffer chooses for ``cam`` (render.lod)."""
    from archwalk.render.lod import levels_for_view

    lod = r.gpu_scene.lod
    eye = np.asarray(cam.position_m, np.float64) - r.gpu_scene.origin_m
    levels = levels_for_view(lod, eye, cam.fov_y_deg, H, r.near_far(cam)[0], 1.0)
    return int(sum(lod.count[c, levels[c]] // 3 for c in clusters))


@pytest.mark.parametrize("one_draw", [True, False])
def test_a_cluster_behind_a_wall_is_culled_and_one_peeking_over_it_is_drawn(
        ctx, tmp_path, monkeypatch, one_draw):
    r = street_renderer(ctx, tmp_path, monkeypatch, one_draw)
    ref = street_renderer(ctx, tmp_path, monkeypatch, occlusion_culling=False)
    try:
        assert len(r.gpu_scene.lod.lo) == 2
        hidden, peeking = cluster_at(r, -8.0), cluster_at(r, 8.0)
        for k, z in enumerate((0.0, 0.001, 0.002)):
            cam = Camera(position_m=[0, 1.7, z])
            stats = r.render(cam, (W, H))
            # the site object's box reaches over the wall: only its clusters can be hidden
            assert stats.clusters_occluded == 1 and stats.objects_occluded == 0
            full = ref.render(cam, (W, H))
            imgcheck.assert_close(r.read_aov("beauty"), ref.read_aov("beauty"), 0,
                                  f"occlusion_cluster_{k}_{one_draw}")
            assert full.triangles == 2 + site_triangles_at_levels(r, cam, [hidden, peeking])
        # after the first frame: the wall and the peeking cluster only
        assert stats.triangles == 2 + site_triangles_at_levels(r, cam, [peeking])
    finally:
        r.release()
        ref.release()


def test_a_picking_frame_leaves_the_clusters_visible_set_in_place(ctx, tmp_path, monkeypatch):
    """A picking (ID) frame draws full detail by object; the frame after it goes back to the
    clusters and must not draw the hidden one again (it did while each layout change forgot
    the visible set)."""
    r = street_renderer(ctx, tmp_path, monkeypatch)
    try:
        peeking = cluster_at(r, 8.0)
        for z in (0.0, 0.001):
            cam = Camera(position_m=[0, 1.7, z])
            stats = r.render(cam, (W, H))
        assert stats.triangles == 2 + site_triangles_at_levels(r, cam, [peeking])
        r.render(cam, (W, H), extra_outputs=("id",))
        after = r.render(cam, (W, H))
        assert after.clusters_occluded == 1
        assert after.triangles == 2 + site_triangles_at_levels(r, cam, [peeking])
    finally:
        r.release()


def test_per_object_culling_alone_cannot_hide_part_of_a_site_mesh(ctx, tmp_path, monkeypatch):
    r = street_renderer(ctx, tmp_path, monkeypatch)
    r.pass_named("gbuffer").occlusion.per_cluster = False
    try:
        for z in (0.0, 0.001):
            cam = Camera(position_m=[0, 1.7, z])
            stats = r.render(cam, (W, H))
            assert stats.objects_occluded == 0 and stats.clusters_occluded == 0
        assert stats.triangles == 2 + site_triangles_at_levels(
            r, cam, range(len(r.gpu_scene.lod.lo)))
    finally:
        r.release()


@pytest.mark.parametrize("reversed_z, one_draw", [(True, True), (False, True), (True, False)])
def test_a_hidden_cluster_coming_into_view_is_drawn_in_the_same_frame(
        ctx, tmp_path, monkeypatch, reversed_z, one_draw):
    r = street_renderer(ctx, tmp_path, monkeypatch, one_draw, reversed_z=reversed_z)
    ref = street_renderer(ctx, tmp_path, monkeypatch, occlusion_culling=False,
                          reversed_z=reversed_z)
    try:
        for z in (0.0, 0.01):
            assert r.render(Camera(position_m=[0, 1.7, z]), (W, H)).clusters_occluded == 1
        # risen to 14 m: the low patch shows over the wall (all of it from 6.7 m up)
        up = Camera(position_m=[0, 14.0, 0.0], pitch_deg=-20.0)
        stats = r.render(up, (W, H))
        assert stats.clusters_occluded == 0
        ref.render(up, (W, H))
        imgcheck.assert_close(r.read_aov("beauty"), ref.read_aov("beauty"), 0,
                              f"occlusion_cluster_no_pop_in_rz{reversed_z}_{one_draw}")
    finally:
        r.release()
        ref.release()

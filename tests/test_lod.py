"""Levels of detail (archwalk/lod, render/lod.py): coarser levels have fewer triangles and an
error bounded against analytic shapes, the level choice follows the projected error, a distant
object looks the same with them, the cache round-trips, and ``lod_pixel_error`` 0 draws full
detail bit for bit."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import imgcheck
from imgcheck import scene_of
from archwalk.camera import Camera
from archwalk.render.options import RenderOptions
from archwalk.render.renderer import Renderer
from archwalk.scene import Material, Primitive

pytest.importorskip("meshoptimizer")

from archwalk.lod import cache as lod_cache  # noqa: E402
from archwalk.lod.build import LEVEL_FRACTIONS, build_scene_lod  # noqa: E402
from archwalk.render.lod import levels_for_texels, levels_for_view  # noqa: E402

MATERIALS = [Material("grey", (0.7, 0.7, 0.7, 1.0))]


def grid_plane(n: int, half_m: float = 2.0) -> Primitive:
    """An (n x n)-cell square in the y = 0 plane, 2 n^2 triangles facing +Y, shared vertices."""
    s = np.linspace(-half_m, half_m, n + 1)
    x, z = np.meshgrid(s, s, indexing="ij")
    pos = np.column_stack([x.ravel(), np.zeros(x.size), z.ravel()]).astype(np.float32)
    i = np.arange(n)[:, None] * (n + 1) + np.arange(n)[None, :]
    a, b, c, d = i, i + (n + 1), i + (n + 2), i + 1
    tri = np.concatenate([np.stack([a, d, c], -1).reshape(-1, 3),
                          np.stack([a, c, b], -1).reshape(-1, 3)]).astype(np.uint32)
    normals = np.tile(np.array([[0.0, 1.0, 0.0]], np.float32), (len(pos), 1))
    return Primitive(pos, normals, None, tri, 0)


def uv_sphere(rings: int, segments: int, radius_m: float = 1.0, centre=(0.0, 0.0, 0.0)):
    """A welded sphere (poles shared), counter-clockwise seen from outside."""
    theta = np.linspace(0.0, np.pi, rings + 1)[1:-1]
    phi = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    unit = np.column_stack([np.sin(t).ravel() * np.cos(p).ravel(), np.cos(t).ravel(),
                            np.sin(t).ravel() * np.sin(p).ravel()])
    unit = np.vstack([[0.0, 1.0, 0.0], unit, [0.0, -1.0, 0.0]])
    ring = lambda r, s: 1 + r * segments + (s % segments)        # noqa: E731
    tris = []
    for s in range(segments):
        tris.append([0, ring(0, s + 1), ring(0, s)])
        last = len(unit) - 1
        tris.append([last, ring(rings - 2, s), ring(rings - 2, s + 1)])
        for r in range(rings - 2):
            a, b, c, d = ring(r, s), ring(r, s + 1), ring(r + 1, s + 1), ring(r + 1, s)
            tris += [[a, b, c], [a, c, d]]
    pos = (unit * radius_m + np.asarray(centre)).astype(np.float32)
    return Primitive(pos, unit.astype(np.float32), None, np.array(tris, np.uint32), 0)


def one_primitive_scene(prim):
    return scene_of([("thing", [prim])], MATERIALS)


def level_triangles(lod, level: int) -> np.ndarray:
    """(K, 3) local ids of every cluster's triangles at ``level`` (1..L)."""
    out = []
    for c in range(len(lod.lo)):
        f, n = lod.level_first[c, level - 1], lod.level_count[c, level - 1]
        assert f >= 0, "the test shapes must simplify"
        out.append(lod.level_indices[f:f + n])
    return np.concatenate(out)


def test_plane_simplifies_to_its_locked_border_with_no_error():
    # Borders are locked (no cracks between clusters): the coarsest a 64 x 64 grid can get is a
    # fan over its 256 border vertices, 254 triangles; every level stays in the plane.
    prim = grid_plane(64)
    lod = build_scene_lod(one_primitive_scene(prim))
    full = prim.triangle_count
    for level, fraction in enumerate(LEVEL_FRACTIONS, start=1):
        tri = level_triangles(lod, level)
        assert len(tri) <= max(fraction * full * 1.05, 254 * 1.2)
        corners = prim.positions[tri].astype(np.float64)
        assert np.all(corners[..., 1] == 0.0)
        area = 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0],
                                             corners[:, 2] - corners[:, 0]), axis=1).sum()
        assert area == pytest.approx(16.0, rel=1e-5)       # the 4 x 4 m square, no hole
        assert lod.level_error_m[0, level - 1] < 1e-5


def test_sphere_levels_have_fewer_triangles_and_their_reported_error_bounds_the_real_one():
    prim = uv_sphere(64, 128)                     # ~16k triangles, radius 1 m
    lod = build_scene_lod(one_primitive_scene(prim))
    previous = prim.triangle_count
    rng = np.random.default_rng(1)
    for level in (1, 2, 3):                       # edge collapses twice, then sloppy
        tri = level_triangles(lod, level)
        assert len(tri) < 0.5 * previous
        previous = len(tri)
        # the real deviation from the sphere: |radius - 1| at random points of each triangle
        w = rng.dirichlet((1.0, 1.0, 1.0), size=(len(tri), 8))
        corners = prim.positions[tri].astype(np.float64)
        points = np.einsum("tsk,tkd->tsd", w, corners)
        deviation = np.abs(np.linalg.norm(points, axis=-1) - 1.0).max()
        reported = lod.level_error_m[0, level - 1]
        # the stored error bounds the real one (plus the full detail's own chord sag: 1 -
        # cos(pi / 128) = 0.3 mm) and is not wildly pessimistic
        assert deviation <= reported + 3.1e-4
        assert reported < 4.0 * deviation and reported < 0.2


def test_level_choice_follows_the_projected_error():
    # errors 1 cm and 5 cm; 720 px high, 60 degrees: 623.5 px per metre at 1 m, so level 1 is
    # under 1 px beyond 6.24 m and level 2 beyond 31.2 m
    boxes = (np.array([[0.0, 0.0, 0.0]] * 4), np.array([[1.0, 1.0, 1.0]] * 4))
    fake = SimpleNamespace(boxes=lambda: boxes, error_m=np.array([[0.0, 0.01, 0.05]] * 4))
    px_per_m = 360.0 / np.tan(np.radians(30.0))
    for distance_m, expected in ((0.5, 0), (6.0, 0), (6.5, 1), (31.0, 1), (32.0, 2), (500.0, 2)):
        eye = np.array([1.0 + distance_m, 0.5, 0.5])
        got = levels_for_view(fake, eye, 60.0, 720, 0.05, 1.0)
        assert list(got) == [expected] * 4, (distance_m, 0.05 * px_per_m / distance_m)
    inside = levels_for_view(fake, np.array([0.5, 0.5, 0.5]), 60.0, 720, 0.05, 1.0)
    assert list(inside) == [0] * 4
    assert list(levels_for_view(fake, np.array([501.0, 0.5, 0.5]), 60.0, 720, 0.05, 0.0)) == [0] * 4
    # shadow map: 2 cm texels -> 1 cm is half a texel, 5 cm 2.5 texels
    assert list(levels_for_texels(fake, 0.02, 1.0)) == [1] * 4
    assert list(levels_for_texels(fake, 0.02, 3.0)) == [2] * 4


def distant_sphere_scene():
    return scene_of([("ground", [grid_plane(4, 60.0)]),
                     ("ball", [uv_sphere(64, 128, radius_m=3.0, centre=(0.0, 3.0, -60.0))])],
                    MATERIALS)


CAMERA = Camera.look_at((0.0, 3.0, 0.0), (0.0, 3.0, -60.0), fov_y_deg=20.0)
SIZE = (96, 72)


def render(ctx, scene, threshold, output="beauty", renderer=None):
    r = renderer or Renderer(ctx, RenderOptions(lod_pixel_error=threshold, ssao=False))
    if renderer is None:
        r.set_scene(scene)
    r.options.lod_pixel_error = threshold
    if threshold > 0:
        assert r.wait_for_lod(60.0)
    stats = r.render(CAMERA, SIZE, output=output, extra_outputs=("depth",))
    return r, stats, r.read_aov(output).astype(np.float64), r.read_aov("depth")


def grow(mask: np.ndarray) -> np.ndarray:
    """``mask`` dilated by one pixel (8-neighbourhood)."""
    padded = np.pad(mask, 1)
    h, w = mask.shape
    return np.any([padded[1 + dy:1 + dy + h, 1 + dx:1 + dx + w]
                   for dy in (-1, 0, 1) for dx in (-1, 0, 1)], axis=0)


def shrink(mask: np.ndarray) -> np.ndarray:
    return ~grow(~mask)


def test_distant_object_looks_the_same_with_levels_of_detail(ctx):
    scene = distant_sphere_scene()
    full_r, full, full_img, full_depth = render(ctx, scene, 0.0)
    lod_r, coarse, lod_img, lod_depth = render(ctx, scene, 1.0)
    try:
        assert coarse.triangles < 0.5 * full.triangles        # the ball is drawn simplified
        ball = np.isfinite(full_depth) & (full_depth < 70.0)
        lod_ball = np.isfinite(lod_depth) & (lod_depth < 70.0)
        assert ball.sum() > 500
        # a level is chosen only where its error is under 1 px, so the outline may move by
        # one pixel: coverage may differ only in the band of pixels next to the outline
        band = grow(ball) & ~shrink(ball)
        assert not np.any((ball ^ lod_ball) & ~band)
        # depth: one pixel is d / (36 / tan 10 deg) = 0.28 m wide at the ball's 57 m; at most
        # two of those along a grazing ray at the outline, and a mean far smaller
        footprint_m = 57.0 * np.tan(np.radians(10.0)) / 36.0
        both = ball & lod_ball
        imgcheck.assert_close(np.where(both, lod_depth, 0.0), np.where(both, full_depth, 0.0),
                              2.0 * footprint_m, "lod_distant_depth")
        assert np.abs(lod_depth[both] - full_depth[both]).mean() < 0.1 * footprint_m
        # beauty off the outline band: the same vertex normals, interpolated over other,
        # larger triangles (with or without shadows alike): a few pixels differ by up to 33
        # levels, the rest by at most 8
        imgcheck.assert_close(lod_img, full_img, 40.0, "lod_distant_beauty", mask=~band)
        assert np.count_nonzero(np.abs(lod_img - full_img).max(axis=-1)[~band] > 8) <= 8
        assert np.abs(lod_img - full_img).mean() < 0.5
    finally:
        full_r.release()
        lod_r.release()


def test_zero_pixel_error_draws_full_detail_bit_for_bit_and_ids_never_see_levels(ctx):
    scene = distant_sphere_scene()
    plain_r, plain, plain_img, plain_depth = render(ctx, scene, 0.0)
    lod_r, _, _, _ = render(ctx, scene, 1.0)
    try:
        assert lod_r.gpu_scene.lod is not None
        _, off, off_img, off_depth = render(ctx, scene, 0.0, renderer=lod_r)
        assert off.triangles == plain.triangles
        assert np.array_equal(off_img, plain_img) and np.array_equal(off_depth, plain_depth)
        lod_r.options.lod_pixel_error = 1.0
        ids = lod_r.render(CAMERA, SIZE, output="id")
        assert ids.triangles == plain.triangles        # the id buffer is drawn at full detail
    finally:
        plain_r.release()
        lod_r.release()


def test_cache_round_trips_and_its_key_follows_the_geometry(tmp_path, monkeypatch):
    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(tmp_path))
    scene = one_primitive_scene(grid_plane(32))
    built = []

    def build(s):
        built.append(1)
        return build_scene_lod(s)

    first, cached = lod_cache.cached_scene_lod(scene, build)
    again, cached_again = lod_cache.cached_scene_lod(scene, build)
    assert (cached, cached_again, len(built)) == (False, True, 1)
    for name in first.__dataclass_fields__:
        assert np.array_equal(getattr(first, name), getattr(again, name)), name
    moved = one_primitive_scene(grid_plane(32))
    moved.objects[0].primitives[0].positions[5, 1] += 0.01
    assert lod_cache.lod_key(moved) != lod_cache.lod_key(scene)
    lod_cache.entry_path(lod_cache.lod_key(scene)).write_bytes(b"damaged")
    _, cached_damaged = lod_cache.cached_scene_lod(scene, build)
    assert cached_damaged is False and len(built) == 2


def test_cached_levels_big_arrays_are_read_through_a_memory_map_and_equal_np_load(
        tmp_path, monkeypatch):
    import dataclasses
    import mmap

    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(tmp_path))
    scene = one_primitive_scene(grid_plane(32))
    lod_cache.cached_scene_lod(scene, build_scene_lod)
    path = lod_cache.entry_path(lod_cache.lod_key(scene))
    with np.load(path, allow_pickle=False) as data:
        reference = {name: data[name] for name in data.files}
    mapped, cached = lod_cache.cached_scene_lod(scene, build_scene_lod)
    assert cached
    for field in dataclasses.fields(mapped):
        value = getattr(mapped, field.name)
        assert value.dtype == reference[field.name].dtype, field.name
        assert np.array_equal(value, reference[field.name]), field.name
        root = value
        while isinstance(root, np.ndarray) and root.base is not None:
            root = root.base
        if isinstance(root, memoryview):
            root = root.obj
        # the triangle order and the level rows: views of the file; the rest: own copies
        assert isinstance(root, mmap.mmap) == (field.name in ("order", "level_indices")), \
            field.name
    assert not mapped.order.flags.writeable
    # an entry written compressed (another writer) is read by np.load instead
    np.savez_compressed(path, **reference)
    again, cached = lod_cache.cached_scene_lod(scene, build_scene_lod)
    assert cached and np.array_equal(again.order, reference["order"])


def test_while_the_sun_moves_the_whole_site_map_is_drawn_coarser_and_then_at_the_set_error(ctx):
    from archwalk.render.passes.shadow_map import SUN_MOVING_LOD_FACTOR

    site = one_primitive_scene(grid_plane(40, half_m=200.0))     # a 400 m site: a near map
    r = Renderer(ctx, RenderOptions(ssao=False, lod_pixel_error=1.0, sun_azimuth_deg=135.0,
                                    sun_elevation_deg=40.0))
    try:
        r.set_scene(site)
        assert r.wait_for_lod(60.0)
        cam = Camera.look_at([0.5, 1.7, 5.0], [0.0, 1.0, 0.0])
        shadow = r.shadow_pass
        r.render(cam, (64, 48))
        assert shadow.near.fit is not None and shadow.whole.key[4][1] == 1.0
        for step in range(3):                            # the sun dragged over three frames
            r.options.sun_elevation_deg = 41.0 + step
            r.render(cam, (64, 48))
            assert shadow.whole.key[4][1] == SUN_MOVING_LOD_FACTOR
        renders = shadow.renders
        r.render(cam, (64, 48))                          # at rest: drawn again at 1 texel
        assert shadow.renders == renders + 1 and shadow.whole.key[4][1] == 1.0
        r.render(cam, (64, 48))
        assert shadow.renders == renders + 1
    finally:
        r.release()

"""16-bit index chunks (render/index_chunks.py): the packing against hand-made indices, the
scene's index buffer at 2 bytes an index, and renders of primitives past 65 536 vertices (and
of triangles reaching across them) equal at tolerance 0 to a render through a 32-bit index
buffer of absolute vertex numbers built here from the primitives."""

from __future__ import annotations

import numpy as np
import pytest

import imgcheck
from imgcheck import scene_of
from archwalk.camera import Camera
from archwalk.render import index_chunks
from archwalk.render.gpu_scene import GpuScene
from archwalk.render.index_chunks import BLOCK_TRIANGLES, CHUNK_TRIANGLES, pack_rows
from archwalk.render.options import RenderOptions
from archwalk.render.renderer import Renderer
from archwalk.scene import Material, Primitive

MATERIALS = [Material("grey", (0.7, 0.7, 0.7, 1.0)), Material("red", (0.8, 0.2, 0.1, 1.0))]
CAMERA = Camera.look_at((0.0, 3.0, 9.0), (0.0, 0.5, 0.0), fov_y_deg=50.0)
SIZE = (96, 64)


def test_rows_that_fit_become_one_run_per_chunk_relative_to_its_smallest_vertex():
    t = CHUNK_TRIANGLES + 10        # one whole chunk and a short one
    rows = (np.arange(3 * t, dtype=np.uint32) // 2 + 100).reshape(-1, 3)
    out = np.full(rows.size, 7, np.uint16)
    runs, wide = pack_rows(rows, 1000, out, 30)
    n0 = 3 * CHUNK_TRIANGLES
    assert wide == []
    assert runs.tolist() == [[30, n0, 1100, 0], [30 + n0, 30, 1000 + 100 + n0 // 2, 0]]
    assert np.array_equal(out[:n0], np.arange(n0) // 2)
    assert np.array_equal(out[n0:], np.arange(n0, 3 * t) // 2 - n0 // 2)


def test_a_chunk_too_wide_splits_into_blocks_and_a_far_reaching_block_stays_32_bit():
    rows = np.zeros((CHUNK_TRIANGLES, 3), np.uint32)
    rows[:] = np.arange(CHUNK_TRIANGLES, dtype=np.uint32)[:, None]   # triangle k: k, k, k
    far = 2 * BLOCK_TRIANGLES + 5          # a triangle in block 2 reaches vertex 70 000
    rows[far, 1] = 70_000
    out = np.full(rows.size, 7, np.uint16)
    runs, wide = pack_rows(rows, 50, out, 0)
    blocks = CHUNK_TRIANGLES // BLOCK_TRIANGLES
    assert len(runs) == blocks
    b = 3 * BLOCK_TRIANGLES
    for k, (first, count, base, is_wide) in enumerate(runs.tolist()):
        assert (first, count) == (k * b, b)
        if k == 2:
            assert (base, is_wide) == (0, 1)
        else:
            assert (base, is_wide) == (50 + k * BLOCK_TRIANGLES, 0)
            assert np.array_equal(out[k * b:(k + 1) * b],
                                  np.repeat(np.arange(BLOCK_TRIANGLES), 3))
    (absolute,) = wide
    expected = rows[2 * BLOCK_TRIANGLES:3 * BLOCK_TRIANGLES].reshape(-1).astype(np.int64) + 50
    assert absolute.dtype == np.uint32 and np.array_equal(absolute, expected)
    assert not out[2 * b:3 * b].any()          # its 16-bit slots: zeros, never drawn


def _absolute(out16, runs, wide_rows, size: int) -> np.ndarray:
    """The absolute vertex numbers the runs give, slot by slot (-1 where no run covers)."""
    absolute = np.full(size, -1, np.int64)
    wide = iter(wide_rows)
    for first, count, base, is_wide in runs.tolist():
        absolute[first:first + count] = (next(wide).astype(np.int64) if is_wide else
                                         out16[first:first + count].astype(np.int64) + base)
    return absolute


def test_many_segments_packed_at_once_equal_each_packed_alone_and_give_their_vertices():
    """`pack_segments` against `pack_rows` per segment, on segments given out of order with
    gaps between them, spans that fit 16 bits, chunks that do not and far-reaching blocks; and
    the runs give back every segment slot's absolute vertex (local + its base)."""
    rng = np.random.default_rng(7)
    lengths = 3 * np.concatenate([[2 * CHUNK_TRIANGLES + 17, CHUNK_TRIANGLES],
                                  rng.integers(1, 900, 40)])
    starts = np.cumsum(lengths + 3 * rng.integers(0, 3, len(lengths))) - lengths
    size = int(starts[-1] + lengths[-1] + 6)
    flat = np.zeros(size, np.uint32)
    for i, (a, n) in enumerate(zip(starts, lengths)):
        span = (100, 70_000, 5_000_000)[i % 3]
        flat[a:a + n] = rng.integers(0, span, n)
        if i % 4 == 1:
            flat[a + n // 2] = 9_000_000          # one triangle reaching far
    bases = rng.integers(0, 1_000_000, len(lengths))
    expected = np.zeros(size, np.uint16)
    runs_each, wide_each = [], []
    for a, n, b in zip(starts.tolist(), lengths.tolist(), bases.tolist()):
        runs, wide = pack_rows(flat[a:a + n].reshape(-1, 3), b, expected[a:a + n], a)
        runs_each.append(runs)
        wide_each += wide
    shuffled = rng.permutation(len(lengths))
    out = np.zeros(size, np.uint16)
    runs, wide = index_chunks.pack_segments(flat, starts[shuffled], lengths[shuffled],
                                            bases[shuffled], out)
    assert np.array_equal(runs, np.concatenate(runs_each))
    assert np.array_equal(out, expected)
    assert len(wide) == len(wide_each) > 0 and runs[:, 3].sum() == len(wide)
    assert all(np.array_equal(a, b) for a, b in zip(wide, wide_each))
    absolute = _absolute(out, runs, wide, size)
    for a, n, b in zip(starts.tolist(), lengths.tolist(), bases.tolist()):
        assert np.array_equal(absolute[a:a + n], flat[a:a + n].astype(np.int64) + b)
    covered = np.zeros(size, bool)
    for a, n in zip(starts.tolist(), lengths.tolist()):
        covered[a:a + n] = True
    assert (absolute[~covered] == -1).all() and not out[~covered].any()   # gaps untouched


def grid(n: int, half_m: float, y_m: float = 0.0, material: int = 0) -> Primitive:
    """An (n x n)-cell square at height ``y_m`` facing +Y: (n + 1)^2 vertices, 2 n^2 triangles."""
    s = np.linspace(-half_m, half_m, n + 1)
    x, z = np.meshgrid(s, s, indexing="ij")
    pos = np.column_stack([x.ravel(), np.full(x.size, y_m), z.ravel()]).astype(np.float32)
    i = (np.arange(n)[:, None] * (n + 1) + np.arange(n)[None, :]).reshape(-1)
    a, b, c, d = i, i + (n + 1), i + (n + 2), i + 1
    # a quad's two triangles one after the other, quads row by row: local vertex ranges
    tri = np.stack([np.stack([a, d, c], -1), np.stack([a, c, b], -1)], 1)
    normals = np.tile(np.array([[0.0, 1.0, 0.0]], np.float32), (len(pos), 1))
    return Primitive(pos, normals, None, tri.reshape(-1, 3).astype(np.uint32), material)


def folded_wall(columns: int, material: int = 1) -> Primitive:
    """A wall facing +Z, x in [-3, 3] m, y in [0.2, 1.4] m, whose top row of vertices is
    stored in reverse after the bottom row: the quads near its ends join vertex 0 to vertex
    2 ``columns`` + 1, so their triangles reach across the whole vertex range."""
    x = np.linspace(-3.0, 3.0, columns + 1)
    bottom = np.column_stack([x, np.full_like(x, 0.2), np.full_like(x, 0.6)])
    top = np.column_stack([x, np.full_like(x, 1.4), np.full_like(x, 0.6)])[::-1]
    pos = np.concatenate([bottom, top]).astype(np.float32)
    last = 2 * columns + 1
    k = np.arange(columns)
    tri = np.concatenate([np.stack([k, k + 1, last - k], -1),
                          np.stack([k + 1, last - k - 1, last - k], -1)]).astype(np.uint32)
    normals = np.tile(np.array([[0.0, 0.0, 1.0]], np.float32), (len(pos), 1))
    return Primitive(pos, normals, None, tri, material)


def wide_scene():
    """A ground of 68 121 vertices (past 16 bits, every chunk narrow), a small roof and a
    folded wall of 70 002 vertices (narrow chunks in its middle, 32-bit blocks at its ends)."""
    return scene_of([("ground", [grid(260, 6.0)]),
                     ("roof", [grid(2, 0.5, y_m=1.8, material=1)]),
                     ("wall", [folded_wall(35_000)])], MATERIALS)


def test_the_scene_index_buffer_holds_2_bytes_an_index_when_every_chunk_fits(ctx):
    scene = scene_of([("ground", [grid(260, 6.0)]),
                      ("roof", [grid(2, 0.5, y_m=1.8, material=1)])], MATERIALS)
    n_index = sum(p.indices.size for _, p in scene.primitives())
    gpu = GpuScene(ctx, scene)
    try:
        assert len(scene.objects[0].primitives[0].positions) > 65_536
        gpu.indices.commit()
        assert gpu.ibo.size == 2 * n_index and gpu.indices.wide is None
        assert gpu.buffer_bytes == gpu.vbo.size + 2 * n_index
    finally:
        gpu.release()


def file_order_indices(scene) -> np.ndarray:
    """The scene's triangles as absolute vertex numbers, primitives one after another (the
    layout of `GpuScene`'s index sequence without instancing)."""
    out, base = [], 0
    for _, prim in scene.primitives():
        out.append(prim.indices.reshape(-1).astype(np.int64) + base)
        base += len(prim.positions)
    return np.concatenate(out).astype(np.uint32)


def test_far_reaching_triangles_are_kept_exactly(ctx):
    scene = wide_scene()
    for background in (False, True):
        gpu = GpuScene(ctx, scene, background=background)
        try:
            gpu.finish_upload()
            assert np.array_equal(gpu.indices.absolute(), file_order_indices(scene))
            assert gpu.indices.wide is not None     # the wall's ends needed 32 bits
        finally:
            gpu.release()


def render_32_bit_reference(ctx, monkeypatch, scene, options, sun_moving: bool):
    """Beauty and depth drawn as before the 16-bit chunks: one 32-bit index buffer of absolute
    vertex numbers (`file_order_indices`), each range drawn by moderngl at its first index."""
    made = {}

    def vertex_array(self, program, textured):
        self.finish_upload()
        key = (id(program), textured)
        if "ibo" not in made:
            made["ibo"] = ctx.buffer(file_order_indices(self.scene).tobytes())
        if key not in made:
            made[key] = ctx.vertex_array(program, self.vertex_content(textured),
                                         index_buffer=made["ibo"], index_element_size=4,
                                         skip_errors=True)
        return made[key]

    def draw(self, vao, firsts, counts, instances=None):
        assert instances is None
        for first, count in zip(np.atleast_1d(firsts), np.atleast_1d(counts)):
            vao.render(ctx.TRIANGLES, vertices=int(count), first=int(first))

    with monkeypatch.context() as patch:
        patch.setattr(GpuScene, "vertex_array", vertex_array)
        patch.setattr(GpuScene, "draw", draw)
        try:
            return render(ctx, scene, options, sun_moving)
        finally:
            for made_thing in made.values():
                made_thing.release()


def render(ctx, scene, options, sun_moving: bool = False):
    """Beauty and depth of one frame and its two shadow maps' depths (near, whole; None where
    not drawn); ``sun_moving``: of the second frame of a sun being dragged (the whole map drawn
    again at a coarser size, only for this view's casters)."""
    renderer = Renderer(ctx, options, scene=scene)
    try:
        renderer.render(CAMERA, SIZE, extra_outputs=("depth",))
        if sun_moving:
            renderer.options.sun_elevation_deg += 2.0
            drawn_before = renderer.shadow_pass.renders
            renderer.render(CAMERA, SIZE, extra_outputs=("depth",))
            assert renderer.shadow_pass.whole.key[5] is True      # drawn as the sun moves
            assert renderer.shadow_pass.renders > drawn_before
        maps = tuple(None if m.texture is None else
                     np.frombuffer(m.texture.read(), np.float32).astype(np.float64)
                     for m in (renderer.shadow_pass.near, renderer.shadow_pass.whole))
        return (renderer.read_aov("beauty").astype(np.float64),
                renderer.read_aov("depth").astype(np.float64)) + maps
    finally:
        renderer.release()


@pytest.mark.parametrize("sun_moving", [False, True])
def test_16_bit_chunks_render_like_a_32_bit_index_buffer(ctx, monkeypatch, sun_moving):
    options = RenderOptions(ssao=False, lod_pixel_error=0.0, sun_azimuth_deg=135.0,
                            sun_elevation_deg=40.0)      # no levels: the file's order
    scene = wide_scene()
    if sun_moving:      # a 400 m site under it: a near shadow map, so the sun's move is seen
        scene.objects.append(type(scene.objects[0])("site", [grid(40, 200.0, y_m=-0.05)]))
    drawn = []
    real_draw = index_chunks.PackedIndices.draw
    monkeypatch.setattr(index_chunks.PackedIndices, "draw",
                        lambda self, *a, **k: drawn.append(1) or real_draw(self, *a, **k))
    ours = render(ctx, scene, options, sun_moving)
    assert drawn                                  # the chunks were really drawn
    n_drawn = len(drawn)
    reference = render_32_bit_reference(ctx, monkeypatch, scene, options, sun_moving)
    assert len(drawn) == n_drawn                  # the reference drew none of them
    assert np.isfinite(reference[1]).sum() > 0.3 * reference[1].size     # the model is seen
    name = "index_chunks_moving" if sun_moving else "index_chunks"
    imgcheck.assert_close(np.nan_to_num(ours[1], posinf=1e9),
                          np.nan_to_num(reference[1], posinf=1e9), 0.0, f"{name}_depth")
    if sun_moving:
        # A moving sun's frame is not the same from one renderer to the next even with the
        # same index buffer (its beauty and both maps differ between two renderers of the
        # 32-bit code too): its depth is compared, and its maps were drawn from the chunks.
        assert ours[2] is not None and ours[3] is not None
        return
    imgcheck.assert_close(ours[0], reference[0], 0.0, f"{name}_beauty")
    side = int(round(np.sqrt(ours[3].size)))
    imgcheck.assert_close(ours[3].reshape(side, side), reference[3].reshape(side, side), 0.0,
                          f"{name}_shadow_map")

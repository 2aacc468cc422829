"""Index buffers of 16-bit indices relative to a base vertex per chunk (`PackedIndices`).

Why: with Mesa's llvmpipe the GL buffers live in process memory, so a 20 M-triangle model's
32-bit index buffer (240 MB) counts in the viewer's peak memory; 16-bit indices halve it.  The
draws stay in index units: a *logical* index sequence (what `DrawItem.first` / ``count`` and
the levels' ranges count in, absolute vertex numbers) is stored as chunks of
`CHUNK_TRIANGLES` triangles, each as uint16 offsets from the chunk's smallest vertex, drawn
with that vertex as the draw's base vertex (glMultiDrawElementsBaseVertex, `gl_extras
.ElementDrawer`).  A chunk whose vertices span 65 536 or more is split into blocks of
`BLOCK_TRIANGLES`; a block that still does not fit (one triangle reaching far across the vertex
buffer is enough) is kept as absolute uint32 indices in a second, "wide", buffer — its 16-bit
slots stay (zeros, never drawn), so every logical index keeps byte ``2 * index`` of the 16-bit
buffer and a fill can write it in place without knowing which chunks fit.

Chunk boundaries count from each segment's start (a primitive's index range, one level range):
a draw range inside one segment covers few runs, and a segment can be written again (cluster
order) without touching the others' runs.
"""

from __future__ import annotations

import numpy as np

from archwalk.render.gl_extras import ElementDrawer

BLOCK_TRIANGLES = 256
CHUNK_BLOCKS = 32
CHUNK_TRIANGLES = BLOCK_TRIANGLES * CHUNK_BLOCKS   # divides the uploads' row steps (2^16, 2^18)
NARROW_SPAN = 1 << 16          # a run fits 16 bits when max - min vertex < this
BYTES_PER_INDEX = 2
GL_TRIANGLES = 0x0004

# one run: logical first index, index count, base vertex, wide (1: absolute uint32 indices)
_RUN_FIRST, _RUN_COUNT, _RUN_BASE, _RUN_WIDE = range(4)


def pack_rows(rows: np.ndarray, vertex0: int, out16: np.ndarray, index0: int):
    """Pack ``rows`` ((T, 3) vertex numbers local to ``vertex0``: absolute = row + vertex0)
    into ``out16`` ((3 T,) uint16, the 16-bit buffer's slots from logical index ``index0``),
    runs counted from ``rows``' first triangle (a multiple of `CHUNK_TRIANGLES` into its
    segment).  Returns (runs (R, 4) int64, [(R,) uint32 absolute indices of each wide run])."""
    flat = rows.reshape(-1)
    n = flat.size
    if n == 0:
        return np.empty((0, 4), np.int64), []
    block = 3 * BLOCK_TRIANGLES
    starts = np.arange(0, n, block)
    lo = np.minimum.reduceat(flat, starts).astype(np.int64)
    hi = np.maximum.reduceat(flat, starts).astype(np.int64)
    chunk_starts = np.arange(0, len(starts), CHUNK_BLOCKS)
    chunk_lo = np.minimum.reduceat(lo, chunk_starts)
    chunk_fits = np.maximum.reduceat(hi, chunk_starts) - chunk_lo < NARROW_SPAN
    runs, wide_rows = [], []
    for c, b0 in enumerate(chunk_starts.tolist()):
        b1 = min(b0 + CHUNK_BLOCKS, len(starts))
        if chunk_fits[c]:
            pieces = [(b0 * block, min(b1 * block, n), int(chunk_lo[c]))]
        else:
            pieces = [(b * block, min((b + 1) * block, n),
                       int(lo[b]) if hi[b] - lo[b] < NARROW_SPAN else -1) for b in range(b0, b1)]
        for a, e, base in pieces:
            if base >= 0:
                np.subtract(flat[a:e], base, out=out16[a:e], casting="unsafe")
                runs.append((index0 + a, e - a, vertex0 + base, 0))
            else:
                out16[a:e] = 0
                wide_rows.append(np.add(flat[a:e], vertex0, dtype=np.uint32, casting="unsafe"))
                runs.append((index0 + a, e - a, 0, 1))
    return np.array(runs, np.int64).reshape(-1, 4), wide_rows


def pack_segments(flat: np.ndarray, starts, lengths, bases, out16: np.ndarray):
    """`pack_rows` of many segments at once, for thousands of small ones (the levels of
    detail's ranges), where a call each would spend its time in the interpreter: segment ``i``
    is ``flat[starts[i]:starts[i] + lengths[i]]`` (logical indices, whole triangles; vertex
    numbers local to ``bases[i]``), packed into the same slots of ``out16`` with its chunks
    counted from its own start, exactly as `pack_rows` packs it.  Segments must not overlap;
    slots outside them are not written.  Returns (runs (R, 4) int64 in the order of their
    first index, [(r,) uint32 absolute indices of each wide run, in that order])."""
    starts = np.asarray(starts, np.int64).reshape(-1)
    lengths = np.asarray(lengths, np.int64).reshape(-1)
    bases = np.asarray(bases, np.int64).reshape(-1)
    keep = lengths > 0
    order = np.argsort(starts[keep], kind="stable")
    starts, lengths, bases = starts[keep][order], lengths[keep][order], bases[keep][order]
    if not len(starts):
        return np.empty((0, 4), np.int64), []
    block = 3 * BLOCK_TRIANGLES
    blocks_of = -(-lengths // block)
    seg = np.repeat(np.arange(len(starts)), blocks_of)          # each block's segment
    k = np.arange(len(seg)) - np.repeat(np.cumsum(blocks_of) - blocks_of, blocks_of)
    b_start = starts[seg] + k * block
    b_end = np.minimum(b_start + block, (starts + lengths)[seg])
    # each block is one interval between consecutive boundaries (blocks do not overlap)
    bounds = np.unique(np.concatenate([b_start, b_end]))
    bounds = bounds[bounds < len(flat)]
    at = np.searchsorted(bounds, b_start)
    lo = np.minimum.reduceat(flat, bounds)[at].astype(np.int64)
    hi = np.maximum.reduceat(flat, bounds)[at].astype(np.int64)
    chunk_first = np.flatnonzero(k % CHUNK_BLOCKS == 0)          # blocks are in segment order
    chunk_lo = np.minimum.reduceat(lo, chunk_first)
    chunk_fits = np.maximum.reduceat(hi, chunk_first) - chunk_lo < NARROW_SPAN
    chunk_of = np.repeat(np.arange(len(chunk_first)),
                         np.diff(np.append(chunk_first, len(seg))))
    fits = chunk_fits[chunk_of]
    # a fitting chunk is one piece (from its first block); a block of another its own
    first_of_chunk = np.zeros(len(seg), bool)
    first_of_chunk[chunk_first] = True
    piece = ~fits | first_of_chunk
    chunk_end = np.maximum.reduceat(b_end, chunk_first)[chunk_of]
    p_start = b_start[piece]
    p_end = np.where(fits, chunk_end, b_end)[piece]
    p_base = np.where(fits, chunk_lo[chunk_of],
                      np.where(hi - lo < NARROW_SPAN, lo, -1))[piece]
    p_vertex0 = bases[seg][piece]
    wide = p_base < 0
    runs = np.column_stack([p_start, p_end - p_start,
                            np.where(wide, 0, p_vertex0 + p_base), wide.astype(np.int64)])
    _subtract_bases(flat, out16, p_start, p_end, np.where(wide, 0, p_base))
    wide_rows = []
    for a, e, v0 in zip(p_start[wide].tolist(), p_end[wide].tolist(), p_vertex0[wide].tolist()):
        out16[a:e] = 0
        wide_rows.append(np.add(flat[a:e], v0, dtype=np.uint32, casting="unsafe"))
    return runs, wide_rows


_SUBTRACT_STEP = 1 << 20     # slots per step of `_subtract_bases`: bounded temporaries


def _subtract_bases(flat, out16, p_start, p_end, p_base) -> None:
    """``out16[a:e] = flat[a:e] - base`` for each piece (sorted, not overlapping), in a few
    large numpy steps instead of a call per piece."""
    lengths = p_end - p_start
    done = np.cumsum(lengths)
    i = 0
    while i < len(p_start):
        j = int(np.searchsorted(done, done[i] - lengths[i] + _SUBTRACT_STEP))
        j = min(max(j, i + 1), len(p_start))
        n = lengths[i:j]
        total = int(n.sum())
        a, e = int(p_start[i]), int(p_end[j - 1])
        base = np.repeat(p_base[i:j], n)
        if e - a == total:      # contiguous pieces: slices, no gather
            np.subtract(flat[a:e], base, out=out16[a:e], casting="unsafe")
        else:
            slots = np.repeat(p_start[i:j] - (np.cumsum(n) - n), n) + np.arange(total)
            out16[slots] = np.subtract(flat[slots], base).astype(np.uint16)
        i = j


class PackedIndices:
    """One logical index sequence on the GPU: ``buffer`` (uint16, 2 bytes a logical index),
    ``wide`` (uint32, the runs that do not fit 16 bits; None when none) and the runs' table.
    Segments are packed with `pack_rows` (by the caller, straight into ``buffer``'s mapped
    memory or into a temporary) and registered with `add_runs`, or packed and written by
    `write_segment`; `commit` makes the table and the wide buffer (once, before a draw)."""

    def __init__(self, ctx, buffer, release_buffer=None):
        """``buffer``: the 16-bit buffer (2 bytes a logical index), owned from now on;
        ``release_buffer(buffer)`` frees it (default ``buffer.release()``: a buffer made
        another way than ``ctx.buffer`` names its own)."""
        self.ctx = ctx
        self.buffer = buffer
        self._release_buffer = release_buffer or (lambda made: made.release())
        self.wide = None
        self._drawer = None
        self._segments: dict = {}        # {key: (runs, wide rows)}
        self._table = None               # (first, end, base, byte offset, wide), sorted
        self._dirty = True

    @property
    def size_bytes(self) -> int:
        return int(self.buffer.size + (self.wide.size if self.wide is not None else 0))

    def add_runs(self, key, runs: np.ndarray, wide_rows: list) -> None:
        """More runs of segment ``key`` (another part of it packed)."""
        old_runs, old_wide = self._segments.get(key, (np.empty((0, 4), np.int64), []))
        self._segments[key] = (np.concatenate([old_runs, runs]), old_wide + wide_rows)
        self._dirty = True

    def write_segment(self, key, rows: np.ndarray, vertex0: int, index0: int,
                      step_triangles: int) -> None:
        """Pack ``rows`` ((T, 3), local to ``vertex0``) as segment ``key`` from logical index
        ``index0``, writing ``buffer`` in steps of ``step_triangles`` (a multiple of
        `CHUNK_TRIANGLES`: ~6 bytes a triangle of temporaries per step)."""
        self._segments.pop(key, None)
        for s in range(0, len(rows), step_triangles):
            part = rows[s:s + step_triangles]
            out16 = np.empty(part.size, np.uint16)
            runs, wide = pack_rows(part, vertex0, out16, index0 + 3 * s)
            self.buffer.write(out16, offset=BYTES_PER_INDEX * (index0 + 3 * s))
            self.add_runs(key, runs, wide)
        self._dirty = True

    def commit(self) -> None:
        """Make the sorted table and the wide buffer from the segments' runs (after changes)."""
        if not self._dirty:
            return
        keys = list(self._segments)
        runs = [self._segments[k][0] for k in keys]
        wide_rows = [w for k in keys for w in self._segments[k][1]]
        table = np.concatenate(runs) if runs else np.empty((0, 4), np.int64)
        # the wide rows in run order: each segment's wide runs in order, segments in key order
        wide_index = np.flatnonzero(table[:, _RUN_WIDE] == 1)
        offsets = np.zeros(len(table), np.int64)
        wide_counts = table[wide_index, _RUN_COUNT]
        offsets[wide_index] = 4 * (np.cumsum(wide_counts) - wide_counts)
        narrow = table[:, _RUN_WIDE] == 0
        offsets[narrow] = BYTES_PER_INDEX * table[narrow, _RUN_FIRST]
        order = np.argsort(table[:, _RUN_FIRST], kind="stable")
        table, offsets = table[order], offsets[order]
        self._table = (table[:, _RUN_FIRST].copy(), table[:, _RUN_FIRST] + table[:, _RUN_COUNT],
                       table[:, _RUN_BASE].copy(), offsets, table[:, _RUN_WIDE] == 1)
        if self.wide is not None:
            self.wide.release()
            self.wide = None
        if wide_rows:
            self.wide = self.ctx.buffer(np.concatenate(wide_rows).astype(np.uint32).tobytes())
        self._dirty = False

    def commands(self, firsts, counts):
        """The runs drawing logical ranges [first, first + count) for each pair: ((counts,
        byte offsets, base vertices) of 16-bit runs, the same of wide runs), numpy int32,
        intp, int32."""
        self.commit()
        first, end, base, offset, wide = self._table
        a = np.asarray(firsts, np.int64).reshape(-1)
        b = a + np.asarray(counts, np.int64).reshape(-1)
        k0 = np.searchsorted(end, a, side="right")
        k1 = np.searchsorted(first, b, side="left")
        n = np.maximum(k1 - k0, 0)
        which = np.repeat(np.arange(len(a)), n)
        k = np.repeat(k0, n) + (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n))
        sub_first = np.maximum(first[k], a[which])
        sub_count = np.minimum(end[k], b[which]) - sub_first
        size = np.where(wide[k], 4, BYTES_PER_INDEX)
        sub_offset = offset[k] + (sub_first - first[k]) * size
        out = []
        for pick in (~wide[k], wide[k]):
            out.append((sub_count[pick].astype(np.int32), sub_offset[pick].astype(np.intp),
                        base[k][pick].astype(np.int32)))
        return out

    def draw(self, vao, firsts, counts, instances: int | None = None) -> None:
        """Draw the logical ranges (``firsts``, ``counts``: ints or sequences, in indices) with
        ``vao`` (a moderngl vertex array over the scene's vertices); ``instances`` of each
        (None: not instanced)."""
        if self._drawer is None:
            self._drawer = ElementDrawer.load()
            if self._drawer is None:
                raise RuntimeError("the GL driver lacks glMultiDrawElementsBaseVertex (GL 3.2)")
        narrow, wide = self.commands(firsts, counts)
        self._drawer.draw(vao, self.buffer, False, GL_TRIANGLES, *narrow, instances=instances)
        if self.wide is not None:
            self._drawer.draw(vao, self.wide, True, GL_TRIANGLES, *wide, instances=instances)

    def absolute(self) -> np.ndarray:
        """The logical sequence as absolute uint32 vertex numbers, read back (tests, tools);
        indices no run covers read 0."""
        self.commit()
        first, end, base, offset, wide = self._table
        narrow16 = np.frombuffer(self.buffer.read(), np.uint16)
        wide32 = np.frombuffer(self.wide.read(), np.uint32) if self.wide is not None else None
        out = np.zeros(len(narrow16), np.uint32)
        for f, e, bv, off, w in zip(first.tolist(), end.tolist(), base.tolist(), offset.tolist(),
                                    wide.tolist()):
            if w:
                out[f:e] = wide32[off // 4:off // 4 + (e - f)]
            else:
                out[f:e] = narrow16[f:e].astype(np.uint32) + bv
        return out

    def release(self) -> None:
        if self.buffer is not None:
            self._release_buffer(self.buffer)
        if self.wide is not None:
            self.wide.release()
        self.buffer = self.wide = None

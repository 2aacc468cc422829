"""Levels of detail on the GPU: the clusters' index ranges and the per-frame choice of level.

`GpuLod` takes a `archwalk.lod.build.SceneLod` for a `GpuScene`: it rewrites each LOD
primitive's range of the scene's index buffer in cluster order (the same triangles, so a draw of
the whole primitive is unchanged but for the order of its triangles) and uploads the coarser
levels as a second index buffer over the same vertex buffer (no vertex memory: the levels reuse
the primitive's vertices).  Both hold 16-bit chunks relative to a base vertex
(`archwalk.render.index_chunks`); each level range is a segment of its own, so its chunks
start with it.

Choice (`levels_for_view`, `levels_for_texels`): per cluster the coarsest level whose error
(metres, `SceneLod.level_error_m`) projects to less than ``threshold`` pixels at the cluster's
nearest box distance from the eye — ``error_m * (height_px / 2) / (tan(fov_y / 2) * d)`` — or,
in an orthographic shadow map, to less than ``threshold`` texels (``error_m / texel_m``, the
same everywhere in the map).

`LodJob` builds (or reads from the cache) the levels in a background thread, so the first frame
of a big model is never delayed; the renderer attaches them on the first frame after they are
ready.  A build (no cache entry) first makes interim levels (`archwalk.lod.build.build_interim`:
the same clusters, sloppy levels only, quick to make), which the renderer attaches until the
full levels replace them (their GL buffers released, the index buffer left in the clusters'
order, which both share); only the full levels are stored.  A live view's background fill of
the scene's buffers (`archwalk.render.gpu_scene`) may take the levels' triangle order from the
job (``LodJob(fill_answers=True)``): it writes the
index buffer in cluster order itself, and the job skips its own gather (`cluster_ordered_rows`).
"""

from __future__ import annotations

import dataclasses
import threading
import time

import numpy as np

from archwalk.lod.build import SceneLod, SimplifierMissing, build_scene_lod, drawable_primitives
from archwalk.lod.cache import cached_scene_lod
from archwalk.render.index_chunks import BYTES_PER_INDEX, PackedIndices, pack_segments

# triangles packed per buffer write when the levels rewrite a primitive's range in cluster
# order (~1.5 MB of temporaries)
_PACK_ROWS = 1 << 16

NOT_DRAWN = -1     # a level value: the cluster is not drawn at all


class GpuLod:
    """The levels of one `GpuScene` (created on its GL context; `release` frees them)."""

    def __init__(self, gpu_scene, lod: SceneLod, reordered: list | None = None,
                 interim: bool = False, in_order: bool = False):
        """``reordered``: `cluster_ordered_rows` of the same scene and levels, when made
        beforehand (off the main thread); else they are made here.  ``interim``: levels for
        the frames until the full ones replace them (`LodJob.take_interim`).  ``in_order``:
        the scene's index buffer holds ``lod``'s cluster order already (written for the
        interim levels of the same clusters), so it is not written again."""
        self.scene = gpu_scene
        self.lod = lod
        self.interim = bool(interim)
        gpu_scene.finish_upload()     # its index buffer is rewritten below
        draws = gpu_scene.draws
        prims = drawable_primitives(gpu_scene.scene)
        self.cluster_draw = lod.primitive[lod.cluster_primitive]        # (C,) draw index
        self._reorder(draws, prims, reordered, in_order)
        self.indices: PackedIndices | None = None    # the levels' index buffer(s)
        if len(lod.level_indices):
            self.indices = self._level_indices(gpu_scene, draws)
        first0 = np.array([draws[i].first for i in self.cluster_draw], np.int64).reshape(-1)
        # (C, L + 1) index ranges: column 0 full detail (scene buffer), then the levels
        full = first0 + 3 * lod.full_first
        self.first = np.column_stack([full] + [np.where(lod.level_first[:, k] < 0, full,
                                                        3 * lod.level_first[:, k])
                                               for k in range(lod.levels)])
        self.count = 3 * np.column_stack([lod.full_count, lod.level_count])
        self.in_lod_ibo = np.column_stack([np.zeros(len(full), bool), lod.level_first >= 0])
        # (C, L + 1) metres; full detail has none
        self.error_m = np.column_stack([np.zeros(len(full)), lod.level_error_m])
        # instanced members (render.instancing) are drawn through their group, whose source
        # has one cluster (lod.build): each instance takes one of its levels
        self.clusters_of = {id(draws[i]): np.flatnonzero(self.cluster_draw == i)
                            for i in np.unique(self.cluster_draw) if draws[i].instanced is None}
        self.group_cluster = {}    # {id(GpuInstanceGroup): its source's one cluster}
        draw_number = {id(d): i for i, d in enumerate(draws)}
        for group in gpu_scene.instance_groups:
            own = np.flatnonzero(self.cluster_draw == draw_number[id(group.source)])
            if len(own) == 1:
                self.group_cluster[id(group)] = int(own[0])
        self.extra_bytes = 0 if self.indices is None else self.indices.size_bytes
        # the triangle order and the level rows are on the GPU now: keep only the small arrays
        # (empty arrays of their own: a slice ``[:0]`` is a view that keeps the whole array,
        # 8 bytes a triangle of the LOD primitives, alive)
        self.lod = dataclasses.replace(lod, order=_emptied(lod.order),
                                       level_indices=_emptied(lod.level_indices))
        # cluster boxes (scene frame, m); a moved part's clusters take its draw's new box
        self.lo, self.hi = lod.lo.copy(), lod.hi.copy()
        self._pose_version = gpu_scene.pose_version
        self._draw_boxes = {i: (draws[i].lo.copy(), draws[i].hi.copy())
                            for i in np.unique(self.cluster_draw)}

    def boxes(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) (C, 3) cluster boxes, scene frame, metres.  Parts moved since the levels
        were attached (door leaves, `render.moving_parts`) give each of their clusters the
        part's whole new box: conservative for culling and for the level choice."""
        if self.scene.pose_version != self._pose_version:
            self._pose_version = self.scene.pose_version
            for i, (lo, hi) in self._draw_boxes.items():
                d = self.scene.draws[i]
                if not (np.array_equal(d.lo, lo) and np.array_equal(d.hi, hi)):
                    moved = self.cluster_draw == i
                    self.lo[moved], self.hi[moved] = d.lo, d.hi
        return self.lo, self.hi

    def _reorder(self, draws, prims, reordered, in_order: bool = False) -> None:
        """Rewrite each LOD primitive's index range in cluster order, unless ``in_order``
        (checked first: levels of another scene raise ValueError before anything is
        written)."""
        lod = self.lod
        if not fits_scene(self.scene, lod):
            raise ValueError("levels of detail made for another scene")
        ordered = self.scene.cluster_ordered_lod
        if in_order or (ordered is not None and ordered() is lod):
            return        # the background fill (or the interim levels) wrote this order
        for p, draw_index in enumerate(lod.primitive):
            draw = draws[draw_index]
            if draw.instanced is not None and draw is not draw.instanced.source:
                continue      # a member: no index range of its own (its source's is shared)
            # gathered here one primitive at a time when not beforehand: 12 bytes a triangle
            # of the biggest primitive at once, not of all
            if reordered is not None:
                # each primitive's rows freed once written, not when all are
                rows, reordered[p] = reordered[p], None
            else:
                rows = _ordered_rows(prims, lod, p)
            self.scene.indices.write_segment(int(draw_index), rows, draw.base_vertex,
                                             draw.first, _PACK_ROWS)
            del rows

    def _level_indices(self, gpu_scene, draws) -> PackedIndices:
        """The level rows on the GPU (logical index 3 * row), each stored level range a
        segment relative to its primitive's first vertex (a level repeated by the next is
        stored, and packed, once: its first row names it)."""
        lod = self.lod
        rows = lod.level_indices
        # packed here (2 bytes a level index) and written once: thousands of small ranges,
        # packed together (a `pack_rows` call each would spend its time in the interpreter)
        first, count = lod.level_first.reshape(-1), lod.level_count.reshape(-1)
        base = np.array([draws[d].base_vertex for d in self.cluster_draw], np.int64)
        stored = np.flatnonzero((first >= 0) & (count > 0))
        # each range once, by the first (cluster, level) naming it
        _, once = np.unique(first[stored], return_index=True)
        stored = stored[once]
        packed_runs = []

        def pack(memory) -> None:      # straight into the buffer's memory where it can be
            out16 = memory.view(np.uint16)
            out16[:] = 0               # fresh host memory: no slot left with stale bytes
            packed_runs.append(pack_segments(rows.reshape(-1), 3 * first[stored],
                                             3 * count[stored],
                                             base[stored // max(lod.levels, 1)], out16))

        buffer = gpu_scene.buffer_filled_by(rows.size * BYTES_PER_INDEX, pack)
        packed = PackedIndices(gpu_scene.ctx, buffer, gpu_scene.release_buffer)
        packed.add_runs("levels", *packed_runs[0])
        return packed

    def has(self, item) -> bool:
        return id(item) in self.clusters_of

    def draw(self, vao, firsts, counts, instances: int | None = None) -> None:
        """Draw ranges [first, first + count) of the levels' index buffer (ints or sequences,
        the ``in_lod_ibo`` entries of ``first`` / ``count``) with ``vao`` (the scene's
        `GpuScene.vertex_array`, or an instance group's)."""
        self.indices.draw(vao, firsts, counts, instances)

    def ranges(self, item, levels: np.ndarray):
        """[(in_level_buffer, first index, index count)] drawing ``item``'s clusters at
        ``levels`` ((C,) int, `NOT_DRAWN` skips one); neighbouring ranges merged."""
        out = []
        for c in self.clusters_of[id(item)]:
            level = levels[c]
            if level == NOT_DRAWN:
                continue
            in_ibo, first, count = bool(self.in_lod_ibo[c, level]), int(self.first[c, level]), \
                int(self.count[c, level])
            if out and out[-1][0] == in_ibo and out[-1][1] + out[-1][2] == first:
                out[-1] = (in_ibo, out[-1][1], out[-1][2] + count)
            else:
                out.append((in_ibo, first, count))
        return out

    def release(self) -> None:
        if self.indices is not None:
            self.indices.release()
            self.indices = None


def fits_scene(gpu_scene, lod: SceneLod) -> bool:
    """Whether ``lod`` was made for ``gpu_scene``'s primitives: as many as it draws, and each
    LOD primitive with the triangles of its draw."""
    draws = gpu_scene.draws
    if len(drawable_primitives(gpu_scene.scene)) != len(draws):
        return False
    if not len(lod.primitive):
        return True
    lengths = np.diff(lod.order_offset)
    return bool(lod.primitive.max() < len(draws) and all(
        lengths[p] == draws[i].triangles for p, i in enumerate(lod.primitive)))


def _emptied(array: np.ndarray) -> np.ndarray:
    """An empty array of ``array``'s dtype and trailing shape that shares no memory with it."""
    return np.empty((0,) + array.shape[1:], array.dtype)


def coarsest_below(error_ratio: np.ndarray, threshold: float) -> np.ndarray:
    """(C,) level: how many levels past full detail have ``error_ratio`` ((C, L + 1), errors
    growing with the level, in pixels or texels) below ``threshold``; 0 when ``threshold`` <= 0."""
    if threshold <= 0.0:
        return np.zeros(error_ratio.shape[0], np.int64)
    return np.count_nonzero(error_ratio[:, 1:] < threshold, axis=1)


def levels_for_view(gpu_lod: GpuLod, eye_scene_m, fov_y_deg: float, height_px: int,
                    near_m: float, threshold_px: float) -> np.ndarray:
    """(C,) levels for a perspective view from ``eye_scene_m`` (scene frame, metres)."""
    lo, hi = gpu_lod.boxes()
    eye = np.asarray(eye_scene_m, np.float64)
    dist_m = np.maximum(np.linalg.norm(eye - np.clip(eye, lo, hi), axis=1), near_m)
    px_per_m_at_1m = 0.5 * height_px / np.tan(np.radians(fov_y_deg) / 2.0)
    return coarsest_below(gpu_lod.error_m * (px_per_m_at_1m / dist_m)[:, None], threshold_px)


def instance_levels_for_view(gpu_lod: GpuLod, group, eye_scene_m, fov_y_deg: float,
                             height_px: int, near_m: float, threshold_px: float):
    """(K,) level of each instance of ``group`` (a `render.instancing.GpuInstanceGroup`) for
    a perspective view from ``eye_scene_m`` (scene frame, metres), or None when its source has
    no levels: the rule of `levels_for_view` with the instance's own box and its source's error
    times the instance's scale."""
    cluster = gpu_lod.group_cluster.get(id(group))
    if cluster is None:
        return None
    lo, hi = group.boxes()
    eye = np.asarray(eye_scene_m, np.float64)
    dist_m = np.maximum(np.linalg.norm(eye - np.clip(eye, lo, hi), axis=1), near_m)
    px_per_m_at_1m = 0.5 * height_px / np.tan(np.radians(fov_y_deg) / 2.0)
    error_m = gpu_lod.error_m[cluster][None, :] * group.scales[:, None]
    return coarsest_below(error_m * (px_per_m_at_1m / dist_m)[:, None], threshold_px)


def instance_levels_for_texels(gpu_lod: GpuLod, group, texel_m: float,
                               threshold_texels: float):
    """(K,) level of each instance of ``group`` for an orthographic map of ``texel_m`` metres
    a texel (the rule of `levels_for_texels`, its source's error times the instance's scale),
    or None when its source has no levels."""
    cluster = gpu_lod.group_cluster.get(id(group))
    if cluster is None:
        return None
    error_m = gpu_lod.error_m[cluster][None, :] * group.scales[:, None]
    return coarsest_below(error_m / float(texel_m), threshold_texels)


def group_level_range(gpu_lod: GpuLod, group, level: int) -> tuple[bool, int, int]:
    """(in the levels' index buffer, first index, index count) of ``group``'s source at
    ``level`` (0 = full detail)."""
    c = gpu_lod.group_cluster[id(group)]
    return bool(gpu_lod.in_lod_ibo[c, level]), int(gpu_lod.first[c, level]), \
        int(gpu_lod.count[c, level])


def levels_for_texels(gpu_lod: GpuLod, texel_m: float, threshold_texels: float) -> np.ndarray:
    """(C,) levels for an orthographic map of ``texel_m`` metres a texel."""
    return coarsest_below(gpu_lod.error_m / float(texel_m), threshold_texels)


def cluster_ordered_rows(prims, lod: SceneLod) -> list:
    """Per LOD primitive of ``lod`` (in its order), its (T, 3) uint32 triangles in cluster
    order; ``prims``: `drawable_primitives` of the scene the levels were made for."""
    return [_ordered_rows(prims, lod, p) for p in range(len(lod.primitive))]


def _ordered_rows(prims, lod: SceneLod, p: int) -> np.ndarray:
    """LOD primitive ``p``'s (T, 3) uint32 triangles in cluster order."""
    order = lod.order[lod.order_offset[p]:lod.order_offset[p + 1]]
    return np.asarray(prims[lod.primitive[p]].indices, np.uint32).reshape(-1, 3)[order]


class LodJob:
    """Builds a scene's levels in a daemon thread (from the cache when it has them).

    ``result`` is the `SceneLod` once ``done``; ``error`` a one-line reason when none can be
    made (meshoptimizer missing); ``seconds`` the time it took; ``from_cache`` whether it was read.
    A build first offers interim levels of the same clusters (`take_interim`, ``interim_s``
    after the start); the cache gets the full levels only.

    ``fill_answers``: a background fill of the scene's buffers (`archwalk.render.gpu_scene`)
    will answer, through `levels_for_fill` or `decline_fill`, whether it writes the triangles
    in the levels' cluster order itself; the job waits for that answer before it gathers them
    (`cluster_ordered_rows`), and skips the gather when the fill takes the order."""

    def __init__(self, scene, use_cache: bool = True, fill_answers: bool = False):
        self.scene = scene
        self.result: SceneLod | None = None
        self.reordered: list | None = None     # `cluster_ordered_rows` of the result
        self.error: str | None = None
        self.seconds = 0.0
        self.from_cache = False
        self.cache_hit: bool | None = None     # whether the cache holds them, once looked up
        self.order_to_fill = False   # the scene's background fill took their triangle order
        self._looked_up = threading.Event()
        self._read = threading.Event()     # the levels are read (or built), not yet gathered
        self._read_lod: SceneLod | None = None
        self._done = threading.Event()
        # ``fill_answers``: the job waits for the fill's answer (`levels_for_fill`,
        # `decline_fill`) before it gathers the triangles itself.
        self._fill_lock = threading.Lock()
        # interim levels (a build only): (SceneLod, their `cluster_ordered_rows`) until taken
        # by the renderer (`take_interim`) or passed by the full levels
        self._interim: tuple | None = None
        self._interim_lock = threading.Lock()
        self._interim_closed = False
        self.interim_taken = False
        self.interim_s: float | None = None   # when the interim levels were ready (s after start)
        self._fill_answered = threading.Event()
        if not fill_answers:
            self._fill_answered.set()
        self._thread = threading.Thread(target=self._run, args=(use_cache,),
                                        name="archwalk-lod", daemon=True)
        self._thread.start()

    def _run(self, use_cache: bool) -> None:
        t0 = time.perf_counter()
        self._t0 = t0
        try:
            lod, self.from_cache = cached_scene_lod(
                self.scene, lambda scene: build_scene_lod(scene, on_interim=self._interim_made),
                use_cache, self._note_lookup)
            self._read_lod = lod
            self._read.set()
            with self._interim_lock:
                # the full levels are here: interim ones not taken yet never will be; taken
                # ones wrote the triangles in this very order (the same clusters)
                self._interim_closed, self._interim = True, None
            # the gather of every LOD primitive's triangles in cluster order, here and not on
            # the main thread, where attaching the levels would otherwise stall a frame —
            # unless the scene's background fill writes them in that order itself
            if not self.interim_taken:
                self.reordered = self._gathered(lod)
            self.result, self._read_lod = lod, None     # (the fill holds its own reference)
        except SimplifierMissing as exc:
            self.error = str(exc)
        except MemoryError:
            self.error = "not enough memory for the levels of detail"
        except Exception:  # noqa: BLE001 - a failed build leaves full detail, never a crash
            self.error = "the levels of detail could not be made: full detail is drawn"
        finally:
            self.seconds = time.perf_counter() - t0
            self._looked_up.set()
            self._read.set()
            self._done.set()

    def _gathered(self, lod: SceneLod) -> list | None:
        """`cluster_ordered_rows` of ``lod``, or None where the fill writes that order or the
        levels do not fit the scene (attaching them says so)."""
        prims = drawable_primitives(self.scene)
        if (not self._fill_takes_order() and len(lod.primitive)
                and lod.primitive.max() < len(prims)):
            return cluster_ordered_rows(prims, lod)
        return None

    def _interim_made(self, interim: SceneLod) -> None:
        """The build's interim levels (its thread): gathered in cluster order here (on the
        window's thread the gather would stall a big model's frame), then offered to the
        renderer; the full levels, which find the index buffer in their order, need none."""
        if not len(interim.lo):
            return
        reordered = self._gathered(interim)
        if reordered is not None:
            # attaching them needs the gathered rows, not the order they were gathered in
            # (4 bytes a triangle of the LOD primitives, held until the renderer takes them)
            interim = dataclasses.replace(interim, order=_emptied(interim.order))
        with self._interim_lock:
            if not self._interim_closed:
                self._interim = (interim, reordered)
                self.interim_s = time.perf_counter() - self._t0

    def take_interim(self) -> tuple | None:
        """(interim `SceneLod`, its `cluster_ordered_rows` or None) once, when a build has
        made them and the full levels are not done yet; else None.  Whoever takes them
        attaches them (the full levels then find the index buffer in their order)."""
        with self._interim_lock:
            if self._interim is None or self._interim_closed:
                return None
            taken, self._interim = self._interim, None
            self.interim_taken = True
            return taken

    def _fill_takes_order(self) -> bool:
        """Whether the background fill writes the triangle order (waiting for its answer)."""
        self._fill_answered.wait()
        return self.order_to_fill

    def levels_for_fill(self, timeout_s: float) -> SceneLod | None:
        """The fill's answer (on its thread): the levels, whose ``order`` it writes, when they
        are read from the cache within ``timeout_s`` seconds (never waiting for a build); None
        when not, and then the job gathers the triangles itself."""
        lod = None
        try:
            deadline_s = time.perf_counter() + timeout_s
            if self._looked_up.wait(timeout_s) and self.cache_hit and self._read.wait(
                    max(0.0, deadline_s - time.perf_counter())):
                lod = self._read_lod
            return lod
        finally:
            self._answer_fill(lod is not None)

    def decline_fill(self) -> None:
        """The fill's answer when it cannot write the order after all (it failed before
        asking): the job gathers the triangles itself.  No effect once answered."""
        self._answer_fill(False)

    def _answer_fill(self, takes_order: bool) -> None:
        with self._fill_lock:
            if self._fill_answered.is_set():
                return
            self.order_to_fill = takes_order
            self._fill_answered.set()

    def _note_lookup(self, found: bool) -> None:
        self.cache_hit = bool(found)
        self._looked_up.set()

    def wait_if_cached(self, timeout_s: float) -> bool:
        """Wait (at most ``timeout_s`` seconds in all) until done, but only while the levels
        are being read from the cache, not built; whether they are done."""
        deadline_s = time.perf_counter() + timeout_s
        if not self._looked_up.wait(timeout_s) or not self.cache_hit:
            return self.done
        return self._done.wait(max(0.0, deadline_s - time.perf_counter()))

    @property
    def done(self) -> bool:
        return self._done.is_set()

    def wait(self, timeout_s: float | None = None) -> bool:
        """Block until done (or ``timeout_s`` seconds); whether it is done."""
        return self._done.wait(timeout_s)


def caster_ranges(gpu_lod: GpuLod, draws, levels: np.ndarray):
    """(scene buffer ranges, level buffer ranges), each [(first index, count, triangles)] in
    draw order and merged where contiguous: the shadow casters ``draws`` with their clusters at
    ``levels`` and the draws without levels whole."""
    scene_ranges, level_ranges = [], []

    def add(out, first, count):
        if out and out[-1][0] + out[-1][1] == first:
            f, c, _ = out[-1]
            out[-1] = (f, c + count, (c + count) // 3)
        else:
            out.append((first, count, count // 3))

    for d in draws:
        if not gpu_lod.has(d):
            add(scene_ranges, d.first, d.count)
            continue
        for in_level_buffer, first, count in gpu_lod.ranges(d, levels):
            add(level_ranges if in_level_buffer else scene_ranges, first, count)
    return scene_ranges, level_ranges


def status_text(job: LodJob | None, gpu_lod: GpuLod | None, threshold_px: float) -> str:
    """One line for the panel: whether levels of detail are in use, being made, or why not."""
    if threshold_px <= 0.0:
        return "level of detail: off (pixel error 0): full detail"
    if gpu_lod is not None and gpu_lod.interim:
        return (f"level of detail: interim levels on {len(gpu_lod.error_m)} clusters, "
                "making the full ones in the background")
    if gpu_lod is not None:
        source = "from the cache" if job is not None and job.from_cache else "made"
        seconds = f", {job.seconds:.1f} s" if job is not None else ""
        return (f"level of detail: on, {len(gpu_lod.error_m)} clusters "
                f"({source}{seconds})")
    if job is None:
        return "level of detail: not started"
    if not job.done:
        return "level of detail: making the levels in the background"
    if job.error:
        return f"level of detail off: {job.error}"
    return "level of detail: none needed (no primitive is big enough)"

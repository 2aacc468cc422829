"""Build the levels of detail of a `Scene`: clusters per primitive, simplified per cluster.

Frames and units: positions are the primitives' own (the scene frame, metres); every error is
a distance in metres.  Triangle offsets count triangles (3 indices each); vertex ids are local
to their primitive.

Why clusters: big exports are flattened to one mesh per material spanning the whole site, so a
primitive's box holds the visitor and its nearest distance says nothing.  A grid of
``CELL_M``-metre cells cuts each big primitive into clusters small enough for their own nearest
distance to matter, yet few enough (one or two per house and material) to stay cheap in draws.

Why meshoptimizer (docs/algorithms.md, "Level of detail"): its edge collapses keep a subset of
the input vertices, so a level is only an index range into the vertex buffer already on the GPU
(no vertex memory), it reaches the requested triangle count on split-normal architecture, it
reports each level's error, and it runs at about 1 s per million triangles and level on one
core; fast-simplification moves vertices (new vertex data), took 10 s per million triangles on
the estates and stopped at 32-40 % of the triangles when asked for 6-25 %.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# A primitive with fewer triangles gets no levels (its full detail costs less than the draws).
MIN_TRIANGLES = 512
CELL_M = 16.0                  # side of the cluster grid's cells, metres
LEVEL_FRACTIONS = (0.25, 0.06)  # target share of the full triangle count per level
# A last level from meshoptimizer's "sloppy" simplifier (vertex clustering, topology ignored):
# far coarser than edge collapses with locked borders can go, for far clusters only — its
# error is larger, and any crack it opens towards a neighbour is within that error.
SLOPPY_FRACTION = 0.03
# meshoptimizer's error is a quadric estimate, not the largest deviation: on tessellated spheres
# the real largest distance from the sphere was 1.05-2.8 times it (tests/test_lod.py), so the
# stored error is this multiple of it — a level is chosen a little later, never too early.
ESTIMATE_TO_MAX = 3.0
# The interim levels (`build_interim`, for the frames before the levels above exist) are sloppy
# levels too, here and then at SLOPPY_FRACTION: far quicker to make than edge collapses, with a
# larger error (docs/algorithms.md, "Interim levels").
INTERIM_FRACTIONS = (0.25,)
# A level that keeps more than this share of the one before it is not worth a draw.
MIN_REDUCTION = 0.85


class SimplifierMissing(RuntimeError):
    """meshoptimizer is not installed (``pip install "archwalk[lod]"``)."""


def _simplifier():
    try:
        import meshoptimizer
    except ImportError as exc:
        raise SimplifierMissing('install with: pip install "archwalk[lod]"') from exc
    return meshoptimizer


@dataclass
class SceneLod:
    """The levels of a scene, as flat arrays (what the cache stores).

    Per LOD primitive p (``primitive[p]``: its index among the scene's drawable primitives, in
    `Scene.primitives` order without those with no triangle or vertex): ``order[order_offset[p]:
    order_offset[p + 1]]`` is its triangles' new order, clusters contiguous.
    Per cluster c: ``cluster_primitive[c]`` (into ``primitive``), ``lo``/``hi`` (scene frame, m),
    ``full_first``/``full_count`` (triangles in the reordered primitive), and per level l:
    ``level_first``/``level_count`` (rows of ``level_indices``, local vertex ids; first -1:
    the level is the full detail, nothing could be removed) and
    ``level_error_m`` (metres: meshoptimizer's error estimate times ``ESTIMATE_TO_MAX``, an
    upper estimate of the largest distance of the level's surface from the full detail; the
    edge-collapse levels are made one from the other and their errors added)."""

    primitive: np.ndarray          # (P,) int64
    order_offset: np.ndarray       # (P + 1,) int64
    order: np.ndarray              # (sum T,) int32
    cluster_primitive: np.ndarray  # (C,) int64
    lo: np.ndarray                 # (C, 3) float64
    hi: np.ndarray                 # (C, 3) float64
    full_first: np.ndarray         # (C,) int64
    full_count: np.ndarray         # (C,) int64
    level_first: np.ndarray        # (C, L) int64
    level_count: np.ndarray        # (C, L) int64
    level_error_m: np.ndarray      # (C, L) float64
    level_indices: np.ndarray      # (K, 3) uint32

    @property
    def levels(self) -> int:
        return int(self.level_first.shape[1])

    def triangles_at(self, level: int) -> int:
        """Triangles of all clusters at ``level`` (0 = full detail)."""
        if level == 0:
            return int(self.full_count.sum())
        return int(self.level_count[:, level - 1].sum())


def drawable_primitives(scene):
    """The primitives the GPU scene uploads, in its order (`GpuScene` skips empty ones)."""
    return [p for _, p in scene.primitives() if p.triangle_count > 0 and len(p.positions) > 0]


def cluster_order(positions: np.ndarray, triangles: np.ndarray, cell_m: float = CELL_M):
    """(order, starts): the triangles sorted by the grid cell of their centroid, and where
    each cell's run starts (plus the end).  ``positions`` (N, 3) metres, ``triangles`` (T, 3);
    an infinite ``cell_m`` keeps them all in one cluster, in their own order."""
    if not math.isfinite(cell_m):
        return np.arange(len(triangles)), np.array([0, len(triangles)])
    # the cells of the centroids as ``positions[triangles].mean(axis=1, dtype=float64)``
    # makes them (the same sums in the same order, bit for bit), one axis at a time: no
    # (T, 3, 3) temporary and no strided reductions
    key = np.zeros(len(triangles), np.int64)
    for axis in range(3):
        coordinate = positions[:, axis].astype(np.float64)
        centroid = coordinate[triangles[:, 0]]
        centroid += coordinate[triangles[:, 1]]
        centroid += coordinate[triangles[:, 2]]
        centroid /= 3.0
        centroid -= centroid.min()
        centroid /= cell_m
        cell = np.floor(centroid, out=centroid).astype(np.int64)
        key *= int(cell.max()) + 1
        key += cell
    del centroid, cell
    order = np.argsort(key, kind="stable")
    k = key[order]
    starts = np.flatnonzero(np.r_[True, k[1:] != k[:-1]])
    return order, np.r_[starts, len(order)]


def simplify_indices(mo, positions_f32: np.ndarray, indices: np.ndarray, target_triangles: int):
    """(indices (M, 3) uint32, error_m): ``indices`` ((T, 3) local ids) simplified towards
    ``target_triangles`` with borders locked; the error (metres) is ``ESTIMATE_TO_MAX`` times
    meshoptimizer's absolute estimate."""
    flat = np.ascontiguousarray(indices, dtype=np.uint32).reshape(-1)
    out = np.zeros_like(flat)
    error = np.zeros(1, np.float32)
    n = mo.simplify(out, flat, positions_f32, target_index_count=max(3, 3 * target_triangles),
                    target_error=1e9,   # the triangle count decides, not the error
                    options=mo.SIMPLIFY_ERROR_ABSOLUTE | mo.SIMPLIFY_LOCK_BORDER,
                    result_error=error)
    return out[:n].reshape(-1, 3).copy(), ESTIMATE_TO_MAX * float(error[0])


def sloppy_indices(mo, positions_f32: np.ndarray, indices: np.ndarray, target_triangles: int):
    """(indices (M, 3) uint32, error_m): ``indices`` clustered down towards
    ``target_triangles``; meshoptimizer reports the error relative to the vertices' extent
    (`simplify_scale`), scaled here to metres and by ``ESTIMATE_TO_MAX``."""
    flat = np.ascontiguousarray(indices, dtype=np.uint32).reshape(-1)
    out = np.zeros_like(flat)
    error = np.zeros(1, np.float32)
    n = mo.simplify_sloppy(out, flat, positions_f32, target_index_count=max(3, 3 * target_triangles),
                           target_error=1e9, result_error=error)
    scale = float(mo.simplify_scale(positions_f32))
    return out[:n].reshape(-1, 3).copy(), ESTIMATE_TO_MAX * float(error[0]) * scale


def build_scene_lod(scene, fractions=LEVEL_FRACTIONS, cell_m: float = CELL_M,
                    min_triangles: int = MIN_TRIANGLES, on_interim=None) -> SceneLod:
    """The levels of ``scene`` (see `SceneLod`); raises `SimplifierMissing` without
    meshoptimizer when some primitive is big enough to need levels (a scene of small ones gets
    an empty `SceneLod` without it).  About 1.3 s per million triangles on one core of the
    2-core machine.

    ``on_interim(interim)``, when given, is called first with interim levels (`build_interim`:
    the same clusters and triangle order, two sloppy levels each, made before the slower edge
    collapses); the levels returned are the same as without it (the
    cluster order and the last sloppy level are reused, not made again)."""
    sources, copies = instance_sources(scene)
    big = [(draw_index, prim) for draw_index, prim in enumerate(drawable_primitives(scene))
           if prim.triangle_count >= min_triangles and id(prim) not in copies]
    acc = _Accumulator(len(fractions) + 1, big)   # + the sloppy level
    mo = _simplifier() if big else None
    # an instance group's source is one cluster: each instance picks one level for the whole
    # mesh (render.lod.instance_levels_for_view), so every level is one index range
    cells_m = [math.inf if id(prim) in sources else cell_m for _, prim in big]
    layouts = sloppies = [None] * len(big)
    if on_interim is not None:
        interim, layouts, sloppies = build_interim(mo, big, cells_m)
        acc.whole_order = interim.order     # the layouts' orders are views of it, in order
        on_interim(interim)
        del interim
    for (draw_index, prim), c_m, layout, sloppy in zip(big, cells_m, layouts, sloppies):
        _add_primitive(mo, acc, draw_index, prim, fractions, c_m, layout, sloppy)
    return acc.result()


def build_interim(mo, big, cells_m) -> tuple:
    """(interim `SceneLod`, per primitive its (order, starts), per primitive and cluster its
    last sloppy level (indices into the cluster's own vertices, error_m), which the full
    levels reuse): for the primitives ``big`` ([(draw index, primitive)], cells ``cells_m``)
    the clusters and triangle order of the full levels, each cluster with meshoptimizer's
    sloppy levels of the full detail at ``INTERIM_FRACTIONS`` and ``SLOPPY_FRACTION`` (errors
    as in `sloppy_indices`, each at least the one before; a level that removes too little
    repeats the one before, -1 the full detail), made before the edge collapses that take most
    of the time, for the frames until those exist."""
    acc, layouts, sloppies = _Accumulator(len(INTERIM_FRACTIONS) + 1, big), [], []
    # every primitive's order in one array, which both levels' `SceneLod.order` are (no
    # concatenation at their ends, each another 4 bytes a triangle)
    acc.whole_order = np.empty(sum(prim.triangle_count for _, prim in big), np.int32)
    offset = 0
    for (draw_index, prim), c_m in zip(big, cells_m):
        positions, triangles = _primitive_arrays(prim)
        order, starts = cluster_order(positions, triangles, c_m)
        # kept for the full levels through their whole build: 4 bytes a triangle, not 8
        whole = acc.whole_order[offset:offset + len(order)]
        whole[:] = order
        offset += len(order)
        order = whole
        layouts.append((order, starts))
        sloppies.append([])
        acc.begin_primitive(draw_index, order)
        for a, b, cluster, used, local, pts in _clusters(positions, triangles, order, starts):
            levels = [sloppy_indices(mo, pts, local, int(f * len(cluster)))
                      for f in INTERIM_FRACTIONS + (SLOPPY_FRACTION,)]
            sloppies[-1].append(levels[-1])
            firsts, counts, errors = [], [], []
            first, count, error_m = -1, len(cluster), 0.0     # the full detail
            for coarser, err in levels:
                if len(coarser) and len(coarser) <= MIN_REDUCTION * count:
                    first, count = acc.add_level(used[coarser]), len(coarser)
                    error_m = max(err, error_m)
                firsts.append(first)
                counts.append(count)
                errors.append(error_m)
            acc.add_cluster(pts.min(axis=0), pts.max(axis=0), int(a), int(b - a),
                            firsts, counts, errors)
    return acc.result(), layouts, sloppies


def instance_sources(scene) -> tuple[set, set]:
    """(ids of the instance groups' sources (member 0), ids of their other members): the
    copies get no levels, since the renderer draws them from their source's ranges."""
    sources, copies = set(), set()
    for group in scene.instance_groups:
        for k, (o, p) in enumerate(group.members):
            (copies if k else sources).add(id(scene.objects[o].primitives[p]))
    return sources, copies


class _ClusterVertices:
    """The vertices a cluster uses, as ``np.unique(cluster, return_inverse=True)`` gives them
    (sorted ids, and the cluster's indices into them) but through a mark and a remap table of
    the primitive's ``vertex_count`` (cleared after each cluster): no sort."""

    def __init__(self, vertex_count: int):
        self.mark = np.zeros(vertex_count, bool)
        self.remap = np.zeros(vertex_count, np.int64)

    def __call__(self, cluster: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(used (U,) int64 ascending, local (M, 3) int64 into ``used``) of ``cluster`` (M, 3)."""
        flat = cluster.reshape(-1)
        lo, hi = int(flat.min()), int(flat.max()) + 1
        self.mark[flat] = True
        used = lo + np.flatnonzero(self.mark[lo:hi])
        self.mark[used] = False
        self.remap[used] = np.arange(len(used))
        return used, self.remap[flat].reshape(-1, 3)


def _clusters(positions, triangles, order, starts):
    """Per cluster of a primitive (`cluster_order`'s ``order`` and ``starts``): (first and
    end offsets into ``order``, its triangles (M, 3) into ``positions``, the vertices it uses,
    its triangles (M, 3) into those, their positions).  The simplifier's work is per vertex of
    the buffer it is given: it gets the cluster's own vertices, not the primitive's millions."""
    vertices_of = _ClusterVertices(len(positions))
    for a, b in zip(starts[:-1], starts[1:]):
        cluster = triangles[order[a:b]]
        used, local = vertices_of(cluster)
        yield a, b, cluster, used, local, positions[used]


def _primitive_arrays(prim) -> tuple:
    """(positions (N, 3) float32, triangles (T, 3) of ``prim``'s own integer type) of
    ``prim``: its indices are viewed, not widened (an int64 copy is 24 bytes a triangle of the
    primitive beside its own 12, for as long as its levels are being made)."""
    indices = np.asarray(prim.indices)
    if indices.dtype.kind not in "iu":
        indices = indices.astype(np.int64)
    return np.ascontiguousarray(prim.positions, dtype=np.float32), indices.reshape(-1, 3)


def _add_primitive(mo, acc, draw_index, prim, fractions, cell_m, layout=None,
                   sloppies=None) -> None:
    """``prim``'s clusters and levels into ``acc``; ``layout`` (order, starts) and
    ``sloppies`` (per cluster) from `build_interim`, when it made them."""
    positions, triangles = _primitive_arrays(prim)
    if layout is None:
        order, starts = cluster_order(positions, triangles, cell_m)
        order = order.astype(np.int32)    # held to the build's end: 4 bytes a triangle, not 8
    else:
        order, starts = layout
    acc.begin_primitive(draw_index, order)
    clusters = _clusters(positions, triangles, order, starts)
    for c, (a, b, cluster, used, local, pts) in enumerate(clusters):
        firsts, counts, errors = [], [], []
        stored, stored_first = None, -1
        sloppy = None if sloppies is None else sloppies[c]
        for level, error_m in cluster_levels(mo, pts, local, fractions, sloppy):
            if level is not None and level is not stored:      # a repeated level is stored once
                stored, stored_first = level, acc.add_level(used[level])
            firsts.append(-1 if level is None else stored_first)   # -1: the full detail
            counts.append(len(cluster) if level is None else len(level))
            errors.append(error_m)
        acc.add_cluster(pts.min(axis=0), pts.max(axis=0), int(a), int(b - a),
                        firsts, counts, errors)


def cluster_levels(mo, pts: np.ndarray, full: np.ndarray, fractions, sloppy=None) -> list:
    """[(indices (M, 3) into ``pts``, or None for the full detail; error_m)] per level: the
    edge-collapse levels of ``fractions``, each made from the one before (errors added), then
    the sloppy level (its own error, at least the one before; ``sloppy``: (indices, error_m)
    of `sloppy_indices` for these very ``pts`` and ``full``, when made before); a level that
    would not remove enough repeats the one before."""
    out, current, error_m = [], full, 0.0
    for fraction in fractions:
        target = int(fraction * len(full))
        if len(current) > max(target, 1):
            coarser, err = simplify_indices(mo, pts, current, target)
            if len(coarser) and len(coarser) <= MIN_REDUCTION * len(current):
                current, error_m = coarser, error_m + err
        out.append((None if current is full else current, error_m))
    coarser, err = sloppy if sloppy is not None else sloppy_indices(
        mo, pts, full, int(SLOPPY_FRACTION * len(full)))
    if len(coarser) and len(coarser) <= MIN_REDUCTION * len(current):
        current, error_m = coarser, max(err, error_m)
    out.append((None if current is full else current, error_m))
    return out


class _Accumulator:
    """Collects clusters and levels, then packs them into a `SceneLod`."""

    def __init__(self, levels: int, big=()):
        """``levels`` per cluster of the primitives ``big`` ((draw index, primitive))."""
        self.levels = levels
        self.primitive, self.orders = [], []
        self.cluster_primitive, self.lo, self.hi = [], [], []
        self.full_first, self.full_count = [], []
        self.level_first, self.level_count, self.level_error = [], [], []
        # The level rows go straight into one array reserved for the most there can be (each
        # level of a cluster at most its triangles): its pages cost memory only once written,
        # and no chunks are held beside a final concatenation (twice the rows at the end).
        self._rows = np.empty((levels * sum(p.triangle_count for _, p in big), 3), np.uint32)
        self.level_rows = 0
        # all primitives' orders in one array, when made beforehand (`build_interim`): the
        # result's ``order``, in place of the orders' concatenation
        self.whole_order: np.ndarray | None = None

    def begin_primitive(self, draw_index: int, order: np.ndarray) -> None:
        self.primitive.append(draw_index)
        self.orders.append(order)

    def add_level(self, indices: np.ndarray) -> int:
        """First row of ``indices`` ((M, 3) local vertex ids) in the level array."""
        first = self.level_rows
        rows = np.asarray(indices).reshape(-1, 3)
        end = first + len(rows)
        if end > len(self._rows):     # more than reserved (not with `build_scene_lod`'s)
            grown = np.empty((max(2 * len(self._rows), end), 3), np.uint32)
            grown[:first] = self._rows[:first]
            self._rows = grown
        self._rows[first:end] = rows
        self.level_rows = end
        return first

    def add_cluster(self, lo, hi, first, count, firsts, counts, errors) -> None:
        self.cluster_primitive.append(len(self.primitive) - 1)
        self.lo.append(lo)
        self.hi.append(hi)
        self.full_first.append(first)
        self.full_count.append(count)
        self.level_first.append(firsts)
        self.level_count.append(counts)
        self.level_error.append(errors)

    def result(self) -> SceneLod:
        L = self.levels
        lengths = [len(o) for o in self.orders]

        def arr(values, dtype, shape):
            return np.asarray(values, dtype).reshape(shape)

        return SceneLod(
            primitive=arr(self.primitive, np.int64, (-1,)),
            order_offset=np.r_[0, np.cumsum(lengths)].astype(np.int64),
            order=self._order(lengths),
            cluster_primitive=arr(self.cluster_primitive, np.int64, (-1,)),
            lo=arr(self.lo, np.float64, (-1, 3)), hi=arr(self.hi, np.float64, (-1, 3)),
            full_first=arr(self.full_first, np.int64, (-1,)),
            full_count=arr(self.full_count, np.int64, (-1,)),
            level_first=arr(self.level_first, np.int64, (-1, L)),
            level_count=arr(self.level_count, np.int64, (-1, L)),
            level_error_m=arr(self.level_error, np.float64, (-1, L)),
            level_indices=self._level_rows())

    def _order(self, lengths) -> np.ndarray:
        """(sum T,) int32: the primitives' orders, one after the other."""
        whole = self.whole_order
        if whole is not None and len(whole) == sum(lengths):
            return whole
        return (np.concatenate(self.orders) if self.orders else np.zeros(0)).astype(np.int32)

    def _level_rows(self) -> np.ndarray:
        """(K, 3) uint32: the level rows, a view of the reserved array (its unwritten pages
        never touched)."""
        return self._rows[:self.level_rows]

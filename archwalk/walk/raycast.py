"""Exact CPU ray casting and contact queries against every triangle of a scene.

All inputs and outputs are in the scene frame (`archwalk.scene`), metres, float64.  The triangles
are kept relative to ``Scene.origin_m`` so a georeferenced model far from the file origin is as
exact as one at the origin; their vertices are stored float32 when every coordinate is a float32
number (scene positions are, so this is lossless) and float64 otherwise, and all arithmetic is
float64.
Rays are watertight (a ray aimed exactly at a shared edge or vertex of a closed mesh never slips
through, see `archwalk.walk._kernels`) and both faces of every triangle are hit.  Distances are
metres along the normalised direction; hits at distance 0 (the origin on a surface) count.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from archwalk.scene import Primitive

from . import _batches, _contacts
from .bvh import _sparse_empty, build_bvh, build_bvh_indexed

_SERIAL_MAX = 64  # batches up to this size skip the thread pool (its start-up costs ~10 us)
_SORT_MIN = 8192  # batches from this size are traced in a coherent order (see ray_order)
_NO_ORDER = np.empty(0, np.int32)  # "rays in their own order" for the range kernels


def _order(o: np.ndarray, d: np.ndarray) -> np.ndarray:
    if o.shape[0] >= _SORT_MIN:
        return _batches.ray_order(o, d)
    return np.arange(o.shape[0], dtype=np.int32)


@dataclass
class Hit:
    """The nearest hit of one ray.

    distance_m:   metres along the normalised ray direction.
    point:        (3,) float64 hit point, scene frame.
    triangle:     index into the caster's input triangles.
    object_index: the triangle's object (index into ``Scene.objects``).
    normal:       (3,) float64 unit geometric normal, facing against the ray.
    """

    distance_m: float
    point: np.ndarray
    triangle: int
    object_index: int
    normal: np.ndarray


_F64 = np.dtype(np.float64)
_ROWS3 = (24, 8)           # strides of a C-contiguous (N, 3) float64 array
_trace_rays = _batches.trace_rays
_trace_query = _batches.trace_query
_PER_RAY_NONE = np.empty(0, np.float64)  # "one scalar limit for every ray" for the kernels


def _as_rays(values, name: str, n: int | None = None) -> np.ndarray:
    # Fast path: an (N, 3) C-contiguous float64 array (what the controller passes) is used as is;
    # the checks below cost more than the 9-ray query they would guard.
    if (type(values) is np.ndarray and values.dtype is _F64 and values.ndim == 2
            and values.shape[1] == 3 and values.flags.c_contiguous
            and (n is None or values.shape[0] == n)):
        return values
    arr = np.asarray(values, dtype=np.float64)
    if arr.ndim == 1 and arr.shape == (3,):
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 3 or (n is not None and arr.shape[0] != n):
        raise ValueError(f"{name} must be (N, 3), got shape {np.shape(values)}")
    return np.ascontiguousarray(arr)


def _as_point(values, name: str) -> np.ndarray:
    if type(values) is np.ndarray and values.dtype is _F64 and values.shape == (3,):
        return values
    arr = np.asarray(values, dtype=np.float64).reshape(-1)
    if arr.shape != (3,):
        raise ValueError(f"{name} must have 3 coordinates, got shape {np.shape(values)}")
    return arr


def _as_triangles(triangles) -> np.ndarray:
    """``triangles`` as a C-contiguous (T, 3, 3) array: float32 kept as it is (a loaded scene's
    coordinates; the kernels compute in float64 either way), anything else as float64."""
    if type(triangles) is np.ndarray and triangles.dtype == np.float32:
        tris = triangles
    else:
        tris = np.asarray(triangles, dtype=np.float64)
    if tris.ndim != 3 or tris.shape[1:] != (3, 3):
        if tris.size == 0:
            return np.zeros((0, 3, 3))
        raise ValueError(f"triangles must be (T, 3, 3), got shape {tris.shape}")
    return np.ascontiguousarray(tris)


def scene_triangles(scene) -> tuple[np.ndarray, np.ndarray]:
    """Every triangle of an `archwalk.scene.Scene` in the rows of ``Scene.triangle_soup()``:
    (vertices (T, 3, 3) scene frame, metres; object index (T,) int32).  float32 when every
    primitive's positions are (what the loaders produce: the same values as the float64 soup at
    half its memory, 36 bytes a triangle), else float64.  Filled in place, one primitive at a
    time, so no per-primitive copies are concatenated."""
    return _soup([(i, p) for i, p in scene.primitives() if p.triangle_count])


def _soup(prims) -> tuple[np.ndarray, np.ndarray]:
    """`scene_triangles` of the (object index, primitive) pairs ``prims``, in their order."""
    dtype = (np.float32 if all(p.positions.dtype == np.float32 for _, p in prims)
             else np.float64)
    total = sum(p.triangle_count for _, p in prims)
    tris = np.empty((total, 3, 3), dtype)
    obj_ids = np.empty(total, np.int32)
    row = 0
    for i, p in prims:
        end = row + p.triangle_count
        # mode="clip": take buffers ``out`` in its default mode; the loaders have checked
        # every index against its primitive's vertex count.
        np.take(p.positions.astype(dtype, copy=False), p.indices, axis=0, out=tris[row:end],
                mode="clip")
        obj_ids[row:end] = i
        row = end
    return tris, obj_ids


_PART_MIN = 32768  # primitives with fewer triangles are passed to the build several at once


def _owner(arr: np.ndarray) -> np.ndarray:
    """The array whose memory ``arr`` views (``arr`` itself if it owns its memory)."""
    while isinstance(arr.base, np.ndarray):
        arr = arr.base
    return arr


def _shared_rows(prims) -> tuple[np.ndarray, list[int]] | None:
    """(one (N, 3) array, the first row of each primitive's positions in it) when the positions
    of every primitive of ``prims`` are C-contiguous float32 rows of the memory of one
    writeable float32 array (a cached scene's: `archwalk.loaders.cache`), else None.  A
    read-only one is not shared: the kernels would need a numba specialisation of their own
    for it."""
    owner = _owner(prims[0][1].positions)
    if not (owner.dtype == np.float32 and owner.flags.c_contiguous and owner.flags.writeable
            and owner.size % 3 == 0):
        return None
    root = owner.reshape(-1, 3)
    row_bytes = 3 * 4
    start = root.ctypes.data
    bases = []
    for _, p in prims:
        pos = p.positions
        if (pos.dtype != np.float32 or pos.ndim != 2 or pos.shape[1] != 3
                or not pos.flags.c_contiguous or _owner(pos) is not owner):
            return None
        offset = pos.ctypes.data - start
        if offset < 0 or offset % row_bytes or offset // row_bytes + len(pos) > len(root):
            return None
        bases.append(offset // row_bytes)
    return root, bases


def scene_vertices(prims) -> tuple[np.ndarray, list[int], bool]:
    """One (V, 3) float32 vertex array for the primitives ``prims`` ((object index, primitive)
    pairs with float32 positions, at least one), the first row of each primitive's vertices in
    it, and whether it is the scene's own array (shared: no copy) rather than their
    concatenation."""
    shared = _shared_rows(prims)
    if shared is not None:
        return shared[0], shared[1], True
    lengths = [len(p.positions) for _, p in prims]
    bases = np.cumsum([0] + lengths[:-1]).tolist()
    vertices = np.empty((sum(lengths), 3), np.float32)
    for (_, p), base, n in zip(prims, bases, lengths):
        vertices[base:base + n] = p.positions
    return vertices, bases, False


def _indexed_parts(prims, vertices: np.ndarray, bases: list[int]):
    """(first row, positions, indices (K, 3) uint32, base) covering the rows of
    `scene_triangles` for the primitives ``prims`` ((object index, primitive) with triangles)
    whose vertices are rows ``bases`` .. of ``vertices`` (`scene_vertices`), as
    `archwalk.walk.bvh.build_bvh_indexed` reads them: a big primitive's own indices, small
    consecutive ones joined into one part of at least _PART_MIN triangles, with indices into
    the whole array (so a scene of thousands of small primitives costs a few kernel calls, and
    the copies are a few of them at a time; a big primitive is never copied into a group)."""
    row = 0
    group: list = []
    group_rows = 0
    for (_, p), base in zip(prims, bases):
        if p.triangle_count >= _PART_MIN:
            if group:
                # the open group ends here: a big primitive joined to it would be copied
                yield row, vertices, _joined(group), 0
                row += group_rows
                group, group_rows = [], 0
            yield (row, vertices[base:base + len(p.positions)],
                   np.ascontiguousarray(p.indices, dtype=np.uint32), base)
            row += p.triangle_count
            continue
        group.append((p, base))
        group_rows += p.triangle_count
        if group_rows >= _PART_MIN:
            yield row, vertices, _joined(group), 0
            row += group_rows
            group, group_rows = [], 0
    if group:
        yield row, vertices, _joined(group), 0


def _joined(group) -> np.ndarray:
    """The indices of the triangles of the (primitive, first vertex row) pairs ``group``, in
    their order, as rows of the whole vertex array: each primitive's indices clipped to its own
    vertices (as np.take's mode="clip") and offset."""
    return np.ascontiguousarray(np.concatenate([
        np.minimum(p.indices, max(len(p.positions) - 1, 0)).astype(np.uint32) + np.uint32(base)
        for p, base in group]))


def _without_rows(prims, rows: np.ndarray) -> list:
    """``prims`` ((object index, primitive) pairs with triangles, in `scene_triangles` order)
    without the soup rows ``rows`` (sorted): a primitive that loses some gets a copy of its
    kept indices over the same vertex arrays; one that loses all is dropped."""
    out = []
    row = 0
    for i, p in prims:
        n = p.triangle_count
        lo, hi = np.searchsorted(rows, [row, row + n])
        if hi > lo:
            keep = np.ones(n, bool)
            keep[rows[lo:hi] - row] = False
            if keep.any():
                out.append((i, Primitive(p.positions, p.normals, p.uvs,
                                         np.ascontiguousarray(p.indices[keep]), p.material)))
        else:
            out.append((i, p))
        row += n
    return out


class ObjectIds:
    """The object index of each triangle a caster numbers, held as runs of triangles of one
    object (``_run_starts`` (R,) int64 first triangle of each run, ascending, the first 0;
    ``_run_objects`` (R,) int32 its object), not one entry per triangle: a scene's runs are its
    primitives, so a few kB instead of 4 bytes a triangle."""

    _run_starts: np.ndarray
    _run_objects: np.ndarray

    def _set_runs(self, starts: np.ndarray, objects: np.ndarray) -> None:
        self._run_starts = np.ascontiguousarray(starts, dtype=np.int64)
        self._run_objects = np.ascontiguousarray(objects, dtype=np.int32)

    def object_index(self, triangle: int) -> int:
        """Object index of triangle ``triangle`` (0 <= triangle < triangle_count)."""
        run = int(np.searchsorted(self._run_starts, int(triangle), side="right")) - 1
        return int(self._run_objects[run])

    def objects_of(self, triangles) -> np.ndarray:
        """(K,) int64 object index of each of ``triangles`` ((K,) ints); -1 where one is -1
        (a miss)."""
        tri = np.asarray(triangles, dtype=np.int64).reshape(-1)
        run = np.searchsorted(self._run_starts, tri, side="right") - 1
        found = self._run_objects[np.clip(run, 0, None)].astype(np.int64)
        return np.where(tri >= 0, found, -1)

    @property
    def object_ids(self) -> np.ndarray:
        """(T,) int32 object index per triangle, made from the runs on each call (read-only;
        the caster itself holds no per-triangle array: use `objects_of` for a few)."""
        count = self.triangle_count
        lengths = np.diff(np.append(self._run_starts, count))
        ids = np.repeat(self._run_objects, lengths)
        ids.flags.writeable = False
        return ids


def id_runs(object_ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(first triangle of each run, its object) of the (T,) per-triangle ``object_ids``."""
    ids = np.asarray(object_ids).reshape(-1)
    if len(ids) == 0:
        return np.zeros(1, np.int64), np.zeros(1, np.int32)
    starts = np.flatnonzero(np.concatenate(([True], ids[1:] != ids[:-1])))
    return starts.astype(np.int64), ids[starts].astype(np.int32)


def primitive_runs(prims) -> tuple[np.ndarray, np.ndarray]:
    """`id_runs` of the triangles of the (object index, primitive) pairs ``prims`` in their
    order (`scene_triangles`' rows), without the per-triangle array."""
    counts = np.array([p.triangle_count for _, p in prims], np.int64)
    objects = np.array([i for i, _ in prims], np.int32)
    starts = np.concatenate(([0], np.cumsum(counts)[:-1])).astype(np.int64)
    keep = counts > 0
    if not keep.any():
        return np.zeros(1, np.int64), np.zeros(1, np.int32)
    return starts[keep], objects[keep]


class RayCaster(ObjectIds):
    """A BVH over triangles with nearest-hit, any-hit and contact queries.

    triangles:   (T, 3, 3) float64 or float32, scene frame, metres (``Scene.triangle_soup()[0]``
                 or `scene_triangles`); float32 input is used without a float64 copy.
    object_ids:  (T,) int32 object index per triangle, or None (every triangle is object 0).

    Triangles with a NaN or infinite coordinate are left out (``skipped_nonfinite`` counts them);
    zero-area ones are kept in the numbering but can never be hit or touched
    (``skipped_degenerate``).  Triangle indices in every answer refer to the input order.
    Ray queries are thread-safe (the caster is read-only after construction); the contact queries
    reuse one scratch buffer, so give each thread its own caster for those.
    """

    def __init__(self, triangles: np.ndarray, object_ids: np.ndarray | None = None):
        tris = _as_triangles(triangles)
        count = int(tris.shape[0])
        if object_ids is None:
            runs = (np.zeros(1, np.int64), np.zeros(1, np.int32))
        else:
            ids = np.asarray(object_ids)
            if ids.shape != (count,):
                raise ValueError(f"object_ids must be ({count},), got shape {ids.shape}")
            runs = id_runs(ids.astype(np.int32, copy=False))
        built = build_bvh(tris)
        del tris
        self._adopt(built, count, runs)

    def _adopt(self, built, count: int, runs) -> None:
        """Take the built hierarchy ``built`` over ``count`` input triangles whose objects are
        the runs ``runs`` (`ObjectIds`)."""
        self._count = count
        self.skipped_nonfinite = built.skipped_nonfinite
        self.skipped_degenerate = built.skipped_degenerate
        bvh = built.bvh
        self.bvh = bvh
        self._set_runs(*runs)
        self._zero_ids = None        # `_unread_ids`, made on the first `cast`
        self._nb = bvh.nodes
        self._ni = bvh.nodes_i
        self._verts = bvh.vertices
        self._slots = bvh.slots
        self._depth = bvh.depth
        # The kernels' leading arguments, in one tuple: fewer attribute look-ups per call.
        self._tree = (self._nb, self._ni, self._verts, self._slots, self._depth)
        self._contacts = _contacts.ContactBuffer()

    @classmethod
    def from_scene(cls, scene, leave_out=None) -> "RayCaster":
        """A caster over every triangle of an `archwalk.scene.Scene`, in its scene frame: the
        caster `RayCaster(*scene_triangles(scene))` gives, built from the primitives' indexed
        vertices when they are float32 (a loaded scene's) without that soup of 36 bytes a
        triangle; the BVH then indexes the scene's own positions (`scene_vertices`: shared
        where they are one array, as a cached scene's are, else one copy of them).
        ``leave_out``: sorted rows of `scene_triangles` to leave out (door leaves);
        the caster then numbers the rest in their order, as ``RayCaster(tris[keep],
        obj_ids[keep])`` would, still without the soup."""
        prims = [(i, p) for i, p in scene.primitives() if p.triangle_count]
        if leave_out is not None and len(leave_out):
            prims = _without_rows(prims, np.asarray(leave_out, np.int64))
        runs = primitive_runs(prims)
        if not all(p.positions.dtype == np.float32 for _, p in prims):
            tris, _ = _soup(prims)
            caster = cls.__new__(cls)
            caster._adopt(build_bvh(_as_triangles(tris)), int(tris.shape[0]), runs)
            return caster
        count = sum(p.triangle_count for _, p in prims)
        caster = cls.__new__(cls)
        if count == 0:
            caster._adopt(build_bvh(np.zeros((0, 3, 3), np.float32)), 0, runs)
            return caster
        vertices, bases, shared = scene_vertices(prims)
        built = build_bvh_indexed(vertices, lambda: _indexed_parts(prims, vertices, bases),
                                  count, shared)
        caster._adopt(built, count, runs)
        return caster

    def _unread_ids(self) -> np.ndarray:
        """(T,) int32 zeros on an anonymous mapping of their own, made once: a page is made
        resident only when written, and nothing writes it, so the cast kernel's per-triangle
        argument costs no memory (`_sparse_empty`)."""
        if self._zero_ids is None:
            self._zero_ids = _sparse_empty((max(self._count, 1),), np.int32)
        return self._zero_ids

    # ------------------------------------------------------------------ bookkeeping
    @property
    def triangle_count(self) -> int:
        """Number of input triangles (including skipped ones)."""
        return self._count

    @property
    def hittable_count(self) -> int:
        """Triangles in the BVH (input minus non-finite and zero-area ones)."""
        return int(self._slots.shape[0])

    # ------------------------------------------------------------------ rays
    def cast(self, origin, direction, t_max: float = np.inf) -> Hit | None:
        """Nearest hit of the ray origin + t * unit(direction), 0 <= t <= t_max (metres), or
        None.  A zero or non-finite direction or origin never hits."""
        o = _as_point(origin, "origin")
        d = _as_point(direction, "direction")
        out = np.empty(9)
        # cast_one's object column reads a per-triangle id array, which the caster no longer
        # holds: it reads zeros from a mapping never written (no memory), and the object
        # comes from the runs.
        _batches.cast_one(self._nb, self._ni, self._verts, self._slots, self._unread_ids(),
                          self._depth, o, d, float(t_max), out)
        if out[1] < 0.0:
            return None
        tri = int(out[1])
        # Views of the fresh output buffer: no copies needed.
        return Hit(float(out[0]), out[5:8], tri, self.object_index(tri), out[2:5])

    def _t_max_array(self, t_max, n: int):
        """(per-ray limits (N,) or empty, scalar limit used when the array is empty)."""
        if type(t_max) is float or type(t_max) is int or np.isscalar(t_max):
            return _PER_RAY_NONE, float(t_max)
        arr = np.ascontiguousarray(np.asarray(t_max, dtype=np.float64).reshape(-1))
        if arr.shape[0] == 1:
            return _PER_RAY_NONE, float(arr[0])
        if arr.shape[0] != n:
            raise ValueError(f"t_max must be a scalar or ({n},), got shape {np.shape(t_max)}")
        return arr, 0.0

    def cast_batch(self, origins, directions, t_max=np.inf):
        """Nearest hits of N rays.  origins, directions (N, 3) (or (3,) for one ray), t_max
        scalar or (N,) metres.  Returns (distance (N,) float64, inf = miss; triangle (N,) int64,
        -1 = miss; normal (N, 3) float64 unit, facing against the ray, 0 on a miss)."""
        o = origins
        d = directions
        # Fast path, what the controller passes: (N, 3) C-contiguous float64 arrays (strides
        # (24, 8) say all of shape, layout and item size at once) and a float limit.  At 9 rays
        # the checks would otherwise cost a tenth of the query.
        if not (type(o) is np.ndarray and o.dtype is _F64 and o.strides == _ROWS3):
            o = _as_rays(origins, "origins")
        n = o.shape[0]
        if not (type(d) is np.ndarray and d.dtype is _F64 and d.strides == _ROWS3
                and d.shape[0] == n):
            d = _as_rays(directions, "directions", n)
        if type(t_max) is float:
            tm, t_all = _PER_RAY_NONE, t_max
        else:
            tm, t_all = self._t_max_array(t_max, n)
        out_t = np.empty(n, np.float64)
        out_tri = np.empty(n, np.int64)
        out_n = np.empty((n, 3), np.float64)
        if n <= _SERIAL_MAX and tm is _PER_RAY_NONE:
            _trace_query(self._nb, self._verts, self._slots, self._depth, o, d, t_all, out_t,
                         out_tri, out_n)
        elif n <= _SERIAL_MAX:
            _trace_rays(*self._tree, o, d, tm, t_all, _NO_ORDER, 0, n, out_t, out_tri, out_n)
        else:
            _batches.cast_rays_parallel(*self._tree, o, d, tm, t_all, _order(o, d), out_t,
                                        out_tri, out_n)
        return out_t, out_tri, out_n

    def occluded_batch(self, origins, directions, t_max=np.inf) -> np.ndarray:
        """Any-hit: (N,) bool, True where the ray hits something at 0 <= t <= t_max (metres)."""
        o = _as_rays(origins, "origins")
        d = _as_rays(directions, "directions", o.shape[0])
        n = o.shape[0]
        tm, t_all = self._t_max_array(t_max, n)
        out = np.empty(n, np.bool_)
        if n <= _SERIAL_MAX:
            _batches.occluded_rays(*self._tree, o, d, tm, t_all, _NO_ORDER, 0, n, out)
        else:
            _batches.occluded_parallel(*self._tree, o, d, tm, t_all, _order(o, d), out)
        return out

    # ------------------------------------------------------------------ contacts
    def capsule_contacts(self, a, b, radius: float):
        """Every triangle within ``radius`` metres of the segment ab (a capsule's core).

        Returns (triangle (K,) int64 input indices, closest point on the triangle (K, 3),
        closest point on the segment (K, 3), distance (K,) metres), all float64 scene frame,
        in increasing triangle order.  Distance 0 means the segment touches or crosses the
        triangle."""
        return self._contacts.query(self, np.asarray(a, np.float64), np.asarray(b, np.float64),
                                    float(radius))

    def sphere_contacts(self, centre, radius: float):
        """Every triangle within ``radius`` metres of ``centre``; same return as
        `capsule_contacts` (the segment points are all ``centre``)."""
        c = np.asarray(centre, np.float64)
        return self._contacts.query(self, c, c, float(radius))

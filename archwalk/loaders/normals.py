"""Vertex normals for meshes whose file gave none, with hard edges split (vectorised numpy).

Architecture is mostly flat walls, floors and ceilings meeting at right angles, plus a few
curved parts (columns, arches, handrails) tessellated finely.  Smoothing across a 90-degree
wall corner makes walls look like pillows; faceting a 64-segment column shows every facet.  So
each vertex is split into one copy per *smoothing group*: the faces around it whose normals lie
within the crease angle of each other share one normal (their mean weighted by the corner
angle, which unlike area weighting does not depend on how a facet was cut into triangles: a
cylinder's side normals come out exactly radial), faces beyond it get their own copy.

``DEFAULT_CREASE_DEG`` = 40 degrees: a 16-segment cylinder turns 22.5 degrees between facets
and an 8-segment one 45 degrees, so columns and arches of 16 segments or more are smooth, while
every wall/floor/ceiling corner (90 degrees), a typical roof ridge (2 x 30..45 degree pitch =
60..90 degrees between the faces) and a 45-degree chamfer stay crisp.  (Blender's "auto smooth"
default is 30 degrees; 40 keeps coarser CAD cylinders smooth too.)

Method (per corner, i.e. per triangle vertex): a corner's normal is the angle-weighted sum of the
face normals of all corners at the same vertex whose face normal is within the crease angle of
its own face's.  Corners at one vertex with the same resulting normal become one output vertex.
All pairs of corners at a vertex are compared, which costs sum(valence^2); vertices with more than
``MAX_PAIRWISE_VALENCE`` faces (fan centres of big polygons) group their corners by quantised
face direction instead, which is exact for flat fans and faceted for a high-valence cone apex.

Degenerate (zero-area) triangles have no direction: they add nothing to their neighbours and
their own corners get the vertex's plain angle-weighted normal, or +Y if that is zero too, so no
normal is ever NaN.

Two implementations of the corner pass and of `weld` give the same result (normals equal to
~3e-15, identical vertex splitting): the vectorised numpy code below, which is the reference, and
the numba kernels of `archwalk.loaders._normals_kernel` (about 13x faster; from
``THREADED_MIN_TRIANGLES`` triangles their split runs each pass on one thread per core, with the
same result bit for bit, `_on_threads`).  The kernels cost a
fixed ~1.1 s to import numba and load them from numba's disk cache, and 8-15 s to compile on
a cold cache (2-core machine, idle to busy), so `use_compiled` takes them only where that pays: from
``COMPILED_MIN_TRIANGLES`` triangles needing normals when they are cached (or already loaded in
this process: from ``COMPILED_LOADED_MIN_TRIANGLES``), from ``COMPILED_COLD_MIN_TRIANGLES`` when
they would have to compile first.  The viewer's warm-up process compiles them on a first start,
so later starts take the compiled path.  The glTF reader starts that fixed cost on a thread
as soon as it has parsed the file's JSON (`prefetch_compiled`), so that it runs beside the
reading of the accessors.
"""

from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np

DEFAULT_CREASE_DEG = 40.0
MAX_PAIRWISE_VALENCE = 48
_PAIR_CHUNK = 4_000_000  # corner pairs per vectorised batch (bounds memory to ~200 MB)
_FALLBACK = np.array([0.0, 1.0, 0.0])
_NO_CLASSES = np.zeros(0, dtype=np.int32)  # `_normals_kernel.split_normals` without a weld
_DEGENERATE_CHUNK = 65_536  # triangles per batch of `degenerate_count`
# Break-even points of the compiled path (see the module docstring; numpy costs ~2.5 µs and the
# kernels ~0.2 µs per triangle on a quiet machine): fixed cost / saving per triangle.
COMPILED_MIN_TRIANGLES = 400_000         # ~1.1 s (numba import + cache load) / 2.3 µs
COMPILED_LOADED_MIN_TRIANGLES = 20_000   # kernels already in this process: no fixed cost left
COMPILED_COLD_MIN_TRIANGLES = 8_000_000  # 8-15 s compile (busy machine) / 2.3 µs: 3.5-6.5 M
# The compiled split runs its passes in one part per core (up to 4) on as many threads for
# meshes from THREADED_MIN_TRIANGLES triangles; below it the 4-5 hand-overs per mesh (~35 µs
# each) would cost more than they save.  (The weld stays on one thread: cut into hash
# partitions it took 1.7x its CPU time.)
THREADED_MIN_TRIANGLES = 50_000
MAX_THREADS = 4


def default_threads() -> int:
    """The threads the compiled split uses by default: one per core this process may run on,
    at most ``MAX_THREADS``."""
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    return max(1, min(MAX_THREADS, cores))


_helpers_lock = threading.Lock()
_helpers: ThreadPoolExecutor | None = None


def _on_threads(calls) -> list:
    """The results of ``calls`` (functions of no arguments, numba kernels that release the
    interpreter lock), the first called on this thread and the others at the same time on
    helper threads.  Python threads rather than numba's ``parallel=True``: numba's default
    threading layer (workqueue; TBB is not installed here) aborts the process when two threads
    enter parallel code at once, and the loader calls this from its own threads."""
    global _helpers
    if len(calls) < 2:
        return [call() for call in calls]
    with _helpers_lock:
        if _helpers is None:
            _helpers = ThreadPoolExecutor(max_workers=MAX_THREADS - 1,
                                          thread_name_prefix="archwalk-normals")
        pool = _helpers
    futures = [pool.submit(call) for call in calls[1:]]
    try:
        first = calls[0]()
    finally:
        # the helpers write into the caller's arrays: none may outlive this call
        others = [future.result() for future in futures]
    return [first, *others]


def _parts(threads: int | None, n_triangles: int) -> int:
    """The parts (threads) the compiled passes use for a mesh of ``n_triangles``."""
    if n_triangles < THREADED_MIN_TRIANGLES:
        return 1
    return max(1, min(MAX_THREADS, default_threads() if threads is None else int(threads)))


def _kernel_module():
    """`archwalk.loaders._normals_kernel`, or None when numba cannot be imported."""
    try:
        import archwalk.loaders._normals_kernel as kernels
    except Exception:  # noqa: BLE001 - a broken numba install: the numpy path still works
        return None
    return kernels


_prefetch_lock = threading.Lock()
_prefetch_thread: threading.Thread | None = None


def prefetch_compiled(triangles: int) -> threading.Thread | None:
    """Start numba's import and the kernels' load (from numba's disk cache; compiling them
    only where `use_compiled` would) on a background thread, for a model about to be read
    whose meshes have about ``triangles`` triangles without normals: ~1.1 s that then overlap
    the reading instead of following it (`use_compiled` waits for the thread).  Returns the
    thread, or None where `use_compiled` would not take the kernels (judged, as there, without
    importing numba), where they are loaded already or a prefetch is still running."""
    global _prefetch_thread
    if triangles < COMPILED_MIN_TRIANGLES:
        return None
    if triangles < COMPILED_COLD_MIN_TRIANGLES and not _cache_index_seen():
        return None
    import sys

    with _prefetch_lock:
        if _prefetch_thread is not None and _prefetch_thread.is_alive():
            return None
        kernel_module = sys.modules.get("archwalk.loaders._normals_kernel")
        split = getattr(kernel_module, "split_normals", None)   # None while half imported
        if split is not None and split.signatures:
            return None
        # not a daemon: interpreter shutdown (an input error found while reading) waits for
        # the import instead of tearing it down half done
        _prefetch_thread = threading.Thread(target=_load_kernels, args=(triangles,),
                                            name="archwalk-numba-prefetch")
        _prefetch_thread.start()
        return _prefetch_thread


def _load_kernels(triangles: int) -> None:
    """`prefetch_compiled`'s thread: import the kernels and load them where cached (or where
    even compiling them pays, from ``COMPILED_COLD_MIN_TRIANGLES``)."""
    kernels = _kernel_module()
    if kernels is None:
        return
    if triangles < COMPILED_COLD_MIN_TRIANGLES and not kernels.kernels_cached():
        return
    try:
        kernels.compile_kernels()
    except Exception:  # noqa: BLE001 - the first real call meets the same problem and reports it
        pass


def _wait_for_prefetch() -> None:
    """Let a running `prefetch_compiled` thread finish: until then the kernel module may be in
    ``sys.modules`` half imported."""
    thread = _prefetch_thread
    if thread is not None and thread is not threading.current_thread():
        thread.join()


def use_compiled(triangles: int) -> bool:
    """Whether `compute_normals` / `weld_and_compute_normals` should use the compiled kernels
    for a scene with ``triangles`` triangles that need normals (thresholds in the module
    docstring).  Imports numba only for models big enough to possibly take that path."""
    if triangles < COMPILED_LOADED_MIN_TRIANGLES:
        return False
    _wait_for_prefetch()
    import sys

    kernel_module = sys.modules.get("archwalk.loaders._normals_kernel")
    if kernel_module is not None and kernel_module.split_normals.signatures:
        return True
    if triangles < COMPILED_MIN_TRIANGLES:
        return False
    if triangles >= COMPILED_COLD_MIN_TRIANGLES:
        return _kernel_module() is not None
    if not _cache_index_seen():
        return False       # cold for certain: not even numba's import (~0.45 s) is spent
    kernel_module = _kernel_module()
    return kernel_module is not None and kernel_module.kernels_cached()


def _cache_index_seen(pattern: str = "_normals_kernel.split_normals-*.nbi") -> bool:
    """Whether numba's disk cache may hold the kernels: an index file matching ``pattern`` (by
    default that of ``split_normals``) in one of the places numba writes it
    (``NUMBA_CACHE_DIR``, ``__pycache__`` beside the source, the user's cache folder).  A quick
    look without importing numba; `kernels_cached` decides."""
    import os
    from pathlib import Path

    override = os.environ.get("NUMBA_CACHE_DIR")
    if override:
        return any(Path(override).rglob(pattern))
    if any((Path(__file__).resolve().parent / "__pycache__").glob(pattern)):
        return True
    user_cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "numba"
    return user_cache.is_dir() and any(user_cache.rglob(pattern))


def face_normals(positions: np.ndarray, indices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(unit normals (M,3) float64, areas (M,) float64) of triangles, counter-clockwise front.

    Degenerate triangles get a zero normal and zero area.  ``positions`` in any frame/unit; the
    areas are in that unit squared.
    """
    p = np.asarray(positions, dtype=np.float64)
    tri = np.asarray(indices, dtype=np.int64)
    a, b, c = p[tri[:, 0]], p[tri[:, 1]], p[tri[:, 2]]
    e1, e2 = b - a, c - a
    cross = np.cross(e1, e2)
    length = np.linalg.norm(cross, axis=1)
    # Relative test: collinear float points give a tiny but non-zero cross product.
    scale = np.einsum("ij,ij->i", e1, e1) + np.einsum("ij,ij->i", e2, e2)
    good = length > 1e-12 * scale
    unit = np.zeros_like(cross)
    unit[good] = cross[good] / length[good, None]
    return unit, np.where(good, 0.5 * length, 0.0)


def corner_angles(positions: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """(M,3) float64 interior angle in radians at each triangle corner (0 where an edge has
    zero length)."""
    p = np.asarray(positions, dtype=np.float64)
    tri = np.asarray(indices, dtype=np.int64)
    a, b, c = p[tri[:, 0]], p[tri[:, 1]], p[tri[:, 2]]
    edges = (b - a, c - b, a - c)                      # edge k leaves corner k
    lengths = [np.sqrt(np.einsum("ij,ij->i", e, e)) for e in edges]
    out = np.empty((len(tri), 3))
    for k in range(3):
        # The angle at corner k lies between edge k and the reversed edge k-1.
        prev = (k + 2) % 3
        dot = -np.einsum("ij,ij->i", edges[k], edges[prev])
        ln = lengths[k] * lengths[prev]
        cos = np.divide(dot, ln, out=np.ones_like(dot), where=ln > 0)
        out[:, k] = np.arccos(np.clip(cos, -1.0, 1.0))
    return out


def degenerate_mask(positions: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """Boolean (M,) mask of zero-area triangles (collinear or repeated corners)."""
    return face_normals(positions, indices)[1] == 0.0


def degenerate_count(positions: np.ndarray, indices: np.ndarray, compiled: bool = False) -> int:
    """The number of zero-area triangles (as `degenerate_mask`); ``compiled``: with the numba
    kernel (the caller has decided, see `use_compiled`)."""
    kernels = _kernel_module() if compiled else None
    if kernels is not None:
        return int(kernels.degenerate_faces(np.ascontiguousarray(positions, dtype=np.float64),
                                            np.ascontiguousarray(indices, dtype=np.int64)))
    # The test of `face_normals` without its normals, in chunks that stay in the CPU's cache and
    # with the cross product written out (np.cross is slow): 3x faster on 500k triangles.
    p = np.asarray(positions, dtype=np.float64)
    tri = np.asarray(indices)
    count = 0
    for s in range(0, len(tri), _DEGENERATE_CHUNK):
        t = tri[s:s + _DEGENERATE_CHUNK]
        a = p[t[:, 0]]
        e1, e2 = p[t[:, 1]] - a, p[t[:, 2]] - a
        cx = e1[:, 1] * e2[:, 2] - e1[:, 2] * e2[:, 1]
        cy = e1[:, 2] * e2[:, 0] - e1[:, 0] * e2[:, 2]
        cz = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
        length = np.sqrt(cx * cx + cy * cy + cz * cz)
        scale = np.einsum("ij,ij->i", e1, e1) + np.einsum("ij,ij->i", e2, e2)
        count += int(np.count_nonzero(~(length > 1e-12 * scale)))
    return count


def smooth_vertex_normals(positions: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """Angle-weighted vertex normals without splitting, (N,3) float64 unit length; vertices that
    touch no non-degenerate triangle get +Y."""
    n = len(positions)
    unit, _ = face_normals(positions, indices)
    weighted = (unit[:, None, :] * corner_angles(positions, indices)[:, :, None]).reshape(-1, 3)
    corners = np.asarray(indices, dtype=np.int64).ravel()
    acc = np.stack(
        [np.bincount(corners, weights=weighted[:, k], minlength=n) for k in range(3)], axis=1)
    return _normalise_or(acc, np.broadcast_to(_FALLBACK, acc.shape))


def _normalise_or(vectors: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    length = np.sqrt(np.einsum("ij,ij->i", vectors, vectors))[:, None]
    ok = length > 1e-30
    out = np.array(np.broadcast_to(fallback, vectors.shape), dtype=np.float64)
    np.divide(vectors, length, out=out, where=ok)
    return out


def compute_normals(
    positions: np.ndarray,
    indices: np.ndarray,
    crease_angle_deg: float = DEFAULT_CREASE_DEG,
    uvs: np.ndarray | None = None,
    compiled: bool | None = None,
    threads: int | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray]:
    """Split vertices at hard edges and compute their normals.

    positions: (N,3) any float dtype, any frame (the result is in the same frame and dtype
               float64); indices: (M,3) integer, counter-clockwise front faces; uvs: (N,2) or None,
               carried over to the copies.
    Returns (positions (K,3) float64, normals (K,3) float64 unit, uvs (K,2) or None,
    indices (M,3) uint32) with K >= number of used vertices; triangle order is unchanged.
    ``compiled``: True for the numba kernels, False for the numpy reference, None to let
    `use_compiled` decide (the results are the same).  ``threads``: for the compiled path,
    how many threads run its passes (None: `default_threads`; meshes below
    ``THREADED_MIN_TRIANGLES`` use one); the results do not depend on it.
    """
    pos = np.ascontiguousarray(positions, dtype=np.float64)
    tri = np.ascontiguousarray(np.asarray(indices).reshape(-1, 3), dtype=np.int64)
    m = len(tri)
    if m == 0:
        empty_uv = None if uvs is None else np.zeros((0, 2), dtype=np.asarray(uvs).dtype)
        return np.zeros((0, 3)), np.zeros((0, 3)), empty_uv, np.zeros((0, 3), np.uint32)
    if tri.min() < 0 or tri.max() >= len(pos):
        raise ValueError("indices outside the vertex array")

    cos_crease = np.cos(np.radians(float(crease_angle_deg)))
    corner_vertex = tri.ravel()
    kernels = _kernel_module() if (use_compiled(m) if compiled is None else compiled) else None
    if kernels is not None and _fits_kernels(len(pos), m):
        first_vertex, out_pos, normal, corner_id, _ = _split_compiled(
            kernels, pos, tri, cos_crease, None, threads=threads)
        out_uv = None if uvs is None else np.asarray(uvs)[first_vertex]
        return out_pos, normal, out_uv, corner_id
    unit, _ = face_normals(pos, tri)
    corner_face = np.repeat(np.arange(m), 3)
    corner_normal, representative = _corner_normals(
        corner_vertex, unit[corner_face], corner_angles(pos, tri).ravel(), cos_crease)
    _repair_lost(corner_normal, corner_vertex, pos, tri)
    is_rep = representative == np.arange(3 * m)
    new_id = np.cumsum(is_rep) - 1
    first = np.flatnonzero(is_rep)
    corner_id = new_id[representative].astype(np.uint32)

    out_vertex = corner_vertex[first]
    out_uv = None if uvs is None else np.asarray(uvs)[out_vertex]
    return pos[out_vertex], corner_normal[first], out_uv, corner_id.reshape(m, 3)


def _repair_lost(corner_normal, corner_vertex, pos, tri) -> None:
    """Corners that found nothing (degenerate faces) take the vertex's plain smooth normal; such
    corners at one vertex were merged with each other, so they stay consistent."""
    lost = ~np.any(corner_normal != 0.0, axis=1)
    if np.any(lost):
        smooth = smooth_vertex_normals(pos, tri)
        corner_normal[lost] = smooth[corner_vertex[lost]]


def _fits_kernels(n_vertices: int, n_triangles: int) -> bool:
    """Whether the kernels' 32-bit corner slots and vertex rows can hold this mesh (3 x 715 M
    triangles; larger ones take the numpy path)."""
    return 3 * n_triangles < 2**31 and n_vertices < 2**31


class SplitWorkspace:
    """The compiled split's scratch arrays (~150 bytes per triangle), handed from one mesh of a
    scene to the next: first touching fresh memory (the kernel zeroing its pages) costs about
    as much as half of the split itself (docs/benchmarks.md).  One mesh at a time: the results
    `scene_normals` returns are copies, but a call overwrites the previous one's scratch
    (`split_budget.SplitBudget` hands them to the normalising threads)."""

    def __init__(self) -> None:
        self._arrays = None
        self._size = (0, 0, 0)

    @property
    def capacity_triangles(self) -> int:
        """The largest mesh (triangles) it holds without growing."""
        return self._size[1]

    def arrays(self, kernels, n_vertices: int, n_triangles: int, parts: int = 1) -> tuple:
        """The ``work`` tuple of `_normals_kernel.split_normals` (``parts`` = 1) or
        `split_in_parts` for this mesh (views of arrays grown to the largest mesh so far)."""
        if (self._arrays is None or n_vertices > self._size[0] or n_triangles > self._size[1]
                or parts > self._size[2]):
            self._size = (max(n_vertices, self._size[0]), max(n_triangles, self._size[1]),
                          max(parts, self._size[2]))
            self._arrays = None   # the old arrays go before the new ones are made
            self._arrays = kernels.split_work(*self._size)
        cursor, *per_corner = self._arrays
        nc = 3 * n_triangles
        # the cursor's rows are n_vertices long and C-contiguous, as the kernels expect
        cursor = cursor.reshape(-1)[:parts * n_vertices].reshape(parts, n_vertices)
        return (cursor, *(array[:nc] for array in per_corner))


def _split_compiled(kernels, pos, tri, cos_crease: float, vertex_class, workspace=None,
                    threads: int | None = None):
    """`compute_normals` by `_normals_kernel.split_normals` for pos (N,3) float64, tri (M,3)
    int64, vertex_class from `_weld_classes` or None: (first_vertex (K,) int64: the input
    vertex of each output vertex, its positions (K,3) float64 (pos[first_vertex]), normals
    (K,3) float64, indices (M,3) uint32, the number of zero-area triangles), views of
    ``workspace``'s arrays (a `SplitWorkspace`) if one is given.  ``threads``: as
    `compute_normals` (the results do not depend on it).
    Raises ValueError for an index outside pos."""
    welded = vertex_class is not None
    parts = _parts(threads, len(tri))
    work = (kernels.split_work(len(pos), len(tri), parts) if workspace is None
            else workspace.arrays(kernels, len(pos), len(tri), parts))
    args = (pos, tri, vertex_class if welded else _NO_CLASSES, welded, float(cos_crease),
            MAX_PAIRWISE_VALENCE, work)
    count, degenerate = (kernels.split_normals(*args) if parts == 1
                         else kernels.split_in_parts(*args, run=_on_threads))
    if count < 0:
        raise ValueError("indices outside the vertex array")
    corner_id = work[2].view(np.uint32).reshape(-1, 3)
    return work[3][:count], work[6][:count], work[4][:count], corner_id, int(degenerate)


def _weld_classes(kernels, positions, uvs):
    """(N,) int32: each vertex's first bit-identical vertex (position and uv, -0.0 = 0.0), or
    None when all are distinct."""
    columns = positions if uvs is None else np.hstack([positions, uvs])
    columns = np.ascontiguousarray(columns, dtype=np.float64)   # the kernel reads -0.0 as 0.0
    vertex_class = np.empty(len(columns), dtype=np.int32)
    distinct = kernels.weld_classes(columns.view(np.uint64), vertex_class,
                                    kernels.weld_table(len(columns)))
    return None if distinct == len(columns) else vertex_class


def weld(positions: np.ndarray, indices: np.ndarray, uvs: np.ndarray | None,
         compiled: bool = False):
    """Merge vertices with bit-identical position (and uv), so that triangle soups (STL, some
    PLY/OBJ exports) can be smoothed; `compute_normals` splits them again at hard edges.
    Returns (positions, indices int64 (M,3), uvs), the inputs themselves when no two vertices
    are equal.  The numpy path orders the merged vertices by their bytes, the compiled one
    (``compiled=True``) keeps their order of first occurrence; `compute_normals`' result does
    not depend on the vertex order."""
    kernels = _kernel_module() if compiled and len(positions) < 2**31 else None
    if kernels is not None:
        vertex_class = _weld_classes(kernels, positions, uvs)
        if vertex_class is None:
            return positions, indices, uvs
        is_first = vertex_class == np.arange(len(vertex_class))
        first = np.flatnonzero(is_first)
        new_id = (np.cumsum(is_first) - 1)[vertex_class]
        return positions[first], new_id[indices], None if uvs is None else uvs[first]
    columns = positions if uvs is None else np.hstack([positions, uvs])
    columns = np.ascontiguousarray(columns, dtype=np.float64) + 0.0  # -0.0 -> 0.0
    rows = columns.view(np.dtype((np.void, columns.dtype.itemsize * columns.shape[1]))).ravel()
    _, first, inverse = np.unique(rows, return_index=True, return_inverse=True)
    if len(first) == len(positions):
        return positions, indices, uvs
    new_indices = inverse.ravel()[indices]
    return positions[first], new_indices, None if uvs is None else uvs[first]


def weld_and_compute_normals(positions, indices, crease_angle_deg: float = DEFAULT_CREASE_DEG,
                             uvs=None, compiled: bool | None = None,
                             threads: int | None = None):
    """`weld`, then `compute_normals` (same arguments and result as the latter)."""
    return _weld_and_split(positions, indices, crease_angle_deg, uvs, compiled, None,
                           threads)[:4]


def scene_normals(positions, indices, crease_angle_deg: float = DEFAULT_CREASE_DEG,
                  uvs=None, compiled: bool | None = None,
                  workspace: SplitWorkspace | None = None, threads: int | None = None):
    """`weld_and_compute_normals` with the arrays a `Primitive` stores, and the zero-area
    triangles counted on the way: (positions (K,3) float32, normals (K,3) float32, uvs (K,2)
    float32 or None, indices (M,3) uint32, number of zero-area triangles as
    `degenerate_count`), all fresh arrays.  The float32 arrays are the float64 results
    rounded once.  ``workspace``: scratch kept between the meshes of a scene; ``threads`` as
    `compute_normals`."""
    pos, normal, out_uv, corner_id, degenerate = _weld_and_split(
        positions, indices, crease_angle_deg, uvs, compiled, workspace, threads)
    return (pos.astype(np.float32), normal.astype(np.float32),
            None if out_uv is None else out_uv.astype(np.float32),
            np.array(corner_id, dtype=np.uint32), degenerate)


def _weld_and_split(positions, indices, crease_angle_deg, uvs, compiled, workspace=None,
                    threads=None):
    """(`weld_and_compute_normals`' four arrays, number of zero-area triangles); the compiled
    path welds by vertex classes inside the split instead of rewriting the arrays."""
    tri = np.ascontiguousarray(np.asarray(indices).reshape(-1, 3), dtype=np.int64)
    if compiled is None:
        compiled = use_compiled(len(tri))
    kernels = _kernel_module() if compiled else None
    pos = np.ascontiguousarray(positions, dtype=np.float64)
    if kernels is None or not len(tri) or not _fits_kernels(len(pos), len(tri)):
        degenerate = degenerate_count(pos, tri, compiled=kernels is not None)
        welded, tri, uvs = weld(pos, tri, uvs, compiled=kernels is not None)
        return (*compute_normals(welded, tri, crease_angle_deg, uvs=uvs,
                                 compiled=kernels is not None, threads=threads), degenerate)
    vertex_class = _weld_classes(kernels, pos, uvs)
    cos_crease = np.cos(np.radians(float(crease_angle_deg)))
    first_vertex, out_pos, normal, corner_id, degenerate = _split_compiled(
        kernels, pos, tri, cos_crease, vertex_class, workspace, threads)
    out_uv = None if uvs is None else np.asarray(uvs)[first_vertex]
    return out_pos, normal, out_uv, corner_id, degenerate


def _corner_normals(corner_vertex, corner_fn, corner_weight, cos_crease):
    """For every corner: its smoothing-group normal (unit; zeros where the group has no area)
    and the index of the first corner at the same vertex with the same group (the corner whose
    copy of the vertex it shares)."""
    nc = len(corner_vertex)
    order = np.argsort(corner_vertex, kind="stable")
    sorted_vertex = corner_vertex[order]
    starts = np.flatnonzero(np.r_[True, sorted_vertex[1:] != sorted_vertex[:-1]])
    sizes = np.diff(np.r_[starts, nc])
    fn = corner_fn[order]
    weighted = fn * corner_weight[order, None]
    acc = np.zeros((nc, 3), dtype=np.float64)
    rep_sorted = np.arange(nc)

    # Vertices of equal valence k are processed together as (groups, k, k) matrices: the crease
    # mask times the weighted face normals is one batched matrix product, no gathers per pair.
    for k in np.unique(sizes[sizes <= MAX_PAIRWISE_VALENCE]):
        group_starts = starts[sizes == k]
        for batch in np.array_split(group_starts, max(1, len(group_starts) * k * k // _PAIR_CHUNK)):
            slots = batch[:, None] + np.arange(k)
            f = fn[slots]
            close = (f @ f.transpose(0, 2, 1)) > cos_crease
            acc[slots] = close.astype(np.float64) @ weighted[slots]
            # Corners with the same partner set share a vertex copy: compare the sets packed
            # into one integer each (k <= 48 bits fits in 8 bytes).
            packed = np.zeros((len(batch), k, 8), dtype=np.uint8)
            packed[:, :, : (k + 7) // 8] = np.packbits(close, axis=2)
            key = packed.view(np.uint64)[:, :, 0]
            rep_sorted[slots] = batch[:, None] + np.argmax(key[:, :, None] == key[:, None, :], axis=2)

    big = np.repeat(sizes > MAX_PAIRWISE_VALENCE, sizes)
    if np.any(big):
        # Fan centres: group by vertex and face direction quantised to about 1.5 degrees.
        rows = np.flatnonzero(big)
        keys = np.column_stack([sorted_vertex[rows], np.round(fn[rows] * 40.0).astype(np.int64)])
        _, first, group = np.unique(keys, axis=0, return_index=True, return_inverse=True)
        group = group.ravel()
        sums = np.stack([np.bincount(group, weights=weighted[rows, a]) for a in range(3)], axis=1)
        acc[rows] = sums[group]
        rep_sorted[rows] = rows[first[group]]

    normal = np.zeros_like(acc)
    normal[order] = _normalise_or(acc, np.zeros_like(acc))
    representative = np.empty(nc, dtype=np.int64)
    representative[order] = order[rep_sorted]
    return normal, representative

"""The OBJ reader's compiled path: the bulk lines and the corner weld through the numba kernels
of `archwalk.loaders._obj_kernel`, with the numpy code (`archwalk.loaders.obj_parse`,
`archwalk.loaders.obj._deduplicate`) taking over wherever a kernel meets input it does not
read itself, so results and error messages are the numpy code's.

The kernels make `archwalk.loaders.obj.read` about 3x faster (the 88 MB OBJ of 1.13 M
triangles with normals: 1.5 s against 4.7 s on a busy 2-core machine, ~36 ms saved per MB) but
cost a fixed ~1-1.5 s to import numba and load them from its disk cache (numba's first cache
load also imports scipy.linalg, for its BLAS check) and 16-33 s to compile on a cold cache, so
`use_compiled` takes them, by file size, from ``COMPILED_MIN_BYTES`` when they are cached (from
``COMPILED_NUMBA_DUE_MIN_BYTES`` for a file without normals, whose normals load numba anyway;
from ``COMPILED_LOADED_MIN_BYTES`` once loaded in this process) and from
``COMPILED_COLD_MIN_BYTES`` when they would have to compile first.  The viewer's warm-up process
compiles them (`archwalk.walk.warmup`), so later starts take the compiled path.
"""

from __future__ import annotations

import sys

import numpy as np

from archwalk.loaders import obj_parse
from archwalk.loaders.normals import _cache_index_seen

# Break-even points by file size (fixed cost / ~36 ms saved per MB of OBJ, see above).
MB = 1 << 20
COMPILED_MIN_BYTES = 40 * MB           # ~1-1.5 s: numba's import, its first cache load
COMPILED_NUMBA_DUE_MIN_BYTES = 16 * MB  # no 'vn': the normals kernels load numba anyway
COMPILED_LOADED_MIN_BYTES = 1 * MB     # kernels already in this process: no fixed cost left
COMPILED_COLD_MIN_BYTES = 1024 * MB    # 16-33 s compile (busy machine)
_MODULE = "archwalk.loaders._obj_kernel"
_SLOW_SHARE = 8  # more than one token in 8 left to numpy: numpy reads the whole kind


def _kernel_module():
    """`archwalk.loaders._obj_kernel`, or None when numba cannot be imported."""
    try:
        import archwalk.loaders._obj_kernel as kernels
    except Exception:  # noqa: BLE001 - a broken numba install: the numpy path still works
        return None
    return kernels


def has_normals(data: bytes) -> bool:
    """Whether an OBJ file's bytes hold a 'vn' line (a quick look, before any parsing)."""
    return data.startswith(b"vn ") or b"\nvn " in data or b"\nvn\t" in data


def use_compiled(data: bytes) -> bool:
    """Whether to read the OBJ file of these bytes through the kernels (thresholds in the
    module docstring; a file without 'vn' lines has its normals computed, by numba kernels too
    for a big model when those are cached).  Imports numba only where that may pay."""
    size_bytes = len(data)
    if size_bytes < COMPILED_LOADED_MIN_BYTES:
        return False
    loaded = sys.modules.get(_MODULE)
    if loaded is not None and loaded.weld_corners.signatures:
        return True
    if size_bytes < COMPILED_NUMBA_DUE_MIN_BYTES:
        return False
    if size_bytes < COMPILED_MIN_BYTES and (has_normals(data) or not _cache_index_seen()):
        return False
    if size_bytes >= COMPILED_COLD_MIN_BYTES:
        return _kernel_module() is not None
    if not _cache_index_seen("_obj_kernel.weld_corners-*.nbi"):
        return False       # cold for certain: not even numba's import is spent
    kernels = _kernel_module()
    return kernels is not None and kernels.kernels_cached()


def scan(kernels, data: bytes):
    """(text, starts, ends, kinds) as `obj_parse.prepare` and `obj_parse.classify` give them
    for plain text (then ``text`` is ``data`` itself and no line is continued), or None for
    text the numpy code must prepare (byte order mark, tabs, CR, continuations, control bytes,
    indented lines)."""
    if data.startswith(b"\xef\xbb\xbf"):
        return None
    ok, starts, ends, codes = kernels.scan_lines(np.frombuffer(data, dtype=np.uint8))
    if not ok:
        return None
    names = ("v", "vt", "vn", "f")
    kinds = {name: np.flatnonzero(codes == code) for code, name in enumerate(names)}
    kinds["other"] = np.flatnonzero(codes == kernels.KIND_OTHER)
    return data, starts, ends, kinds


def read_floats(kernels, text_arr, text: bytes, starts, ends, lines, prefix: int, want: int,
                least: int, what: str) -> np.ndarray:
    """As `obj_parse.parse_floats` over `obj_parse.gather` of the same lines (same result, same
    errors): (L, want) float64."""
    n_lines = len(lines)
    if n_lines == 0:
        return np.zeros((0, want), dtype=np.float64)
    out = np.zeros((n_lines, want), dtype=np.float64)
    counts = np.empty(n_lines, dtype=np.int64)
    capacity = max(1024, n_lines * want // _SLOW_SHARE)
    slow = [np.empty(capacity, dtype=np.int64) for _ in range(4)]
    n_slow = kernels.parse_float_lines(text_arr, starts, ends, lines, prefix, out, counts, *slow)
    ok = n_slow <= capacity and not np.any(counts < least)
    if ok and n_slow:
        ok = _read_slow_tokens(text, out, [s[:n_slow] for s in slow])
    if not ok:  # the numpy code reads it, or says what is wrong exactly as it always did
        arr, newlines, _ = obj_parse.gather(text, starts, ends, lines, prefix)
        return obj_parse.parse_floats(arr, newlines, lines, want, least, what)
    return out


def _read_slow_tokens(text: bytes, out: np.ndarray, slow) -> bool:
    """Read the tokens the kernel left (nan, inf, long mantissas, big exponents) with numpy's
    parser, as `obj_parse.parse_floats` does; False when numpy refuses one."""
    start, end, row, col = (s.tolist() for s in slow)
    joined = b" ".join(text[s:e] for s, e in zip(start, end))
    values = obj_parse._fromstring(joined, np.float64)
    if values is None or len(values) != len(start):
        return False
    keep = np.asarray(col) >= 0
    out[np.asarray(row)[keep], np.asarray(col)[keep]] = values[keep]
    return True


def read_faces(kernels, text_arr, text: bytes, starts, ends, face_lines, kinds, totals):
    """(vi, ti, ni, counts, corner_face) as `obj_parse.parse_faces` and
    `obj_parse.resolve_indices` give them (0-based, -1 where absent), or None when a face line
    is not plain well-formed corners in range (the numpy code then reads or refuses it)."""
    counts = kernels.count_face_corners(text_arr, starts, ends, face_lines)
    offsets = np.zeros(len(counts) + 1, dtype=np.int64)
    np.cumsum(counts, out=offsets[1:])
    n_corners = int(offsets[-1])
    before = [np.searchsorted(kinds[k], face_lines) for k in ("v", "vt", "vn")]
    vi, ti, ni, corner_face = (np.empty(n_corners, dtype=np.int64) for _ in range(4))
    bad = kernels.parse_face_lines(text_arr, starts, ends, face_lines, offsets, *before, *totals,
                                   vi, ti, ni, corner_face)
    if bad >= 0:
        return None
    return vi, ti, ni, counts, corner_face


def weld(kernels, flat, vi, ti, ni, tri_state, n_vertices: int):
    """As `obj._deduplicate`: yields (state, local (T, 3) vertex numbers, (N,) corner of each
    vertex's first use) for each state in increasing order."""
    corner_state = np.repeat(tri_state, 3)
    n_states = int(tri_state.max()) + 1 if len(tri_state) else 1
    local, first, offsets = kernels.weld_corners(vi[flat], ti[flat], ni[flat], corner_state,
                                                 n_vertices, n_states)
    tri_order = np.argsort(tri_state, kind="stable")
    sorted_state = tri_state[tri_order]
    local = local.reshape(-1, 3)
    for state in np.flatnonzero(np.diff(offsets)).tolist():
        t_lo, t_hi = np.searchsorted(sorted_state, [state, state + 1])
        yield state, local[tri_order[t_lo:t_hi]], flat[first[offsets[state]:offsets[state + 1]]]

"""The compiled (numba) form of the bulk of the OBJ reader: the numbers of 'v'/'vt'/'vn' lines,
the corners of 'f' lines and the (v, vt, vn) corner weld.  The numpy code of
`archwalk.loaders.obj_parse` and `archwalk.loaders.obj._deduplicate` stays the reference, the
path for anything unusual and the one taken where compiling would cost more than it saves
(`archwalk.loaders.obj_fast.use_compiled`).

Each kernel reads the ordinary, well-formed case straight from the file's bytes and says so when
it meets anything else (a malformed number or corner, an index out of range, a comment in the
middle of a number...): the caller then runs the numpy code, which gives the result or the error
message it always gave.  So every kernel only has to agree with the numpy code on input it
accepts:

* numbers: ``[+-]digits[.digits][(e|E)[+-]digits]`` (either digit run may be empty, not both)
  with at most 17 significant digits whose value fits in 53 bits and a decimal exponent within
  +-22 are read exactly (Clinger's fast path: the integer and the power of ten are exact doubles,
  so one IEEE multiplication or division gives the correctly rounded value, as strtod and
  Python's float() do); every other token (more digits, big exponents, 'nan', 'inf', garbage) is
  handed back by position for numpy's own parser.
* corners: ``v``, ``v/vt``, ``v//vn``, ``v/vt/vn`` with optional '-' and 1-15 digits per index,
  non-zero and in range.
* weld: corners counting-sorted by vertex, then each vertex's corners ordered by (state, vt, vn):
  the same numbering as the numpy code's sorts (by state, then v, vt, vn), first corner kept.

Every array argument is C-contiguous with the dtypes documented, so each kernel has one compiled
signature, the one `compile_kernels` compiles.
"""

from __future__ import annotations

import numpy as np
from numba import njit

SPACE, HASH, SLASH, MINUS, PLUS, DOT = 32, 35, 47, 45, 43, 46
_POW10 = np.array([10.0 ** k for k in range(23)])  # 1e0..1e22: each an exact double
_EXACT_MANTISSA = 2 ** 53
_INDEX_DIGITS = 15                                 # as obj_parse._is_int


KIND_V, KIND_VT, KIND_VN, KIND_F, KIND_SKIP, KIND_OTHER = 0, 1, 2, 3, 4, 5
_CONTROL = np.zeros(256, dtype=np.bool_)
_CONTROL[[i for i in range(32) if i not in (9, 10, 11, 12, 13, 27)]] = True
_CONTROL[127] = True
_REWRITTEN = np.zeros(256, dtype=np.bool_)  # bytes obj_parse.prepare would rewrite or act on
_REWRITTEN[[9, 11, 12, 13, 92]] = True      # \t \v \f \r (to blanks), '\\' (continuations)


@njit(cache=True)
def scan_lines(data):
    """Line ranges and kinds of plain text (uint8) that `obj_parse.prepare` would leave as it is:
    no control bytes, tabs, CR, FF, VT, backslashes, nor a line starting with a blank.  Returns
    (ok, starts (N,) int64, ends (N,) int64, kinds (N,) int8: KIND_*, as `obj_parse.classify`);
    ok False (and empty arrays) for any other text, which the numpy code then prepares."""
    n = data.shape[0]
    newlines = 0
    for i in range(n):
        c = data[i]
        if c == 10:
            newlines += 1
        elif _CONTROL[c] or _REWRITTEN[c]:
            empty = np.zeros(0, dtype=np.int64)
            return False, empty, empty, np.zeros(0, dtype=np.int8)
    count = newlines + 1
    if n > 0 and data[n - 1] == 10:
        count -= 1
    starts = np.empty(count, dtype=np.int64)
    ends = np.empty(count, dtype=np.int64)
    kinds = np.empty(count, dtype=np.int8)
    line = 0
    start = 0
    for i in range(n + 1):
        if i == n or data[i] == 10:
            if line < count:
                starts[line] = start
                ends[line] = i
                c0 = data[start] if start < n else 10
                c1 = data[start + 1] if start + 1 < n else 10
                c2 = data[start + 2] if start + 2 < n else 10
                if c0 == SPACE and start < n:
                    empty = np.zeros(0, dtype=np.int64)
                    return False, empty, empty, np.zeros(0, dtype=np.int8)
                kind = KIND_OTHER
                if c0 == 118 and c1 == SPACE:                    # "v "
                    kind = KIND_V
                elif c0 == 118 and c1 == 116 and c2 == SPACE:    # "vt "
                    kind = KIND_VT
                elif c0 == 118 and c1 == 110 and c2 == SPACE:    # "vn "
                    kind = KIND_VN
                elif c0 == 102 and c1 == SPACE:                  # "f "
                    kind = KIND_F
                elif c0 == 10 or c0 == HASH:
                    kind = KIND_SKIP
                kinds[line] = kind
            line += 1
            start = i + 1
    return True, starts, ends, kinds


@njit(cache=True, inline="always")
def _token_end(text, pos, end):
    while pos < end and text[pos] != SPACE and text[pos] != HASH:
        pos += 1
    return pos


@njit(cache=True)
def _fast_float(text, pos, end):
    """(ok, value) for the token text[pos:end]; ok False when it is not a plain decimal number
    that the fast path reads exactly."""
    negative = False
    c = text[pos]
    if c == MINUS or c == PLUS:
        negative = c == MINUS
        pos += 1
    mantissa = 0
    significant = 0
    exponent = 0
    digits = 0
    while pos < end and 48 <= text[pos] <= 57:
        d = text[pos] - 48
        if significant > 0 or d != 0:
            significant += 1
            if significant > 17:
                return False, 0.0
            mantissa = mantissa * 10 + d
        digits += 1
        pos += 1
    if pos < end and text[pos] == DOT:
        pos += 1
        while pos < end and 48 <= text[pos] <= 57:
            d = text[pos] - 48
            if significant > 0 or d != 0:
                significant += 1
                if significant > 17:
                    return False, 0.0
                mantissa = mantissa * 10 + d
            exponent -= 1
            digits += 1
            pos += 1
    if digits == 0:
        return False, 0.0
    if pos < end and (text[pos] == 101 or text[pos] == 69):  # e, E
        pos += 1
        exp_negative = False
        if pos < end and (text[pos] == MINUS or text[pos] == PLUS):
            exp_negative = text[pos] == MINUS
            pos += 1
        exp_digits = 0
        written = 0
        while pos < end and 48 <= text[pos] <= 57:
            written = written * 10 + (text[pos] - 48)
            exp_digits += 1
            if exp_digits > 4:
                return False, 0.0
            pos += 1
        if exp_digits == 0:
            return False, 0.0
        exponent += -written if exp_negative else written
    if pos != end:
        return False, 0.0
    if mantissa == 0:
        value = 0.0
    else:
        if mantissa > _EXACT_MANTISSA or exponent > 22 or exponent < -22:
            return False, 0.0
        value = float(mantissa)
        if exponent >= 0:
            value = value * _POW10[exponent]
        else:
            value = value / _POW10[-exponent]
    return True, -value if negative else value


@njit(cache=True)
def parse_float_lines(text, starts, ends, lines, prefix, out, counts, slow_start, slow_end,
                      slow_row, slow_col):
    """The numbers of the given lines of text (uint8): out (L, want) float64 gets the first
    ``want`` numbers of line ``lines[i]`` (its keyword of ``prefix`` bytes skipped, a '#' ends
    it), counts (L,) int64 how many numbers each line has.  Tokens the fast path cannot read
    are recorded (their byte range, and row/column of out, column -1 beyond ``want``) in the
    slow_* arrays (capacity S) and left for the caller; returns their number (> S: not all
    recorded)."""
    want = out.shape[1]
    capacity = slow_start.shape[0]
    n_slow = 0
    for i in range(lines.shape[0]):
        line = lines[i]
        pos = starts[line] + prefix
        end = ends[line]
        k = 0
        while True:
            while pos < end and text[pos] == SPACE:
                pos += 1
            if pos >= end or text[pos] == HASH:
                break
            token_end = _token_end(text, pos, end)
            ok, value = _fast_float(text, pos, token_end)
            if ok:
                if k < want:
                    out[i, k] = value
            else:
                if n_slow < capacity:
                    slow_start[n_slow] = pos
                    slow_end[n_slow] = token_end
                    slow_row[n_slow] = i
                    slow_col[n_slow] = k if k < want else -1
                n_slow += 1
            k += 1
            pos = token_end
        counts[i] = k
    return n_slow


@njit(cache=True)
def count_face_corners(text, starts, ends, lines):
    """Blank-separated tokens of each 'f' line (keyword skipped, a '#' ends the line): (F,)."""
    counts = np.zeros(lines.shape[0], dtype=np.int64)
    for i in range(lines.shape[0]):
        line = lines[i]
        pos = starts[line] + 1
        end = ends[line]
        k = 0
        while True:
            while pos < end and text[pos] == SPACE:
                pos += 1
            if pos >= end or text[pos] == HASH:
                break
            pos = _token_end(text, pos, end)
            k += 1
        counts[i] = k
    return counts


@njit(cache=True, inline="always")
def _index(text, pos, end):
    """(next position, written index; 0 when there is no well-formed non-zero index at pos)."""
    negative = False
    if pos < end and text[pos] == MINUS:
        negative = True
        pos += 1
    value = 0
    digits = 0
    while pos < end and 48 <= text[pos] <= 57:
        value = value * 10 + (text[pos] - 48)
        digits += 1
        pos += 1
    if digits == 0 or digits > _INDEX_DIGITS:
        return pos, 0
    return pos, -value if negative else value


@njit(cache=True, inline="always")
def _resolve(raw, before, total):
    """0-based index of a written one (1-based, or negative: relative to the ``before``
    elements defined before the line); -2 when out of range."""
    out = raw - 1 if raw > 0 else before + raw
    if out < 0 or out >= total:
        return -2
    return out


@njit(cache=True)
def parse_face_lines(text, starts, ends, lines, offsets, v_before, t_before, n_before,
                     n_v, n_t, n_n, vi, ti, ni, corner_face):
    """Fill vi, ti, ni (C,) int64 with each corner's 0-based indices (-1: field absent) and
    corner_face (C,) with its face; offsets (F+1,) int64: the first corner of each face;
    *_before (F,) int64: elements of each kind defined before the face's line; n_*: their
    totals.  Returns the face whose line is not all well-formed corners with indices in range
    (the caller's numpy code then explains it), or -1."""
    for i in range(lines.shape[0]):
        line = lines[i]
        pos = starts[line] + 1
        end = ends[line]
        c = offsets[i]
        if offsets[i + 1] == c:
            return i
        while True:
            while pos < end and text[pos] == SPACE:
                pos += 1
            if pos >= end or text[pos] == HASH:
                break
            token_end = _token_end(text, pos, end)
            pos, raw_v = _index(text, pos, token_end)
            raw_t = 0
            raw_n = 0
            if raw_v == 0:
                return i
            if pos < token_end:
                if text[pos] != SLASH:
                    return i
                pos += 1
                if pos < token_end and text[pos] == SLASH:
                    pos, raw_n = _index(text, pos + 1, token_end)
                    if raw_n == 0:
                        return i
                else:
                    pos, raw_t = _index(text, pos, token_end)
                    if raw_t == 0:
                        return i
                    if pos < token_end:
                        if text[pos] != SLASH:
                            return i
                        pos, raw_n = _index(text, pos + 1, token_end)
                        if raw_n == 0:
                            return i
                if pos != token_end:
                    return i
            v = _resolve(raw_v, v_before[i], n_v)
            t = _resolve(raw_t, t_before[i], n_t) if raw_t != 0 else -1
            n = _resolve(raw_n, n_before[i], n_n) if raw_n != 0 else -1
            if v == -2 or t == -2 or n == -2:
                return i
            vi[c] = v
            ti[c] = t
            ni[c] = n
            corner_face[c] = i
            c += 1
            pos = token_end
    return -1


@njit(cache=True, inline="always")
def _before(state, t, n, a, b):
    """Whether corner key a orders before key b (state, vt, vn)."""
    if state[a] != state[b]:
        return state[a] < state[b]
    if t[a] != t[b]:
        return t[a] < t[b]
    return n[a] < n[b]


@njit(cache=True)
def weld_corners(v, t, n, state, n_vertices, n_states):
    """Number the distinct (v, vt, vn) corners of each state from 0 in (v, vt, vn) order.

    v, t, n, state: (C,) int64 per corner (t, n: -1 when absent; v in [0, n_vertices), state in
    [0, n_states)).  Returns (local (C,) int64: each corner's vertex number within its state,
    first (K,) int64: the first corner of each vertex, grouped by state in state order,
    offsets (n_states+1,) int64: where each state's vertices start in first)."""
    nc = v.shape[0]
    start = np.zeros(n_vertices + 1, dtype=np.int64)
    for c in range(nc):
        start[v[c] + 1] += 1
    for k in range(n_vertices):
        start[k + 1] += start[k]
    fill = start[:-1].copy()
    order = np.empty(nc, dtype=np.int64)
    for c in range(nc):          # stable: each vertex's corners stay in corner order
        order[fill[v[c]]] = c
        fill[v[c]] += 1
    local = np.empty(nc, dtype=np.int64)
    next_id = np.zeros(n_states, dtype=np.int64)
    key_state = np.empty(nc, dtype=np.int64)
    key_id = np.empty(nc, dtype=np.int64)
    key_first = np.empty(nc, dtype=np.int64)
    n_keys = 0
    for vertex in range(n_vertices):
        a, b = start[vertex], start[vertex + 1]
        if b - a > 16:
            # long runs (fan centres): three stable sorts, least significant key first
            run = order[a:b]
            run = run[np.argsort(n[run], kind="mergesort")]
            run = run[np.argsort(t[run], kind="mergesort")]
            order[a:b] = run[np.argsort(state[run], kind="mergesort")]
        else:
            for j in range(a + 1, b):  # stable insertion sort
                c = order[j]
                m = j - 1
                while m >= a and _before(state, t, n, c, order[m]):
                    order[m + 1] = order[m]
                    m -= 1
                order[m + 1] = c
        previous = -1
        for j in range(a, b):
            c = order[j]
            if (previous < 0 or state[c] != state[previous] or t[c] != t[previous]
                    or n[c] != n[previous]):
                s = state[c]
                key_state[n_keys] = s
                key_id[n_keys] = next_id[s]
                key_first[n_keys] = c
                next_id[s] += 1
                n_keys += 1
            local[c] = next_id[state[c]] - 1
            previous = c
    offsets = np.zeros(n_states + 1, dtype=np.int64)
    for s in range(n_states):
        offsets[s + 1] = offsets[s] + next_id[s]
    first = np.empty(n_keys, dtype=np.int64)
    for k in range(n_keys):
        first[offsets[key_state[k]] + key_id[k]] = key_first[k]
    return local, first, offsets


_KERNELS = ("scan_lines", "parse_float_lines", "count_face_corners", "parse_face_lines",
            "weld_corners")


def compile_kernels() -> None:
    """Compile (or load from numba's disk cache) the kernels for the one signature that
    `archwalk.loaders.obj_fast` calls them with."""
    text = np.frombuffer(b"v 1 2 3\nf 1/1/1 -1//1 1\n", dtype=np.uint8)
    _, starts, ends, _ = scan_lines(text)
    one = np.array([0], dtype=np.int64)
    out = np.zeros((1, 3))
    counts = np.zeros(1, dtype=np.int64)
    slow = np.zeros(1, dtype=np.int64)
    parse_float_lines(text, starts, ends, one, 1, out, counts, slow, slow.copy(), slow.copy(),
                      slow.copy())
    faces = np.array([1], dtype=np.int64)
    corner_counts = count_face_corners(text, starts, ends, faces)
    offsets = np.array([0, int(corner_counts[0])], dtype=np.int64)
    corners = [np.zeros(int(corner_counts[0]), dtype=np.int64) for _ in range(4)]
    parse_face_lines(text, starts, ends, faces, offsets, counts + 1, counts + 1, counts + 1, 1, 1,
                     1, *corners)
    weld_corners(corners[0], corners[1], corners[2], corners[3] * 0, 1, 1)


def kernels_cached() -> bool:
    """True when every kernel has an entry in numba's disk cache for this CPU and their current
    source (so the first call loads instead of compiling); False when one has none or numba's
    cache cannot be inspected."""
    from archwalk.loaders.numba_cache import disk_cached

    return disk_cached(globals()[name] for name in _KERNELS)

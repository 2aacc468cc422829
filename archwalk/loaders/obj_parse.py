"""Vectorised parsing of the bulk of an OBJ file: the 'v', 'vt', 'vn' and 'f' lines.

The file is handled as bytes: line starts are found with numpy, lines are classified by their
first bytes, and each kind is parsed in one pass over a block that holds all lines of that kind
(numbers with ``np.fromstring``, face corners with a byte-level integer parser).  Only the few
other lines (o, g, usemtl, mtllib, ...) go through Python one by one.

Lines are numbered here as *logical* lines (after joining backslash continuations); `LineMap`
turns them into the physical line numbers an editor shows.
"""

from __future__ import annotations

import re
import warnings as _warnings

import numpy as np

SPACE, NEWLINE, HASH, SLASH = 32, 10, 35, 47


class ParseError(Exception):
    """A malformed line: ``line`` is the logical line index (0-based)."""

    def __init__(self, line: int, message: str):
        super().__init__(message)
        self.line = line
        self.message = message


class LineMap:
    """Logical line index (0-based, continuations joined) -> physical line number (1-based)."""

    def __init__(self, continued_lines: np.ndarray):
        self._continued = np.sort(np.asarray(continued_lines, dtype=np.int64))

    def physical(self, logical: int) -> int:
        return int(logical) + 1 + int(np.searchsorted(self._continued, logical, side="left"))


_CONTROL = np.zeros(256, dtype=bool)
_CONTROL[[i for i in range(32) if i not in (9, 10, 11, 12, 13, 27)]] = True
_CONTROL[127] = True
_CONTROL_BYTES = bytes(np.flatnonzero(_CONTROL).tolist())
_WS_TABLE = bytes.maketrans(b"\t\r\f\v", b"    ")


def prepare(data: bytes) -> tuple[bytes, np.ndarray, np.ndarray, LineMap]:
    """Normalise whitespace and split into lines.

    Returns (text, starts, ends, line_map): ``text`` with tabs/CR as spaces, continuations
    joined and leading blanks removed; ``starts``/``ends`` the byte range of every logical line.
    Raises ParseError for binary data.
    """
    if data.startswith(b"\xef\xbb\xbf"):
        data = b"   " + data[3:]  # a UTF-8 byte order mark (Windows tools): same length
    if len(data.translate(None, _CONTROL_BYTES)) != len(data):
        arr = np.frombuffer(data, dtype=np.uint8)
        bad = int(np.flatnonzero(_CONTROL[arr])[0])
        line = data.count(b"\n", 0, bad)
        raise ParseError(line, f"binary data (byte 0x{arr[bad]:02x}): not a text OBJ file")
    if b"\n" not in data and b"\r" in data:
        data = data.replace(b"\r", b"\n")  # classic Mac line ends
    data = data.translate(_WS_TABLE)
    continued = np.zeros(0, dtype=np.int64)
    if b"\\" in data:
        # Join "\\\n" continuations with same-length blanks, remembering which logical lines
        # swallowed a newline so error messages still name the editor's line.
        positions = [m.start() for m in re.finditer(rb"\\ *\n", data)]
        if positions:
            data = re.sub(rb"\\ *\n", lambda m: b" " * len(m.group()), data)
            nl = np.flatnonzero(np.frombuffer(data, np.uint8) == NEWLINE)
            continued = np.searchsorted(nl, np.array(positions))
    starts, ends = _split_lines(data)
    if len(starts) and np.any(np.frombuffer(data, np.uint8)[starts[starts < len(data)]] == SPACE):
        data = re.sub(rb"(?m)^ +", b"", data)  # leading blanks; the line count is unchanged
        starts, ends = _split_lines(data)
    return data, starts, ends, LineMap(continued)


def _split_lines(data: bytes) -> tuple[np.ndarray, np.ndarray]:
    nl = np.flatnonzero(np.frombuffer(data, np.uint8) == NEWLINE)
    starts = np.concatenate([[0], nl + 1]).astype(np.int64)
    ends = np.concatenate([nl, [len(data)]]).astype(np.int64)
    if len(data) and data.endswith(b"\n"):
        starts, ends = starts[:-1], ends[:-1]
    return starts, ends


def classify(data: bytes, starts: np.ndarray) -> dict[str, np.ndarray]:
    """Logical line indices of each kind: 'v', 'vt', 'vn', 'f', 'skip' (blank, comment) and
    'other' (everything parsed one by one)."""
    padded = np.frombuffer(data + b"\n\n\n", dtype=np.uint8)
    c0, c1, c2 = padded[starts], padded[starts + 1], padded[starts + 2]
    is_v = (c0 == ord("v")) & (c1 == SPACE)
    is_vt = (c0 == ord("v")) & (c1 == ord("t")) & (c2 == SPACE)
    is_vn = (c0 == ord("v")) & (c1 == ord("n")) & (c2 == SPACE)
    is_f = (c0 == ord("f")) & (c1 == SPACE)
    skip = (c0 == NEWLINE) | (c0 == HASH) | ((c0 == SPACE) & (c1 == NEWLINE))
    other = ~(is_v | is_vt | is_vn | is_f | skip)
    return {k: np.flatnonzero(m) for k, m in
            (("v", is_v), ("vt", is_vt), ("vn", is_vn), ("f", is_f), ("other", other))}


def gather(data: bytes, starts: np.ndarray, ends: np.ndarray, lines: np.ndarray, prefix: int):
    """One block holding the given lines joined by newlines, their keyword blanked.

    Returns (block as a writable uint8 array, newline positions in it (one per line end),
    the logical line index of each block line).  Consecutive lines are copied as one slice.
    """
    if len(lines) == 0:
        return np.zeros(0, np.uint8), np.zeros(0, np.int64), lines
    breaks = np.flatnonzero(np.diff(lines) != 1) + 1
    run_first = np.concatenate([[0], breaks])
    run_last = np.concatenate([breaks, [len(lines)]]) - 1
    s_first = starts[lines[run_first]]
    e_last = ends[lines[run_last]]
    block = bytearray(b"\n".join(data[s:e] for s, e in zip(s_first.tolist(), e_last.tolist())))
    block += b"\n"
    arr = np.frombuffer(block, dtype=np.uint8)
    run_offset = np.concatenate([[0], np.cumsum(e_last - s_first + 1)[:-1]])
    run_of_line = np.repeat(np.arange(len(run_first)), run_last - run_first + 1)
    line_start = starts[lines] - s_first[run_of_line] + run_offset[run_of_line]
    for k in range(prefix):
        arr[line_start + k] = SPACE
    newlines = np.flatnonzero(arr == NEWLINE)
    if HASH in block:
        _blank_comments(arr, newlines)
    return arr, newlines, lines


def _blank_comments(arr: np.ndarray, newlines: np.ndarray) -> None:
    """Trailing '# ...' comments on data lines become blanks."""
    for pos in np.flatnonzero(arr == HASH):
        if arr[pos] != HASH:
            continue  # already blanked as part of an earlier comment on the same line
        end = newlines[np.searchsorted(newlines, pos)]
        arr[pos:end] = SPACE


def parse_floats(arr: np.ndarray, newlines: np.ndarray, lines: np.ndarray, want: int,
                 least: int, what: str) -> np.ndarray:
    """The first ``want`` numbers of each block line as (L, want) float64; a line with fewer
    than ``least`` numbers is an error, missing ones up to ``want`` are 0."""
    n_lines = len(lines)
    if n_lines == 0:
        return np.zeros((0, want), dtype=np.float64)
    ws = (arr == SPACE) | (arr == NEWLINE)
    token_start = np.flatnonzero(~ws & np.concatenate([[True], ws[:-1]]))
    line_of_token = np.searchsorted(newlines, token_start)
    counts = np.bincount(line_of_token, minlength=n_lines)
    values = _fromstring(arr.tobytes(), np.float64) if len(token_start) else np.zeros(0)
    if values is None or len(values) != len(token_start):
        # numpy stops (older versions) or raises (newer) at the first bad token: find it.
        bad = _first_bad_float(arr, token_start)
        line = lines[line_of_token[bad]]
        raise ParseError(int(line), f"'{_token_at(arr, token_start[bad])}' is not a number "
                                    f"in a '{what}' line")
    short = np.flatnonzero(counts < least)
    if len(short):
        raise ParseError(int(lines[short[0]]), f"'{what}' needs at least {least} numbers, "
                                               f"has {int(counts[short[0]])}")
    if np.all(counts == want):
        return values.reshape(n_lines, want)
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    out = np.zeros((n_lines, want), dtype=np.float64)
    for k in range(want):
        has = counts > k
        out[has, k] = values[first[has] + k]
    return out


def _fromstring(text: bytes, dtype) -> np.ndarray | None:
    """All blank-separated numbers of ``text`` (numpy's C parser), or None on a bad token."""
    with _warnings.catch_warnings():
        _warnings.simplefilter("ignore")  # numpy < 2: "could not be read to its end"
        try:
            return np.fromstring(text, dtype=dtype, sep=" ")
        except ValueError:
            return None


def _token_at(arr: np.ndarray, pos: int) -> str:
    end = pos
    while end < len(arr) and arr[end] not in (SPACE, NEWLINE) and end - pos < 40:
        end += 1
    return bytes(arr[pos:end]).decode("utf-8", errors="replace")


def _first_bad_float(arr: np.ndarray, token_start: np.ndarray) -> int:
    """Index of the first token Python's float() refuses (numpy's parser and Python's differ
    only in corner cases; then the first token is blamed)."""
    for i, pos in enumerate(token_start.tolist()):
        try:
            float(_token_at(arr, pos))
        except ValueError:
            return i
    return 0


_FACE_CHARS = b"0123456789-+/ \n"


def parse_faces(arr: np.ndarray, newlines: np.ndarray, lines: np.ndarray):
    """Parse face corners ``v``, ``v/vt``, ``v//vn``, ``v/vt/vn`` from a block of 'f' lines.

    Returns (v, vt, vn, counts, corner_face): per corner int64 indices as written (1-based or
    negative; 0 where the field is absent), corners per face (F,), and each corner's face.
    """
    n_faces = len(lines)
    empty = np.zeros(0, np.int64)
    if n_faces == 0:
        return empty, empty, empty, np.zeros(0, np.int64), empty
    raw = arr.tobytes()
    if raw.translate(None, _FACE_CHARS) or b" /" in raw or b"\n/" in raw or b"///" in raw:
        _explain_bad_faces(arr, newlines, lines)
    # numpy's C parser reads every number once '/' is a blank, and refuses anything that is not
    # a well-formed integer ("3-1", "--2", a lone "-"); absent fields simply give no number.
    double_slashes = raw.count(b"//")
    text = raw.replace(b"/", b" ")
    values = _fromstring(text, np.int64)
    blank = np.frombuffer(text, dtype=np.uint8) <= SPACE
    del text, raw
    starts_mask = np.empty(len(arr), dtype=bool)
    starts_mask[0] = False  # every line starts with its blanked keyword
    np.greater(blank[:-1], blank[1:], out=starts_mask[1:])
    del blank
    num_start = np.flatnonzero(starts_mask)
    del starts_mask
    if values is None or len(values) != len(num_start):
        _explain_bad_faces(arr, newlines, lines)

    before = arr[num_start - 1]
    zero = np.flatnonzero(values == 0)
    uniform = _uniform_layout(before, double_slashes, len(values))
    if uniform is not None:
        # The common case (every corner written the same way): no per-number bookkeeping.
        per_corner, fields = uniform
        table = values.reshape(-1, per_corner)
        corner_start = num_start[::per_corner]
        corner_face = np.searchsorted(newlines, corner_start)
        if len(zero):
            raise ParseError(int(lines[corner_face[zero[0] // per_corner]]),
                             "face index 0 is invalid (OBJ indices start at 1)")
        out = [table[:, fields.index(k)] if k in fields else np.zeros(len(table), np.int64)
               for k in range(3)]
        counts = np.bincount(corner_face, minlength=n_faces).astype(np.int64)
        return out[0], out[1], out[2], counts, corner_face

    # A number right after a blank starts a corner (every corner starts with its vertex index,
    # checked above); after '/' it is the next field, after '//' the one after next.
    new_corner = before <= SPACE
    slash1 = before == SLASH
    gap = slash1.astype(np.int64) + (slash1 & (arr[num_start - 2] == SLASH))
    running = np.cumsum(gap)
    field = running - np.maximum.accumulate(np.where(new_corner, running, 0))
    corner_of_num = np.cumsum(new_corner) - 1
    corner_start = num_start[new_corner]
    corner_face = np.searchsorted(newlines, corner_start)
    counts = np.bincount(corner_face, minlength=n_faces).astype(np.int64)
    if np.any(field > 2):
        at = int(np.flatnonzero(field > 2)[0])
        raise ParseError(int(lines[corner_face[corner_of_num[at]]]),
                         f"'{_token_at(arr, int(corner_start[corner_of_num[at]]))}' has more "
                         "than three '/' fields")
    if len(zero):
        raise ParseError(int(lines[corner_face[corner_of_num[zero[0]]]]),
                         "face index 0 is invalid (OBJ indices start at 1)")
    out = [np.zeros(len(corner_start), dtype=np.int64) for _ in range(3)]
    for k in range(3):
        sel = field == k
        out[k][corner_of_num[sel]] = values[sel]
    return out[0], out[1], out[2], counts, corner_face


def _uniform_layout(before: np.ndarray, double_slashes: int, n_numbers: int):
    """(numbers per corner, their fields) when every corner has the same form — v, v/vt,
    v//vn or v/vt/vn — judged from the byte before each number; None otherwise.

    Each corner starts with a number after a blank; if every m-th number (and only those)
    follows a blank and the others follow '/', every corner holds exactly m numbers.
    """
    for per_corner in (3, 1, 2):
        if n_numbers == 0 or n_numbers % per_corner:
            continue
        table = before.reshape(-1, per_corner)
        if not np.all(table[:, 0] <= SPACE) or not np.all(table[:, 1:] == SLASH):
            continue
        corners = n_numbers // per_corner
        if per_corner == 1:
            return 1, (0,)
        if per_corner == 3:
            if double_slashes == 0:  # else "1//2/3" hides an empty field: the slow path says so
                return 3, (0, 1, 2)
            continue
        # "a//b" holds one '//' and "a/b" none ('///' was refused): all or none of them.
        if double_slashes == corners:
            return 2, (0, 2)
        if double_slashes == 0:
            return 2, (0, 1)
    return None


def _explain_bad_faces(arr: np.ndarray, newlines: np.ndarray, lines: np.ndarray) -> None:
    """Raise ParseError for the first malformed corner in a block of 'f' lines (slow: only
    called when the fast parser has refused the block)."""
    text = arr.tobytes()
    for i, start in enumerate(np.concatenate([[0], newlines[:-1] + 1]).tolist()):
        line = text[start:int(newlines[i])].decode("utf-8", errors="replace")
        for corner in line.split():
            fields = corner.split("/")
            if len(fields) > 3:
                raise ParseError(int(lines[i]), f"'{corner[:40]}' has more than three '/' fields")
            if not fields[0]:
                raise ParseError(int(lines[i]), f"'{corner[:40]}' has no vertex index")
            for f in fields:
                if f and not _is_int(f):
                    raise ParseError(int(lines[i]), f"'{corner[:40]}' is not a face corner "
                                                    "(expected v, v/vt, v//vn or v/vt/vn)")
    raise ParseError(int(lines[-1]), "face corners could not be read")


def _is_int(token: str) -> bool:
    body = token[1:] if token[:1] in "+-" else token
    return body.isdigit() and body.isascii() and len(body) <= 15


def resolve_indices(raw: np.ndarray, defined_before: np.ndarray, total: int, corner_face,
                    face_lines: np.ndarray, noun: str) -> np.ndarray:
    """1-based / negative (relative) OBJ indices -> 0-based; 0 (absent) -> -1.

    defined_before: per face, how many elements of this kind precede its line (negative indices
    count back from there).  Positive indices may point forward (all of the file is read first).
    """
    before = defined_before[corner_face]
    out = np.where(raw > 0, raw - 1, np.where(raw < 0, before + raw, -1))
    bad_pos = (raw > 0) & (out >= total)
    bad_neg = (raw < 0) & (out < 0)
    bad = np.flatnonzero(bad_pos | bad_neg)
    if len(bad):
        c = int(bad[0])
        limit = total if raw[c] > 0 else int(before[c])
        raise ParseError(int(face_lines[corner_face[c]]),
                         f"face index {int(raw[c])} is out of range ({limit} {noun})")
    return out

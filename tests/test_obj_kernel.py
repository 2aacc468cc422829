"""The OBJ reader's compiled kernels (archwalk.loaders._obj_kernel, archwalk.loaders.obj_fast):
numbers against Python's float(), corners and the weld against hand-worked OBJ files, and the
whole reader against its numpy path (results and error messages)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("numba")

from archwalk.errors import InputError  # noqa: E402
from archwalk.loaders import _obj_kernel as kernels  # noqa: E402
from archwalk.loaders import obj, obj_fast  # noqa: E402


def _lines(text: bytes):
    ok, starts, ends, codes = kernels.scan_lines(np.frombuffer(text, dtype=np.uint8))
    assert ok
    return starts, ends, codes


def _kernel_floats(tokens: list[str]):
    """Each token through `parse_float_lines` on its own 'v' line: (value or None when the fast
    path leaves it to numpy)."""
    text = "".join(f"v {t}\n" for t in tokens).encode()
    starts, ends, _ = _lines(text)
    lines = np.arange(len(tokens), dtype=np.int64)
    out = np.full((len(tokens), 1), 7.0)
    counts = np.zeros(len(tokens), dtype=np.int64)
    slow = [np.zeros(len(tokens), dtype=np.int64) for _ in range(4)]
    n_slow = kernels.parse_float_lines(np.frombuffer(text, np.uint8), starts, ends, lines, 1, out,
                                       counts, *slow)
    assert np.all(counts == 1)
    left = set(slow[2][:n_slow].tolist())
    return [None if i in left else float(out[i, 0]) for i in range(len(tokens))]


def _bits(x: float) -> int:
    return int(np.float64(x).view(np.uint64))


def _random_numbers(rng, count: int) -> list[str]:
    out = []
    for _ in range(count):
        sign = rng.choice(["", "-", "+"])
        whole = "".join(rng.choice(list("0123456789"), rng.integers(0, 9)))
        frac = "".join(rng.choice(list("0123456789"), rng.integers(0, 12)))
        body = f"{whole}.{frac}" if rng.random() < 0.8 else whole
        if body.endswith(".") and rng.random() < 0.5:
            body = body[:-1]
        if body in ("", "."):
            body = "0" if rng.random() < 0.5 else ".5"
        if rng.random() < 0.3:
            body += rng.choice(["e", "E"]) + rng.choice(["", "-", "+"]) + str(rng.integers(0, 40))
        out.append(sign + body)
    return out


def test_fast_numbers_are_pythons_float_bit_for_bit():
    fixed = ["1.", ".5", "1e-3", "-0", "-0.0", "+0", "0e0", "1E22", "1e-22", "9007199254740992",
             "4.20000", "-5.22000", "123456.789012", "0.000001", "-.25e+2", "3.14159265358979",
             "17.000000000000000", "1e23", "2.5e-300", "1e400", "-1e-400",
             "12345678901234567890", "0.1234567890123456789"]
    tokens = fixed + _random_numbers(np.random.default_rng(20), 5000)
    values = _kernel_floats(tokens)
    fast = 0
    for token, value in zip(tokens, values):
        if value is not None:
            fast += 1
            assert _bits(value) == _bits(float(token)), token
    # the ordinary forms take the fast path; the rest is left to numpy's parser
    assert all(v is not None for v in values[:16]), list(zip(fixed, values))
    assert all(v is None for v in values[16:23])   # over 53 bits or beyond 1e+-22
    assert fast > 3500


def test_read_floats_matches_numpy_fromstring_including_nan_inf_and_long_numbers():
    rng = np.random.default_rng(3)
    tokens = _random_numbers(rng, 3000) + ["nan", "-inf", "inf", "NaN", "Infinity", "1e400",
                                           "-1e-400", "0.12345678901234567890123", "1e-5000"]
    rng.shuffle(tokens)
    rows = [tokens[i:i + 3] for i in range(0, len(tokens) - 2, 3)]
    text = "".join("v " + " ".join(r) + "\n" for r in rows).encode()
    starts, ends, codes = _lines(text)
    lines = np.flatnonzero(codes == kernels.KIND_V)
    got = obj_fast.read_floats(kernels, np.frombuffer(text, np.uint8), text, starts, ends, lines,
                               1, 3, 3, "v")
    reference = np.array([[float(t) for t in r] for r in rows])
    numpy_parse = np.fromstring(b" ".join(" ".join(r).encode() for r in rows), sep=" ")
    assert got.shape == reference.shape
    finite = ~np.isnan(reference)
    assert np.array_equal(np.isnan(got), ~finite)
    assert np.array_equal(got[finite].view(np.uint64), reference[finite].view(np.uint64))
    assert np.array_equal(got.reshape(-1), numpy_parse, equal_nan=True)
    assert np.isnan(got).sum() == 2 and np.isinf(got).sum() == 4


def _write(tmp_path, text: str, name: str = "m.obj") -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


HAND_OBJ = """o a
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
vn 0 0 1
vn 0 0 -1
vt 0 0
vt 1 1
f 1//1 2//1 3//1
f 1//1 3//1 4//1 # comment
f 3//2 2//2 1//2
usemtl m
f 4/2/1 -3/1/2 -2/2/1
"""


def test_weld_numbers_corners_by_vertex_and_keeps_states_apart(tmp_path):
    raw = obj.read(_write(tmp_path, HAND_OBJ), compiled=True)
    prims = raw.objects[0].primitives
    assert len(prims) == 2
    # state 1 (no material): corners (v, vn) 1/1 2/1 3/1 4/1 3/2 2/2 1/2 numbered in (v, vn)
    # order: (0,0)=0 (0,1)=1 (1,0)=2 (1,1)=3 (2,0)=4 (2,1)=5 (3,0)=6
    first = prims[0]
    assert first.indices.tolist() == [[0, 2, 4], [0, 4, 6], [5, 3, 1]]
    assert first.positions.tolist() == [[0, 0, 0], [0, 0, 0], [1, 0, 0], [1, 0, 0], [1, 1, 0],
                                        [1, 1, 0], [0, 1, 0]]
    assert first.normals[:, 2].tolist() == [1, -1, 1, -1, 1, -1, 1]
    assert first.uvs is None
    # state 2 ('m'): v 4, -3 and -2 count back from the 4 vertices before the line: 1, 2
    second = prims[1]
    assert second.positions.tolist() == [[1, 0, 0], [1, 1, 0], [0, 1, 0]]
    assert second.indices.tolist() == [[2, 0, 1]]
    assert second.uvs.tolist() == [[0.0, 1.0], [1.0, 0.0], [1.0, 0.0]]   # v' = 1 - v
    assert second.normals[:, 2].tolist() == [-1, 1, 1]


def test_face_kernel_reads_every_corner_form_and_negative_indices():
    text = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvn 0 0 1\nf 1 2/1 3//1 -1/-2/-1  #x\n"
    starts, ends, codes = _lines(text)
    kinds = {name: np.flatnonzero(codes == k) for k, name in enumerate(("v", "vt", "vn", "f"))}
    got = obj_fast.read_faces(kernels, np.frombuffer(text, np.uint8), text, starts, ends,
                              kinds["f"], kinds, [3, 2, 1])
    vi, ti, ni, counts, corner_face = got
    assert vi.tolist() == [0, 1, 2, 2]
    assert ti.tolist() == [-1, 0, -1, 0]
    assert ni.tolist() == [-1, -1, 0, 0]
    assert counts.tolist() == [4] and corner_face.tolist() == [0, 0, 0, 0]


@pytest.mark.parametrize("face", ["f 1 2 0", "f 1 2 4", "f 1 2 +3", "f 1 2 3/", "f 1 2 3//",
                                  "f 1 2 3/1/1/1", "f 1 2 x", "f 1 2 -4", "f 1 2 3/5",
                                  "f 1 2 1234567890123456", "f  "])
def test_face_kernel_hands_anything_unusual_back(face):
    text = f"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\n{face}\n".encode()
    starts, ends, codes = _lines(text)
    kinds = {name: np.flatnonzero(codes == k) for k, name in enumerate(("v", "vt", "vn", "f"))}
    assert obj_fast.read_faces(kernels, np.frombuffer(text, np.uint8), text, starts, ends,
                               kinds["f"], kinds, [3, 1, 0]) is None


def test_scan_lines_refuses_what_prepare_rewrites():
    for text in (b"v 1 2 3\r\n", b"v\t1 2 3\n", b" v 1 2 3\n", b"v 1 2 \\\n3\n", b"v 1\x00\n"):
        ok, *_ = kernels.scan_lines(np.frombuffer(text, dtype=np.uint8))
        assert not ok, text
    text = b"v 1 2 3\nvt 0 0\nvn 0 0 1\nf 1 1 1\n# c\n\nusemtl x\nvp 1"
    starts, ends, codes = _lines(text)
    pieces = text.split(b"\n")
    expected_starts = np.cumsum([0] + [len(p) + 1 for p in pieces[:-1]])
    assert starts.tolist() == expected_starts.tolist()
    assert ends.tolist() == (expected_starts + [len(p) for p in pieces]).tolist()
    assert codes.tolist() == [0, 1, 2, 3, 4, 4, 5, 5]
    assert _lines(b"v 1 2 3\n")[0].tolist() == [0]   # a final newline ends the last line


SAMPLES = {
    "plain": HAND_OBJ,
    "crlf, tabs, continuation, indents": "v 0 0 0\r\nv\t1 0 0\r\n  v 1 1 \\\n0\r\nf 1 2 3\r\n",
    "polygons and uv": "v 0 0 0\nv 2 0 0\nv 2 2 0\nv 1 1 0\nv 0 2 0\nvt 0 0\nvt .5 .5 0\n"
                       "f 1/1 2/1 3/2 4/2 5/1\ng wall\nf 1/1 2/2 3/1 5/2\n",
    "vt with one number": "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0.25\nf 1/1 2/1 3/1\n",
    "nan and inf": "v nan 0 0\nv inf 0 0\nv 0 1 -inf\nf 1 2 3\n",
}

BAD = {
    "bad number": ("v 0 0 0\nv 1 0 0\nv 0 1 x\nf 1 2 3\n", "line 3"),
    "short v": ("v 0 0 0\nv 1 0\nv 0 1 0\nf 1 2 3\n", "line 2"),
    "bad number after a short line": ("v 0 0\nv 1 0 0\nv 0 1 1e\nf 1 2 3\n", "line 3"),
    "index 0": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n", "line 4"),
    "out of range": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "line 4"),
    "negative out of range": ("v 0 0 0\nf 1 -2 1\nv 1 0 0\n", "line 2"),
    "normal out of range": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//2 3//1\n", "line 5"),
    "four fields": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3/1/1/1\n", "line 4"),
    "garbage corner": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 a\n", "line 4"),
    "no faces": ("v 0 0 0\nv 1 0 0\n", "no faces"),
}


def _read_both(path):
    return obj.read(path, compiled=True), obj.read(path, compiled=False)


@pytest.mark.parametrize("name", sorted(SAMPLES))
def test_compiled_reader_gives_the_numpy_readers_scene(tmp_path, name):
    fast, ref = _read_both(_write(tmp_path, SAMPLES[name]))
    assert [o.name for o in fast.objects] == [o.name for o in ref.objects]
    assert fast.warnings == ref.warnings
    for fo, ro in zip(fast.objects, ref.objects):
        assert len(fo.primitives) == len(ro.primitives)
        for fp, rp in zip(fo.primitives, ro.primitives):
            assert fp.material == rp.material
            for field in ("positions", "indices", "normals", "uvs"):
                a, b = getattr(fp, field), getattr(rp, field)
                assert (a is None) == (b is None), field
                if a is not None:
                    assert a.dtype == b.dtype and np.array_equal(a, b, equal_nan=True), field


@pytest.mark.parametrize("name", sorted(BAD))
def test_compiled_reader_refuses_with_the_numpy_readers_message(tmp_path, name):
    text, fragment = BAD[name]
    path = _write(tmp_path, text)
    messages = []
    for compiled in (True, False):
        with pytest.raises(InputError) as info:
            obj.read(path, compiled=compiled)
        messages.append(info.value.message)
    assert fragment in messages[0]
    assert messages[0] == messages[1]


def test_use_compiled_skips_small_files_and_numba_for_them():
    assert not obj_fast.use_compiled(b"v 0 0 0\n" * 1000)
    assert not obj_fast.use_compiled(b" " * (obj_fast.COMPILED_LOADED_MIN_BYTES - 1))
    assert obj_fast.has_normals(b"v 0 0 0\nvn 0 0 1\n") and obj_fast.has_normals(b"vn 0 0 1")
    assert not obj_fast.has_normals(b"v 0 0 0\nvt 0 0\n# vn 0 0 1\n")

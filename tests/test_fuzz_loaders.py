"""Property-based fuzzing of the loaders: mutated versions of small valid files (GLB, glTF+bin,
OBJ+MTL, three.js JSON, PLY, STL) go through `load_scene` in-process (no cache).  The property:
the outcome is a usable `Scene` (triangles, finite positions, indices in range) or an
`archwalk.errors.InputError` with a one-line message naming the file — any other exception is a
bug — and no network access is attempted.

Mutations: bit flips, truncation, insertion and deletion of bytes, overwriting with hostile byte
strings; for the JSON formats, replacing any value of the document with a hostile value (the GLB
is re-framed so that the mutation reaches the reader instead of the chunk-length check); for OBJ
and ASCII PLY, replacing a token.  Deterministic (``derandomize=True``, no example database) and
bounded (a fixed number of examples per format, each a few milliseconds).
"""

from __future__ import annotations

import json
import os
import struct
import tempfile
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from archwalk.errors import InputError
from archwalk.loaders import load_scene
from archwalk.loaders.options import LoadOptions
from archwalk.scene import Scene
from corpus.corpus_gltf import BIN, glb, png_rgb, triangle_doc
from corpus.fuzz_compressed import compressed_bases
from corpus.fuzz_threejs_legacy import legacy_bases
from corpus.harness import NetworkGuard

FUZZ = settings(max_examples=150, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
PNG = png_rgb(2, 2)


def _textured_doc(uri_of_buffer: str | None) -> dict:
    doc = triangle_doc(uri_of_buffer)
    doc["images"] = [{"uri": "tex.png"}]
    doc["textures"] = [{"source": 0}]
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {"index": 0}
    doc["nodes"] = [{"name": "root", "children": [1], "translation": [1, 2, 3]},
                    {"mesh": 0, "rotation": [0, 0.7071068, 0, 0.7071068], "scale": [2, 2, 2]}]
    return doc


OBJ = """# fuzz base
mtllib model.mtl
o Box
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 0.5 1.5 0
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 0 1
usemtl tex
f 1/1/1 2/2/1 3/3/1 4/4/1
f -2/3 -4/4 -1/1
g Roof
usemtl plain
f 3 5 4
"""
MTL = "newmtl tex\nKd 0.8 0.8 0.8\nmap_Kd tex.png\nnewmtl plain\nKd 0.5 0.2 0.1\nd 0.5\n"
THREEJS = {
    "metadata": {"version": 4.5, "type": "Object", "generator": "fuzz"},
    "geometries": [{"uuid": "g", "type": "BufferGeometry", "data": {
        "attributes": {"position": {"itemSize": 3, "type": "Float32Array",
                                    "array": [0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0]},
                       "uv": {"itemSize": 2, "type": "Float32Array",
                              "array": [0, 0, 1, 0, 0, 1, 1, 1]}},
        "index": {"type": "Uint16Array", "array": [0, 1, 2, 2, 1, 3]}}}],
    "materials": [{"uuid": "m", "type": "MeshStandardMaterial", "color": 16777215, "map": "t"}],
    "textures": [{"uuid": "t", "image": "i", "repeat": [2, 2]}],
    "images": [{"uuid": "i", "url": "tex.png"}],
    "object": {"uuid": "s", "type": "Scene", "children": [
        {"uuid": "o", "type": "Mesh", "name": "quad", "geometry": "g", "material": "m",
         "matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 5, 0, 0, 1]}]},
}
PLY_ASCII = ("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
             "property float z\nelement face 2\nproperty list uchar int vertex_indices\n"
             "end_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n")
PLY_BINARY = (b"ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\n"
              b"property float y\nproperty float z\nelement face 1\n"
              b"property list uchar int vertex_indices\nend_header\n"
              + struct.pack("<12f", 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0)
              + struct.pack("<B4i", 4, 0, 1, 2, 3))


def _stl_binary() -> bytes:
    out = bytearray(b"fuzz".ljust(80, b"\x00")) + struct.pack("<I", 2)
    for tri in (((0, 0, 0), (1, 0, 0), (0, 1, 0)), ((1, 0, 0), (1, 1, 0), (0, 1, 0))):
        out += struct.pack("<3f", 0, 0, 1) + b"".join(struct.pack("<3f", *v) for v in tri) + b"\0\0"
    return bytes(out)


STL_ASCII = ("solid fuzz\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
             "vertex 0 1 0\nendloop\nendfacet\nendsolid fuzz\n")

# format -> (file loaded, {file name: bytes}): the valid base of each fuzz target.
BASES = {
    "glb": ("model.glb", {"model.glb": glb(_textured_doc(None)), "tex.png": PNG}),
    "gltf": ("model.gltf", {"model.gltf": json.dumps(_textured_doc("tri.bin")).encode(),
                            "tri.bin": BIN, "tex.png": PNG}),
    "obj": ("model.obj", {"model.obj": OBJ.encode(), "model.mtl": MTL.encode(), "tex.png": PNG}),
    "threejs": ("model.json", {"model.json": json.dumps(THREEJS).encode(), "tex.png": PNG}),
    "ply_ascii": ("model.ply", {"model.ply": PLY_ASCII.encode()}),
    "ply_binary": ("model.ply", {"model.ply": PLY_BINARY}),
    "stl_binary": ("model.stl", {"model.stl": _stl_binary()}),
    "stl_ascii": ("model.stl", {"model.stl": STL_ASCII.encode()}),
}
# Draco / meshopt compressed .gltf + .bin, where their decoders are installed
COMPRESSED = compressed_bases()
BASES.update({fmt: (name, files) for fmt, (name, files, _) in COMPRESSED.items()})
# three.js JSON Model format 3 and Scene format 3.2 (with its external model and texture)
LEGACY = legacy_bases(PNG)
BASES.update({fmt: (name, files) for fmt, (name, files, _) in LEGACY.items()})

HOSTILE_BYTES = [b"\x00", b"\xff\xff\xff\xff", b"\x00\x00\x80\x7f", b"\x00\x00\xc0\x7f",
                 b"\xff\xff\xff\x7f", b"-1", b"0", b"nan", b"inf", b"1e309", b"4294967295",
                 b"\n", b"/", b"\\", b"..", b"{", b"]", b'"', b"\xef\xbb\xbf", b"\xc3\x28"]
HOSTILE_VALUES = [-1, 0, 1, 3, 2**16, 2**31, 2**32 - 1, 2**32, 2**63, -2**63, 10**30, 0.5,
                  -0.0, 1e308, float("inf"), float("nan"), "", "x", "VEC3", "SCALAR",
                  "../../etc/passwd", "/etc/passwd", "http://example.invalid/a.bin",
                  "data:,", "data:application/octet-stream;base64,AAAA", None, True, False,
                  [], {}, [-1], [0, 0, 0], [1] * 16, [float("nan")] * 3, {"uri": "x"}]
HOSTILE_TOKENS = ["0", "-1", "-100", "99999999999999999999", "nan", "inf", "-inf", "1e309",
                  "abc", "1/2/3/4", "//", "/", "1//", "-0", "1.5", "0x10", "\x00", "255",
                  "4294967296", "f", "v", "vt", "usemtl", "mtllib", "../../etc/passwd"]

byte_mutation = st.one_of(
    st.tuples(st.just("flip"), st.integers(0, 1 << 20), st.integers(0, 7)),
    st.tuples(st.just("truncate"), st.integers(0, 1 << 20)),
    st.tuples(st.just("insert"), st.integers(0, 1 << 20),
              st.one_of(st.sampled_from(HOSTILE_BYTES), st.binary(min_size=1, max_size=8))),
    st.tuples(st.just("delete"), st.integers(0, 1 << 20), st.integers(1, 64)),
    st.tuples(st.just("overwrite"), st.integers(0, 1 << 20), st.sampled_from(HOSTILE_BYTES)),
)


def mutate_bytes(data: bytes, mutations) -> bytes:
    for op, at, *arg in mutations:
        if not data:
            break
        at %= len(data)
        if op == "flip":
            data = data[:at] + bytes([data[at] ^ (1 << arg[0])]) + data[at + 1:]
        elif op == "truncate":
            data = data[:at]
        elif op == "insert":
            data = data[:at] + arg[0] + data[at:]
        elif op == "delete":
            data = data[:at] + data[at + arg[0]:]
        else:
            data = data[:at] + arg[0] + data[at + len(arg[0]):]
    return data


def replace_json_value(doc, path: list[int], value):
    """``doc`` with the value reached by ``path`` (indices into sorted keys / list items, taken
    modulo the size) replaced by ``value``; the walk stops early at a scalar or empty container."""
    if not path or not isinstance(doc, (dict, list)) or not doc:
        return value
    if isinstance(doc, dict):
        keys = sorted(doc)
        key = keys[path[0] % len(keys)]
        return {**doc, key: replace_json_value(doc[key], path[1:], value)}
    i = path[0] % len(doc)
    return doc[:i] + [replace_json_value(doc[i], path[1:], value)] + doc[i + 1:]


def check_load(folder: str, name: str, files: dict[str, bytes]) -> str:
    """Write ``files`` into ``folder`` and load ``name``; assert the property; returns
    "scene" or "refused"."""
    for existing in os.listdir(folder):
        os.unlink(os.path.join(folder, existing))
    for file_name, data in files.items():
        with open(os.path.join(folder, file_name), "wb") as fh:
            fh.write(data)
    path = os.path.join(folder, name)
    with pytest.MonkeyPatch.context() as mp, warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        guard = NetworkGuard(mp)
        try:
            scene = load_scene(path, LoadOptions(use_cache=False))
        except InputError as exc:
            line = exc.one_line()
            assert exc.source, "an InputError must name what was wrong"
            assert line.strip() and "\n" not in line and "Traceback" not in line
            outcome = "refused"
        else:
            assert isinstance(scene, Scene)
            assert scene.triangle_count > 0
            for _, prim in scene.primitives():
                assert np.all(np.isfinite(prim.positions))
                assert prim.indices.size == 0 or int(prim.indices.max()) < len(prim.positions)
            outcome = "scene"
    assert guard.calls == [], f"network access attempted: {guard.calls}"
    # A real process prints Python warnings on stderr, breaking the one-line contract.
    assert not caught, [f"{w.category.__name__}: {w.message} ({w.filename}:{w.lineno})"
                        for w in caught]
    return outcome


@pytest.fixture(scope="module")
def folder():
    with tempfile.TemporaryDirectory(prefix="archwalk-fuzz-") as path:
        yield path


@pytest.mark.parametrize("fmt", sorted(BASES))
def test_valid_bases_load(fmt, folder):
    """The bases themselves load: otherwise the fuzzing below would only test refusals."""
    name, files = BASES[fmt]
    assert check_load(folder, name, files) == "scene"


@pytest.mark.parametrize("fmt", sorted(BASES))
def test_byte_mutations(fmt, folder):
    name, files = BASES[fmt]
    # The model and its companions (.bin, .mtl) first, then the texture if there is one.
    targets = sorted(n for n in files if not n.endswith(".png"))
    targets += ["tex.png"] if "tex.png" in files else []

    seen = set()

    @FUZZ
    @given(target=st.sampled_from(targets), mutations=st.lists(byte_mutation, min_size=1,
                                                               max_size=4))
    def run(target, mutations):
        mutated = dict(files)
        mutated[target] = mutate_bytes(files[target], mutations)
        seen.add(check_load(folder, name, mutated))

    run()
    assert seen == {"scene", "refused"}, f"the mutations only ever gave {seen}"


JSON_TARGETS = {"glb": lambda doc: glb(doc), "gltf": lambda doc: json.dumps(doc).encode(),
                "threejs": lambda doc: json.dumps(doc).encode()}
JSON_TARGETS.update({fmt: lambda doc: json.dumps(doc).encode() for fmt in COMPRESSED})
JSON_TARGETS.update({fmt: lambda doc: json.dumps(doc).encode() for fmt in LEGACY})


@pytest.mark.parametrize("fmt", sorted(JSON_TARGETS))
def test_json_value_replacement(fmt, folder):
    name, files = BASES[fmt]
    base = {"glb": _textured_doc(None), "gltf": _textured_doc("tri.bin"), "threejs": THREEJS,
            **{f: doc for f, (_, _, doc) in COMPRESSED.items()},
            **{f: doc for f, (_, _, doc) in LEGACY.items()}}[fmt]
    seen = set()

    @FUZZ
    @given(edits=st.lists(st.tuples(st.lists(st.integers(0, 63), min_size=1, max_size=7),
                                    st.sampled_from(HOSTILE_VALUES)), min_size=1, max_size=3))
    def run(edits):
        doc = base
        for path, value in edits:
            doc = replace_json_value(doc, path, value)
        mutated = dict(files)
        mutated[name] = JSON_TARGETS[fmt](doc)
        seen.add(check_load(folder, name, mutated))

    run()
    assert seen == {"scene", "refused"}, f"the mutations only ever gave {seen}"


@pytest.mark.parametrize("fmt", ["obj", "ply_ascii", "stl_ascii"])
def test_token_replacement(fmt, folder):
    name, files = BASES[fmt]
    lines = files[name].decode().split("\n")
    seen = set()

    @FUZZ
    @given(edits=st.lists(st.tuples(st.integers(0, 1 << 16), st.integers(0, 7),
                                    st.sampled_from(HOSTILE_TOKENS)), min_size=1, max_size=3))
    def run(edits):
        edited = list(lines)
        for line_no, token_no, token in edits:
            i = line_no % len(edited)
            tokens = edited[i].split(" ")
            tokens[token_no % len(tokens)] = token
            edited[i] = " ".join(tokens)
        mutated = dict(files)
        mutated[name] = "\n".join(edited).encode()
        seen.add(check_load(folder, name, mutated))

    run()
    assert seen == {"scene", "refused"}, f"the mutations only ever gave {seen}"

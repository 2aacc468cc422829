"""Compressed glTF (KHR_draco_mesh_compression, EXT_meshopt_compression with its filters and
fallback buffers, KHR_mesh_quantization) and the KHR material extensions read as glass, tint
and uv transforms.

Every file is written here by hand: the geometry is made by the test, compressed with the
packages' encoders (DracoPy, meshopt), framed as a GLB by `write_glb`, loaded through
`archwalk.loaders.load_scene`, and compared with the test's own arrays within the quantisation
each file declares.  The refusals without a decoder simulate the package being absent by
blocking its import (``sys.modules[name] = None``).
"""

from __future__ import annotations

import base64
import io
import json
import struct
import sys

import DracoPy  # the test extra installs it
import numpy as np
import pytest
from PIL import Image

from archwalk.errors import InputError
from archwalk.loaders import load_scene
from archwalk.loaders.options import LoadOptions

try:
    import meshopt
except ImportError:
    if sys.version_info >= (3, 11):
        raise
    meshopt = None  # wheels for Python 3.11 and newer only (the `meshopt` extra says so too)
needs_meshopt = pytest.mark.skipif(meshopt is None, reason="meshopt needs Python 3.11+")

FLOAT, BYTE, SHORT, USHORT, UINT = 5126, 5120, 5122, 5123, 5125
DRACO, MESHOPT = "KHR_draco_mesh_compression", "EXT_meshopt_compression"
NO_CACHE = LoadOptions(use_cache=False)


# --- a minimal glTF writer ----------------------------------------------------------------------
class Doc:
    """glTF JSON plus the GLB BIN chunk (buffer 0); more buffers can be added."""

    def __init__(self):
        self.json = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
                     "nodes": [{"mesh": 0, "name": "thing"}], "meshes": [], "accessors": [],
                     "bufferViews": [], "buffers": [{"byteLength": 0}]}
        self.bin = bytearray()

    def bin_range(self, data: bytes) -> tuple[int, int]:
        while len(self.bin) % 4:
            self.bin.append(0)
        offset = len(self.bin)
        self.bin += data
        self.json["buffers"][0]["byteLength"] = len(self.bin)
        return offset, len(data)

    def view(self, data: bytes, stride: int | None = None) -> int:
        offset, length = self.bin_range(data)
        return self._add("bufferViews", {"buffer": 0, "byteOffset": offset, "byteLength": length,
                                         **({"byteStride": stride} if stride else {})})

    def meshopt_view(self, encoded: bytes, count: int, stride: int, mode: str,
                     filter_: str | None = None, buffer: int = 1, view_stride: bool = True,
                     fallback_offset: int = 0) -> int:
        """A bufferView whose data is ``encoded`` (in the BIN chunk) and whose own ``buffer``
        (the fallback) is buffer ``buffer``."""
        offset, length = self.bin_range(encoded)
        ext = {"buffer": 0, "byteOffset": offset, "byteLength": length, "byteStride": stride,
               "count": count, "mode": mode}
        if filter_:
            ext["filter"] = filter_
        view = {"buffer": buffer, "byteOffset": fallback_offset, "byteLength": count * stride,
                "extensions": {MESHOPT: ext}}
        if view_stride and mode == "ATTRIBUTES":
            view["byteStride"] = stride
        return self._add("bufferViews", view)

    def accessor(self, ctype: int, atype: str, count: int, view: int | None = None,
                 normalized: bool = False) -> int:
        acc = {"componentType": ctype, "type": atype, "count": count}
        if view is not None:
            acc["bufferView"] = view
        if normalized:
            acc["normalized"] = True
        return self._add("accessors", acc)

    def plain(self, array: np.ndarray, ctype: int, atype: str) -> int:
        """An uncompressed accessor holding ``array``."""
        return self.accessor(ctype, atype, len(array), self.view(np.ascontiguousarray(array)
                                                                 .tobytes()))

    def mesh(self, primitive: dict) -> None:
        self.json["meshes"].append({"primitives": [primitive]})

    def uses(self, *extensions: str, required: bool = True) -> None:
        self.json.setdefault("extensionsUsed", []).extend(extensions)
        if required:
            self.json.setdefault("extensionsRequired", []).extend(extensions)

    def _add(self, key: str, item: dict) -> int:
        self.json.setdefault(key, []).append(item)
        return len(self.json[key]) - 1


def write_glb(path, doc: Doc):
    payload = json.dumps(doc.json).encode()
    payload += b" " * (-len(payload) % 4)
    bin_chunk = bytes(doc.bin) + b"\0" * (-len(doc.bin) % 4)
    chunks = struct.pack("<II", len(payload), 0x4E4F534A) + payload
    if bin_chunk:
        chunks += struct.pack("<II", len(bin_chunk), 0x004E4942) + bin_chunk
    path.write_bytes(struct.pack("<4sII", b"glTF", 2, 12 + len(chunks)) + chunks)
    return path


def load_error(path) -> str:
    with pytest.raises(InputError) as info:
        load_scene(str(path), NO_CACHE)
    message = info.value.message
    assert "\n" not in message and "No module named" not in message
    assert info.value.source == str(path)
    return message


def only_primitive(scene):
    (obj,) = scene.objects
    (prim,) = obj.primitives
    return prim, np.asarray(scene.origin_m)


def lowest_corner_first(triangles: np.ndarray) -> np.ndarray:
    """Each triangle's corners rotated (winding kept) to start at its lowest index."""
    triangles = np.asarray(triangles).astype(np.int64)
    shift = np.argmin(triangles, axis=1)
    rows = np.arange(len(triangles))[:, None]
    return triangles[rows, (shift[:, None] + np.arange(3)) % 3]


# --- test geometry ------------------------------------------------------------------------------
def wavy_grid(n: int = 7):
    """An n x n grid over 4 m x 3 m, z = 0.3 sin(x) cos(y): positions, analytic unit normals,
    uvs spanning [0, 1]^2, and (counter-clockwise) triangles."""
    u, v = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n), indexing="xy")
    x, y = 4.0 * u - 2.0, 3.0 * v - 1.5
    z = 0.3 * np.sin(x) * np.cos(y)
    positions = np.stack([x, y, z], -1).reshape(-1, 3)
    grad = np.stack([-0.3 * np.cos(x) * np.cos(y), 0.3 * np.sin(x) * np.sin(y),
                     np.ones_like(x)], -1).reshape(-1, 3)
    normals = grad / np.linalg.norm(grad, axis=1, keepdims=True)
    uvs = np.stack([u, v], -1).reshape(-1, 2)
    k = np.arange(n * n).reshape(n, n)
    a, b, c, d = k[:-1, :-1].ravel(), k[:-1, 1:].ravel(), k[1:, 1:].ravel(), k[1:, :-1].ravel()
    triangles = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    return positions, normals, uvs, triangles.astype(np.uint32)


# --- KHR_draco_mesh_compression -----------------------------------------------------------------
def draco_ids(encoded: bytes) -> dict[str, int]:
    """glTF attribute name -> the Draco unique id the encoder gave it."""
    kinds = {0: "POSITION", 1: "NORMAL", 3: "TEXCOORD_0"}
    mesh = DracoPy.decode(encoded)
    return {kinds[int(a["attribute_type"])]: int(a["unique_id"]) for a in mesh.attributes}


def draco_doc(encoded: bytes, vertices: int, triangles: int, ids=None) -> Doc:
    doc = Doc()
    doc.uses(DRACO)
    ids = ids or draco_ids(encoded)
    attrs = {"POSITION": doc.accessor(FLOAT, "VEC3", vertices)}
    if "NORMAL" in ids:
        attrs["NORMAL"] = doc.accessor(FLOAT, "VEC3", vertices)
    if "TEXCOORD_0" in ids:
        attrs["TEXCOORD_0"] = doc.accessor(FLOAT, "VEC2", vertices)
    doc.mesh({"attributes": attrs, "indices": doc.accessor(UINT, "SCALAR", 3 * triangles),
              "extensions": {DRACO: {"bufferView": doc.view(encoded), "attributes": ids}}})
    return doc


POSITION_BITS, NORMAL_BITS, UV_BITS = 11, 10, 10


def draco_grid(preserve_order: bool):
    positions, normals, uvs, triangles = wavy_grid()
    encoded = DracoPy.encode(positions, triangles, quantization_bits=POSITION_BITS,
                             normals=normals, normal_quantization_bits=NORMAL_BITS,
                             tex_coord=uvs, tex_coord_quantization_bits=UV_BITS,
                             preserve_order=preserve_order)
    return positions, normals, uvs, triangles, encoded


def test_draco_mesh_equals_the_original_within_its_quantisation(tmp_path):
    positions, normals, uvs, triangles, encoded = draco_grid(preserve_order=True)
    path = write_glb(tmp_path / "draco.glb", draco_doc(encoded, len(positions), len(triangles)))
    prim, origin = only_primitive(load_scene(str(path), NO_CACHE))
    # Draco quantises each axis over the largest extent in 2**bits steps: error <= half a step
    extent = np.ptp(positions, axis=0).max()
    assert np.abs(prim.positions + origin - positions).max() <= extent / 2 ** POSITION_BITS
    np.testing.assert_array_equal(prim.indices, triangles)
    # octahedral normals: a step of 2 / (2**bits - 1) in each of two coordinates that map to the
    # sphere with a stretch of at most 2 (at the octahedron's edges)
    normal_error = np.linalg.norm(prim.normals - normals, axis=1).max()
    assert normal_error <= 2 * np.sqrt(2) * 2 / (2 ** NORMAL_BITS - 1)
    assert np.abs(prim.uvs - uvs).max() <= 1.0 / 2 ** UV_BITS


def test_draco_reordered_mesh_has_the_same_triangles(tmp_path):
    positions, _, _, triangles, encoded = draco_grid(preserve_order=False)
    path = write_glb(tmp_path / "draco.glb", draco_doc(encoded, len(positions), len(triangles)))
    prim, origin = only_primitive(load_scene(str(path), NO_CACHE))
    assert prim.indices.shape == triangles.shape
    # every decoded triangle is one of the original ones, with the same winding, up to the
    # quantisation of its corners (Draco reorders vertices and triangles, and rotates corners)
    bound = np.ptp(positions, axis=0).max() / 2 ** POSITION_BITS
    original = positions[triangles]
    decoded = (prim.positions + origin)[prim.indices]
    centre_o, centre_d = original.mean(1), decoded.mean(1)
    nearest = np.argmin(np.linalg.norm(centre_d[:, None] - centre_o[None], axis=2), axis=1)
    assert sorted(nearest.tolist()) == list(range(len(triangles)))
    for corners_d, corners_o in zip(decoded, original[nearest]):
        shifts = [np.abs(np.roll(corners_d, s, axis=0) - corners_o).max() for s in range(3)]
        assert min(shifts) <= bound


def test_draco_without_dracopy_is_refused_with_the_install_command(tmp_path, monkeypatch):
    positions, _, _, triangles, encoded = draco_grid(preserve_order=True)
    path = write_glb(tmp_path / "draco.glb", draco_doc(encoded, len(positions), len(triangles)))
    monkeypatch.setitem(sys.modules, "DracoPy", None)  # as if DracoPy were not installed
    expected = ('uses Draco mesh compression (KHR_draco_mesh_compression); install it with: '
                'pip install "archwalk[draco]"')
    assert load_error(path) == expected
    # not required, but the accessors have no uncompressed data either: refused all the same
    doc = draco_doc(encoded, len(positions), len(triangles), ids={"POSITION": 0})
    doc.json["extensionsRequired"] = []
    assert load_error(write_glb(tmp_path / "optional.glb", doc)) == expected


def test_draco_optional_with_uncompressed_fallback_loads_without_dracopy(tmp_path, monkeypatch):
    positions, _, _, triangles, encoded = draco_grid(preserve_order=True)
    doc = Doc()
    doc.uses(DRACO, required=False)
    doc.mesh({"attributes": {"POSITION": doc.plain(positions.astype(np.float32), FLOAT, "VEC3")},
              "indices": doc.plain(triangles.ravel(), UINT, "SCALAR"),
              "extensions": {DRACO: {"bufferView": doc.view(encoded),
                                     "attributes": {"POSITION": draco_ids(encoded)["POSITION"]}}}})
    path = write_glb(tmp_path / "both.glb", doc)
    monkeypatch.setitem(sys.modules, "DracoPy", None)
    prim, origin = only_primitive(load_scene(str(path), NO_CACHE))
    # not quantised (corners compared: normals are computed here, which may split vertices)
    np.testing.assert_allclose((prim.positions + origin)[prim.indices], positions[triangles],
                               atol=1e-6)


def test_damaged_draco_data_is_a_one_line_error(tmp_path):
    positions, _, _, triangles, encoded = draco_grid(preserve_order=True)
    path = write_glb(tmp_path / "cut.glb", draco_doc(encoded[: len(encoded) // 2], len(positions),
                                                     len(triangles), ids=draco_ids(encoded)))
    assert "is not a valid Draco mesh: it is truncated or damaged" in load_error(path)
    doc = draco_doc(encoded, len(positions) + 1, len(triangles))
    message = load_error(write_glb(tmp_path / "count.glb", doc))
    assert "holds 49 x " in message and " says 50 x " in message
    doc = draco_doc(encoded, len(positions), len(triangles) + 1)
    assert "the Draco mesh has 216 indices but the indices accessor says 219" in load_error(
        write_glb(tmp_path / "indices.glb", doc))
    doc = draco_doc(encoded, len(positions), len(triangles), ids={"POSITION": 7})
    assert "names Draco attribute 7, which the Draco mesh does not have" in load_error(
        write_glb(tmp_path / "id.glb", doc))


# --- EXT_meshopt_compression + KHR_mesh_quantization --------------------------------------------
OCT_BITS, EXP_BITS, QUAT_BITS = 8, 14, 12
POSITION_SCALE = 4.0 / 32767  # SHORT positions: the node's scale dequantises them (metres/unit)


def meshopt_grid_doc(fallback: str = "placeholder"):
    """The wavy grid as a meshopt GLB: SHORT positions (KHR_mesh_quantization, dequantised by
    the node's scale), OCTAHEDRAL BYTE normals, EXPONENTIAL float uvs, TRIANGLES indices.
    ``fallback``: "placeholder" (buffer 1 without data, marked fallback) or "data" (buffer 1 is
    a data URI holding the uncompressed bytes)."""
    positions, normals, uvs, triangles = wavy_grid()
    n = len(positions)
    quantized = np.round(positions / POSITION_SCALE).astype(np.int16)
    rows = np.zeros((n, 4), np.int16)  # SHORT VEC3 padded to the 4-byte multiple meshopt needs
    rows[:, :3] = quantized
    normals4 = np.concatenate([normals, np.ones((n, 1))], 1).astype(np.float32)
    oct_rows = meshopt.encode_filter_oct(normals4, 4, OCT_BITS)
    exp_rows = meshopt.encode_filter_exp(uvs.astype(np.float32), EXP_BITS)
    doc = Doc()
    doc.uses(MESHOPT, "KHR_mesh_quantization", required=fallback == "placeholder")
    doc.json["nodes"][0]["scale"] = [POSITION_SCALE] * 3
    plain = [rows.tobytes(), oct_rows.tobytes(), exp_rows.tobytes(), triangles.tobytes()]
    offsets = np.concatenate([[0], np.cumsum([len(p) for p in plain])])
    encoded = [meshopt.encode_gltf_buffer(rows, "ATTRIBUTES"),
               meshopt.encode_gltf_buffer(np.ascontiguousarray(oct_rows), "ATTRIBUTES"),
               meshopt.encode_gltf_buffer(np.ascontiguousarray(exp_rows), "ATTRIBUTES"),
               meshopt.encode_gltf_buffer(triangles.ravel(), "TRIANGLES")]
    specs = [(8, "ATTRIBUTES", None), (4, "ATTRIBUTES", "OCTAHEDRAL"),
             (8, "ATTRIBUTES", "EXPONENTIAL"), (4, "TRIANGLES", None)]
    views = [doc.meshopt_view(e, len(p) // s, s, m, f, fallback_offset=int(o))
             for e, p, (s, m, f), o in zip(encoded, plain, specs, offsets)]
    buffer = {"byteLength": int(offsets[-1])}
    if fallback == "placeholder":
        buffer["extensions"] = {MESHOPT: {"fallback": True}}
    else:
        buffer["uri"] = ("data:application/octet-stream;base64,"
                         + base64.b64encode(b"".join(plain)).decode())
    doc.json["buffers"].append(buffer)
    doc.mesh({"attributes": {"POSITION": doc.accessor(SHORT, "VEC3", n, views[0]),
                             "NORMAL": doc.accessor(BYTE, "VEC3", n, views[1], normalized=True),
                             "TEXCOORD_0": doc.accessor(FLOAT, "VEC2", n, views[2])},
              "indices": doc.accessor(UINT, "SCALAR", triangles.size, views[3])})
    return doc, (positions, normals, uvs, triangles)


@needs_meshopt
def test_meshopt_filters_and_quantised_positions_match_the_original(tmp_path):
    doc, (positions, normals, uvs, triangles) = meshopt_grid_doc()
    prim, origin = only_primitive(load_scene(str(write_glb(tmp_path / "m.glb", doc)), NO_CACHE))
    # the index codec keeps every triangle and its winding; the encoder may rotate its corners
    np.testing.assert_array_equal(lowest_corner_first(prim.indices),
                                  lowest_corner_first(triangles))
    # positions: rounded to the SHORT grid, half a step
    assert np.abs(prim.positions + origin - positions).max() <= POSITION_SCALE / 2 + 1e-6
    # octahedral: two coordinates in (2**(bits-1) - 1) steps, stretched at most 2 on the sphere,
    # then stored as BYTE: another half of 1/127 per component
    step = 1.0 / (2 ** (OCT_BITS - 1) - 1)
    assert np.linalg.norm(prim.normals - normals, axis=1).max() <= 2 * np.sqrt(2) * step + 1 / 127
    # exponential, one exponent per vector: mantissa steps of max|uv| / (2**(bits-1) - 1)
    assert np.abs(prim.uvs - uvs).max() <= 1.0 / (2 ** (EXP_BITS - 1) - 1)


@needs_meshopt
def test_meshopt_uncompressed_fallback_loads_without_meshopt(tmp_path, monkeypatch):
    doc, (positions, normals, uvs, triangles) = meshopt_grid_doc(fallback="data")
    path = write_glb(tmp_path / "fallback.glb", doc)
    monkeypatch.setitem(sys.modules, "meshopt", None)  # as if meshopt were not installed
    prim, origin = only_primitive(load_scene(str(path), NO_CACHE))
    np.testing.assert_array_equal(prim.indices, triangles)  # the uncompressed copy, as written
    assert np.abs(prim.positions + origin - positions).max() <= POSITION_SCALE / 2 + 1e-6


@needs_meshopt
def test_meshopt_without_the_package_is_refused_with_the_install_command(tmp_path, monkeypatch):
    doc, _ = meshopt_grid_doc()
    path = write_glb(tmp_path / "m.glb", doc)
    monkeypatch.setitem(sys.modules, "meshopt", None)
    assert load_error(path).startswith(
        'uses meshoptimizer compression (EXT_meshopt_compression); install it with: '
        'pip install "archwalk[meshopt]"')
    # not required but without fallback data: refused when the view is read
    doc.json["extensionsRequired"] = []
    assert "EXT_meshopt_compression" in load_error(write_glb(tmp_path / "opt.glb", doc))


@needs_meshopt
def test_meshopt_indices_mode_and_quaternion_instance_rotations(tmp_path):
    positions, _, _, triangles = wavy_grid(4)
    rng = np.random.default_rng(3)
    quats = rng.normal(size=(5, 4))
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    doc = Doc()
    doc.uses(MESHOPT, "EXT_mesh_gpu_instancing")
    doc.json["buffers"].append({"byteLength": 4096, "extensions": {MESHOPT: {"fallback": True}}})
    idx16 = triangles.ravel().astype(np.uint16)
    quat_rows = meshopt.encode_filter_quat(quats.astype(np.float32), 8, QUAT_BITS)
    index_view = doc.meshopt_view(meshopt.encode_gltf_buffer(idx16.astype(np.uint32), "INDICES"),
                                  len(idx16), 2, "INDICES")
    quat_view = doc.meshopt_view(
        meshopt.encode_gltf_buffer(np.ascontiguousarray(quat_rows), "ATTRIBUTES"), 5, 8,
        "ATTRIBUTES", "QUATERNION")
    doc.json["nodes"][0]["extensions"] = {"EXT_mesh_gpu_instancing": {"attributes": {
        "ROTATION": doc.accessor(SHORT, "VEC4", 5, quat_view, normalized=True)}}}
    doc.mesh({"attributes": {"POSITION": doc.plain(positions.astype(np.float32), FLOAT, "VEC3")},
              "indices": doc.accessor(USHORT, "SCALAR", len(idx16), index_view)})
    scene = load_scene(str(write_glb(tmp_path / "q.glb", doc)), NO_CACHE)
    (obj,) = scene.objects
    origin = np.asarray(scene.origin_m)
    assert len(obj.primitives) == len(quats)      # one primitive per instance
    for k, (x, y, z, w) in enumerate(quats):
        prim = obj.primitives[k]
        rot = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        # three components in (2**(bits-1) - 1) steps over +-1/sqrt(2): a rotation error of at
        # most ~4 steps moves a point at distance r by r * 4 * step
        step = 1 / np.sqrt(2) / (2 ** (QUAT_BITS - 1) - 1)
        # corners compared (normals are computed on load, which renumbers the vertices); the
        # INDICES codec is lossless, so triangle i of instance k is the file's triangle i
        corners = (prim.positions + origin)[prim.indices]
        err = np.linalg.norm(corners - (positions @ rot.T)[triangles], axis=2)
        assert err.max() <= 4 * step * np.linalg.norm(positions, axis=1).max() + 1e-5


# Test-side encoders written from the bitstream spec (Appendix A and B of the extension), so the
# decoder is checked against the spec and not only against its own package's encoder.
def spec_attributes_stream(rows: np.ndarray) -> bytes:
    """Mode 0 (ATTRIBUTES, version 0) using only header bits 3 (all 16 deltas stored as bytes):
    0xa0, then per attribute block and per byte of the element its header bits and zigzag byte
    deltas, then the tail: a zero baseline element padded to 32 bytes."""
    rows = np.ascontiguousarray(rows).view(np.uint8).reshape(len(rows), -1)
    count, stride = rows.shape
    max_block = min((8192 // stride) & ~15, 256)
    out, previous = bytearray([0xA0]), np.zeros(stride, np.uint8)
    for start in range(0, count, max_block):
        block = rows[start:start + max_block]
        groups = -(-len(block) // 16)
        padded = np.repeat(block[-1:], groups * 16, axis=0)
        padded[:len(block)] = block
        delta = np.diff(np.vstack([previous, padded]).astype(np.int16), axis=0).astype(np.uint8)
        zigzag = np.where(delta & 0x80, ~(delta << 1), delta << 1).astype(np.uint8)
        previous = block[-1]
        for k in range(stride):
            header = bytearray((groups + 3) // 4)
            for g in range(groups):
                header[g // 4] |= 3 << (2 * (g % 4))
            out += header + zigzag[:, k].tobytes()
    return bytes(out + bytes(max(32, stride)))


def spec_index_sequence(indices) -> bytes:
    """Mode 2 (INDICES): 0xd1, per index the varint-7 of (zigzag delta << 1) against baseline 0,
    then 4 zero bytes."""
    out, last = bytearray([0xD1]), 0
    for index in map(int, indices):
        delta, last = index - last, index
        value = ((delta << 1) ^ (delta >> 31)) & 0xFFFFFFFF  # 32-bit zigzag
        value <<= 1                                           # baseline 0
        while value >= 0x80:
            out.append(0x80 | (value & 0x7F))
            value >>= 7
        out.append(value)
    return bytes(out + bytes(4))


def spec_octahedral_bytes(normals: np.ndarray) -> np.ndarray:
    """Filter 1 input, K = 8: x, y of the octahedral map as snorm8, 1.0 (127), a free byte."""
    p = normals / np.abs(normals).sum(axis=1, keepdims=True)
    x, y = p[:, 0].copy(), p[:, 1].copy()
    below = p[:, 2] < 0
    x[below] = (1 - np.abs(p[below, 1])) * np.sign(p[below, 0])
    y[below] = (1 - np.abs(p[below, 0])) * np.sign(p[below, 1])
    rows = np.zeros((len(p), 4), np.int8)
    rows[:, 0], rows[:, 1], rows[:, 2] = np.round(x * 127), np.round(y * 127), 127
    return rows


def spec_exponential_words(values: np.ndarray, exponent: int) -> np.ndarray:
    """Filter 3 input: each value as (exponent << 24) | 24-bit mantissa, value = m * 2**e."""
    mantissa = np.round(values * 2.0 ** -exponent).astype(np.int64)
    return ((exponent << 24) | (mantissa & 0xFFFFFF)).astype(np.uint32)


@needs_meshopt
def test_meshopt_decoding_follows_the_bitstream_spec(tmp_path):
    positions, normals, uvs, triangles = wavy_grid(18)  # 324 vertices: two attribute blocks
    n, exponent = len(positions), -12
    doc = Doc()
    doc.uses(MESHOPT, "KHR_mesh_quantization")
    doc.json["buffers"].append({"byteLength": 1 << 16,
                                "extensions": {MESHOPT: {"fallback": True}}})
    floats = positions.astype(np.float32)
    oct_rows = spec_octahedral_bytes(normals)
    exp_words = spec_exponential_words(uvs, exponent)
    views = [doc.meshopt_view(spec_attributes_stream(floats), n, 12, "ATTRIBUTES"),
             doc.meshopt_view(spec_attributes_stream(oct_rows), n, 4, "ATTRIBUTES", "OCTAHEDRAL"),
             doc.meshopt_view(spec_attributes_stream(exp_words), n, 8, "ATTRIBUTES",
                              "EXPONENTIAL"),
             doc.meshopt_view(spec_index_sequence(triangles.ravel()), triangles.size, 2,
                              "INDICES")]
    doc.mesh({"attributes": {"POSITION": doc.accessor(FLOAT, "VEC3", n, views[0]),
                             "NORMAL": doc.accessor(BYTE, "VEC3", n, views[1], normalized=True),
                             "TEXCOORD_0": doc.accessor(FLOAT, "VEC2", n, views[2])},
              "indices": doc.accessor(USHORT, "SCALAR", triangles.size, views[3])})
    prim, origin = only_primitive(load_scene(str(write_glb(tmp_path / "spec.glb", doc)),
                                             NO_CACHE))
    np.testing.assert_array_equal(prim.indices, triangles)
    np.testing.assert_allclose(prim.positions + origin, floats, atol=1e-6)
    # m * 2**e exactly: the uvs on a 2**-12 grid
    np.testing.assert_array_equal(prim.uvs, (np.round(uvs * 2.0 ** 12) / 2.0 ** 12)
                                  .astype(np.float32))
    step = 1.0 / 127
    assert np.linalg.norm(prim.normals - normals, axis=1).max() <= 2 * np.sqrt(2) * step + step


@needs_meshopt
@pytest.mark.parametrize("view_index, damage, message", [
    (0, lambda ext, view, data: data.__setitem__(ext["byteOffset"], 0x55),
     "ATTRIBUTES stream starts with byte 0x55, not 0xa0 or 0xa1"),
    (3, lambda ext, view, data: data.__setitem__(ext["byteOffset"], 0xA0),
     "TRIANGLES stream starts with byte 0xa0, not 0xe0 or 0xe1"),
    (0, lambda ext, view, data: ext.__setitem__("byteLength", ext["byteLength"] // 2),
     "does not decode to 49 elements of 8 bytes (ATTRIBUTES): it is truncated or damaged"),
    (0, lambda ext, view, data: ext.__setitem__("count", 50),
     "count 50 times byteStride 8 is 400 bytes, but the bufferView's byteLength is 392"),
    (0, lambda ext, view, data: view.__setitem__("byteStride", 12),
     "byteStride 8 does not match the bufferView's byteStride 12"),
    (1, lambda ext, view, data: ext.__setitem__("filter", "QUATERNION"),
     "the QUATERNION filter needs a byteStride of 8, not 4"),
    (3, lambda ext, view, data: ext.__setitem__("filter", "EXPONENTIAL"),
     "TRIANGLES allow no filter, not EXPONENTIAL"),
    (0, lambda ext, view, data: (ext.__setitem__("count", 10 ** 8),
                                 view.__setitem__("byteLength", 8 * 10 ** 8)),
     "compressed bytes cannot hold 100000000 elements of 8 bytes (ATTRIBUTES)"),
    (0, lambda ext, view, data: ext.__setitem__("mode", "LINES"),
     "'mode' must be one of ATTRIBUTES, TRIANGLES, INDICES, not 'LINES'"),
    (0, lambda ext, view, data: ext.__setitem__("byteOffset", 10 ** 6),
     "reads bytes 1000000..")])
def test_malformed_meshopt_views_are_one_line_errors(tmp_path, view_index, damage, message):
    doc, _ = meshopt_grid_doc()
    view = doc.json["bufferViews"][view_index]
    damage(view["extensions"][MESHOPT], view, doc.bin)
    assert message in load_error(write_glb(tmp_path / "bad.glb", doc))


# --- materials: transmission / volume / ior glass, texture transform ---------------------------
def quad_doc(material: dict, uvs=None, image_png: bytes | None = None) -> Doc:
    """A 2 m x 2 m quad at z = -2 facing +z (towards the origin), with normals and uvs (glTF
    convention: (0, 0) at the image's top-left)."""
    doc = Doc()
    positions = np.array([[-1, -1, -2], [1, -1, -2], [1, 1, -2], [-1, 1, -2]], np.float32)
    uvs = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32) if uvs is None else uvs
    attrs = {"POSITION": doc.plain(positions, FLOAT, "VEC3"),
             "NORMAL": doc.plain(np.tile(np.float32([0, 0, 1]), (4, 1)), FLOAT, "VEC3"),
             "TEXCOORD_0": doc.plain(np.asarray(uvs, np.float32), FLOAT, "VEC2")}
    doc.mesh({"attributes": attrs, "material": 0,
              "indices": doc.plain(np.uint16([0, 1, 2, 0, 2, 3]), USHORT, "SCALAR")})
    doc.json["materials"] = [material]
    if image_png is not None:
        doc.json["images"] = [{"bufferView": doc.view(image_png), "mimeType": "image/png"}]
        doc.json["textures"] = [{"source": 0}]
    return doc


def test_transmission_volume_and_ior_make_tinted_glass(tmp_path):
    volume = {"thicknessFactor": 0.5, "attenuationDistance": 2.0,
              "attenuationColor": [0.25, 1.0, 0.5]}
    glass = {"pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.8, 0.8, 1.0]},
             "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1.0},
                            "KHR_materials_volume": volume, "KHR_materials_ior": {"ior": 1.5}}}
    doc = quad_doc(glass)
    doc.uses("KHR_materials_transmission", "KHR_materials_volume", "KHR_materials_ior")
    scene = load_scene(str(write_glb(tmp_path / "glass.glb", doc)), NO_CACHE)
    (material,) = scene.materials
    assert material.alpha_mode.value == "BLEND"
    # Beer-Lambert through 0.5 m with the colour reached at 2 m: c ** (0.5 / 2)
    expected = [0.8 * 0.25 ** 0.25, 0.8, 0.8 * 0.5 ** 0.25, 1.0 - 0.8]
    np.testing.assert_allclose(material.base_color, expected, rtol=1e-6)
    assert not [w for w in scene.warnings if "not supported" in w]
    # thin-walled glass (no thickness) keeps its colour
    volume["thicknessFactor"] = 0.0
    thin = load_scene(str(write_glb(tmp_path / "thin.glb", quad_doc(glass))), NO_CACHE)
    np.testing.assert_allclose(thin.materials[0].base_color, [0.8, 0.8, 0.8, 0.2], rtol=1e-6)


def checker_png(cells: int = 4, texels: int = 8) -> bytes:
    """A cells x cells checker of red and cyan squares, each texels x texels."""
    ij = np.indices((cells * texels, cells * texels)) // texels
    odd = ((ij[0] + ij[1]) % 2).astype(bool)
    pixels = np.where(odd[..., None], np.uint8([230, 30, 30]), np.uint8([30, 200, 230]))
    out = io.BytesIO()
    Image.fromarray(pixels.astype(np.uint8)).save(out, format="PNG")
    return out.getvalue()


def render_albedo(ctx, scene):
    from archwalk.camera import Camera
    from archwalk.render.options import RenderOptions
    from archwalk.render.renderer import Renderer

    renderer = Renderer(ctx, RenderOptions())
    try:
        renderer.set_scene(scene)
        renderer.render(Camera.look_at((0.0, 0.0, 0.0), (0.0, 0.0, -2.0), fov_y_deg=60.0),
                        (64, 48))
        return renderer.read_aov("albedo"), renderer.read_aov("id")
    finally:
        renderer.release()


def test_texture_transform_renders_like_uvs_shifted_by_hand(ctx, tmp_path):
    import imgcheck

    offset, rotation, scale = (0.3, 0.1), 0.4, (1.5, 0.75)
    texture = {"index": 0, "extensions": {"KHR_texture_transform": {
        "offset": list(offset), "rotation": rotation, "scale": list(scale)}}}
    material = {"pbrMetallicRoughness": {"baseColorTexture": texture, "metallicFactor": 0.0}}
    png = checker_png()
    transformed = load_scene(str(write_glb(tmp_path / "t.glb", quad_doc(material, None, png))),
                             NO_CACHE)
    # the spec's uv' = T * R * S * uv, with R = [[cos, sin], [-sin, cos]], applied by hand
    uvs = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float64) * scale
    c, s = np.cos(rotation), np.sin(rotation)
    uvs = uvs @ np.array([[c, s], [-s, c]]).T + offset
    plain_material = {"pbrMetallicRoughness": {"baseColorTexture": {"index": 0},
                                               "metallicFactor": 0.0}}
    by_hand = load_scene(str(write_glb(tmp_path / "h.glb", quad_doc(plain_material, uvs, png))),
                         NO_CACHE)
    untouched = load_scene(str(write_glb(tmp_path / "u.glb", quad_doc(plain_material, None, png))),
                           NO_CACHE)
    image, ids = render_albedo(ctx, transformed)
    expected, _ = render_albedo(ctx, by_hand)
    original, _ = render_albedo(ctx, untouched)
    assert (ids > 0).mean() > 0.5  # the quad fills most of the frame
    imgcheck.assert_close(image, expected, 3.0, "texture_transform_vs_hand_uvs", mask=ids > 0)
    # and the transform is visible: a quarter of the quad's pixels change colour
    changed = np.abs(image.astype(int) - original.astype(int)).max(axis=2) > 60
    assert changed[ids > 0].mean() > 0.25

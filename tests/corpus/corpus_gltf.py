"""glTF / GLB and texture cases of the bad-input corpus (see `make_corpus`), plus the small
valid files they are mutated from (also used by the fuzz tests)."""

from __future__ import annotations

import copy
import json
import os
import struct
import zlib
from dataclasses import dataclass


@dataclass
class Case:
    path: str          # relative to the corpus folder
    expect: str        # "error" | "warn" | "ok"
    why: str           # why this outcome is the right one
    match: str | None = None   # lower-case substring of the error / a warning
    render: bool = False       # in the representative subset that `archwalk render` also runs


# --- PNG ----------------------------------------------------------------------------------------
def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def png_bomb(width: int, height: int) -> bytes:
    """A PNG whose IHDR (valid CRC) claims ``width`` x ``height`` RGB pixels, with one tiny IDAT:
    a decoder that trusts the header allocates width*height*3 bytes."""
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", ihdr)
            + _chunk(b"IDAT", zlib.compress(b"\x00" * 64)) + _chunk(b"IEND", b""))


def png_rgb(width: int, height: int, rgb=(200, 100, 50)) -> bytes:
    """A real, decodable PNG of one colour."""
    row = b"\x00" + bytes(rgb) * width
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", ihdr)
            + _chunk(b"IDAT", zlib.compress(row * height)) + _chunk(b"IEND", b""))


# --- a valid one-triangle glTF ------------------------------------------------------------------
POSITIONS = struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0)
TEXCOORDS = struct.pack("<6f", 0, 0, 1, 0, 0, 1)
INDICES = struct.pack("<3H", 0, 1, 2) + b"\x00\x00"   # padded to 4 bytes
BIN = POSITIONS + TEXCOORDS + INDICES                  # 36 + 24 + 8 = 68 bytes


def triangle_doc(uri: str | None = None) -> dict:
    """glTF JSON of one textured-capable triangle; buffer 0 is the GLB BIN chunk (``uri`` None)
    or the given uri."""
    buffer = {"byteLength": len(BIN)}
    if uri is not None:
        buffer["uri"] = uri
    return {
        "asset": {"version": "2.0", "generator": "archwalk corpus"},
        "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": "tri"}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1},
                                    "indices": 2, "material": 0}]}],
        "materials": [{"name": "m", "pbrMetallicRoughness": {"baseColorFactor": [1, 0.5, 0.2, 1]}}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
             "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"},
            {"bufferView": 2, "componentType": 5123, "count": 3, "type": "SCALAR"},
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 36},
            {"buffer": 0, "byteOffset": 36, "byteLength": 24},
            {"buffer": 0, "byteOffset": 60, "byteLength": 6},
        ],
        "buffers": [buffer],
    }


def glb(doc: dict | bytes, bin_chunk: bytes | None = BIN) -> bytes:
    """GLB bytes: header, JSON chunk (space padded), BIN chunk (zero padded) if given."""
    js = doc if isinstance(doc, bytes) else json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    body = struct.pack("<II", len(js), 0x4E4F534A) + js
    if bin_chunk is not None:
        b = bin_chunk + b"\x00" * (-len(bin_chunk) % 4)
        body += struct.pack("<II", len(b), 0x004E4942) + b
    return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body


def _textured(doc: dict, image: dict) -> dict:
    doc["images"] = [image]
    doc["textures"] = [{"source": 0}]
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {"index": 0}
    return doc


# --- compressed geometry (KHR_draco_mesh_compression, EXT_meshopt_compression) ---------------
# The triangle's POSITIONS as meshoptimizer's ATTRIBUTES stream (header 0xa0, 12-byte rows),
# made once with the meshopt package's encoder so that the corpus needs no encoder.
MESHOPT_POSITIONS = bytes.fromhex(
    "a00000013c000000ffff013c0000007e7d0000010c000000ff010c0000007e00000000000000000000000000"
    "0000000000000000000000000000000000000000")
# A Draco header (magic, version 2.2, triangular mesh, edgebreaker) cut after a few bytes.
DRACO_TRUNCATED = b"DRACO\x02\x02\x01\x01\x00\x00\x00\x05\x00"


def _meshopt_doc(mutate_ext=None, mutate_view=None) -> tuple[dict, bytes]:
    """The triangle with its positions' bufferView meshopt-compressed (the stream after the
    plain BIN; the view's own buffer keeps the uncompressed copy); extension required, so that
    the outcome is a refusal with or without the meshopt package."""
    doc = copy.deepcopy(triangle_doc())
    ext = {"buffer": 0, "byteOffset": len(BIN), "byteLength": len(MESHOPT_POSITIONS),
           "byteStride": 12, "count": 3, "mode": "ATTRIBUTES"}
    view = doc["bufferViews"][0]
    view.update(byteStride=12, extensions={"EXT_meshopt_compression": ext})
    doc["extensionsUsed"] = doc["extensionsRequired"] = ["EXT_meshopt_compression"]
    if mutate_ext:
        mutate_ext(ext)
    if mutate_view:
        mutate_view(view)
    data = BIN + MESHOPT_POSITIONS + b"\x00"
    doc["buffers"][0]["byteLength"] = len(data)
    return doc, data


def compressed_cases(add) -> None:
    """Damaged compressed geometry: one-line refusals naming the extension, whether or not the
    decoder package is installed (without it, the required extension is refused up front)."""
    for rel, ext_edit, view_edit, why in [
        ("meshopt_bad_header", None, None, "the stream's first byte is not 0xa0"),
        ("meshopt_truncated", lambda e: e.update(byteLength=40), None,
         "40 of the 67 compressed bytes"),
        ("meshopt_count_mismatch", lambda e: e.update(count=4), None,
         "count * byteStride differs from the bufferView's byteLength"),
        ("meshopt_stride_mismatch", None, lambda v: v.update(byteStride=16),
         "the bufferView's byteStride differs from the extension's"),
        ("meshopt_bad_mode", lambda e: e.update(mode="POINTS"), None, "no such mode"),
        ("meshopt_lying_count", lambda e: e.update(count=50_000_000),
         lambda v: v.update(byteLength=600_000_000),
         "67 bytes claim 600 MB of vertices: refused before the decoder allocates them"),
    ]:
        doc, data = _meshopt_doc(ext_edit, view_edit)
        if rel == "meshopt_bad_header":
            data = BIN + b"\x55" + MESHOPT_POSITIONS[1:] + b"\x00"
        add(f"gltf/{rel}.glb", glb(doc, data), "error", why, "ext_meshopt_compression")
    doc = copy.deepcopy(triangle_doc())
    doc["bufferViews"].append({"buffer": 0, "byteOffset": len(BIN),
                               "byteLength": len(DRACO_TRUNCATED)})
    doc["meshes"][0]["primitives"][0]["extensions"] = {"KHR_draco_mesh_compression": {
        "bufferView": 3, "attributes": {"POSITION": 0}}}
    doc["extensionsUsed"] = doc["extensionsRequired"] = ["KHR_draco_mesh_compression"]
    data = BIN + DRACO_TRUNCATED + b"\x00\x00"
    doc["buffers"][0]["byteLength"] = len(data)
    add("gltf/draco_truncated.glb", glb(doc, data), "error",
        "a Draco header cut after 14 bytes (without DracoPy: refused as not installed)", "draco")


def gltf_cases(root: str) -> list[Case]:
    cases: list[Case] = []

    def put(rel: str, data: bytes | str) -> None:
        path = os.path.join(root, rel)
        os.makedirs(os.path.dirname(path), exist_ok=True)
        with open(path, "wb") as fh:
            fh.write(data.encode() if isinstance(data, str) else data)

    def add(rel, data, expect, why, match=None, render=False):
        put(rel, data)
        cases.append(Case(rel, expect, why, match, render))

    def doc_case(rel, mutate, expect, why, match=None, render=False):
        """A GLB of the triangle with ``mutate(doc)`` applied to its JSON."""
        doc = copy.deepcopy(triangle_doc())
        mutate(doc)
        add(rel, glb(doc), expect, why, match, render)

    good = glb(triangle_doc())
    add("gltf/valid_reference.glb", good, "ok",
        "the unmodified base: proves the cases below fail for their mutation only", None, True)
    # --- framing ------------------------------------------------------------------------------
    add("gltf/three_bytes.glb", b"glT", "error", "3 bytes cannot hold a GLB header", "glb")
    add("gltf/wrong_magic.glb", b"glTX" + good[4:], "error", "not GLB magic", "glb")
    add("gltf/json_named_glb.glb", json.dumps(triangle_doc("x.bin")), "error",
        "a .glb must be binary; JSON text under that name is refused by magic", "glb")
    add("gltf/version_1.glb", good[:4] + struct.pack("<I", 1) + good[8:], "error",
        "GLB version 1 (glTF 1.0) is not read", "version")
    add("gltf/length_too_big.glb", good[:8] + struct.pack("<I", 10**6) + good[12:], "error",
        "the header claims 1 MB in a 200-byte file", "truncated")
    add("gltf/length_too_small.glb", good[:8] + struct.pack("<I", 4) + good[12:], "error",
        "total length shorter than the header itself", "header")
    add("gltf/chunk_length_huge.glb", good[:12] + struct.pack("<I", 0xFFFFFFF0) + good[16:],
        "error", "the JSON chunk claims 4 GB", "chunk")
    add("gltf/truncated_half.glb", good[:len(good) // 2], "error",
        "cut in the middle (the header's length no longer matches)", "truncated")
    add("gltf/truncated_bin.glb", good[:-40], "error", "cut inside the BIN chunk", None)
    add("gltf/first_chunk_bin.glb", good[:16] + struct.pack("<I", 0x004E4942) + good[20:],
        "error", "the first chunk must be JSON", "json")
    add("gltf/json_not_json.glb", glb(b"{this is not json"), "error",
        "the JSON chunk is not JSON", "json")
    add("gltf/json_not_utf8.glb", glb(b'{"asset": "\xff\xfe"}'), "error",
        "the JSON chunk is not UTF-8", "utf-8")
    add("gltf/json_is_array.glb", glb(b"[1, 2, 3]"), "error", "JSON but not an object", None)
    add("gltf/json_deep_nesting.glb", glb(b"[" * 100000 + b"]" * 100000), "error",
        "nesting 1e5 deep overflows recursive parsers", None)
    add("gltf/no_asset.glb", glb({"meshes": []}), "error", "no 'asset': not glTF 2.0", "asset")
    add("gltf/gltf_1_0.glb", glb({"asset": {"version": "1.0"}}), "error",
        "glTF 1.0 JSON", "1.0")
    # bit flips of the valid file at fixed places: header magic, JSON text, BIN data
    def flip(data: bytes, at: int, bit: int) -> bytes:
        return data[:at] + bytes([data[at] ^ (1 << bit)]) + data[at + 1:]

    add("gltf/bitflip_magic.glb", flip(good, 1, 3), "error", "flipped bit in the magic", "glb")
    add("gltf/bitflip_json_brace.glb", flip(good, 20, 1), "error",
        "the JSON's opening brace becomes 'y': not JSON", "json")
    bin_at = len(good) - len(BIN)
    add("gltf/bitflip_bin_float.glb", flip(good, bin_at + 15, 7), "ok",
        "a sign flipped in a vertex coordinate is still a valid (different) triangle")
    add("gltf/bitflip_bin_index.glb", flip(good, bin_at + 61, 6), "error",
        "an index becomes 16386, past the 3 vertices", "index")
    add("gltf/bitflip_bin_exponent.glb", flip(good, bin_at + 15, 6), "error",
        "1.0f (0x3F800000) becomes 0x7F800000 = inf: a non-finite position", "nan")
    # --- accessors, buffer views, buffers -----------------------------------------------------
    acc = lambda i, **kw: (lambda d: d["accessors"][i].update(**kw))  # noqa: E731
    view = lambda i, **kw: (lambda d: d["bufferViews"][i].update(**kw))  # noqa: E731
    doc_case("gltf/accessor_past_view.glb", acc(0, count=30), "error",
             "30 positions claimed in a 36-byte view", "accessor 0")
    doc_case("gltf/accessor_offset_past_view.glb", acc(0, byteOffset=1000), "error",
             "byteOffset past the view", "accessor 0")
    doc_case("gltf/huge_count.glb", acc(0, count=2**32 - 1), "error",
             "a 4e9-element claim in a 200-byte file must be refused before allocating",
             "accessor 0", True)

    def zero_filled_sparse(d):
        del d["accessors"][0]["bufferView"]
        d["accessors"][0].update(count=2**31, sparse={
            "count": 1, "indices": {"bufferView": 2, "componentType": 5123},
            "values": {"bufferView": 0}})

    doc_case("gltf/huge_count_sparse.glb", zero_filled_sparse, "error",
             "a sparse accessor without data claiming 2^31 zero elements", "allocate")
    doc_case("gltf/view_past_buffer.glb", view(0, byteLength=4000), "error",
             "bufferView longer than its buffer", "bufferview 0")
    doc_case("gltf/buffer_longer_than_bin.glb",
             lambda d: d["buffers"][0].update(byteLength=10**9), "error",
             "buffer declares 1 GB, the BIN chunk has 68 bytes", "buffer 0")
    add("gltf/indices_past_vertices.glb",
        glb(triangle_doc(), POSITIONS + TEXCOORDS + struct.pack("<4H", 0, 1, 7, 0)), "error",
        "indices 0 1 7 with 3 vertices (trimesh would read past the array)", "index 7"),
    doc_case("gltf/component_type_double.glb", acc(0, componentType=5130), "error",
             "5130 (DOUBLE) is not a glTF 2.0 component type", "componenttype")
    doc_case("gltf/indices_float.glb", acc(2, componentType=5126, count=1), "error",
             "indices must be unsigned integers", "indices")
    doc_case("gltf/position_ushort.glb", acc(0, componentType=5123, count=3), "error",
             "POSITION as UNSIGNED_SHORT needs KHR_mesh_quantization (not declared)", "position")
    doc_case("gltf/type_bogus.glb", acc(0, type="VEC7"), "error", "no such accessor type", "type")
    doc_case("gltf/stride_2.glb", view(0, byteStride=2), "error",
             "byteStride below the minimum of 4", "bytestride")
    doc_case("gltf/stride_huge.glb", view(0, byteStride=1 << 30), "error",
             "byteStride above the maximum of 252", "bytestride")
    doc_case("gltf/stride_negative.glb", view(0, byteStride=-12), "error",
             "negative byteStride", "bytestride")
    doc_case("gltf/stride_not_int.glb", view(0, byteStride="12"), "error",
             "byteStride as a string", "bytestride")
    # --- JSON indices ---------------------------------------------------------------------
    doc_case("gltf/node_cycle.glb", lambda d: d.update(
        nodes=[{"mesh": 0, "children": [1]}, {"children": [0]}]), "error",
        "node 0 -> 1 -> 0: an endless transform chain", "cycle")
    doc_case("gltf/node_self_child.glb", lambda d: d["nodes"][0].update(children=[0]), "error",
             "a node that is its own child", "cycle")
    doc_case("gltf/node_two_parents.glb", lambda d: d.update(
        nodes=[{"children": [2]}, {"children": [2]}, {"mesh": 0}], scenes=[{"nodes": [0, 1]}]),
        "error", "a node with two parents is a DAG, not a tree", "child of both")
    doc_case("gltf/negative_scene_node.glb", lambda d: d["scenes"][0].update(nodes=[-1]),
             "error", "negative index in scene.nodes (Python would read the last node)",
             "not a valid index")
    doc_case("gltf/negative_mesh.glb", lambda d: d["nodes"][0].update(mesh=-1), "error",
             "negative mesh index", None)
    doc_case("gltf/negative_accessor.glb",
             lambda d: d["meshes"][0]["primitives"][0]["attributes"].update(POSITION=-1),
             "error", "negative accessor index (trimesh silently reads the last one)", None)
    doc_case("gltf/negative_child.glb", lambda d: d["nodes"][0].update(children=[-2]), "error",
             "negative child index", "not a valid index")
    doc_case("gltf/mesh_out_of_range.glb", lambda d: d["nodes"][0].update(mesh=7), "error",
             "mesh 7 of 1", "mesh 7")
    doc_case("gltf/scene_out_of_range.glb", lambda d: d.update(scene=3), "error",
             "default scene 3 of 1", None)
    doc_case("gltf/material_out_of_range.glb",
             lambda d: d["meshes"][0]["primitives"][0].update(material=9), "error",
             "material 9 of 1", "material")
    doc_case("gltf/bool_as_index.glb", lambda d: d["nodes"][0].update(mesh=True), "error",
             "true is not an index even though Python's bool is an int", None)
    doc_case("gltf/float_index.glb", lambda d: d["nodes"][0].update(mesh=0.5), "error",
             "a fractional index", None)
    doc_case("gltf/nodes_not_array.glb", lambda d: d.update(nodes={"0": {}}), "error",
             "nodes must be an array", "nodes")
    doc_case("gltf/nan_matrix.glb", lambda d: d["nodes"][0].update(
        matrix=[1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 1e309, 0, 0, 1]), "error",
        "1e309 parses to inf: a non-finite transform", "non-finite")
    doc_case("gltf/zero_quaternion.glb", lambda d: d["nodes"][0].update(rotation=[0, 0, 0, 0]),
             "error", "rotation by a zero quaternion is undefined", "quaternion")
    doc_case("gltf/no_meshes.glb", lambda d: d.update(nodes=[{"name": "empty"}]), "error",
             "zero triangles: nothing to walk through", "no triangles")
    compressed_cases(add)
    doc_case("gltf/points_only.glb",
             lambda d: d["meshes"][0]["primitives"][0].update(mode=0), "error",
             "only points: skipped with a warning, then no triangles remain", "no triangles")
    # --- images and buffer URIs -----------------------------------------------------------
    for name, uri, match in [("image_http", "http://example.invalid/wood.png", "remote"),
                             ("image_https", "https://example.invalid/wood.png", "remote"),
                             ("image_passwd", "../../etc/passwd", "leave"),
                             ("image_absolute", "/etc/passwd", "absolute"),
                             ("image_file_url", "file:///etc/passwd", "file:"),
                             ("image_bad_data_uri", "data:image/png;base64,!!!!", "image"),
                             ("image_missing", "missing.png", "not found")]:
        doc_case(f"gltf/{name}.glb", lambda d, u=uri: _textured(d, {"uri": u}), "warn",
                 "an unusable image costs only the texture: base colour with a warning", match,
                 name in ("image_http", "image_passwd"))
    put("gltf/bomb.png", png_bomb(100000, 100000))
    doc_case("gltf/image_bomb.glb", lambda d: _textured(d, {"uri": "bomb.png"}), "warn",
             "IHDR claims 100000x100000 (3e10 bytes): refused before decoding", "100000", True)
    put("gltf/bomb_100m.png", png_bomb(10000, 10000))
    doc_case("gltf/image_bomb_100m.glb", lambda d: _textured(d, {"uri": "bomb_100m.png"}),
             "warn", "1e8 pixels: over archwalk's 8192^2 limit but under PIL's error limit (PIL "
             "only warns there): refused by archwalk's own check", "10000x10000")
    put("gltf/not_image.png", b"GIF89a but not really an image at all")
    doc_case("gltf/image_not_image.glb", lambda d: _textured(d, {"uri": "not_image.png"}),
             "warn", "the image bytes cannot be decoded", "not_image.png")
    doc_case("gltf/image_bad_view.glb",
             lambda d: _textured(d, {"bufferView": 9, "mimeType": "image/png"}), "warn",
             "an image in a bufferView that does not exist", None)
    put("gltf/real.png", png_rgb(4, 4))
    doc_case("gltf/image_ok_reference.glb", lambda d: _textured(d, {"uri": "real.png"}), "ok",
             "a readable texture beside the file: proves the image cases warn for their URI only")
    for name, uri, match in [("buffer_http", "http://example.invalid/x.bin", "remote"),
                             ("buffer_passwd", "../../../../etc/passwd", "leave"),
                             ("buffer_absolute", "/etc/passwd", "absolute"),
                             ("buffer_missing", "nowhere.bin", "not found")]:
        add(f"gltf/{name}.gltf", json.dumps(triangle_doc(uri)), "error",
            "the buffer holds the geometry: without it there is no model", match)
    put("gltf/tri.bin", BIN)
    add("gltf/valid_external.gltf", json.dumps(triangle_doc("tri.bin")), "ok",
        "the unmodified .gltf+.bin base")
    add("gltf/short_bin.gltf", json.dumps(triangle_doc("short.bin")), "error",
        "the .bin is shorter than byteLength", "buffer 0")
    put("gltf/short.bin", BIN[:20])
    add("gltf/binary_blob.gltf", bytes(range(256)) * 4, "error",
        "a .gltf that is binary garbage", None)
    add("gltf/glb_named_gltf.gltf", good, "ok",
        "GLB bytes under a .gltf name: recognised by the magic and read (harmless)")
    huge = copy.deepcopy(triangle_doc())
    huge["nodes"][0]["scale"] = [1e7, 1e7, 1e7]
    add("gltf/one_huge_triangle.glb", glb(huge), "ok",
        "a 1e7 m triangle is at the normaliser's size limit (MAX_SIZE_M = 1e7 m): usable, "
        "the camera backs off to see it", None, True)
    huge["nodes"][0]["scale"] = [1e8, 1e8, 1e8]
    add("gltf/too_huge_triangle.glb", glb(huge), "error",
        "1e8 m across is past the size limit: a corrupt file or wrong units", "across")
    # 1000 vertices, a mesh of 1000 primitives all using them, 40 nodes using that mesh:
    # 4e7 vertices placed from an 80 kB file (each node gets its own copy of its mesh).
    n = 1000
    grid = [(i % 10, (i // 10) % 10, i // 100) for i in range(n)]
    reuse_bin = b"".join(struct.pack("<3f", *v) for v in grid) + struct.pack(f"<{n - 1}I",
                                                                           *range(n - 1))
    reuse = {"asset": {"version": "2.0"}, "scenes": [{"nodes": list(range(40))}],
             "nodes": [{"mesh": 0, "translation": [i * 20, 0, 0]} for i in range(40)],
             "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}] * 1000}],
             "accessors": [{"bufferView": 0, "componentType": 5126, "count": n, "type": "VEC3"},
                           {"bufferView": 1, "componentType": 5125, "count": n - 1,
                            "type": "SCALAR"}],
             "bufferViews": [{"buffer": 0, "byteLength": 12 * n},
                             {"buffer": 0, "byteOffset": 12 * n, "byteLength": 4 * (n - 1)}],
             "buffers": [{"byteLength": len(reuse_bin)}]}
    add("gltf/reuse_bomb.glb", glb(json.dumps(reuse, separators=(",", ":")).encode(), reuse_bin),
        "error", "4e7 vertices placed from an 80 kB file by reusing one mesh: refused before "
        "allocating (a 2 GB address space ran out / segfaulted in numpy before the fix)",
        "more than", True)
    snan_uv = bytearray(BIN)
    snan_uv[44:48] = struct.pack("<I", 0x7F800001)  # a signalling NaN: warns when cast
    add("gltf/snan_texcoord.glb", glb(triangle_doc(), bytes(snan_uv)), "warn",
        "a NaN texture coordinate is repaired (set to 0) with a warning, found by the fuzzer: "
        "the signalling NaN made numpy print a RuntimeWarning on stderr", "texture coordinates")
    bad_normals = copy.deepcopy(triangle_doc())
    bad_normals["meshes"][0]["primitives"][0]["attributes"]["NORMAL"] = 3
    bad_normals["accessors"].append({"bufferView": 3, "componentType": 5126, "count": 3,
                                     "type": "VEC3"})
    bad_normals["bufferViews"].append({"buffer": 0, "byteOffset": 68, "byteLength": 36})
    bad_normals["buffers"][0]["byteLength"] = 104
    normals_bin = struct.pack("<9I", 0x7F800001, 0, 0, 0x7F800000, 0, 0, 0, 0, 0x3F800000)
    add("gltf/nan_normals.glb", glb(bad_normals, BIN + normals_bin), "warn",
        "NaN and inf normals are recomputed with a warning", "normals")
    degenerate = struct.pack("<9f", 0, 0, 0, 1, 0, 0, 2, 0, 0)
    add("gltf/degenerate_only.glb", glb(triangle_doc(), degenerate + BIN[36:]), "error",
        "three collinear points only: no surface, refused like an empty file", "no surface")
    # --- emission: decoration only, so a bad value is a warning and no emission ----------------
    for name, factor in (("emissive_factor_short", [1, 1]), ("emissive_factor_string", "1 1 1"),
                         ("emissive_factor_nan", [float("nan"), 0, 0])):
        doc_case(f"gltf/{name}.glb", lambda d, f=factor: d["materials"][0].update(
            emissiveFactor=f), "warn", "a malformed emissiveFactor: no emission, one warning",
            "emissivefactor", render=name == "emissive_factor_nan")
    doc_case("gltf/emissive_strength_negative.glb", lambda d: d["materials"][0].update(
        emissiveFactor=[1, 1, 1], extensions={
            "KHR_materials_emissive_strength": {"emissiveStrength": -3}}), "warn",
        "a negative emissiveStrength: strength 1, one warning", "emissivestrength")
    return cases

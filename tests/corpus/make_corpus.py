"""Generate the bad-input corpus: small hostile or malformed model files, each with the outcome
archwalk must give for it.

    python tests/corpus/make_corpus.py OUT_DIR      # writes the files, prints one line per case

`make_corpus(out_dir) -> list[Case]` writes every file (deterministic bytes, no randomness; most
under 1 kB, the largest — the amplification bombs — about 230 kB) and returns the cases.
``Case.expect`` is

* ``"error"``: `archwalk info` exits 2 with one line ``archwalk: error: <file>: <problem>``
  (``match``, if set, is a lower-case substring of the problem);
* ``"warn"``: exits 0 and reports a warning containing ``match`` (the file is usable);
* ``"ok"``: exits 0 (the hostile part is harmless, e.g. a lie in a comment).

The glTF and texture cases live in `corpus_gltf`, the three.js legacy (format 3) ones in
`corpus_threejs_legacy` (same folder); this module holds the driver and the OBJ/MTL, three.js
format 4, PLY, STL and generic cases.  The files are written by tests into a temp
folder; they are never committed.
"""

from __future__ import annotations

import io
import json
import os
import struct
import sys
import zipfile

if __package__:  # imported as corpus.make_corpus (tests/ on sys.path)
    from . import corpus_gltf, corpus_threejs_legacy
else:  # run as a script: this folder is not a regular package
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import corpus_gltf
    import corpus_threejs_legacy

Case, png_bomb = corpus_gltf.Case, corpus_gltf.png_bomb

TRI_OBJ = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"


def _write(root: str, rel: str, data: bytes | str) -> None:
    path = os.path.join(root, rel)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "wb") as fh:
        fh.write(data.encode() if isinstance(data, str) else data)


def _obj_cases(root: str) -> list[Case]:
    w = lambda rel, data: _write(root, rel, data)  # noqa: E731
    cases = []

    def add(rel, data, expect, why, match=None, render=False):
        w(rel, data)
        cases.append(Case(rel, expect, why, match, render))

    add("obj/face_index_out_of_range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "error",
        "face refers to vertex 9 of 3: the geometry is wrong, nothing sensible to draw", "9")
    add("obj/face_index_zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", "error",
        "OBJ indices start at 1; 0 is invalid (trimesh silently accepts it)", "0")
    add("obj/negative_index_out_of_range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -9\n",
        "error", "relative index -9 reaches before the first vertex", "-9")
    add("obj/non_numeric_vertex.obj", "v 0 0 0\nv 1 abc 0\nv 0 1 0\nf 1 2 3\n", "error",
        "a coordinate that is not a number: the vertex cannot be placed", "abc")
    add("obj/non_numeric_face.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 two 3\n", "error",
        "a face index that is not a number", "two")
    add("obj/nan_coordinate.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", "error",
        "NaN positions poison bounds, ray casts and the camera: refused by the normaliser", "nan")
    add("obj/inf_coordinate.obj", "v 0 0 0\nv inf 0 0\nv 0 1 0\nf 1 2 3\n", "error",
        "infinite positions: same as NaN", None)
    add("obj/inf_quad.obj", "v 0 0 0\nv 1 0 0\nv 1 inf 0\nv 0 1 0\nf 1 2 3 4\n", "error",
        "inf in a quad: refused, and no numpy warning from splitting the quad", "nan")
    add("obj/huge_count_comment.obj", "# 10000000 vertices, 20000000 faces\n" + TRI_OBJ, "ok",
        "a claim in a comment allocates nothing; the one real triangle loads", None, True)
    add("obj/only_vertices.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n", "error",
        "zero triangles: nothing to walk through", "no faces")
    add("obj/only_comments.obj", "# nothing here\n\n# at all\n", "error",
        "zero triangles", "no faces")
    add("obj/one_huge_triangle.obj", "v 0 0 0\nv 1e7 0 0\nv 0 1e7 0\nf 1 2 3\n", "ok",
        "1e7 units is guessed as mm (10 km): usable", None, True)
    add("obj/too_huge_triangle.obj", "v 0 0 0\nv 1e12 0 0\nv 0 1e12 0\nf 1 2 3\n", "error",
        "1e12 units is past MAX_FILE_COORD: a corrupt file", "corrupt")
    add("obj/degenerate_only.obj",
        "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 5 5 5\nf 1 2 3\nf 4 4 4\nf 1 1 2\n", "error",
        "only zero-area triangles: nothing to draw or walk on, refused like an empty file",
        "no surface")
    add("obj/binary_blob.obj", bytes(range(256)) * 8, "error",
        "binary garbage is not an OBJ", None)
    add("obj/nul_bytes.obj", TRI_OBJ.encode().replace(b"\n", b"\x00\n"), "error",
        "NUL bytes: a binary file misnamed .obj", None)
    add("obj/two_vertex_face.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", "error",
        "a face of 2 vertices has no area and is the only face", None)
    add("obj/utf16.obj", TRI_OBJ.encode("utf-16"), "error",
        "UTF-16 text is not what any exporter writes; it parses as garbage", None)
    # --- MTL references -------------------------------------------------------------------
    add("obj/missing_mtl.obj", "mtllib nowhere.mtl\nusemtl wood\n" + TRI_OBJ, "warn",
        "a missing MTL only loses colours: load with a warning", "nowhere.mtl", True)
    add("obj/mtllib_self.obj", "mtllib mtllib_self.obj\nusemtl a\n" + TRI_OBJ, "warn",
        "the OBJ names itself as its MTL: its lines are not MTL statements; no loop, "
        "usemtl a is unknown", None)
    w("obj/loop_a.mtl", "newmtl a\nKd 1 0 0\nmtllib loop_b.mtl\nmap_Kd loop_a.mtl\n")
    w("obj/loop_b.mtl", "newmtl b\nmtllib loop_a.mtl\n")
    add("obj/mtl_loop.obj", "mtllib loop_a.mtl loop_b.mtl\nusemtl a\n" + TRI_OBJ, "warn",
        "MTLs that name each other (mtllib is not an MTL statement) and a map_Kd that is the "
        "MTL itself: read each once, the texture is not an image", "loop_a.mtl")
    add("obj/mtllib_twice.obj", "mtllib loop_b.mtl\nmtllib loop_b.mtl\nusemtl b\n" + TRI_OBJ,
        "ok", "the same MTL twice is read once and is harmless", None)
    w("obj/not_image.mtl", "newmtl t\nmap_Kd not_image.png\n")
    w("obj/not_image.png", "this is a text file, not a PNG\n")
    add("obj/texture_not_image.obj",
        "mtllib not_image.mtl\nusemtl t\nvt 0 0\nvt 1 0\nvt 0 1\n"
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1 2/2 3/3\n", "warn",
        "an undecodable texture falls back to the base colour", "not_image.png", True)
    w("obj/bomb.mtl", "newmtl t\nmap_Kd bomb.png\n")
    w("obj/bomb.png", png_bomb(100000, 100000))
    add("obj/texture_bomb.obj",
        "mtllib bomb.mtl\nusemtl t\nvt 0 0\nvt 1 0\nvt 0 1\n"
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1 2/2 3/3\n", "warn",
        "a PNG claiming 100000x100000 pixels is refused before decoding", "bomb.png", True)
    w("obj/passwd.mtl", "newmtl t\nmap_Kd ../../../../../../../etc/passwd\n")
    add("obj/texture_passwd.obj", "mtllib passwd.mtl\nusemtl t\n" + TRI_OBJ, "warn",
        "MTL paths may leave the folder (documented: exporters write ../tex and absolute "
        "paths); /etc/passwd is then not an image", None)
    add("obj/mtllib_url.obj", "mtllib http://example.invalid/x.mtl\nusemtl a\n" + TRI_OBJ,
        "warn", "a URL is never fetched; the MTL counts as missing", None)
    os.makedirs(os.path.join(root, "obj/model.obj"), exist_ok=True)
    cases.append(Case("obj/model.obj", "error", "a directory named like a model file",
                      "directory"))
    return cases


def _ply(header_lines: list[str], body: bytes | str) -> bytes:
    head = "ply\n" + "\n".join(header_lines) + "\nend_header\n"
    return head.encode() + (body.encode() if isinstance(body, str) else body)


def _stl_binary(triangles: list[tuple], claimed: int | None = None) -> bytes:
    out = bytearray(b"archwalk corpus binary stl".ljust(80, b" "))
    out += struct.pack("<I", len(triangles) if claimed is None else claimed)
    for tri in triangles:
        out += struct.pack("<3f", 0, 0, 1)
        for v in tri:
            out += struct.pack("<3f", *v)
        out += b"\x00\x00"
    return bytes(out)


TRI = ((0, 0, 0), (1, 0, 0), (0, 1, 0))
PLY_VERTEX = ["element vertex 3", "property float x", "property float y", "property float z"]
PLY_FACE = ["element face 1", "property list uchar int vertex_indices"]


def _3mf(vertex_count: int, item_count: int) -> bytes:
    """A 3MF (zip, fixed timestamps: deterministic) of one mesh placed ``item_count`` times."""
    # Vertex 3j + r: corner r of a unit right triangle j (none degenerate).
    verts = "".join(f'<vertex x="{2 * (i // 3 % 10) + (i % 3 == 1)}" y="{int(i % 3 == 2)}" '
                    f'z="{i // 30}"/>' for i in range(vertex_count))
    tris = "".join(f'<triangle v1="{i}" v2="{i + 1}" v3="{i + 2}"/>'
                   for i in range(0, vertex_count - 2, 3))
    items = "".join(f'<item objectid="1" transform="1 0 0 0 1 0 0 0 1 {i * 20} 0 0"/>'
                    for i in range(item_count))
    parts = {
        "[Content_Types].xml": '<?xml version="1.0" encoding="UTF-8"?><Types xmlns="http://'
        'schemas.openxmlformats.org/package/2006/content-types"><Default Extension="rels" '
        'ContentType="application/vnd.openxmlformats-package.relationships+xml"/><Default '
        'Extension="model" ContentType="application/vnd.ms-package.3dmanufacturing-3dmodel+xml"'
        '/></Types>',
        "_rels/.rels": '<?xml version="1.0" encoding="UTF-8"?><Relationships xmlns="http://'
        'schemas.openxmlformats.org/package/2006/relationships"><Relationship Target="/3D/'
        '3dmodel.model" Id="rel0" Type="http://schemas.microsoft.com/3dmanufacturing/2013/01/'
        '3dmodel"/></Relationships>',
        "3D/3dmodel.model": '<?xml version="1.0" encoding="UTF-8"?><model unit="millimeter" '
        'xmlns="http://schemas.microsoft.com/3dmanufacturing/core/2015/02"><resources>'
        f'<object id="1" type="model"><mesh><vertices>{verts}</vertices><triangles>{tris}'
        f'</triangles></mesh></object></resources><build>{items}</build></model>',
    }
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as archive:
        for name, text in parts.items():
            info = zipfile.ZipInfo(name, date_time=(2020, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            archive.writestr(info, text)
    return out.getvalue()


def _other_cases(root: str) -> list[Case]:
    cases = []

    def add(rel, data, expect, why, match=None, render=False):
        _write(root, rel, data)
        cases.append(Case(rel, expect, why, match, render))

    body = "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"
    add("ply/lying_vertex_count.ply",
        _ply(["format ascii 1.0", "element vertex 1000000"] + PLY_VERTEX[1:] + PLY_FACE, body),
        "error", "the header claims a million vertices; the file holds three (trimesh read "
        "the face line as a vertex and reported 'no triangles')", "truncated")
    add("ply/lying_face_count_ascii.ply",
        _ply(["format ascii 1.0"] + PLY_VERTEX + ["element face 2000000000", PLY_FACE[1]], body),
        "error", "2e9 faces declared, one present: trimesh silently loaded the one; a truncated "
        "file is refused like a truncated GLB", "truncated", True)
    add("ply/lying_face_count_binary.ply",
        _ply(["format binary_little_endian 1.0"] + PLY_VERTEX
             + ["element face 100000000", PLY_FACE[1]],
             struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0) + struct.pack("<B3i", 3, 0, 1, 2)),
        "error", "a binary PLY claiming 1e8 faces in 50 bytes must not allocate for the claim",
        None, True)
    add("ply/face_index_out_of_range.ply",
        _ply(["format ascii 1.0"] + PLY_VERTEX + PLY_FACE, "0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n"),
        "error", "vertex 7 of 3", None)
    add("ply/negative_face_index.ply",
        _ply(["format ascii 1.0"] + PLY_VERTEX + PLY_FACE, "0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n"),
        "error", "negative indices are out of range in PLY", None)
    add("ply/non_numeric.ply",
        _ply(["format ascii 1.0"] + PLY_VERTEX + PLY_FACE, "0 0 0\n1 x 0\n0 1 0\n3 0 1 2\n"),
        "error", "not a number", None)
    add("ply/superscript_count.ply",
        _ply(["format ascii 1.0", "element vertex \u00b2"] + PLY_VERTEX[1:] + PLY_FACE, body),
        "error", "'²' passes str.isdigit() but is no count (found by the fuzzer)", None)
    add("ply/no_end_header.ply", "ply\nformat ascii 1.0\nelement vertex 3\n", "error",
        "header never ends", None)
    add("ply/vertices_only.ply",
        _ply(["format ascii 1.0"] + PLY_VERTEX, "0 0 0\n1 0 0\n0 1 0\n"), "error",
        "a point cloud has no triangles", "no triangles")
    add("stl/count_exceeds_size.stl", _stl_binary([TRI], claimed=4000000000), "error",
        "the header claims 4e9 triangles (200 GB) in a 134-byte file", "truncated", True)
    add("stl/binary_truncated.stl", _stl_binary([TRI, TRI])[:-30], "error",
        "the last triangle is cut off", "truncated")
    add("stl/ascii_empty_solid.stl", "solid empty\nendsolid empty\n", "error",
        "zero triangles", None)
    add("stl/ascii_garbage.stl", "solid x\nfacet normal a b c\nouter loop\nvertex 1 2\n", "error",
        "a broken ASCII STL", None)
    add("stl/nan_binary.stl", _stl_binary([((0, 0, 0), (float("nan"), 0, 0), (0, 1, 0))]),
        "error", "NaN positions are refused by the normaliser", None)
    add("stl/inf_ascii.stl", "solid x\nfacet normal 0 0 1\nouter loop\nvertex inf 0 0\n"
        "vertex 1 0 0\nvertex 0 1e39 0\nendloop\nendfacet\nendsolid x\n", "error",
        "inf and a float32 overflow in an ASCII STL: non-finite positions", "nan")
    add("stl/degenerate_only.stl", _stl_binary([((0, 0, 0), (1, 0, 0), (2, 0, 0))] * 2), "error",
        "only zero-area triangles: nothing to draw, refused like an empty file", "no surface")
    add("other/valid_reference.3mf", _3mf(30, 3), "ok",
        "the 3MF writer below makes readable files", None)
    add("other/reuse_bomb.3mf", _3mf(30000, 1200), "error",
        "a 135 kB 3MF placing one 30000-vertex mesh 1200 times (3.6e7 vertices): refused before "
        "copying (segfaulted / ran out of a 2 GB address space before the fix)", "more than")
    add("other/not_zip.3mf", b"PK\x03\x04 this is not really a zip", "error",
        "3MF is a zip; this is not", None)
    add("other/not_xml.dae", "<COLLADA><library_geometries><geometry>", "error",
        "truncated XML", None)
    add("other/off_lying.off", "OFF\n3000000 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "error",
        "an OFF header claiming 3e6 vertices", None)
    # --- three.js JSON --------------------------------------------------------------------
    geometry = {"uuid": "g", "type": "BufferGeometry", "data": {"attributes": {"position": {
        "itemSize": 3, "type": "Float32Array", "array": [0, 0, 0, 1, 0, 0, 0, 1, 0]}}}}
    scene = {"metadata": {"version": 4.5, "type": "Object", "generator": "corpus"},
             "geometries": [geometry], "materials": [{"uuid": "m", "type": "MeshBasicMaterial"}],
             "object": {"uuid": "o", "type": "Mesh", "geometry": "g", "material": "m",
                        "matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]}}

    def three(rel, mutate, expect, why, match=None, render=False):
        doc = json.loads(json.dumps(scene))
        mutate(doc)
        add(rel, json.dumps(doc), expect, why, match, render)

    three("threejs/valid_reference.json", lambda d: None, "ok",
          "the unmodified base: proves the three.js cases fail for their mutation only")
    three("threejs/wrong_metadata_type.json",
          lambda d: d["metadata"].update(type="Geometry"), "error",
          "metadata.type says this is not an Object scene", "three.js")
    three("threejs/format_3.json",
          lambda d: d.update(metadata={"formatVersion": 3.1}), "error",
          "format 3 metadata on a format-4 body: read as a legacy model, which has no faces",
          "no faces")
    three("threejs/no_metadata.json", lambda d: d.pop("metadata"), "error",
          "plain JSON without metadata is not a model", "three.js")
    three("threejs/index_out_of_range.json",
          lambda d: d["geometries"][0]["data"].update(index={"type": "Uint16Array",
                                                             "array": [0, 1, 5]}),
          "error", "index 5 of 3 vertices", "5")
    three("threejs/position_not_numbers.json",
          lambda d: d["geometries"][0]["data"]["attributes"]["position"].update(
              array=[0, 0, 0, "x", 0, 0, 0, 1, 0]), "error", "a string among the floats", None)
    three("threejs/huge_item_size.json",
          lambda d: d["geometries"][0]["data"]["attributes"]["position"].update(
              itemSize=1000000000), "error", "itemSize does not fit the array", None)
    three("threejs/missing_geometry.json",
          lambda d: d["object"].update(geometry="nope"), "error",
          "the mesh names a geometry that does not exist: the only mesh is gone", None)
    three("threejs/image_passwd.json",
          lambda d: d.update(images=[{"uuid": "i", "url": "../../../../etc/passwd"}],
                             textures=[{"uuid": "t", "image": "i"}],
                             materials=[{"uuid": "m", "type": "MeshBasicMaterial", "map": "t"}]),
          "warn", "image paths leaving the folder are refused: base colour with a warning",
          "passwd")
    reuse = json.loads(json.dumps(scene))
    reuse["geometries"][0]["data"]["attributes"]["position"]["array"] = [
        v for i in range(9999) for v in (i % 10, (i // 10) % 10, i // 100)]
    reuse["object"] = {"uuid": "s", "type": "Scene", "children": [
        {"type": "Mesh", "geometry": "g", "material": "m"}] * 3400}
    add("threejs/reuse_bomb.json", json.dumps(reuse, separators=(",", ":")), "error",
        "3.4e7 vertices placed from a 170 kB file by 3400 objects reusing one geometry: refused "
        "before allocating", "more than")
    add("threejs/deep_nesting.json", '{"metadata":{"version":4.5,"type":"Object"},"object":'
        + '{"type":"Group","children":[' * 3000 + "{}" + "]}" * 3000 + "}", "error",
        "3000 nested groups: past the JSON parser's recursion limit", "nested")
    add("threejs/not_json.json", "{\"metadata\": {\"type\": \"Object\", ", "error",
        "truncated JSON", None)
    # --- generic --------------------------------------------------------------------------
    for ext in ("glb", "gltf", "obj", "json", "js", "ply", "stl"):
        add(f"generic/empty.{ext}", b"", "error", "an empty file", "empty")
    add("generic/model.fbx", b"Kaydara FBX Binary  \x00", "error",
        "unknown extension: the message lists the supported ones", "unsupported")
    add("generic/no_extension", TRI_OBJ, "error", "no extension at all", "unsupported")
    os.symlink("does_not_exist.obj", os.path.join(root, "generic/broken_link.obj"))
    cases.append(Case("generic/broken_link.obj", "error", "a dangling symbolic link",
                      "broken symbolic link"))
    return cases


def make_corpus(out_dir: str) -> list[Case]:
    """Write every corpus file under ``out_dir`` (created; must not hold an older corpus) and
    return the cases, paths relative to ``out_dir``."""
    out_dir = os.fspath(out_dir)
    os.makedirs(out_dir, exist_ok=True)
    cases = corpus_gltf.gltf_cases(out_dir) + _obj_cases(out_dir) + _other_cases(out_dir)
    cases += corpus_threejs_legacy.legacy_cases(out_dir, _write)
    names = [c.path for c in cases]
    if len(set(names)) != len(names):
        raise AssertionError("duplicate corpus case names")
    return cases


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: make_corpus.py OUT_DIR")
    for case in make_corpus(sys.argv[1]):
        print(f"{case.expect:5}  {case.path}  -- {case.why}")

"""The glTF 2.0 reader: geometry, hierarchy, materials, textures, URIs and malformed files.

Every file is built by hand in tmp_path (`GltfBuilder`), so each test knows exactly what the
file holds and checks the reader against the math.
"""

from __future__ import annotations

import base64
import io
import json
import math
import os
import struct
import sys

import numpy as np
import pytest
from PIL import Image

from archwalk.errors import InputError
from archwalk.loaders import gltf
from archwalk.scene import AlphaMode

FLOAT, UBYTE, USHORT, UINT, SHORT = 5126, 5121, 5123, 5125, 5122
TRI = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)


class GltfBuilder:
    """Builds glTF JSON plus one binary buffer; writes .glb, .gltf+.bin or data-URI .gltf."""

    def __init__(self):
        self.json = {"asset": {"version": "2.0"}, "scenes": [{"nodes": []}], "scene": 0,
                     "nodes": [], "meshes": [], "accessors": [], "bufferViews": [],
                     "buffers": [{"byteLength": 0}]}
        self.bin = bytearray()

    def view(self, data: bytes, stride: int | None = None) -> int:
        while len(self.bin) % 4:
            self.bin.append(0)
        v = {"buffer": 0, "byteOffset": len(self.bin), "byteLength": len(data)}
        if stride:
            v["byteStride"] = stride
        self.bin += data
        self.json["bufferViews"].append(v)
        return len(self.json["bufferViews"]) - 1

    def accessor(self, array, ctype: int, atype: str, normalized: bool = False,
                 view: int | None = None, offset: int = 0, count: int | None = None) -> int:
        array = np.asarray(array)
        if view is None:
            view = self.view(array.tobytes())
        acc = {"bufferView": view, "componentType": ctype, "type": atype,
               "count": int(count if count is not None else len(array))}
        if offset:
            acc["byteOffset"] = offset
        if normalized:
            acc["normalized"] = True
        self.json["accessors"].append(acc)
        return len(self.json["accessors"]) - 1

    def primitive(self, positions, indices=None, normals=None, uvs=None, material=None,
                  mode=None, index_type=UINT) -> dict:
        attrs = {"POSITION": self.accessor(np.asarray(positions, np.float32), FLOAT, "VEC3")}
        if normals is not None:
            attrs["NORMAL"] = self.accessor(np.asarray(normals, np.float32), FLOAT, "VEC3")
        if uvs is not None:
            attrs["TEXCOORD_0"] = self.accessor(np.asarray(uvs, np.float32), FLOAT, "VEC2")
        prim = {"attributes": attrs}
        if indices is not None:
            dtype = {UBYTE: np.uint8, USHORT: np.uint16, UINT: np.uint32}[index_type]
            prim["indices"] = self.accessor(np.asarray(indices, dtype).ravel(), index_type,
                                            "SCALAR")
        if material is not None:
            prim["material"] = material
        if mode is not None:
            prim["mode"] = mode
        return prim

    def mesh(self, primitives: list[dict], name: str | None = None) -> int:
        m = {"primitives": primitives}
        if name:
            m["name"] = name
        self.json["meshes"].append(m)
        return len(self.json["meshes"]) - 1

    def node(self, root: bool = True, **fields) -> int:
        self.json["nodes"].append(fields)
        index = len(self.json["nodes"]) - 1
        if root:
            self.json["scenes"][0]["nodes"].append(index)
        return index

    def material(self, **fields) -> int:
        self.json.setdefault("materials", []).append(fields)
        return len(self.json["materials"]) - 1

    def image_texture(self, image: dict) -> int:
        self.json.setdefault("images", []).append(image)
        self.json.setdefault("textures", []).append({"source": len(self.json["images"]) - 1})
        return len(self.json["textures"]) - 1

    def _final_json(self) -> dict:
        doc = json.loads(json.dumps(self.json))
        if not doc["buffers"][0]["byteLength"]:  # a test may set a wrong length on purpose
            doc["buffers"][0]["byteLength"] = len(self.bin)
        return doc

    def glb(self) -> bytes:
        js = json.dumps(self._final_json()).encode()
        js += b" " * (-len(js) % 4)
        bin_ = bytes(self.bin) + b"\0" * (-len(self.bin) % 4)
        total = 12 + 8 + len(js) + 8 + len(bin_)
        return (struct.pack("<4sII", b"glTF", 2, total) + struct.pack("<II", len(js), 0x4E4F534A)
                + js + struct.pack("<II", len(bin_), 0x004E4942) + bin_)

    def write_glb(self, path) -> str:
        path.write_bytes(self.glb())
        return str(path)

    def write_gltf(self, path, bin_name: str = "model.bin") -> str:
        doc = self._final_json()
        doc["buffers"][0]["uri"] = bin_name
        (path.parent / bin_name).write_bytes(bytes(self.bin))
        path.write_text(json.dumps(doc))
        return str(path)

    def write_embedded(self, path) -> str:
        doc = self._final_json()
        doc["buffers"][0]["uri"] = ("data:application/octet-stream;base64,"
                                    + base64.b64encode(bytes(self.bin)).decode())
        path.write_text(json.dumps(doc))
        return str(path)


def png_bytes(pixels: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(pixels.astype(np.uint8), "RGBA").save(buf, format="PNG")
    return buf.getvalue()


def quad_rgba() -> np.ndarray:
    """2x2 image: red, green on the top row; blue, white below."""
    return np.array([[[255, 0, 0, 255], [0, 255, 0, 255]],
                     [[0, 0, 255, 255], [255, 255, 255, 128]]], np.uint8)


def simple(b: GltfBuilder, **node_fields) -> int:
    return b.node(mesh=b.mesh([b.primitive(TRI, [0, 1, 2])]), **node_fields)


def read_err(path) -> str:
    with pytest.raises(InputError) as info:
        gltf.read(str(path), None)
    return info.value.message


# --- hierarchy and transforms -----------------------------------------------------------------
def test_parent_child_rotation_translation_scale(tmp_path):
    b = GltfBuilder()
    mesh = b.mesh([b.primitive(TRI, [0, 1, 2], normals=[[0, 0, 1]] * 3)], name="tri")
    child = b.node(root=False, name="child", mesh=mesh, translation=[0, 0, 5], scale=[2, 2, 2])
    s = math.sqrt(0.5)  # 90 degrees about +Y: (x, y, z) -> (z, y, -x)
    b.node(name="parent", children=[child], translation=[10, 0, 0], rotation=[0, s, 0, s])
    scene = gltf.read(b.write_glb(tmp_path / "h.glb"), None)
    assert [o.name for o in scene.objects] == ["parent", "child"]
    parent, obj = scene.objects
    assert parent.primitives == []
    prim = obj.primitives[0]
    # child: (1,0,0) -> scale 2 -> (2,0,0) -> +(0,0,5) -> (2,0,5); parent: rotate -> (5,0,-2),
    # translate -> (15,0,-2).
    np.testing.assert_allclose(prim.positions[1], [15, 0, -2], atol=1e-12)
    np.testing.assert_allclose(prim.positions[0], [15, 0, 0], atol=1e-12)
    np.testing.assert_allclose(prim.normals, [[1, 0, 0]] * 3, atol=1e-6)
    assert prim.positions.dtype == np.float64
    np.testing.assert_allclose(obj.world_transform[:3, 3], [15, 0, 0], atol=1e-12)
    np.testing.assert_allclose(obj.world_transform @ [1, 0, 0, 1], [15, 0, -2, 1], atol=1e-12)
    assert scene.native_units == "m" and scene.native_up == "y" and scene.format == "gltf"


def test_matrix_node_and_nonuniform_scale_normals(tmp_path):
    b = GltfBuilder()
    tilted = np.array([[0, 0, 0], [1, -1, 0], [0, 0, 1]], np.float32)  # plane x + y = 0
    n = np.array([1, 1, 0]) / math.sqrt(2)
    mesh = b.mesh([b.primitive(tilted, [0, 1, 2], normals=[n] * 3)])
    m = np.diag([3.0, 1.0, 1.0, 1.0])
    m[:3, 3] = [1, 2, 3]
    b.node(mesh=mesh, matrix=m.T.ravel().tolist())  # column-major in the file
    prim = gltf.read(b.write_glb(tmp_path / "m.glb"), None).objects[0].primitives[0]
    np.testing.assert_allclose(prim.positions[1], [4, 1, 3])
    p = prim.positions
    for normal in prim.normals:  # the transformed normal stays perpendicular to the surface
        assert abs(np.dot(normal, p[1] - p[0])) < 1e-6 and abs(np.dot(normal, p[2] - p[0])) < 1e-6
        assert abs(np.linalg.norm(normal) - 1) < 1e-6
    expected = np.array([1 / 3, 1, 0]) / np.linalg.norm([1 / 3, 1, 0])  # inverse transpose
    np.testing.assert_allclose(prim.normals[0], expected, atol=1e-6)


def test_mirrored_node_flips_winding(tmp_path):
    b = GltfBuilder()
    simple(b, name="mirror", scale=[-1, 1, 1])
    prim = gltf.read(b.write_glb(tmp_path / "mir.glb"), None).objects[0].primitives[0]
    tri = prim.positions[prim.indices[0]]
    # The mirror in x keeps the triangle facing +z; the front must still be counter-clockwise.
    normal = np.cross(tri[1] - tri[0], tri[2] - tri[0])
    assert normal[2] > 0
    assert sorted(map(tuple, tri.tolist())) == sorted([(0, 0, 0), (-1, 0, 0), (0, 1, 0)])


def test_empty_named_node_kept_and_unnamed_dropped(tmp_path):
    b = GltfBuilder()
    simple(b, name="floor")
    b.node(name="spawn", translation=[1, 2, 3])
    b.node(translation=[4, 5, 6])  # no name, no mesh: nothing to keep
    scene = gltf.read(b.write_glb(tmp_path / "s.glb"), None)
    assert [o.name for o in scene.objects] == ["floor", "spawn"]
    spawn = scene.objects[1]
    assert spawn.primitives == []
    np.testing.assert_allclose(spawn.world_transform[:3, 3], [1, 2, 3])


def test_names_fall_back_and_are_unique(tmp_path):
    b = GltfBuilder()
    plain = b.mesh([b.primitive(TRI, [0, 1, 2])])
    door = b.mesh([b.primitive(TRI, [0, 1, 2])], name="Door")
    b.node(name="Wall", mesh=plain)
    b.node(name="Wall", mesh=plain)
    b.node(mesh=door)
    b.node(mesh=plain)
    b.node(name="Wall", mesh=plain)
    names = [o.name for o in gltf.read(b.write_glb(tmp_path / "n.glb"), None).objects]
    assert names == ["Wall", "Wall.1", "Door", "node_3", "Wall.2"]


def test_progress_is_reported(tmp_path):
    b = GltfBuilder()
    simple(b, name="x")
    calls = []
    gltf.read(b.write_glb(tmp_path / "p.glb"), lambda f, msg: calls.append((f, msg)))
    fractions = [f for f, _ in calls]
    assert fractions[-1] == 1.0 and fractions == sorted(fractions)
    assert all(0.0 <= f <= 1.0 and isinstance(m, str) for f, m in calls)


def test_scene_selection_and_instanced_mesh(tmp_path):
    b = GltfBuilder()
    mesh = b.mesh([b.primitive(TRI, [0, 1, 2])])
    b.node(name="in_scene_0", mesh=mesh)
    b.node(root=False, name="a", mesh=mesh, translation=[0, 0, 1])
    b.node(root=False, name="b", mesh=mesh, translation=[0, 0, 2])
    b.json["scenes"].append({"nodes": [1, 2]})
    b.json["scene"] = 1
    scene = gltf.read(b.write_glb(tmp_path / "sc.glb"), None)
    assert [o.name for o in scene.objects] == ["a", "b"]
    z = [o.primitives[0].positions[:, 2] for o in scene.objects]
    np.testing.assert_allclose(z, [[1, 1, 1], [2, 2, 2]])
    assert z[0] is not z[1]


# --- primitives and accessors -----------------------------------------------------------------
def test_several_primitives_and_materials(tmp_path):
    b = GltfBuilder()
    red = b.material(name="red", pbrMetallicRoughness={"baseColorFactor": [1, 0, 0, 1]})
    glass = b.material(name="glass", alphaMode="BLEND", doubleSided=True,
                       pbrMetallicRoughness={"baseColorFactor": [0.2, 0.4, 0.6, 0.3],
                                             "roughnessFactor": 0.1, "metallicFactor": 0.0})
    leaves = b.material(name="leaves", alphaMode="MASK", alphaCutoff=0.3)
    quad = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]
    mesh = b.mesh([b.primitive(quad, [[0, 1, 2], [0, 2, 3]], material=red),
                   b.primitive(TRI, [0, 1, 2], material=glass, index_type=USHORT),
                   b.primitive(TRI, [0, 1, 2], material=leaves, index_type=UBYTE),
                   b.primitive(TRI, [0, 1, 2])])
    b.node(name="house", mesh=mesh)
    scene = gltf.read(b.write_glb(tmp_path / "p.glb"), None)
    prims = scene.objects[0].primitives
    assert [p.indices.shape[0] for p in prims] == [2, 1, 1, 1]
    assert [scene.materials[p.material].name for p in prims] == ["red", "glass", "leaves",
                                                                  "default"]
    r, g, lv = scene.materials[:3]
    assert r.base_color == (1, 0, 0, 1) and r.alpha_mode == AlphaMode.OPAQUE
    assert not r.double_sided and r.metallic == 1.0 and r.roughness == 1.0  # glTF defaults
    assert g.alpha_mode == AlphaMode.BLEND and g.double_sided
    np.testing.assert_allclose(g.base_color, [0.2, 0.4, 0.6, 0.3])
    assert g.roughness == pytest.approx(0.1) and g.metallic == 0.0
    assert lv.alpha_mode == AlphaMode.MASK and lv.alpha_cutoff == pytest.approx(0.3)


def test_strip_fan_nonindexed_and_points(tmp_path):
    b = GltfBuilder()
    strip_pts = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0, 2, 0]]
    mesh = b.mesh([b.primitive(strip_pts, mode=5),
                   b.primitive([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [0, 1, 2, 3], mode=6),
                   b.primitive(np.concatenate([TRI, TRI + 5])),
                   b.primitive(TRI, mode=0)])
    b.node(name="m", mesh=mesh)
    scene = gltf.read(b.write_glb(tmp_path / "sf.glb"), None)
    prims = scene.objects[0].primitives
    assert len(prims) == 3
    assert any("POINTS" in w for w in scene.warnings)
    for prim in prims:  # every triangle of a strip or fan faces +z, counter-clockwise
        tris = prim.positions[prim.indices]
        normals = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
        assert np.all(normals[:, 2] > 0)
    assert [len(p.indices) for p in prims] == [3, 2, 2]
    np.testing.assert_array_equal(prims[1].indices, [[1, 2, 0], [2, 3, 0]])


def test_interleaved_stride_normalized_uvs_and_sparse(tmp_path):
    b = GltfBuilder()
    inter = np.zeros((3, 6), np.float32)
    inter[:, :3] = TRI
    inter[:, 3:] = [0, 0, 1]
    v = b.view(inter.tobytes(), stride=24)
    b.json["accessors"].append({"bufferView": v, "componentType": FLOAT, "type": "VEC3",
                                "count": 3})
    pos = len(b.json["accessors"]) - 1
    b.json["accessors"].append({"bufferView": v, "byteOffset": 12, "componentType": FLOAT,
                                "type": "VEC3", "count": 3})
    nrm = len(b.json["accessors"]) - 1
    uv = b.accessor(np.array([[0, 0], [255, 0], [0, 51]], np.uint8), UBYTE, "VEC2",
                    normalized=True)
    # Sparse: move vertex 2 from (0,1,0) to (0,4,0) without touching the base data.
    sp_idx = b.view(np.array([2], np.uint16).tobytes())
    sp_val = b.view(np.array([[0, 4, 0]], np.float32).tobytes())
    b.json["accessors"][pos]["sparse"] = {
        "count": 1, "indices": {"bufferView": sp_idx, "componentType": USHORT},
        "values": {"bufferView": sp_val}}
    b.mesh([{"attributes": {"POSITION": pos, "NORMAL": nrm, "TEXCOORD_0": uv}}])
    b.node(name="i", mesh=0)
    prim = gltf.read(b.write_glb(tmp_path / "i.glb"), None).objects[0].primitives[0]
    np.testing.assert_allclose(prim.positions, [[0, 0, 0], [1, 0, 0], [0, 4, 0]])
    np.testing.assert_allclose(prim.normals, [[0, 0, 1]] * 3)
    np.testing.assert_allclose(prim.uvs, [[0, 0], [1, 0], [0, 0.2]], atol=1e-6)


def test_unused_vertices_are_dropped(tmp_path):
    b = GltfBuilder()
    pts = np.concatenate([TRI, TRI + 10])
    b.node(name="x", mesh=b.mesh([b.primitive(pts, [3, 4, 5])]))
    prim = gltf.read(b.write_glb(tmp_path / "u.glb"), None).objects[0].primitives[0]
    np.testing.assert_array_equal(prim.indices, [[0, 1, 2]])
    np.testing.assert_allclose(prim.positions, TRI + 10)


# --- textures and external files --------------------------------------------------------------
def _textured(b: GltfBuilder, image: dict, **mat) -> None:
    tex = b.image_texture(image)
    m = b.material(name="wood", pbrMetallicRoughness={"baseColorTexture": {"index": tex}}, **mat)
    b.node(name="t", mesh=b.mesh([b.primitive(TRI, [0, 1, 2], uvs=[[0, 0], [1, 0], [0, 1]],
                                              material=m)]))


def test_external_bin_and_png(tmp_path):
    (tmp_path / "tex").mkdir()
    (tmp_path / "tex" / "wood grain.png").write_bytes(png_bytes(quad_rgba()))
    b = GltfBuilder()
    _textured(b, {"uri": "tex/wood%20grain.png"})
    scene = gltf.read(b.write_gltf(tmp_path / "ext.gltf"), None)
    assert scene.warnings == []
    mat = scene.materials[0]
    assert mat.missing_texture is None
    rgba = mat.base_color_texture.rgba
    assert rgba.shape == (2, 2, 4) and tuple(rgba[0, 0]) == (255, 0, 0, 255)  # row 0 = top
    assert tuple(rgba[1, 1]) == (255, 255, 255, 128)
    np.testing.assert_allclose(scene.objects[0].primitives[0].uvs, [[0, 0], [1, 0], [0, 1]])
    deps = sorted(os.path.relpath(d, tmp_path) for d in scene.dependencies)
    assert deps == ["model.bin", os.path.join("tex", "wood grain.png")]


def test_texture_found_ignoring_case(tmp_path):
    (tmp_path / "Tex").mkdir()
    (tmp_path / "Tex" / "wood.png").write_bytes(png_bytes(quad_rgba()))
    b = GltfBuilder()
    _textured(b, {"uri": "tex/Wood.PNG"})  # as written by an exporter on Windows
    scene = gltf.read(b.write_glb(tmp_path / "c.glb"), None)
    assert scene.warnings == [] and scene.materials[0].base_color_texture is not None
    assert scene.dependencies == [str(tmp_path / "Tex" / "wood.png")]


def test_data_uri_buffer_and_image(tmp_path):
    b = GltfBuilder()
    uri = "data:image/png;base64," + base64.b64encode(png_bytes(quad_rgba())).decode()
    _textured(b, {"uri": uri, "name": "inline"})
    scene = gltf.read(b.write_embedded(tmp_path / "emb.gltf"), None)
    assert scene.warnings == [] and scene.dependencies == []
    assert tuple(scene.materials[0].base_color_texture.rgba[0, 1]) == (0, 255, 0, 255)
    np.testing.assert_allclose(scene.objects[0].primitives[0].positions, TRI)


def test_glb_image_from_buffer_view(tmp_path):
    b = GltfBuilder()
    view = b.view(png_bytes(quad_rgba()))
    _textured(b, {"bufferView": view, "mimeType": "image/png"})
    scene = gltf.read(b.write_glb(tmp_path / "img.glb"), None)
    assert tuple(scene.materials[0].base_color_texture.rgba[1, 0]) == (0, 0, 255, 255)


@pytest.mark.parametrize("uri, reason", [
    ("missing.png", "file not found"),
    ("https://example.com/wood.png", "remote URLs are never fetched"),
    ("../outside.png", "leave the model's folder"),
    ("/etc/hostname", "absolute paths are refused"),
    ("data:image/png;base64,!!!!", "not valid base64"),
])
def test_unreadable_texture_is_a_warning(tmp_path, uri, reason):
    (tmp_path / "outside.png").write_bytes(png_bytes(quad_rgba()))
    (tmp_path / "model").mkdir()
    b = GltfBuilder()
    _textured(b, {"uri": uri})
    scene = gltf.read(b.write_glb(tmp_path / "model" / "m.glb"), None)
    mat = scene.materials[0]
    label = "image 0" if uri.startswith("data:") else uri  # a data URI is not printed whole
    assert mat.base_color_texture is None and mat.missing_texture == label
    assert len(scene.warnings) == 1
    assert label in scene.warnings[0] and reason in scene.warnings[0]
    assert scene.dependencies == []


def test_undecodable_texture_is_a_warning(tmp_path):
    (tmp_path / "bad.png").write_bytes(b"\x89PNG not really")
    b = GltfBuilder()
    _textured(b, {"uri": "bad.png"})
    scene = gltf.read(b.write_glb(tmp_path / "m.glb"), None)
    assert scene.materials[0].missing_texture == "bad.png"
    assert "bad.png" in scene.warnings[0] and "not a readable image" in scene.warnings[0]


def test_texture_transform_is_baked_into_uvs(tmp_path):
    b = GltfBuilder()
    uri = "data:image/png;base64," + base64.b64encode(png_bytes(quad_rgba())).decode()
    tex = b.image_texture({"uri": uri})
    ext = {"KHR_texture_transform": {"offset": [0.5, 0.25], "scale": [2, 3],
                                     "rotation": math.pi / 2}}
    m = b.material(pbrMetallicRoughness={"baseColorTexture": {"index": tex, "extensions": ext}})
    b.node(name="t", mesh=b.mesh([b.primitive(TRI, [0, 1, 2], uvs=[[0, 0], [1, 0], [0, 1]],
                                              material=m)]))
    uvs = gltf.read(b.write_glb(tmp_path / "tt.glb"), None).objects[0].primitives[0].uvs
    # uv' = T R S uv with R = [[cos, sin], [-sin, cos]]: (1,0) -> S (2,0) -> R (0,-2) -> T.
    np.testing.assert_allclose(uvs, [[0.5, 0.25], [0.5, -1.75], [3.5, 0.25]], atol=1e-6)


def test_gpu_instancing_is_baked(tmp_path):
    b = GltfBuilder()
    t = b.accessor(np.array([[0, 0, 0], [10, 0, 0]], np.float32), FLOAT, "VEC3")
    s = b.accessor(np.array([[1, 1, 1], [-1, 1, 1]], np.float32), FLOAT, "VEC3")
    mesh = b.mesh([b.primitive(TRI, [0, 1, 2], normals=[[0, 0, 1]] * 3)])
    b.node(name="chairs", mesh=mesh, translation=[0, 5, 0], extensions={
        "EXT_mesh_gpu_instancing": {"attributes": {"TRANSLATION": t, "SCALE": s}}})
    # one primitive per instance, each tagged as a copy of mesh 0 primitive 0
    prims = gltf.read(b.write_glb(tmp_path / "inst.glb"), None).objects[0].primitives
    assert len(prims) == 2 and all(p.instance_key == (0, 0) for p in prims)
    np.testing.assert_allclose(np.concatenate([p.positions for p in prims]),
                               [[0, 5, 0], [1, 5, 0], [0, 6, 0], [10, 5, 0], [9, 5, 0], [10, 6, 0]])
    for prim in prims:
        tris = prim.positions[prim.indices]
        assert np.all(np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])[:, 2] > 0)
    np.testing.assert_array_equal(prims[1].indices, [[2, 1, 0]])
    np.testing.assert_allclose(prims[1].instance_world[:3, 3], [10, 5, 0])


def test_transmission_and_spec_gloss_materials(tmp_path):
    b = GltfBuilder()
    b.material(name="glass", extensions={"KHR_materials_transmission": {
        "transmissionFactor": 1.0}})
    b.material(name="old", extensions={"KHR_materials_pbrSpecularGlossiness": {
        "diffuseFactor": [0.5, 0.25, 0.125, 1.0], "glossinessFactor": 0.75}})
    simple(b, name="x")
    glass, old = gltf.read(b.write_glb(tmp_path / "g.glb"), None).materials[:2]
    assert glass.alpha_mode == AlphaMode.BLEND and glass.base_color[3] == pytest.approx(0.2)
    assert old.base_color == (0.5, 0.25, 0.125, 1.0)
    assert old.metallic == 0.0 and old.roughness == pytest.approx(0.25)


# --- malformed files --------------------------------------------------------------------------
def _valid(tmp_path) -> GltfBuilder:
    b = GltfBuilder()
    simple(b, name="tri")
    return b


def test_truncated_glb(tmp_path):
    data = _valid(tmp_path).glb()
    (tmp_path / "t.glb").write_bytes(data[:-10])
    assert "truncated GLB" in read_err(tmp_path / "t.glb")
    (tmp_path / "h.glb").write_bytes(data[:7])
    assert "shorter than the 12-byte header" in read_err(tmp_path / "h.glb")


def test_wrong_magic_and_version(tmp_path):
    data = bytearray(_valid(tmp_path).glb())
    (tmp_path / "m.glb").write_bytes(b"GLTF" + data[4:])
    assert "not a binary glTF (GLB) file" in read_err(tmp_path / "m.glb")
    data[4:8] = struct.pack("<I", 1)
    (tmp_path / "v.glb").write_bytes(bytes(data))
    assert "GLB version 1" in read_err(tmp_path / "v.glb")


def test_bad_chunk_length(tmp_path):
    data = bytearray(_valid(tmp_path).glb())
    data[12:16] = struct.pack("<I", 10 ** 9)
    (tmp_path / "c.glb").write_bytes(bytes(data))
    assert "chunk 0 at byte 12 claims 1000000000 bytes" in read_err(tmp_path / "c.glb")


def test_json_not_json(tmp_path):
    (tmp_path / "j.gltf").write_text('{"asset": {"version": "2.0"}, "nodes": [}')
    assert "not valid JSON (line 1" in read_err(tmp_path / "j.gltf")
    (tmp_path / "a.gltf").write_text('{"nodes": []}')
    assert "missing required field 'asset'" in read_err(tmp_path / "a.gltf")
    (tmp_path / "v1.gltf").write_text('{"asset": {"version": "1.0"}}')
    assert "glTF 1.0 is not supported" in read_err(tmp_path / "v1.gltf")


def test_accessor_past_buffer_view(tmp_path):
    b = _valid(tmp_path)
    b.json["accessors"][0]["count"] = 400  # 400 VEC3 floats = 4800 bytes, the view has 36
    assert read_err(b.write_glb(tmp_path / "a.glb")) == \
        "accessor 0 reads bytes 0..4800 of bufferView 0 which has 36"
    b = _valid(tmp_path)
    b.json["bufferViews"][0]["byteLength"] = 10 ** 6
    assert "bufferView 0 reads bytes 0..1000000 of buffer 0 which has" in read_err(
        b.write_glb(tmp_path / "v.glb"))


def test_index_out_of_range(tmp_path):
    b = GltfBuilder()
    b.node(name="x", mesh=b.mesh([b.primitive(TRI, [0, 1, 7])]))
    assert read_err(b.write_glb(tmp_path / "i.glb")) == (
        "mesh 0 primitive 0: index 7 (at position 2 of accessor 1) >= vertex count 3")


def test_wrong_component_types(tmp_path):
    b = _valid(tmp_path)
    b.json["accessors"][1]["componentType"] = FLOAT
    assert "indices must be a SCALAR of UNSIGNED_BYTE" in read_err(b.write_glb(tmp_path / "i.glb"))
    b = _valid(tmp_path)
    b.json["accessors"][0]["componentType"] = USHORT
    msg = read_err(b.write_glb(tmp_path / "p.glb"))
    assert "POSITION must be a VEC3 of FLOAT" in msg and "KHR_mesh_quantization" in msg
    b = _valid(tmp_path)
    b.json["accessors"][0]["componentType"] = 5124
    assert "accessor 0: unknown componentType 5124" in read_err(b.write_glb(tmp_path / "u.glb"))


def test_missing_required_fields(tmp_path):
    b = _valid(tmp_path)
    del b.json["accessors"][0]["count"]
    assert read_err(b.write_glb(tmp_path / "c.glb")) == \
        "accessor 0: missing required field 'count'"
    b = _valid(tmp_path)
    b.json["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 9
    assert "refers to accessor 9, but the file has 2 accessors" in read_err(
        b.write_glb(tmp_path / "r.glb"))


def test_node_cycle_and_two_parents(tmp_path):
    b = _valid(tmp_path)
    b.node(root=False, name="a", children=[2])
    b.node(root=False, name="b", children=[1])
    assert read_err(b.write_glb(tmp_path / "c.glb")) == \
        "node hierarchy has a cycle: node 1 -> node 2 -> node 1"
    b = _valid(tmp_path)
    b.node(root=False, name="leaf")
    b.node(name="p1", children=[1])
    b.node(name="p2", children=[1])
    assert "node 1 is a child of both node 2 and node 3" in read_err(
        b.write_glb(tmp_path / "t.glb"))
    b = _valid(tmp_path)
    b.json["nodes"][0]["children"] = [0]
    assert "cycle" in read_err(b.write_glb(tmp_path / "s.glb"))


@pytest.mark.parametrize("uri, reason", [
    ("http://example.com/model.bin", "remote URLs are never fetched"),
    ("../model.bin", "paths that leave the model's folder ('..') are refused"),
    ("missing.bin", "file not found"),
])
def test_buffer_uri_refused(tmp_path, uri, reason):
    b = _valid(tmp_path)
    (tmp_path / "sub").mkdir()
    b.write_gltf(tmp_path / "sub" / "m.gltf")
    doc = json.loads((tmp_path / "sub" / "m.gltf").read_text())
    doc["buffers"][0]["uri"] = uri
    (tmp_path / "model.bin").write_bytes(bytes(b.bin))  # reachable only through '..'
    (tmp_path / "sub" / "m.gltf").write_text(json.dumps(doc))
    assert read_err(tmp_path / "sub" / "m.gltf") == f"buffer 0 '{uri}': {reason}"


def test_huge_claims_allocate_nothing(tmp_path):
    b = _valid(tmp_path)
    b.json["accessors"].append({"componentType": FLOAT, "type": "VEC3", "count": 10 ** 12})
    b.json["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 2
    assert "refusing to allocate" in read_err(b.write_glb(tmp_path / "h.glb"))
    b = _valid(tmp_path)
    b.json["buffers"][0]["byteLength"] = 10 ** 15
    assert "buffer 0 declares 1000000000000000 bytes but the GLB BIN chunk has" in read_err(
        b.write_glb(tmp_path / "b.glb"))


def test_draco_required_is_refused_without_dracopy(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "DracoPy", None)  # as if DracoPy were not installed
    b = _valid(tmp_path)
    b.json["extensionsRequired"] = ["KHR_draco_mesh_compression"]
    msg = read_err(b.write_glb(tmp_path / "d.glb"))
    assert "KHR_draco_mesh_compression" in msg and 'pip install "archwalk[draco]"' in msg


def test_random_corruption_never_escapes_as_another_exception(tmp_path):
    """Flip bytes of a valid GLB: the reader may succeed or raise InputError, nothing else."""
    b = GltfBuilder()
    mat = b.material(name="m", pbrMetallicRoughness={"baseColorFactor": [1, 1, 1, 1]})
    b.node(name="n", translation=[1, 2, 3],
           mesh=b.mesh([b.primitive(TRI, [0, 1, 2], normals=[[0, 0, 1]] * 3,
                                    uvs=[[0, 0], [1, 0], [0, 1]], material=mat)]))
    data = b.glb()
    rng = np.random.default_rng(1234)
    path = tmp_path / "f.glb"
    for _ in range(300):
        mutated = bytearray(data)
        for pos in rng.integers(0, len(data), size=rng.integers(1, 4)):
            mutated[pos] = int(rng.integers(0, 256))
        if rng.random() < 0.2:
            mutated = mutated[: int(rng.integers(0, len(mutated)))]
        path.write_bytes(bytes(mutated))
        try:
            gltf.read(str(path), None)
        except InputError:
            pass

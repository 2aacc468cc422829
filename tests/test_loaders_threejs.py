"""The three.js JSON Object Scene (format 4) reader: tree transforms, geometries, materials,
textures, and malformed files.  Scenes are written by hand in the shape Object3D.toJSON() gives.
"""

from __future__ import annotations

import base64
import io
import json
import math

import numpy as np
import pytest
from PIL import Image

from archwalk.errors import InputError
from archwalk.loaders import threejs
from archwalk.scene import AlphaMode

IDENTITY = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]
TRI_POS = [0, 0, 0, 1, 0, 0, 0, 1, 0]


def column_major(m: np.ndarray) -> list[float]:
    return np.asarray(m, float).T.ravel().tolist()


def translation(x, y, z) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = [x, y, z]
    return m


def rot_y(deg) -> np.ndarray:
    a = math.radians(deg)
    m = np.eye(4)
    m[0, 0], m[0, 2], m[2, 0], m[2, 2] = math.cos(a), math.sin(a), -math.sin(a), math.cos(a)
    return m


def geometry(uuid, positions, index=None, normals=None, uvs=None, groups=None, name=None):
    data = {"attributes": {"position": {"itemSize": 3, "type": "Float32Array",
                                        "array": list(positions), "normalized": False}}}
    if normals is not None:
        data["attributes"]["normal"] = {"itemSize": 3, "type": "Float32Array",
                                        "array": list(normals), "normalized": False}
    if uvs is not None:
        data["attributes"]["uv"] = {"itemSize": 2, "type": "Float32Array", "array": list(uvs),
                                    "normalized": False}
    if index is not None:
        data["index"] = {"type": "Uint16Array", "array": list(index)}
    if groups is not None:
        data["groups"] = groups
    geo = {"uuid": uuid, "type": "BufferGeometry", "data": data}
    if name:
        geo["name"] = name
    return geo


def mesh(name, geo, material, matrix=None, children=None, **extra):
    obj = {"uuid": f"obj-{name}", "type": "Mesh", "name": name, "layers": 1,
           "matrix": column_major(matrix) if matrix is not None else IDENTITY,
           "geometry": geo, "material": material}
    if children:
        obj["children"] = children
    obj.update(extra)
    return obj


def scene(children, geometries, materials, textures=(), images=(), matrix=None):
    return {
        "metadata": {"version": 4.6, "type": "Object", "generator": "Object3D.toJSON"},
        "geometries": list(geometries), "materials": list(materials),
        "textures": list(textures), "images": list(images),
        "object": {"uuid": "root", "type": "Scene", "name": "Scene", "layers": 1,
                   "matrix": column_major(matrix) if matrix is not None else IDENTITY,
                   "children": children},
    }


def material(uuid, **fields):
    return {"uuid": uuid, "type": "MeshStandardMaterial", "color": 0xFFFFFF, "roughness": 1,
            "metalness": 0, **fields}


def write(tmp_path, doc, name="scene.json") -> str:
    path = tmp_path / name
    path.write_text(json.dumps(doc))
    return str(path)


def png_data_uri(rgba: np.ndarray) -> str:
    buf = io.BytesIO()
    Image.fromarray(rgba, "RGBA").save(buf, format="PNG")
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode()


def read_err(path) -> str:
    with pytest.raises(InputError) as info:
        threejs.read(str(path), None)
    return info.value.message


def test_group_transform_and_children(tmp_path):
    geo = geometry("g1", TRI_POS, index=[0, 1, 2], normals=[0, 0, 1] * 3)
    child = mesh("Window", "g1", "m1", matrix=translation(0, 0, 5) @ np.diag([2, 2, 2, 1]))
    group = {"uuid": "grp", "type": "Group", "name": "Walls", "layers": 1,
             "matrix": column_major(translation(10, 0, 0) @ rot_y(90)), "children": [child]}
    doc = scene([group, {"uuid": "s", "type": "Object3D", "name": "spawn",
                         "matrix": column_major(translation(1, 2, 3))}],
                [geo], [material("m1")], matrix=translation(0, 1, 0))
    raw = threejs.read(write(tmp_path, doc), None)
    assert [o.name for o in raw.objects] == ["Walls", "Window", "spawn"]
    assert raw.format == "threejs" and raw.native_units is None and raw.native_up == "y"
    prim = raw.objects[1].primitives[0]
    # (1,0,0): scale 2, +z 5 -> (2,0,5); rotate 90 about y -> (5,0,-2); +x 10, scene +y 1.
    np.testing.assert_allclose(prim.positions[1], [15, 1, -2], atol=1e-12)
    np.testing.assert_allclose(prim.normals, [[1, 0, 0]] * 3, atol=1e-6)
    assert raw.objects[0].primitives == [] and raw.objects[2].primitives == []
    np.testing.assert_allclose(raw.objects[2].world_transform[:3, 3], [1, 3, 3])


def test_indexed_and_nonindexed_geometry(tmp_path):
    quad = [0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0]
    soup = TRI_POS + [5, 0, 0, 6, 0, 0, 5, 1, 0]
    doc = scene([mesh("a", "g1", "m"), mesh("b", "g2", "m")],
                [geometry("g1", quad, index=[0, 1, 2, 0, 2, 3]), geometry("g2", soup)],
                [material("m")])
    raw = threejs.read(write(tmp_path, doc), None)
    a, b = (o.primitives[0] for o in raw.objects)
    np.testing.assert_array_equal(a.indices, [[0, 1, 2], [0, 2, 3]])
    np.testing.assert_array_equal(b.indices, [[0, 1, 2], [3, 4, 5]])
    np.testing.assert_allclose(b.positions[3:], [[5, 0, 0], [6, 0, 0], [5, 1, 0]])
    assert a.normals is None and a.uvs is None


def test_material_colors_and_modes(tmp_path):
    mats = [material("red", name="red", color=0xFF0000, roughness=0.25, metalness=0.5),
            material("grey", name="grey", color=0x808080),
            material("glass", name="glass", transparent=True, opacity=0.3, side=2),
            material("leaf", name="leaf", alphaTest=0.4),
            {"uuid": "phong", "type": "MeshPhongMaterial", "color": 0x0000FF, "shininess": 30}]
    doc = scene([mesh(m["uuid"], "g", m["uuid"]) for m in mats],
                [geometry("g", TRI_POS)], mats)
    raw = threejs.read(write(tmp_path, doc), None)
    red, grey, glass, leaf, phong = raw.materials
    assert red.base_color == (1.0, 0.0, 0.0, 1.0)
    assert red.roughness == 0.25 and red.metallic == 0.5 and red.alpha_mode == AlphaMode.OPAQUE
    # sRGB 128/255 -> linear ((0.502 + 0.055) / 1.055) ** 2.4
    np.testing.assert_allclose(grey.base_color[:3], [0.2158605] * 3, atol=1e-6)
    assert glass.alpha_mode == AlphaMode.BLEND and glass.base_color[3] == pytest.approx(0.3)
    assert glass.double_sided and not red.double_sided
    assert leaf.alpha_mode == AlphaMode.MASK and leaf.alpha_cutoff == pytest.approx(0.4)
    assert phong.base_color[2] == 1.0 and phong.roughness == pytest.approx(0.25)
    assert [o.primitives[0].material for o in raw.objects] == [0, 1, 2, 3, 4]


def test_groups_with_material_array(tmp_path):
    pos = TRI_POS + [0, 0, 1, 1, 0, 1, 0, 1, 1] + [0, 0, 2, 1, 0, 2, 0, 1, 2]
    groups = [{"start": 0, "count": 3, "materialIndex": 1},
              {"start": 3, "count": 6, "materialIndex": 0}]
    doc = scene([mesh("multi", "g", ["m0", "m1"])],
                [geometry("g", pos, index=list(range(9)), groups=groups)],
                [material("m0", name="wall"), material("m1", name="trim")])
    raw = threejs.read(write(tmp_path, doc), None)
    prims = raw.objects[0].primitives
    assert [raw.materials[p.material].name for p in prims] == ["trim", "wall"]
    np.testing.assert_allclose(prims[0].positions[:, 2], [0, 0, 0])
    assert len(prims[1].indices) == 2 and len(prims[1].positions) == 6  # compacted
    np.testing.assert_allclose(sorted(set(prims[1].positions[:, 2])), [1, 2])


def test_texture_data_uri_flip_and_repeat(tmp_path):
    rgba = np.zeros((2, 2, 4), np.uint8)
    rgba[0, 0] = [255, 0, 0, 255]
    images = [{"uuid": "img", "url": png_data_uri(rgba)},
              {"uuid": "img2", "url": {"url": png_data_uri(rgba)}}]
    textures = [{"uuid": "t1", "image": "img"},
                {"uuid": "t2", "image": "img2", "repeat": [2, 3], "offset": [0.5, 0],
                 "flipY": False}]
    geo = geometry("g", TRI_POS, index=[0, 1, 2], uvs=[0, 0, 1, 0, 0, 1])
    doc = scene([mesh("a", "g", "m1"), mesh("b", "g", "m2")], [geo],
                [material("m1", map="t1"), material("m2", map="t2")], textures, images)
    raw = threejs.read(write(tmp_path, doc), None)
    assert raw.warnings == []
    m1, m2 = raw.materials
    assert tuple(m1.base_color_texture.rgba[0, 0]) == (255, 0, 0, 255)
    assert m2.base_color_texture is not None
    # flipY (default): three.js v -> glTF 1 - v.
    np.testing.assert_allclose(raw.objects[0].primitives[0].uvs, [[0, 1], [1, 1], [0, 0]])
    # repeat (2, 3) then offset (0.5, 0), no flip: u' = 2u + 0.5, v' = 3v.
    np.testing.assert_allclose(raw.objects[1].primitives[0].uvs, [[0.5, 0], [2.5, 0], [0.5, 3]])


def test_missing_texture_file_is_a_warning(tmp_path):
    doc = scene([mesh("a", "g", "m")], [geometry("g", TRI_POS, uvs=[0, 0, 1, 0, 0, 1])],
                [material("m", map="t")], [{"uuid": "t", "image": "i"}],
                [{"uuid": "i", "url": "textures/brick.jpg"}])
    raw = threejs.read(write(tmp_path, doc), None)
    assert raw.materials[0].missing_texture == "textures/brick.jpg"
    assert len(raw.warnings) == 1 and "textures/brick.jpg" in raw.warnings[0]
    assert "file not found" in raw.warnings[0]


def test_external_image_is_a_dependency(tmp_path):
    Image.fromarray(np.full((4, 4, 4), 200, np.uint8), "RGBA").save(tmp_path / "wood.png")
    doc = scene([mesh("a", "g", "m")], [geometry("g", TRI_POS)], [material("m", map="t")],
                [{"uuid": "t", "image": "i"}], [{"uuid": "i", "url": "wood.png"}])
    raw = threejs.read(write(tmp_path, doc), None)
    assert raw.materials[0].base_color_texture.rgba.shape == (4, 4, 4)
    assert raw.dependencies == [str(tmp_path / "wood.png")]


def test_mirror_and_back_side_flip_winding(tmp_path):
    doc = scene([mesh("mirror", "g", "m", matrix=np.diag([-1, 1, 1, 1])),
                 mesh("back", "g", "back")],
                [geometry("g", TRI_POS, normals=[0, 0, 1] * 3)],
                [material("m"), material("back", side=1)])
    raw = threejs.read(write(tmp_path, doc), None)
    for obj, expect in zip(raw.objects, (1.0, -1.0)):
        prim = obj.primitives[0]
        tri = prim.positions[prim.indices[0]]
        face = np.cross(tri[1] - tri[0], tri[2] - tri[0])
        assert np.sign(face[2]) == expect  # counter-clockwise seen from the normal's side
        np.testing.assert_allclose(prim.normals[:, 2], [expect] * 3, atol=1e-6)


def test_box_and_plane_geometries(tmp_path):
    geos = [{"uuid": "box", "type": "BoxGeometry", "width": 2, "height": 4, "depth": 6,
             "widthSegments": 1, "heightSegments": 2, "depthSegments": 1},
            {"uuid": "plane", "type": "PlaneGeometry", "width": 2, "height": 2}]
    doc = scene([mesh("box", "box", "m"), mesh("plane", "plane", "m")], geos, [material("m")])
    raw = threejs.read(write(tmp_path, doc), None)
    box, plane = (o.primitives[0] for o in raw.objects)
    np.testing.assert_allclose(box.positions.min(0), [-1, -2, -3])
    np.testing.assert_allclose(box.positions.max(0), [1, 2, 3])
    tris = box.positions[box.indices]
    assert len(tris) == 2 * (2 + 2 + 1 + 1 + 2 + 2)
    face = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    assert np.all(np.einsum("ij,ij->i", face, tris.mean(axis=1)) > 0)  # all face outwards
    ptri = plane.positions[plane.indices]
    assert np.all(np.cross(ptri[:, 1] - ptri[:, 0], ptri[:, 2] - ptri[:, 0])[:, 2] > 0)


def test_sphere_and_cylinder_geometries(tmp_path):
    geos = [{"uuid": "s", "type": "SphereGeometry", "radius": 2, "widthSegments": 8,
             "heightSegments": 6},
            {"uuid": "c", "type": "CylinderGeometry", "radiusTop": 1, "radiusBottom": 2,
             "height": 3, "radialSegments": 12, "heightSegments": 2}]
    doc = scene([mesh("ball", "s", "m"), mesh("column", "c", ["side", "top", "bottom"])], geos,
                [material(n, name=n) for n in ("m", "side", "top", "bottom")])
    raw = threejs.read(write(tmp_path, doc), None)
    ball = raw.objects[0].primitives[0]
    np.testing.assert_allclose(np.linalg.norm(ball.positions, axis=1), 2.0, atol=1e-12)
    # 9 x 7 grid vertices less the last one of each pole row, which no triangle uses.
    assert len(ball.positions) == 9 * 7 - 2 and len(ball.indices) == 2 * 8 * 5
    column = raw.objects[1].primitives
    assert [raw.materials[p.material].name for p in column] == ["side", "top", "bottom"]
    assert [len(p.indices) for p in column] == [2 * 12 * 2, 12, 12]
    for prim in [ball] + column:  # convex, centred on the origin: every face points outwards
        tris = prim.positions[prim.indices]
        face = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
        area = np.linalg.norm(face, axis=1)
        outward = np.einsum("ij,ij->i", face, tris.mean(axis=1))
        assert np.all(outward[area > 1e-12] > 0)
        # the vertex normals agree with the faces they belong to
        vertex_n = prim.normals[prim.indices].mean(axis=1)
        assert np.all(np.einsum("ij,ij->i", vertex_n, face)[area > 1e-12] > 0)
    top_y = column[1].positions[:, 1]
    np.testing.assert_allclose(top_y, 1.5)
    np.testing.assert_allclose(np.linalg.norm(column[2].positions[12:, [0, 2]], axis=1), 2.0)


def test_hidden_objects_and_lines(tmp_path):
    line = {"uuid": "l", "type": "Line", "geometry": "g", "material": "m", "matrix": IDENTITY}
    doc = scene([mesh("hidden", "g", "m", visible=False, children=[mesh("inner", "g", "m")]),
                 line], [geometry("g", TRI_POS)], [material("m")])
    raw = threejs.read(write(tmp_path, doc), None)
    assert [o.name for o in raw.objects] == ["hidden", "inner"]
    assert all(o.primitives == [] for o in raw.objects)
    assert any("Line objects are not drawn" in w for w in raw.warnings)


def test_instanced_mesh_gives_one_tagged_primitive_per_instance(tmp_path):
    inst = np.concatenate([column_major(translation(0, 0, 0)), column_major(translation(5, 0, 0)),
                           column_major(translation(9, 9, 9))])
    obj = mesh("chairs", "g", "m", matrix=translation(0, 1, 0), type="InstancedMesh", count=2,
               instanceMatrix={"type": "Float32Array", "itemSize": 16, "array": inst.tolist()})
    raw = threejs.read(write(tmp_path, scene([obj], [geometry("g", TRI_POS)],
                                             [material("m")])), None)
    first, second = raw.objects[0].primitives      # count 2: the third matrix is unused
    np.testing.assert_allclose(first.positions, [[0, 1, 0], [1, 1, 0], [0, 2, 0]])
    np.testing.assert_allclose(second.positions, [[5, 1, 0], [6, 1, 0], [5, 2, 0]])
    np.testing.assert_array_equal(second.indices, [[0, 1, 2]])
    assert first.instance_key == second.instance_key is not None
    np.testing.assert_allclose(second.instance_world, translation(5, 1, 0))


def test_interleaved_attribute(tmp_path):
    values = np.array([[0, 0, 0, 9], [1, 0, 0, 9], [0, 1, 0, 9]], np.float32)
    geo = {"uuid": "g", "type": "BufferGeometry", "data": {
        "attributes": {"position": {"isInterleavedBufferAttribute": True, "itemSize": 3,
                                    "data": "ib", "offset": 0, "normalized": False}},
        "interleavedBuffers": {"ib": {"uuid": "ib", "buffer": "ab", "type": "Float32Array",
                                      "stride": 4}},
        "arrayBuffers": {"ab": np.frombuffer(values.tobytes(), np.uint32).tolist()}}}
    raw = threejs.read(write(tmp_path, scene([mesh("i", "g", "m")], [geo], [material("m")])),
                       None)
    np.testing.assert_allclose(raw.objects[0].primitives[0].positions, values[:, :3])


@pytest.mark.parametrize("text, message", [
    ('{"metadata": {"version": 4.5, "type": "Object"}, "object": ', "not valid JSON (line 1"),
    ('{"asset": {"version": "2.0"}}', "not a three.js JSON Object Scene (format 4) file"),
    ('[1, 2, 3]', "not a three.js JSON Object Scene (format 4) file"),
    # format 3 goes to the legacy reader (tests/test_loaders_threejs_legacy.py): no faces here
    ('{"metadata": {"formatVersion": 3.1, "generatedBy": "Blender"}, "vertices": []}',
     "model has no faces"),
    ('{"metadata": {"formatVersion": 2, "generatedBy": "Blender"}, "vertices": []}',
     "not a three.js JSON format 3 file: formatVersion is 2"),
    ('{"metadata": {"version": 4.5, "type": "BufferGeometry"}, "data": {}}',
     "its metadata type is 'BufferGeometry', not 'Object'"),
    ('{"metadata": {"version": 5, "type": "Object"}, "object": {}}', "metadata version is 5"),
])
def test_not_a_threejs_scene(tmp_path, text, message):
    path = tmp_path / "x.json"
    path.write_text(text)
    assert message in read_err(path)


def test_malformed_geometry_and_references(tmp_path):
    doc = scene([mesh("a", "g", "m")], [geometry("g", TRI_POS, index=[0, 1, 5])],
                [material("m")])
    assert read_err(write(tmp_path, doc)) == "geometry 'g': index 5 is out of range for 3 vertices"
    doc = scene([mesh("a", "nope", "m")], [geometry("g", TRI_POS)], [material("m")])
    assert "object 'a' refers to geometry 'nope', which is not in 'geometries'" in read_err(
        write(tmp_path, doc))
    bad = geometry("g", TRI_POS[:-1])
    doc = scene([mesh("a", "g", "m")], [bad], [material("m")])
    assert "9 values" not in read_err(write(tmp_path, doc))
    assert "8 values is not a multiple of itemSize 3" in read_err(write(tmp_path, doc))
    doc = scene([mesh("a", "g", "m")], [geometry("g", TRI_POS)], [material("m", color="red")])
    assert "'color' must be an integer 0xRRGGBB" in read_err(write(tmp_path, doc))
    doc = scene([mesh("a", "g", "m")], [geometry("g", TRI_POS)], [material("m")])
    doc["object"]["children"][0]["matrix"] = [1, 2, 3]
    assert "'matrix' must be 16 numbers" in read_err(write(tmp_path, doc))
    doc["geometries"][0]["data"]["attributes"]["position"]["array"] = ["a", 1, 2]
    doc["object"]["children"][0]["matrix"] = IDENTITY
    assert "not a number" in read_err(write(tmp_path, doc))

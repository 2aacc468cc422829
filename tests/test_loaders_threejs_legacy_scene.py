"""three.js JSON Scene format 3.2 (the r6x Blender exporter's scenes): object transforms
(position/rotation/scale, quaternion, row-major matrix, nested children, the scene
``transform``), external and embedded geometries, scene materials and textures, defaults, and
files outside the scene's folder.  The expected triangles are the authored box moved by
transforms the test writes out by hand, saved as an OBJ; both must give the same triangles and
the same rendered depth."""

from __future__ import annotations

import io
import math

import numpy as np
import pytest
from PIL import Image

from archwalk.errors import InputError
from archwalk.loaders import threejs
from threejs_legacy_authoring import (assert_same_depth, canonical_soup, load, render_depth,
                                      write_json, write_obj)

# A box 1 x 2 x 0.5 m with a corner at the origin: its 8 corners and 6 outward quads
# (counter-clockwise from outside), faces alternating between its two materials.
CORNERS = np.array([(x, y, z) for x in (0, 1) for y in (0, 2) for z in (0, 0.5)], float)
QUADS = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
QUAD_UVS = [(0, 0), (1, 0), (1, 1), (0, 1)]
SPLIT = [(0, 1, 3), (1, 2, 3)]
S45 = math.sqrt(0.5)


def box_model(texture=None) -> dict:
    faces = []
    for k, quad in enumerate(QUADS):  # type 11: quad, material, face-vertex uvs
        faces += [11, *quad, k % 2, 0, 1, 2, 3]
    materials = [{"DbgName": "boxA", "colorDiffuse": [0.7, 0.7, 0.7]},
                 {"DbgName": "boxB", "colorDiffuse": [0.2, 0.6, 0.2]}]
    if texture:
        materials[1]["mapDiffuse"] = texture
    return {"metadata": {"formatVersion": 3.1}, "scale": 1.0, "materials": materials,
            "vertices": CORNERS.ravel().tolist(), "uvs": [[c for uv in QUAD_UVS for c in uv]],
            "faces": faces}


def box_triangles(transform) -> list:
    """The box's triangles, corners mapped by ``transform`` (a function of one point), with
    each triangle's face material index."""
    out = []
    for k, quad in enumerate(QUADS):
        for split in SPLIT:
            out.append((k % 2, np.array([transform(CORNERS[quad[i]]) for i in split])))
    return out


def png_bytes(rgb) -> bytes:
    out = io.BytesIO()
    Image.new("RGB", (2, 2), rgb).save(out, "PNG")
    return out.getvalue()


RAISE = np.array([0.0, 1.0, 0.0])  # the scene's top-level transform
# Hand-written placements (the scene transform added last):
PLACED = {
    # Euler XYZ [90, 90, 0] deg = Rx(90) Ry(90): (x, y, z) -> (z, x, y), after scale (2, 1, 1)
    "Euler": lambda p: np.array([p[2], 2 * p[0], p[1]]) + [10, 0, 0] + RAISE,
    # quaternion: 90 deg about +Y: (x, y, z) -> (z, y, -x)
    "Quat": lambda p: np.array([p[2], p[1], -p[0]]) + [0, 0, 10] + RAISE,
    # row-major matrix: scale 0.5, then move by (-10, 0, 0)
    "Matrix": lambda p: 0.5 * p + [-10, 0, 0] + RAISE,
    # a child 3 m up inside a parent at (0, 0, -10)
    "Child": lambda p: p + [0, 3, 0] + [0, 0, -10] + RAISE,
}


def write_scene(folder) -> str:
    models = folder / "models"
    models.mkdir(parents=True)
    write_json(models / "box.js", box_model(texture="box.png"))
    (models / "box.png").write_bytes(png_bytes((10, 200, 10)))
    (folder / "wood.png").write_bytes(png_bytes((200, 120, 40)))
    write_json(folder.parent / "outside.js", box_model())  # exists, but outside the folder
    doc = {
        "metadata": {"formatVersion": 3.2, "type": "scene", "generatedBy": "Blender 2.7 Exporter"},
        "urlBaseType": "relativeToScene",
        "objects": {
            "Euler": {"geometry": "geo_box", "material": "", "position": [10, 0, 0],
                      "rotation": [math.pi / 2, math.pi / 2, 0], "scale": [2, 1, 1],
                      "visible": True},
            "Quat": {"geometry": "geo_box", "material": "red", "position": [0, 0, 10],
                     "rotation": [9, 9, 9], "quaternion": [0, S45, 0, S45], "scale": [1, 1, 1],
                     "doubleSided": True},
            "Matrix": {"geometry": "geo_emb", "matrix": [0.5, 0, 0, -10, 0, 0.5, 0, 0,
                                                         0, 0, 0.5, 0, 0, 0, 0, 1]},
            "Parent": {"position": [0, 0, -10], "rotation": [0, 0, 0], "scale": [1, 1, 1],
                       "children": {"Child": {"geometry": "geo_box", "material": "multi",
                                              "position": [0, 3, 0]}}},
            "Hidden": {"geometry": "geo_box", "position": [0, 50, 0], "visible": False},
            "Outside": {"geometry": "geo_out", "position": [0, 60, 0]},
            "Lamp": {"type": "PointLight", "position": [0, 5, 0], "color": 0xFFFFFF},
            "Camera": {"type": "PerspectiveCamera", "fov": 50, "position": [0, 1.7, 20],
                       "target": [0, 1.7, 0]},
        },
        "geometries": {"geo_box": {"type": "ascii", "url": "models/box.js"},
                       "geo_emb": {"type": "embedded", "id": "emb_box"},
                       "geo_out": {"type": "ascii", "url": "../outside.js"}},
        "embeds": {"emb_box": {k: v for k, v in box_model().items() if k != "metadata"}},
        "textures": {"wood": {"url": "wood.png", "repeat": [2, 2], "wrap": ["repeat", "repeat"]}},
        "materials": {
            "red": {"type": "MeshLambertMaterial", "parameters": {"color": 0xCC2222,
                                                                  "opacity": 1}},
            "textured": {"type": "MeshPhongMaterial", "parameters": {"color": 0xFFFFFF,
                                                                     "map": "wood",
                                                                     "shininess": 30}},
            "multi": {"type": "MeshFaceMaterial", "parameters": {"materials": ["red",
                                                                                "textured"]}},
        },
        "transform": {"position": RAISE.tolist(), "rotation": [0, 0, 0], "scale": [1, 1, 1]},
        "defaults": {"bgcolor": [0, 0, 0], "bgalpha": 1, "camera": "Camera"},
    }
    return write_json(folder / "house.js", doc)


def test_scene_objects_transforms_and_geometries(ctx, tmp_path):
    scene = load(write_scene(tmp_path / "scene"))
    assert scene.source_format == "threejs3"
    expected = [(name, tri) for name, place in PLACED.items() for _, tri in box_triangles(place)]
    reference = load(write_obj(tmp_path / "reference.obj",
                               [("m", (0.5, 0.5, 0.5), (tri, None)) for _, tri in expected]))
    np.testing.assert_allclose(canonical_soup(scene), canonical_soup(reference), atol=1e-5)
    names = {o.name for o in scene.objects}
    assert {"Euler", "Quat", "Matrix", "Parent", "Child", "Hidden", "Camera", "spawn"} <= names
    assert "Lamp" not in names
    assert scene.find_object("Hidden").triangle_count == 0
    assert scene.find_object("Outside").triangle_count == 0
    # defaults.camera: a spawn marker where the camera stands (file frame), its -Z axis
    # towards the target straight ahead
    spawn = scene.find_object("spawn").world_transform
    np.testing.assert_allclose(spawn[:3, 3], np.array([0, 1.7, 20]) + RAISE, atol=1e-9)
    np.testing.assert_allclose(-spawn[:3, 2], [0, 0, -1], atol=1e-9)
    warnings = " ".join(scene.warnings)
    assert "outside.js" in warnings and "leave the model's folder" in warnings
    assert "lights are not used" in warnings
    eye, target = (0.0, 25.0, 22.0), (0.0, 0.0, 0.0)
    assert_same_depth(render_depth(ctx, scene, eye, target),
                      render_depth(ctx, reference, eye, target), "legacy_scene_depth")


def test_scene_materials_and_textures(tmp_path):
    raw = threejs.read(write_scene(tmp_path / "scene"))
    objects = {o.name: o for o in raw.objects}
    by_name = lambda obj: {raw.materials[p.material].name: (raw.materials[p.material], p)  # noqa
                           for p in objects[obj].primitives}
    euler = by_name("Euler")  # material "": the model's own materials
    assert set(euler) == {"boxA", "boxB"}
    box_texture = euler["boxB"][0].base_color_texture
    assert box_texture is not None and box_texture.rgba[0, 0, :3].tolist() == [10, 200, 10]
    assert str(tmp_path / "scene" / "models" / "box.png") in raw.dependencies
    quat = by_name("Quat")  # one scene material for every face, drawn from both sides
    assert list(quat) == ["red"] and quat["red"][0].double_sided
    red = (((0xCC / 255 + 0.055) / 1.055) ** 2.4, ((0x22 / 255 + 0.055) / 1.055) ** 2.4)
    assert quat["red"][0].base_color[:2] == pytest.approx(red)
    child = by_name("Child")  # MeshFaceMaterial: face material index -> its list
    assert set(child) == {"red", "textured"} and not child["red"][0].double_sided
    textured, prim = child["textured"]
    assert textured.base_color_texture.rgba[0, 0, :3].tolist() == [200, 120, 40]
    assert textured.roughness == pytest.approx(0.25)
    # the box's uvs (0..1) times the texture's repeat 2, then v' = 1 - v
    assert set(map(tuple, np.round(prim.uvs, 6).tolist())) == {
        (2.0 * u, 1.0 - 2.0 * v) for u, v in QUAD_UVS}
    assert objects["Hidden"].primitives == [] and objects["Outside"].primitives == []


def test_primitive_geometries_and_unsupported_types(tmp_path):
    doc = {"metadata": {"formatVersion": 3.2, "type": "scene"},
           "objects": {"Cube": {"geometry": "cube", "position": [20, 0, 0]},
                       "Torus": {"geometry": "torus"}},
           "geometries": {"cube": {"type": "cube", "width": 2, "height": 3, "depth": 4},
                          "torus": {"type": "torus", "radius": 1, "tube": 0.2}}}
    scene = load(write_json(tmp_path / "prims.json", doc))
    lo, hi = scene.bounds_file()
    np.testing.assert_allclose(lo, [19, -1.5, -2], atol=1e-6)
    np.testing.assert_allclose(hi, [21, 1.5, 2], atol=1e-6)
    assert scene.triangle_count == 12
    assert any("'torus' is not supported" in w for w in scene.warnings)


def test_scene_reused_model_bomb_is_refused(tmp_path):
    tri = {"vertices": [0, 0, 0, 1, 0, 0, 0, 1, 0], "faces": [0, 0, 1, 2] * 40000}
    doc = {"metadata": {"formatVersion": 3.2, "type": "scene"}, "embeds": {"e": tri},
           "geometries": {"g": {"type": "embedded", "id": "e"}},
           "objects": {f"o{i}": {"geometry": "g"} for i in range(300)}}
    with pytest.raises(InputError, match="more than 33554432 vertices in all"):
        load(write_json(tmp_path / "bomb.json", doc))


SCENE = {"metadata": {"formatVersion": 3.2, "type": "scene"},
         "objects": {"a": {"geometry": "g", "material": "m"}},
         "geometries": {"g": {"type": "embedded", "id": "e"}},
         "embeds": {"e": {"vertices": [0, 0, 0, 1, 0, 0, 0, 1, 0], "faces": [0, 0, 1, 2]}},
         "materials": {"m": {"type": "MeshLambertMaterial", "parameters": {"color": 0xFFFFFF}}}}


def edited(**changes):
    doc = {k: (dict(v) if isinstance(v, dict) else v) for k, v in SCENE.items()}
    for key, value in changes.items():
        section, _, item = key.partition("__")
        if item:
            doc[section] = {**doc[section], item: value}
        else:
            doc[section] = value
    return doc


@pytest.mark.parametrize("doc, message", [
    (edited(objects=[1, 2]), "'objects' must be an object of objects"),
    (edited(objects__a={"geometry": "nope"}), "refers to geometry 'nope', which is not in"),
    (edited(objects__a={"geometry": "g", "matrix": [1] * 15}),
     "object 'a': 'matrix' must be 16 finite numbers"),
    (edited(objects__a={"geometry": "g", "quaternion": ["a", 0, 0, 1]}),
     "'quaternion' must be 4 finite numbers"),
    (edited(objects__a={"geometry": "g", "position": [0, float("nan"), 0]}),
     "'position' must be 3 finite numbers"),
    (edited(objects__a={"geometry": "g", "children": "x"}), "'children' must be an object"),
    (edited(objects__a={"geometry": "g", "children": {"b": 5}}),
     "object 'b' must be a JSON object"),
    (edited(materials__m={"type": "MeshLambertMaterial", "parameters": 3}),
     "'parameters' must be a JSON object"),
    (edited(materials__m={"parameters": {"color": "red"}}), "'color' must be an integer"),
    (edited(materials__m={"parameters": {"opacity": [1]}}), "'opacity' must be a number"),
    (edited(materials__m={"type": "MeshFaceMaterial", "parameters": {"materials": "m"}}),
     "'materials' must be an array of material ids"),
    (edited(embeds__e={"vertices": [0, 0, 0], "faces": [0, 0, 0]}),
     "geometry 'g': the face stream ends inside face 0"),
    (edited(embeds__e={"vertices": [0, 0, 0], "faces": [0, 0, 0, 1]}),
     "geometry 'g': face 0 refers to vertex 1"),
    (edited(embeds__e=[1]), "'embeds' must be an object of objects"),
    (edited(transform=[1]), "'transform' must be a JSON object"),
    (edited(defaults=[1]), "'defaults' must be a JSON object"),
])
def test_malformed_scenes_are_one_line_errors(tmp_path, doc, message):
    with pytest.raises(InputError) as info:
        load(write_json(tmp_path / "bad.json", doc))
    line = info.value.one_line()
    assert message in line and "\n" not in line


def test_missing_or_remote_model_files_are_warnings(tmp_path):
    doc = edited(geometries={"g": {"type": "embedded", "id": "e"},
                             "web": {"type": "ascii", "url": "http://example.invalid/a.js"},
                             "gone": {"type": "ascii", "url": "gone.js"},
                             "bad": {"type": "ascii", "url": "bad.js"}},
                 objects={"a": {"geometry": "g"}, "b": {"geometry": "web"},
                          "c": {"geometry": "gone"}, "d": {"geometry": "bad"}})
    (tmp_path / "bad.js").write_text("var model = {")
    scene = load(write_json(tmp_path / "s.json", doc))
    warnings = " ".join(scene.warnings)
    assert "remote URLs are never fetched" in warnings and "file not found" in warnings
    assert "not a JSON model file" in warnings and scene.triangle_count == 1

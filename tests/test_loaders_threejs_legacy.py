"""three.js JSON Model format 3 (the r6x exporters' ``.js`` models): the face-type stream with
every one of its 256 type combinations, uv layers, scale, materials, ignored animation, and
malformed files.  Each geometry is also written by the test as an OBJ from the same authored
triangles (quads split (0, 1, 3), (1, 2, 3) as JSONLoader splits them), and both files must
give the same triangles and the same rendered depth."""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

from archwalk.errors import InputError
from archwalk.loaders import threejs
from archwalk.scene import AlphaMode
from threejs_legacy_authoring import (assert_same_depth, canonical_soup, corner_attributes, load,
                                      render_depth, write_json, write_obj)

QUAD_SPLIT = [(0, 1, 3), (1, 2, 3)]
COLOURS = {"red": [0.8, 0.1, 0.1], "blue": [0.1, 0.1, 0.8]}


def unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def all_face_types():
    """A 16 x 16 grid of faces, face t of type t: every bit combination once.  Returns the
    model document and the authored triangles: (material, corners (3, 3), uvs (3, 2) in
    three.js convention or None, expected normals (3, 3))."""
    verts, normals, uv0, uv1, faces, tris = [], [], [[0.5, 0.5]], [[0.25, 0.75]], [], []
    for t in range(256):
        quad = bool(t & 1)
        xy = [(0, 0), (0.8, 0), (0.8, 0.8), (0, 0.8)] if quad else [(0, 0), (0.8, 0), (0, 0.8)]
        cx, cy = t % 16, t // 16
        corners = [(cx + x, cy + y, 0.1 * ((t * 7 + j * 3) % 5)) for j, (x, y) in enumerate(xy)]
        n = len(corners)
        record = [t] + list(range(len(verts), len(verts) + n))
        verts += corners
        material = "red"
        if t & 2:
            material = ["red", "blue"][(t >> 2) % 2]
            record.append((t >> 2) % 2)
        if t & 4:
            record += [0, 0]  # one face uv per layer
        corner_uvs = [(cx / 16 + x / 20, cy / 16 + y / 20) for x, y in xy]
        if t & 8:
            record += list(range(len(uv0), len(uv0) + n))
            uv0 += corner_uvs
            record += list(range(len(uv1), len(uv1) + n))
            uv1 += [(0.9, 0.1)] * n
        face_normal = unit((0.1 * (t % 3 - 1), 0.2, 1.0))
        vertex_normals = [unit((0.05 * j, -0.05 * j, 1.0)) for j in range(n)]
        if t & 16:
            record.append(len(normals))
            normals.append(face_normal)
        if t & 32:
            record += list(range(len(normals), len(normals) + n))
            normals += vertex_normals
        if t & 64:
            record.append(t % 2)
        if t & 128:
            record += [1] * n
        faces += record
        for split in (QUAD_SPLIT if quad else [(0, 1, 2)]):
            p = np.array([corners[k] for k in split], float)
            if t & 32:
                expected_n = np.array([vertex_normals[k] for k in split])
            elif t & 16:
                expected_n = np.array([face_normal] * 3)
            else:  # drawn flat: the triangle's own normal
                expected_n = np.array([unit(np.cross(p[1] - p[0], p[2] - p[0]))] * 3)
            uvs = np.array([corner_uvs[k] for k in split]) if t & 8 else None
            tris.append((material, p, uvs, expected_n))
    doc = {"metadata": {"formatVersion": 3.1, "generatedBy": "test"}, "scale": 1.0,
           "materials": [{"DbgName": name, "colorDiffuse": rgb} for name, rgb in COLOURS.items()],
           "vertices": [c for v in verts for c in v],
           "normals": [c for v in normals for c in v], "colors": [0xFF0000, 0x00FF00],
           "uvs": [[c for uv in uv0 for c in uv], [c for uv in uv1 for c in uv]], "faces": faces}
    return doc, tris


def obj_of(tris):
    return [(m, COLOURS[m], (p, uvs)) for m, p, uvs, _ in tris]


def test_every_face_type_gives_the_authored_triangles(ctx, tmp_path):
    doc, tris = all_face_types()
    model = load(write_json(tmp_path / "grid.js", doc))
    reference = load(write_obj(tmp_path / "grid.obj", obj_of(tris)))
    assert model.source_format == "threejs3"
    assert model.triangle_count == len(tris) == 128 * 2 + 128
    np.testing.assert_allclose(canonical_soup(model), canonical_soup(reference), atol=1e-5)
    got, ref = corner_attributes(model), corner_attributes(reference)
    for material, p, uvs, normals in tris:
        key = tuple(np.round(p, 4).ravel())
        got_n, got_uv, got_material = got[key]
        assert got_material == material == ref[key][2]
        np.testing.assert_allclose(got_n, normals, atol=1e-5)
        if uvs is not None:  # glTF convention: v' = 1 - v, as the OBJ reader converts too
            np.testing.assert_allclose(got_uv, np.c_[uvs[:, 0], 1 - uvs[:, 1]], atol=1e-6)
            np.testing.assert_allclose(got_uv, ref[key][1], atol=1e-6)
    warnings = " ".join(model.warnings)
    assert "colours are not shown" in warnings and "face uvs" in warnings
    assert "uv layers after the first" in warnings
    eye, target = (8.0, 8.0, 11.0), (8.0, 8.0, 0.0)
    expected = render_depth(ctx, reference, eye, target)
    assert np.isfinite(expected).mean() > 0.3
    assert_same_depth(render_depth(ctx, model, eye, target), expected,
                      "legacy_all_face_types_depth")


def test_scale_divides_the_vertices(ctx, tmp_path):
    # JSONLoader multiplies by 1 / scale: a file written with scale 0.5 holds half-size numbers
    corners = np.array([[0, 0, 0], [2, 0, 0], [2, 1, 0.5], [0, 1, 0.5]], float)
    doc = {"metadata": {"formatVersion": 3}, "scale": 0.5,
           "vertices": (corners * 0.5).ravel().tolist(), "faces": [1, 0, 1, 2, 3]}
    model = load(write_json(tmp_path / "half.json", doc))
    tris = [("red", COLOURS["red"], (corners[list(s)], None)) for s in QUAD_SPLIT]
    reference = load(write_obj(tmp_path / "full.obj", tris))
    np.testing.assert_allclose(canonical_soup(model), canonical_soup(reference), atol=1e-6)
    eye, target = (1.0, 0.5, 4.0), (1.0, 0.5, 0.0)
    assert_same_depth(render_depth(ctx, model, eye, target),
                      render_depth(ctx, reference, eye, target), "legacy_scale_depth")


def png_bytes() -> bytes:
    out = io.BytesIO()
    Image.new("RGB", (2, 2), (200, 30, 30)).save(out, "PNG")
    return out.getvalue()


def test_material_fields(tmp_path):
    (tmp_path / "wood.png").write_bytes(png_bytes())
    materials = [
        {"DbgName": "glass", "colorDiffuse": [0.5, 0.5, 0.5], "colorAmbient": [0.1, 0.1, 0.1],
         "colorSpecular": [1, 1, 1], "transparency": 0.4, "transparent": True,
         "doubleSided": True},
        {"DbgName": "wood", "colorDiffuse": [1, 1, 1], "mapDiffuse": "wood.png",
         "mapDiffuseRepeat": [2, 2], "mapDiffuseOffset": [0.1, 0.2],
         "mapDiffuseWrap": ["repeat", "repeat"], "shading": "phong", "specularCoef": 30},
        {"DbgName": "inside", "DbgColor": 0xFF0000, "flipSided": True, "opacity": 0.5},
    ]
    doc = {"metadata": {"formatVersion": 3.1}, "materials": materials,
           "vertices": [0, 0, 0, 1, 0, 0, 0, 1, 0], "uvs": [[0.25, 0.5, 0, 0, 1, 1]],
           "faces": [2, 0, 1, 2, 0, 10, 0, 1, 2, 1, 0, 1, 2, 2, 0, 1, 2, 2]}
    raw = threejs.read(write_json(tmp_path / "m.js", doc))
    glass, wood, inside = raw.materials
    srgb_half = ((0.5 + 0.055) / 1.055) ** 2.4  # 0.214041: the sRGB curve, written out
    assert glass.name == "glass" and glass.base_color == pytest.approx(
        (srgb_half, srgb_half, srgb_half, 0.4))
    assert glass.alpha_mode == AlphaMode.BLEND and glass.double_sided
    assert wood.base_color_texture is not None and wood.roughness == pytest.approx(0.25)
    assert wood.base_color_texture.rgba[0, 0, :3].tolist() == [200, 30, 30]
    assert inside.base_color == pytest.approx((1, 0, 0, 0.5))
    assert inside.alpha_mode == AlphaMode.OPAQUE  # opacity without 'transparent', as r6x
    by_material = {p.material: p for p in raw.objects[0].primitives}
    # uv (0.25, 0.5) * repeat 2 + offset (0.1, 0.2) = (0.6, 1.2); v' = 1 - v
    assert by_material[1].uvs[0] == pytest.approx((0.6, -0.2))
    assert by_material[0].indices.tolist() == [[0, 1, 2]]
    assert by_material[2].indices.tolist() == [[2, 1, 0]]  # back side: winding reversed
    assert str(tmp_path / "wood.png") in raw.dependencies


def test_morph_targets_and_skinning_are_ignored_with_a_warning(tmp_path):
    doc = {"metadata": {"formatVersion": 3.1}, "vertices": [0, 0, 0, 1, 0, 0, 0, 1, 0],
           "faces": [0, 0, 1, 2], "morphTargets": [{"name": "a", "vertices": [0] * 9}],
           "bones": [{"parent": -1, "name": "root"}], "skinWeights": [1, 0] * 3,
           "skinIndices": [0, 0] * 3}
    raw = threejs.read(write_json(tmp_path / "anim.js", doc))
    assert raw.objects[0].primitives[0].positions.tolist() == [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
    assert any("rest pose" in w for w in raw.warnings)


def test_texture_outside_the_folder_is_refused_with_a_warning(tmp_path):
    doc = {"metadata": {"formatVersion": 3.1}, "vertices": [0, 0, 0, 1, 0, 0, 0, 1, 0],
           "faces": [2, 0, 1, 2, 0], "materials": [{"DbgName": "m",
                                                      "mapDiffuse": "../../etc/passwd"}]}
    raw = threejs.read(write_json(tmp_path / "m.js", doc))
    assert raw.materials[0].base_color_texture is None
    assert any("passwd" in w and "leave the model's folder" in w for w in raw.warnings)


BASE = {"metadata": {"formatVersion": 3.1}, "vertices": [0, 0, 0, 1, 0, 0, 0, 1, 0],
        "normals": [0, 0, 1], "uvs": [[0, 0]], "colors": [0xFFFFFF], "faces": [0, 0, 1, 2]}


@pytest.mark.parametrize("edit, message", [
    ({"faces": [0, 0, 1]}, "the face stream ends inside face 0"),
    ({"faces": [1, 0, 1, 2]}, "ends inside face 0 (type 1 at faces[0] needs 5 integers"),
    ({"faces": [0, 0, 1, 2, 0, 0, 1, 9]}, "face 1 refers to vertex 9, but there are only 3"),
    ({"faces": [0, 0, -1, 2]}, "face 0 refers to vertex -1"),
    ({"faces": [256, 0, 1, 2]}, "face 0 (faces[0]) has type 256: bits above 7"),
    ({"faces": [-1, 0, 1, 2]}, "has type -1"),
    ({"faces": [8, 0, 1, 2, 0, 0, 3]}, "refers to uv (layer 0) 3, but there are only 1"),
    ({"faces": [16, 0, 1, 2, 1]}, "refers to normal 1, but there are only 1"),
    ({"faces": [32, 0, 1, 2, 0, 0, 5]}, "refers to normal 5"),
    ({"faces": [128, 0, 1, 2, 0, 0, 2]}, "refers to colour 2, but there are only 1"),
    ({"faces": [0, 0, 1, "2"]}, "'faces' must hold integers only; item 3 is '2'"),
    ({"faces": [0, 0, 1, 2.5]}, "item 3 is 2.5"),
    ({"faces": [0, 0, 1, True]}, "item 3 is True"),
    ({"faces": [0, 0, 1, 2**70]}, "too large"),
    ({"faces": "0 0 1 2"}, "'faces' must be an array of integers"),
    ({"faces": []}, "model has no faces"),
    ({"vertices": [0, 0, 0, 1, 0, 0, 0, float("nan"), 0]}, "'vertices' holds NaN or infinity"),
    ({"vertices": [0, 0, 0, 1, 0, 0, 0, 1]}, "'vertices' has 8 numbers, not a multiple of 3"),
    ({"vertices": [0, 0, 0, 1, 0, 0, 0, "1", 0]}, "'vertices' must be a flat array of numbers"),
    ({"vertices": [[0, 0, 0]]}, "'vertices' must be a flat array of numbers"),
    ({"vertices": {"x": 1}}, "'vertices' must be an array of numbers"),
    ({"normals": [0, 0, float("inf")]}, "'normals' holds NaN or infinity"),
    ({"uvs": [0, 0]}, "'uvs' must be an array of uv layers"),
    ({"uvs": [[0, 0, 1]]}, "'uvs' has 3 numbers, not a multiple of 2"),
    ({"scale": 0}, "'scale' must be a positive number"),
    ({"scale": "big"}, "'scale' must be a number"),
    ({"materials": {"a": 1}}, "'materials' must be an array"),
    ({"materials": ["red"]}, "materials[0] must be a JSON object"),
    ({"materials": [{"colorDiffuse": "red"}]}, "'colorDiffuse' must be three numbers"),
    ({"materials": [{"colorSpecular": [1, 1]}]}, "'colorSpecular' must be three numbers"),
    ({"materials": [{"transparency": None, "opacity": "x"}]}, "'opacity' must be a number"),
    ({"materials": [{"DbgColor": -5}]}, "'DbgColor' must be an integer 0xRRGGBB"),
    ({"materials": [{"mapDiffuseRepeat": [1]}]}, "'mapDiffuseRepeat' must be two numbers"),
    ({"metadata": {"formatVersion": 2}}, "formatVersion is 2"),
    ({"metadata": {"formatVersion": "3"}}, "formatVersion is '3'"),
])
def test_malformed_models_are_one_line_errors(tmp_path, edit, message):
    path = write_json(tmp_path / "bad.js", {**BASE, **edit})
    with pytest.raises(InputError) as info:
        load(path)
    line = info.value.one_line()
    assert message in line and "\n" not in line and "Traceback" not in line


def test_cli_info_names_the_format(tmp_path, capsys):
    from archwalk.cli import main

    path = write_json(tmp_path / "m.js", BASE)
    assert main(["info", path, "--no-cache"]) == 0
    assert "threejs3" in capsys.readouterr().out
    assert main(["info", write_json(tmp_path / "bad.js", {**BASE, "faces": [0, 0]}),
                 "--no-cache"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("archwalk: error: ")

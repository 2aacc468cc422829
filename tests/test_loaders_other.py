"""PLY / STL / OFF / 3MF / DAE through trimesh (archwalk.loaders.trimesh_formats): round trips
of files trimesh writes, hand-written COLLADA with transforms and units, malformed files."""

from __future__ import annotations

import sys

import numpy as np
import pytest
import trimesh

from archwalk.errors import InputError
from archwalk.loaders import trimesh_formats as tf
from archwalk.scene import AlphaMode


def box_mesh():
    return trimesh.creation.box(extents=(2.0, 1.0, 0.5))


def triangles(raw):
    return np.concatenate([p.positions[p.indices.astype(np.int64)]
                           for o in raw.objects for p in o.primitives])


def total_area(tris):
    return float(np.linalg.norm(np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]),
                                axis=1).sum() / 2)


@pytest.mark.parametrize("ext, kw", [
    ("ply", {"encoding": "binary"}), ("ply", {"encoding": "ascii"}), ("stl", {}),
    ("stl_ascii", {}), ("off", {}), ("3mf", {})])
def test_round_trip_of_a_box(tmp_path, ext, kw):
    mesh = box_mesh()
    mesh.apply_translation([10.0, 20.0, 30.0])
    suffix = "stl" if ext == "stl_ascii" else ext
    path = tmp_path / f"box.{suffix}"
    data = mesh.export(file_type=ext, **kw)
    path.write_bytes(data if isinstance(data, bytes) else data.encode())
    raw = tf.read(str(path), None)
    assert raw.format == suffix
    tris = triangles(raw)
    assert len(tris) == 12
    assert total_area(tris) == pytest.approx(2 * (2 * 1 + 2 * 0.5 + 1 * 0.5))
    lo, hi = tris.reshape(-1, 3).min(axis=0), tris.reshape(-1, 3).max(axis=0)
    np.testing.assert_allclose(lo, [9.0, 19.5, 29.75])
    np.testing.assert_allclose(hi, [11.0, 20.5, 30.25])
    # Winding kept: every normal points away from the box's centre.
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    assert np.all(np.einsum("ij,ij->i", n, tris.mean(axis=1) - [10, 20, 30]) > 0)
    assert raw.objects[0].primitives[0].positions.dtype == np.float64
    assert len(raw.materials) == 1
    expected_units = "mm" if suffix == "3mf" else None
    assert raw.native_units == expected_units
    assert raw.native_up == ("z" if suffix in ("3mf", "stl") else "y")


def test_3mf_keeps_nodes_transforms_and_units(tmp_path):
    scene = trimesh.Scene()
    a = trimesh.transformations.translation_matrix([100.0, 0, 0])
    b = trimesh.transformations.rotation_matrix(np.pi / 2, [0, 0, 1])
    scene.add_geometry(box_mesh(), node_name="left", geom_name="left", transform=a)
    scene.add_geometry(box_mesh(), node_name="right", geom_name="right", transform=b)
    path = tmp_path / "two.3mf"
    path.write_bytes(scene.export(file_type="3mf"))
    raw = tf.read(str(path), None)
    assert raw.native_units == "mm" and len(raw.objects) == 2
    centres = sorted(tuple(np.round(o.primitives[0].positions.mean(axis=0), 6))
                     for o in raw.objects)
    assert centres[1][0] == pytest.approx(100.0)
    rotated = min(raw.objects, key=lambda o: abs(o.primitives[0].positions.mean(axis=0)[0]))
    ext = np.ptp(rotated.primitives[0].positions, axis=0)
    np.testing.assert_allclose(ext, [1.0, 2.0, 0.5], atol=1e-9)  # x and y swapped by the turn

    text = path.read_bytes()
    import io
    import zipfile

    src = zipfile.ZipFile(io.BytesIO(text))
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename.endswith(".model"):
                data = data.replace(b'unit="millimeter"', b'unit="inch"')
            dst.writestr(item, data)
    inch = tmp_path / "inch.3mf"
    inch.write_bytes(out.getvalue())
    assert tf.read(str(inch), None).native_units == "in"


DAE = """<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="inch" meter="0.0254"/><up_axis>Z_UP</up_axis></asset>
  <library_effects><effect id="red-fx"><profile_COMMON><technique sid="common"><lambert>
    <diffuse><color>1 0 0 1</color></diffuse></lambert></technique></profile_COMMON></effect>
  </library_effects>
  <library_materials><material id="red" name="red"><instance_effect url="#red-fx"/></material>
  </library_materials>
  <library_geometries><geometry id="tri" name="tri"><mesh>
    <source id="tri-pos"><float_array id="tri-pos-arr" count="9">0 0 0 1 0 0 0 1 0</float_array>
      <technique_common><accessor source="#tri-pos-arr" count="3" stride="3">
        <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
      </accessor></technique_common></source>
    <vertices id="tri-vtx"><input semantic="POSITION" source="#tri-pos"/></vertices>
    <triangles material="mat" count="1"><input semantic="VERTEX" source="#tri-vtx" offset="0"/>
      <p>0 1 2</p></triangles>
  </mesh></geometry></library_geometries>
  <library_visual_scenes><visual_scene id="scene">
    <node id="Roof" name="Roof"><matrix>1 0 0 5 0 1 0 6 0 0 1 7 0 0 0 1</matrix>
      <instance_geometry url="#tri"><bind_material><technique_common>
        <instance_material symbol="mat" target="#red"/></technique_common></bind_material>
      </instance_geometry></node>
  </visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#scene"/></scene>
</COLLADA>
"""


def test_dae_transforms_units_up_and_colour(tmp_path):
    pytest.importorskip("collada")
    path = tmp_path / "roof.dae"
    path.write_text(DAE)
    raw = tf.read(str(path), None)
    assert raw.format == "dae" and raw.native_units == "in" and raw.native_up == "z"
    assert len(raw.objects) == 1
    tris = triangles(raw)
    np.testing.assert_allclose(tris[0], [[5, 6, 7], [6, 6, 7], [5, 7, 7]])
    mat = raw.materials[raw.objects[0].primitives[0].material]
    assert mat.base_color[:3] == pytest.approx((1.0, 0.0, 0.0))
    assert mat.alpha_mode == AlphaMode.OPAQUE


def test_dae_without_pycollada_says_how_to_install(tmp_path, monkeypatch):
    path = tmp_path / "roof.dae"
    path.write_text(DAE)
    monkeypatch.setitem(sys.modules, "collada", None)  # makes "import collada" fail
    with pytest.raises(InputError, match=r'pycollada: pip install "archwalk\[dae\]"'):
        tf.read(str(path), None)


def test_3mf_without_lxml_names_the_extra_in_one_line(tmp_path, monkeypatch, capsys):
    from archwalk import cli

    path = tmp_path / "box.3mf"
    path.write_bytes(trimesh.Scene(box_mesh()).export(file_type="3mf"))
    monkeypatch.setitem(sys.modules, "lxml", None)  # makes "import lxml" fail
    assert cli.main(["info", "--no-cache", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"archwalk: error: {path}: reading .3mf files needs the optional package "
                   'lxml: pip install "archwalk[3mf]"')


def test_an_import_error_inside_trimesh_is_one_line_without_the_exception_text(tmp_path,
                                                                              monkeypatch):
    path = tmp_path / "box.stl"
    path.write_bytes(box_mesh().export(file_type="stl"))

    def missing_package(*_args, **_kwargs):
        raise ModuleNotFoundError("No module named 'lxml'", name="lxml")

    monkeypatch.setattr(trimesh, "load_scene", missing_package)
    with pytest.raises(InputError) as caught:
        tf.read(str(path), None)
    message = caught.value.one_line()
    assert "No module named" not in message
    assert message.endswith("needs the optional package lxml, which is not installed: "
                            "pip install lxml")


def test_duplicate_node_names_are_made_unique():
    used: dict[str, int] = {}
    assert [tf._unique(n, used) for n in ["a", "a", "b", "a"]] == ["a", "a.001", "b", "a.002"]


def test_ply_colour_gives_the_material(tmp_path):
    mesh = box_mesh()
    mesh.visual.face_colors = [255, 128, 0, 255]
    path = tmp_path / "orange.ply"
    path.write_bytes(mesh.export(file_type="ply"))
    raw = tf.read(str(path), None)
    assert raw.materials[0].base_color[:3] == pytest.approx((1.0, 0.2159, 0.0), abs=1e-3)


PLY_POINTS = b"""ply
format ascii 1.0
element vertex 3
property float x
property float y
property float z
end_header
0 0 0
1 0 0
0 1 0
"""


@pytest.mark.parametrize("name, data, fragment", [
    ("points.ply", PLY_POINTS, "no triangles"),
    ("garbage.ply", b"ply\nformat nonsense\x00\x01\x02", "not a readable PLY"),
    ("garbage.stl", b"\x00" * 80 + (10 ** 6).to_bytes(4, "little") + b"\x00" * 50, "truncated"),
    ("garbage.3mf", b"PK\x03\x04 this is no zip", "not a readable 3MF"),
    ("garbage.off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 9\n", "face index"),
    ("huge.ply", b"ply\nformat binary_little_endian 1.0\nelement vertex 1000000000\n"
                 b"property float x\nproperty float y\nproperty float z\nelement face 1\n"
                 b"property list uchar int vertex_indices\nend_header\n" + b"\x00" * 64, "PLY"),
    ("garbage.dae", b"<COLLADA><library_geometries><oops", "DAE"),
    ("empty.stl", b"", "empty"),
])
def test_malformed_files_are_one_line_input_errors(tmp_path, name, data, fragment):
    if name.endswith(".dae"):
        pytest.importorskip("collada")
    path = tmp_path / name
    path.write_bytes(data)
    with pytest.raises(InputError) as info:
        tf.read(str(path), None)
    assert fragment in info.value.message, info.value.message
    assert "\n" not in info.value.one_line()


def test_ply_face_index_out_of_range_is_caught(tmp_path):
    path = tmp_path / "bad.ply"
    path.write_bytes(b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                     b"property float y\nproperty float z\nelement face 1\n"
                     b"property list uchar int vertex_indices\nend_header\n"
                     b"0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n")
    with pytest.raises(InputError, match="out of range"):
        tf.read(str(path), None)


def test_unknown_extension(tmp_path):
    path = tmp_path / "x.xyz"
    path.write_bytes(b"1 2 3")
    with pytest.raises(InputError, match="not a format"):
        tf.read(str(path), None)

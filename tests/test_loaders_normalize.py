"""normalize(): units guessing, up axis, georeferenced origin, validation and repairs.

All scenes are built by hand as RawScenes, so these tests do not depend on any format reader.
"""

from __future__ import annotations

import numpy as np
import pytest

from archwalk.errors import InputError
from archwalk.loaders.normalize import guess_units, normalize
from archwalk.loaders.options import LoadOptions
from archwalk.loaders.raw import RawObject, RawPrimitive, RawScene
from archwalk.scene import Material

# A unit cube's corners and its 12 counter-clockwise (outward) triangles.
CUBE_CORNERS = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
CUBE_FACES = np.array([
    [0, 1, 3], [0, 3, 2],  # -x
    [4, 6, 7], [4, 7, 5],  # +x
    [0, 4, 5], [0, 5, 1],  # -y
    [2, 3, 7], [2, 7, 6],  # +y
    [0, 2, 6], [0, 6, 4],  # -z
    [1, 5, 7], [1, 7, 3],  # +z
])


def box(size, offset=(0.0, 0.0, 0.0)):
    return CUBE_CORNERS * np.asarray(size, float) + np.asarray(offset, float)


def raw_scene(objects, fmt="obj", native_units=None, native_up="y", materials=None):
    return RawScene(
        objects=[RawObject(name=name, primitives=[RawPrimitive(positions=pos, indices=CUBE_FACES.copy()
                                                               if idx is None else idx, material=0)])
                 for name, pos, idx in objects],
        materials=materials or [Material(name="plaster")],
        format=fmt, native_units=native_units, native_up=native_up)


def house(scale=1.0, fmt="obj", native_units=None, native_up="y"):
    """A 12 x 6 x 8 m (x, y, z) 'house' and a 3 m 'Wall_3', scaled to file units."""
    return raw_scene([("Body", box((12, 6, 8)) * scale, None),
                      ("Wall_3", box((3, 2.5, 0.2), (1, 0, 8)) * scale, None)],
                     fmt=fmt, native_units=native_units, native_up=native_up)


def size_of(scene):
    lo, hi = scene.bounds_file()
    return hi - lo


@pytest.mark.parametrize("extent, expected", [
    (12, "m"), (300, "m"), (500, "m"), (2.5, "m"), (0.5, "m"), (501, "cm"), (1200, "cm"),
    (3000, "cm"), (4999, "cm"),
    (5000, "mm"), (12000, "mm"), (30000, "mm"), (1e6, "mm"),
])
def test_guess_units_rule(extent, expected):
    assert guess_units(extent) == expected


@pytest.mark.parametrize("scale, units", [(1.0, "m"), (100.0, "cm"), (1000.0, "mm")])
def test_units_guess_gives_the_same_size_in_metres(scale, units):
    scene = normalize(house(scale), "house.obj", LoadOptions())
    assert scene.units == units and scene.units_guessed
    np.testing.assert_allclose(size_of(scene), [12, 6, 8.2], rtol=1e-6)
    assert scene.unit_scale == pytest.approx(1.0 / scale)


def test_gltf_metres_are_never_guessed():
    scene = normalize(house(1000.0, fmt="gltf", native_units="m"), "h.glb", LoadOptions())
    assert scene.units == "m" and not scene.units_guessed
    np.testing.assert_allclose(size_of(scene), [12000, 6000, 8200], rtol=1e-6)


def test_explicit_units_override_the_guess():
    scene = normalize(house(1000.0), "house.obj", LoadOptions(units="cm"))
    assert scene.units == "cm" and not scene.units_guessed
    np.testing.assert_allclose(size_of(scene), [120, 60, 82], rtol=1e-6)
    feet = normalize(house(1.0), "house.obj", LoadOptions(units="ft"))
    np.testing.assert_allclose(size_of(feet), np.array([12, 6, 8.2]) * 0.3048, rtol=1e-6)


def tower_z_up():
    """A 4 x 5 x 30 (x, y, z) tower: tall along file Z."""
    return raw_scene([("Tower", box((4, 5, 30)), None)], fmt="ply", native_up="z")


def test_z_up_model_comes_out_standing():
    scene = normalize(tower_z_up(), "tower.ply", LoadOptions(units="m"))
    assert scene.up_axis == "z" and scene.up_guessed
    size = size_of(scene)
    assert int(np.argmax(size)) == 1
    np.testing.assert_allclose(size, [4, 30, 5], rtol=1e-6)
    # (x, y, z) -> (x, z, -y): file point (4, 5, 30) lands at (4, 30, -5).
    lo, hi = scene.bounds_file()
    np.testing.assert_allclose(lo, [0, 0, -5], atol=1e-6)
    np.testing.assert_allclose(hi, [4, 30, 0], atol=1e-6)


def test_z_up_rotation_keeps_outward_normals_and_transforms():
    raw = tower_z_up()
    raw.objects[0].world_transform = np.array([[1, 0, 0, 2], [0, 1, 0, 3], [0, 0, 1, 4], [0, 0, 0, 1.0]])
    scene = normalize(raw, "tower.ply", LoadOptions(units="cm"))
    prim = scene.objects[0].primitives[0]
    centre = prim.positions.mean(axis=0)
    tri = prim.positions[prim.indices].astype(np.float64)
    face_n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    outward = tri.mean(axis=1) - centre
    assert np.all(np.einsum("ij,ij->i", face_n, outward) > 0)  # winding still outward
    assert np.all(np.einsum("ij,ij->i", prim.normals[prim.indices[:, 0]], face_n) > 0)
    # The node's origin (2, 3, 4) cm, Z-up, is (0.02, 0.04, -0.03) m in the file frame.
    np.testing.assert_allclose(scene.objects[0].world_transform @ [0, 0, 0, 1],
                               [0.02, 0.04, -0.03, 1], atol=1e-12)


def test_explicit_up_overrides_the_format():
    scene = normalize(tower_z_up(), "tower.ply", LoadOptions(units="m", up="y"))
    assert scene.up_axis == "y" and not scene.up_guessed
    np.testing.assert_allclose(size_of(scene), [4, 5, 30], rtol=1e-6)
    obj = normalize(house(), "house.obj", LoadOptions(up="z"))
    np.testing.assert_allclose(size_of(obj), [12, 8.2, 6], rtol=1e-6)


def test_georeferenced_offset_keeps_millimetres():
    target = np.array([500000.123, 12.5, 5000000.456])
    body = box((20, 9, 15), (499990.0, 0.0, 4999990.0))
    body[7] = target
    raw = raw_scene([("Site", body, None)], fmt="gltf", native_units="m")
    scene = normalize(raw, "site.glb", LoadOptions())
    assert scene.origin_m.dtype == np.float64
    assert np.all(scene.origin_m == np.round(scene.origin_m))
    prim = scene.objects[0].primitives[0]
    assert np.abs(prim.positions).max() < 100.0
    file_points = prim.positions.astype(np.float64) + scene.origin_m
    err = np.linalg.norm(file_points - target, axis=1).min()
    assert err < 1e-3
    lo, hi = scene.bounds_file()
    np.testing.assert_allclose(hi, [500010.0, 12.5, 5000005.0], atol=2e-3)


def test_output_arrays_follow_the_scene_contract():
    raw = house()
    raw.objects[0].primitives[0].uvs = np.random.default_rng(1).random((8, 2))
    scene = normalize(raw, "house.obj", LoadOptions())
    for _, prim in scene.primitives():
        for arr, cols, dtype in ((prim.positions, 3, np.float32), (prim.normals, 3, np.float32),
                                 (prim.indices, 3, np.uint32)):
            assert arr.dtype == dtype and arr.ndim == 2 and arr.shape[1] == cols
            assert arr.flags.c_contiguous
        assert prim.indices.max() < len(prim.positions)
        np.testing.assert_allclose(np.linalg.norm(prim.normals, axis=1), 1.0, atol=1e-6)
    body = scene.objects[0].primitives[0]
    assert body.uvs.dtype == np.float32 and body.uvs.shape == (24, 2) and body.uvs.flags.c_contiguous
    assert scene.objects[1].primitives[0].uvs is None


def test_nan_vertex_is_an_input_error_naming_the_object():
    raw = house()
    raw.objects[1].primitives[0].positions[[2, 5]] = [np.nan, 0, np.inf]
    with pytest.raises(InputError) as info:
        normalize(raw, "house.obj", LoadOptions())
    assert info.value.source == "house.obj"
    assert "object 'Wall_3' has 2 vertices with NaN or infinite coordinates" in info.value.message


def test_no_triangles_is_an_input_error():
    raw = raw_scene([("Empty", box((1, 1, 1)), np.zeros((0, 3), np.int64))])
    raw.objects.append(RawObject(name="spawn"))
    with pytest.raises(InputError, match="the model has no triangles"):
        normalize(raw, "empty.obj", LoadOptions())


def test_index_out_of_range_is_an_input_error():
    raw = raw_scene([("Bad", box((1, 1, 1)), np.array([[0, 1, 8]]))])
    with pytest.raises(InputError, match="object 'Bad' has face indices outside its 8 vertices"):
        normalize(raw, "bad.obj", LoadOptions())


@pytest.mark.parametrize("coords, options", [
    (2e11, LoadOptions()),                   # beyond 1e11 file units
    (5e8, LoadOptions(units="m")),           # 5e8 m across: beyond 1e7 m
])
def test_absurd_sizes_are_input_errors(coords, options):
    raw = raw_scene([("Huge", box((coords, 1, 1)), None)])
    with pytest.raises(InputError):
        normalize(raw, "huge.obj", options)


def test_nan_normals_and_uvs_are_repaired_with_warnings():
    raw = raw_scene([("Floor", box((4, 1, 4)), None)])
    prim = raw.objects[0].primitives[0]
    normals = CUBE_CORNERS - 0.5
    normals[3] = np.nan
    normals[4] = 0.0
    prim.normals = normals * 7.0  # not unit length: must be renormalised
    uvs = CUBE_CORNERS[:, :2].copy()
    uvs[1] = [np.inf, np.nan]
    prim.uvs = uvs
    scene = normalize(raw, "floor.obj", LoadOptions(units="m"))
    out = scene.objects[0].primitives[0]
    assert len(out.positions) == 8  # file normals kept: no vertex split
    assert np.all(np.isfinite(out.normals)) and np.all(np.isfinite(out.uvs))
    np.testing.assert_allclose(np.linalg.norm(out.normals, axis=1), 1.0, atol=1e-6)
    np.testing.assert_allclose(out.normals[0], -np.ones(3) / np.sqrt(3), atol=1e-6)
    np.testing.assert_array_equal(out.uvs[1], [0, 0])
    text = " ".join(scene.warnings)
    assert "2 normals were NaN" in text and "1 texture coordinates were NaN" in text


def test_many_degenerate_triangles_are_kept_with_a_warning():
    pos = box((2, 2, 2))
    faces = np.vstack([CUBE_FACES, [[0, 0, 1]], [[0, 1, 1]], [[2, 2, 2]]])
    scene = normalize(raw_scene([("Box", pos, faces)]), "box.obj", LoadOptions(units="m"))
    prim = scene.objects[0].primitives[0]
    assert prim.triangle_count == 15
    assert np.all(np.isfinite(prim.normals))
    assert any("3 of 15 triangles have zero area" in w for w in scene.warnings)


def test_missing_material_index_gets_a_default():
    raw = house()
    raw.objects[0].primitives[0].material = 5
    scene = normalize(raw, "house.obj", LoadOptions())
    prim = scene.objects[0].primitives[0]
    assert 0 <= prim.material < len(scene.materials)
    assert scene.materials[prim.material].name == "default"
    assert raw.objects[0].primitives[0].material == 5  # the raw scene is not modified


def test_bad_option_values_are_input_errors():
    with pytest.raises(InputError, match="--units"):
        normalize(house(), "house.obj", LoadOptions(units="furlong"))
    with pytest.raises(InputError, match="--up"):
        normalize(house(), "house.obj", LoadOptions(up="x"))


def test_crease_angle_option():
    raw = raw_scene([("Box", box((2, 2, 2)), None)])
    hard = normalize(raw, "box.obj", LoadOptions(units="m"))
    assert len(hard.objects[0].primitives[0].positions) == 24
    smooth = normalize(raw, "box.obj", LoadOptions(units="m", crease_angle_deg=100.0))
    prim = smooth.objects[0].primitives[0]
    assert len(prim.positions) == 8
    centre = prim.positions.mean(axis=0)
    radial = (prim.positions - centre) / np.linalg.norm(prim.positions - centre, axis=1)[:, None]
    np.testing.assert_allclose(prim.normals, radial, atol=1e-6)
    with pytest.raises(InputError, match="crease_angle_deg"):
        normalize(raw, "box.obj", LoadOptions(crease_angle_deg=270.0))


@pytest.mark.parametrize("size, expected", [
    ((12, 8, 6), "z"),     # a Z-up house: 12 x 8 m plan, 6 m tall
    ((12, 6, 8), "y"),     # the same house Y-up
    ((10, 10, 9.5), "y"),  # nearly a cube: no reason to turn it
])
def test_ply_up_axis_is_guessed_from_the_shape(size, expected):
    raw = raw_scene([("Scan", box(size), None)], fmt="ply", native_up="y")
    scene = normalize(raw, "scan.ply", LoadOptions(units="m"))
    assert scene.up_axis == expected and scene.up_guessed
    height = size[2] if expected == "z" else size[1]
    assert size_of(scene)[1] == pytest.approx(height)
    forced = normalize(raw, "scan.ply", LoadOptions(units="m", up="y"))
    assert forced.up_axis == "y" and not forced.up_guessed


def test_triangle_soup_is_welded_before_smoothing():
    # A 32-segment cylinder side as an unindexed soup (what STL gives): smooth after welding.
    seg = 32
    angle = 2 * np.pi * np.arange(seg + 1) / seg
    ring = np.column_stack([np.cos(angle), np.zeros(seg + 1), -np.sin(angle)])
    ring[seg] = ring[0]  # the seam repeats the first vertex exactly, as a mesh exporter does
    tris = []
    for k in range(seg):
        a, b = ring[k], ring[k + 1]
        tris += [[a, b, b + [0, 2, 0]], [a, b + [0, 2, 0], a + [0, 2, 0]]]
    soup = np.array(tris).reshape(-1, 3)
    raw = raw_scene([("Column", soup, np.arange(len(soup)).reshape(-1, 3))])
    prim = normalize(raw, "column.stl", LoadOptions(units="m")).objects[0].primitives[0]
    assert len(prim.positions) == 2 * seg
    horizontal = prim.positions[:, [0, 2]] - prim.positions[:, [0, 2]].mean(axis=0)
    horizontal /= np.linalg.norm(horizontal, axis=1)[:, None]
    np.testing.assert_allclose(prim.normals[:, [0, 2]], horizontal, atol=1e-5)

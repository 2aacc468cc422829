"""The OBJ reader (archwalk.loaders.obj) and its polygon triangulation (archwalk.loaders.polygons):
analytic references (areas, normals, point-in-triangle) on small files written to tmp_path."""

from __future__ import annotations

import numpy as np
import pytest

from archwalk.errors import InputError
from archwalk.loaders import obj
from archwalk.loaders.polygons import triangulate_faces, triangulate_polygon, triangulate_quads
from archwalk.scene import AlphaMode


def write(tmp_path, text, name="model.obj"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def all_triangles(raw):
    """(T, 3, 3) float64 triangle corners of every primitive."""
    tris = [p.positions[p.indices.astype(np.int64)] for o in raw.objects for p in o.primitives]
    return np.concatenate(tris) if tris else np.zeros((0, 3, 3))


def tri_normals(tris):
    return np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])


def area(tris):
    return float(np.linalg.norm(tri_normals(tris), axis=1).sum() / 2)


def point_in_triangles(tris2d, point):
    """Which 2D triangles contain ``point`` strictly inside."""
    a, b, c = tris2d[:, 0], tris2d[:, 1], tris2d[:, 2]

    def side(p, q):
        return ((q[:, 0] - p[:, 0]) * (point[1] - p[:, 1])
                - (q[:, 1] - p[:, 1]) * (point[0] - p[:, 0]))

    s1, s2, s3 = side(a, b), side(b, c), side(c, a)
    return ((s1 > 0) & (s2 > 0) & (s3 > 0)) | ((s1 < 0) & (s2 < 0) & (s3 < 0))


CUBE_QUADS = """# a 2 m cube, outward counter-clockwise quads
o Cube
v -1 -1 -1
v 1 -1 -1
v 1 1 -1
v -1 1 -1
v -1 -1 1
v 1 -1 1
v 1 1 1
v -1 1 1
f 1 4 3 2
f 5 6 7 8
f 1 2 6 5
f 2 3 7 6
f 3 4 8 7
f 4 1 5 8
"""


def test_cube_of_quads_keeps_outward_winding(tmp_path):
    raw = obj.read(write(tmp_path, CUBE_QUADS), None)
    assert raw.format == "obj" and raw.native_units is None
    assert [o.name for o in raw.objects] == ["Cube"]
    tris = all_triangles(raw)
    assert len(tris) == 12
    assert area(tris) == pytest.approx(24.0)
    centres = tris.mean(axis=1)
    outward = np.einsum("ij,ij->i", tri_normals(tris), centres)
    assert np.all(outward > 0)
    prim = raw.objects[0].primitives[0]
    assert prim.positions.dtype == np.float64 and len(prim.positions) == 8
    assert prim.normals is None and prim.uvs is None


# A 4 m x 3 m wall with a 1 m x 2 m door opening: Blender's Boolean leaves one U-shaped n-gon.
DOOR_2D = [(0, 0), (1.5, 0), (1.5, 2), (2.5, 2), (2.5, 0), (4, 0), (4, 3), (0, 3)]


@pytest.mark.parametrize("plane", ["xy", "tilted"])
def test_concave_door_ngon_leaves_the_opening_open(tmp_path, plane):
    pts2 = np.array(DOOR_2D, dtype=float)
    if plane == "xy":
        origin, ex, ey = np.array([5e5, 10.0, 5e6]), np.array([1.0, 0, 0]), np.array([0, 1.0, 0])
    else:
        ex = np.array([np.cos(0.7), 0.0, np.sin(0.7)])
        ey = np.array([0.3, 1.0, -0.2])
        ey -= ex * (ey @ ex)
        ey /= np.linalg.norm(ey)
        origin = np.array([-3.0, 2.0, 7.0])
    pts3 = origin + pts2[:, :1] * ex + pts2[:, 1:] * ey
    text = "o Wall\n" + "".join(f"v {x:.10f} {y:.10f} {z:.10f}\n" for x, y, z in pts3)
    text += "f " + " ".join(str(i + 1) for i in range(len(pts3))) + "\n"
    raw = obj.read(write(tmp_path, text), None)
    tris = all_triangles(raw)
    assert len(tris) == len(DOOR_2D) - 2
    assert area(tris) == pytest.approx(4 * 3 - 1 * 2, rel=1e-9)
    normal = np.cross(ex, ey)
    assert np.all(tri_normals(tris) @ normal > 0)  # all keep the polygon's winding
    local = tris - origin
    tris2d = np.stack([local @ ex, local @ ey], axis=-1)
    assert not np.any(point_in_triangles(tris2d, (2.0, 1.0)))   # middle of the door
    assert not np.any(point_in_triangles(tris2d, (2.0, 0.05)))  # the door's threshold
    assert np.count_nonzero(point_in_triangles(tris2d, (2.0, 2.5))) == 1  # wall above it


def test_concave_quad_is_split_through_its_reflex_corner():
    # A dart whose corner b is reflex: the a-c split would put a triangle outside the quad.
    quad = np.array([[[2, -1, 0], [1, 0, 0], [2, 1, 0], [0, 0, 0]],
                     [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]], dtype=float)
    local = triangulate_quads(quad)
    assert local[0].tolist() == [[0, 1, 3], [1, 2, 3]]
    assert local[1].tolist() == [[0, 1, 2], [0, 2, 3]]  # convex: the usual a-c split
    tris = quad[0][local[0]]
    assert area(tris) == pytest.approx(1.0)  # the dart's area (shoelace)
    assert np.all(tri_normals(tris)[:, 2] > 0)  # counter-clockwise like the quad


@pytest.mark.parametrize("k", [5, 6])
def test_regular_ngons(tmp_path, k):
    angles = 2 * np.pi * np.arange(k) / k
    pts = np.stack([np.cos(angles), np.zeros(k), -np.sin(angles)], axis=1)  # CCW seen from +Y
    text = "".join(f"v {x} {y} {z}\n" for x, y, z in pts)
    text += "f " + " ".join(map(str, range(1, k + 1))) + "\n"
    text += "f " + " ".join(map(str, range(k, 0, -1))) + "\n"  # the same, wound the other way
    raw = obj.read(write(tmp_path, text), None)
    tris = all_triangles(raw)
    assert len(tris) == 2 * (k - 2)
    expected = 0.5 * k * np.sin(2 * np.pi / k)
    assert area(tris) == pytest.approx(2 * expected)
    ny = tri_normals(tris)[:, 1]
    # The file's face order is kept: the first face's triangles come first.
    assert np.all(ny[:k - 2] > 0) and np.all(ny[k - 2:] < 0)


def test_triangulate_polygon_degenerate_gives_nothing_and_nan_passes_through():
    collinear = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0], [4, 0, 0]], float)
    assert triangulate_polygon(collinear).shape == (0, 3)
    repeated = np.array([[1, 1, 1]] * 6, float)
    assert triangulate_polygon(repeated).shape == (0, 3)
    with_nan = np.array([[0, 0, 0], [1, 0, 0], [np.nan, 1, 0], [0, 1, 0], [-1, 0.5, 0]], float)
    assert triangulate_polygon(with_nan).shape == (3, 3)


def test_degenerate_faces_are_skipped_with_a_count(tmp_path):
    text = ("v 0 0 0\nv 1 0 0\nv 2 0 0\nv 3 0 0\nv 4 0 0\nv 0 1 0\n"
            "f 1 2 3 4 5\n"       # collinear pentagon: skipped
            "f 1 2\n"             # two corners: skipped
            "f 1 2 6\n")
    raw = obj.read(write(tmp_path, text), None)
    assert len(all_triangles(raw)) == 1
    assert any("skipped 2 degenerate" in w for w in raw.warnings)
    with pytest.raises(InputError, match="all 1 faces are degenerate"):
        obj.read(write(tmp_path, "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 3 0 0\nv 4 0 0\nf 1 2 3 4 5\n"), None)


def test_triangulate_faces_maps_to_corner_positions():
    pos = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    corners = np.array([0, 1, 2, 0, 1, 2, 3])
    tri_corners, tri_face, skipped = triangulate_faces(pos, corners, np.array([3, 4]))
    assert skipped == 0 and tri_face.tolist() == [0, 1, 1]
    assert tri_corners[0].tolist() == [0, 1, 2]
    assert set(tri_corners[1:].ravel().tolist()) <= {3, 4, 5, 6}


def test_corner_forms_uvs_normals_and_negative_indices(tmp_path):
    text = """v 0 0 0
v 1 0 0
v 1 1 0
vt 0.25 0.75
vt 1 0
vt 1 1
vn 0 0 1
f 1/1/1 2/2/1 3/3/1
f -3//-1 -2//-1 -1//-1
f -3/-3 -2/-2 -1/-1
f 1 2 3
"""
    raw = obj.read(write(tmp_path, text), None)
    prims = raw.objects[0].primitives
    assert len(prims) == 1
    p = prims[0]
    # Distinct (v, vt, vn) triples: 3 with all, 3 with v//vn, 3 with v/vt, 3 plain -> 12 vertices
    # (a primitive with some corners lacking normals gets none: the normaliser computes them).
    assert len(p.positions) == 12 and len(p.indices) == 4
    assert p.normals is None
    tri0 = p.indices[0]
    np.testing.assert_allclose(p.positions[tri0], [[0, 0, 0], [1, 0, 0], [1, 1, 0]])
    np.testing.assert_allclose(p.uvs[tri0[0]], [0.25, 0.25])  # v -> 1 - v
    np.testing.assert_allclose(p.uvs[tri0[1]], [1.0, 1.0])


@pytest.mark.parametrize("form", ["{v}/{t}/{n}", "{v}//{n}", "{v}/{t}", "{v}"])
def test_uniform_corner_forms(tmp_path, form):
    # Every corner written the same way (the fast path); vt/vn numbered differently from v.
    text = ("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 9 9 9\nvt 0.1 0.2\nvt 0.3 0.4\nvt 0.5 0.6\n"
            "vn 1 0 0\nvn 0 1 0\nvn 0 0 1\n")
    corners = [(1, 3, 2), (2, 1, 3), (3, 2, 1)]
    text += "f " + " ".join(form.format(v=v, t=t, n=n) for v, t, n in corners) + "\n"
    p = obj.read(write(tmp_path, text), None).objects[0].primitives[0]
    assert len(p.positions) == 3
    order = p.indices[0]
    np.testing.assert_allclose(p.positions[order], [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    if "{t}" in form:
        np.testing.assert_allclose(p.uvs[order], [[0.5, 0.4], [0.1, 0.8], [0.3, 0.6]])
    else:
        assert p.uvs is None
    if "{n}" in form:
        np.testing.assert_allclose(p.normals[order], [[0, 1, 0], [0, 0, 1], [1, 0, 0]])
    else:
        assert p.normals is None


def test_normals_kept_when_every_corner_has_one(tmp_path):
    text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nvn 0 0.6 0.8\nf 1//1 2//2 3//1\n"
    p = obj.read(write(tmp_path, text), None).objects[0].primitives[0]
    assert p.normals is not None and len(p.positions) == 3
    np.testing.assert_allclose(p.normals[p.indices[0]], [[0, 0, 1], [0, 0.6, 0.8], [0, 0, 1]])


def test_objects_groups_and_materials(tmp_path):
    (tmp_path / "m.mtl").write_text("newmtl red\nKd 1 0 0\nnewmtl blue\nKd 0 0 1\n")
    text = """mtllib m.mtl
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
f 1 2 3
o Wall
usemtl red
f 1 2 3
usemtl blue
f 1 3 4
usemtl red
f 2 3 4
g Door
f 1 2 4
o Floor
f 1 2 3
o Wall
usemtl blue
f 2 4 1
"""
    raw = obj.read(write(tmp_path, text, "house.obj"), None)
    names = [o.name for o in raw.objects]
    assert names == ["house", "Wall", "Wall/Door", "Floor"]
    assert len(set(names)) == len(names)
    mats = [m.name for m in raw.materials]
    assert mats == ["default", "red", "blue"]
    wall = raw.objects[1]
    by_mat = {mats[p.material]: p for p in wall.primitives}
    assert sorted(by_mat) == ["blue", "red"]
    assert len(by_mat["red"].indices) == 2 and len(by_mat["blue"].indices) == 2
    # Re-indexed: each primitive holds only the vertices it uses.
    assert len(by_mat["red"].positions) == 4
    assert len(raw.objects[0].primitives[0].positions) == 3
    assert raw.materials[1].base_color[:3] == pytest.approx((1.0, 0.0, 0.0))
    assert raw.warnings == []
    assert [str(d).endswith("m.mtl") for d in raw.dependencies] == [True]


def test_missing_mtl_and_missing_material_are_warnings(tmp_path):
    text = "mtllib nowhere.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl Brick\nf 1 2 3\n"
    raw = obj.read(write(tmp_path, text), None)
    assert any("nowhere.mtl" in w and "not found" in w for w in raw.warnings)
    assert raw.materials[0].name == "Brick"
    assert raw.materials[0].base_color == pytest.approx((0.8, 0.8, 0.8, 1.0))
    (tmp_path / "real.mtl").write_text("newmtl Other\nKd 1 1 1\n")
    text = "mtllib real.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl Brick\nf 1 2 3\n"
    raw = obj.read(write(tmp_path, text), None)
    assert any("'Brick' is not defined" in w for w in raw.warnings)


def test_mtllib_forms(tmp_path):
    (tmp_path / "my materials.mtl").write_text("newmtl a\nKd 1 0 0\n")
    (tmp_path / "b.mtl").write_text("newmtl b\nKd 0 1 0\n")
    (tmp_path / "c.mtl").write_text("newmtl c\nKd 0 0 1\n")
    text = ("mtllib my materials.mtl\nmtllib b.mtl c.mtl\nmtllib b.mtl\nmtllib http://x.org/a.mtl\n"
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\nusemtl b\nf 1 2 3\nusemtl c\nf 1 2 3\n")
    raw = obj.read(write(tmp_path, text), None)
    assert [m.base_color[:3] for m in raw.materials] == [(1, 0, 0), (0, 1, 0), (0, 0, 1)]
    assert len(raw.dependencies) == 3  # b.mtl named twice, read once
    assert any("URL" in w for w in raw.warnings)


def test_textures_blender_style_and_missing(tmp_path):
    from PIL import Image

    Image.new("RGB", (4, 2), (200, 100, 50)).save(tmp_path / "Wood.png")
    (tmp_path / "m.mtl").write_text(
        "newmtl wood\nNs 250\nKa 1.000000 1.000000 1.000000\nKs 0.5 0.5 0.5\nd 1.0\nillum 2\n"
        "map_Kd -s 2 3 1 C:\\Users\\arch\\textures\\wood.png\n"
        "newmtl gone\nKa 1 1 1\nmap_Kd textures/missing.jpg\n"
        "newmtl glass\nKd 0.8 0.9 1.0\nd 0.25\nillum 9\n")
    text = ("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0.5 0.25\nvt 1 0\nvt 0 1\n"
            "usemtl wood\nf 1/1 2/2 3/3\nusemtl gone\nf 1/1 2/2 3/3\nusemtl glass\nf 1 2 3\n")
    raw = obj.read(write(tmp_path, text), None)
    wood, gone, glass = raw.materials
    assert wood.base_color == pytest.approx((1.0, 1.0, 1.0, 1.0))  # not washed out or darkened
    assert wood.base_color_texture is not None and wood.base_color_texture.rgba.shape == (2, 4, 4)
    assert wood.missing_texture is None and wood.double_sided
    assert gone.base_color_texture is None and gone.missing_texture == "textures/missing.jpg"
    assert gone.base_color[:3] == pytest.approx((0.8, 0.8, 0.8))
    assert any("missing.jpg" in w and "not found" in w for w in raw.warnings)
    assert glass.alpha_mode == AlphaMode.BLEND and glass.base_color[3] == pytest.approx(0.25)
    deps = [str(d) for d in raw.dependencies]
    assert any(d.endswith("m.mtl") for d in deps) and any(d.endswith("Wood.png") for d in deps)
    # -s 2 3 scales the texture coordinates before the flip: (0.5, 0.25) -> (1.0, 0.75) -> v' 0.25
    wood_prim = next(p for p in raw.objects[0].primitives if p.material == 0)
    corner = np.flatnonzero(np.isclose(wood_prim.positions, [0, 0, 0]).all(axis=1))[0]
    np.testing.assert_allclose(wood_prim.uvs[corner], [1.0, 0.25])


def test_whitespace_comments_continuations_and_colours(tmp_path):
    text = ("# vertex count: 10000000\r\n"
            "  v\t0 0 0 1 0 0\r\n"          # leading blanks, a tab, a vertex colour (ignored)
            "v 1 0 0 # trailing comment\r\n"
            "v 0 1 0\r\n"
            "s off\r\nl 1 2\r\np 1\r\n"
            "f 1 \\\r\n 2 3\r\n")
    raw = obj.read(write(tmp_path, text), None)
    tris = all_triangles(raw)
    np.testing.assert_allclose(tris[0], [[0, 0, 0], [1, 0, 0], [0, 1, 0]])


def test_nan_and_inf_coordinates_parse(tmp_path):
    raw = obj.read(write(tmp_path, "v nan 0 0\nv inf 0 0\nv 0 1 -inf\nf 1 2 3\n"), None)
    pos = raw.objects[0].primitives[0].positions
    assert np.isnan(pos).sum() == 1 and np.isinf(pos).sum() == 2


def expect_error(tmp_path, text, *fragments):
    path = write(tmp_path, text) if isinstance(text, str) else None
    if path is None:
        path = tmp_path / "model.obj"
        path.write_bytes(text)
        path = str(path)
    with pytest.raises(InputError) as info:
        obj.read(path, None)
    for fragment in fragments:
        assert fragment in info.value.message, info.value.message
    assert info.value.source == path
    return info.value


VERTS = "v 0 0 0\nv 1 0 0\nv 0 1 0\n"


def test_malformed_files_name_the_line(tmp_path):
    expect_error(tmp_path, VERTS + "f 1 2 0\n", "line 4", "index 0")
    expect_error(tmp_path, VERTS + "f 1 2 3\nf 1 2 9\n", "line 5",
                 "face index 9 is out of range (3 vertices)")
    expect_error(tmp_path, VERTS + "f -1 -2 -4\n", "line 4", "-4 is out of range (3 vertices)")
    expect_error(tmp_path, VERTS + "f 1/5 2/1 3/1\nvt 0 0\n", "line 4",
                 "out of range (1 texture coordinates)")
    expect_error(tmp_path, VERTS + "f 1 2 x3\n", "line 4", "'x3'")
    expect_error(tmp_path, VERTS + "f 1 2 3-1\n", "line 4", "'3-1'")
    expect_error(tmp_path, VERTS + "f 1 2 3/1/1/1\n", "line 4", "more than three")
    expect_error(tmp_path, VERTS + "vt 0 0\nvn 0 0 1\nf 1//1/1 2//1/1 3//1/1\n", "line 6",
                 "more than three")
    expect_error(tmp_path, VERTS + "f 1/1/1/1 2/1 3/1\nvt 0 0\n", "line 4", "more than three")
    expect_error(tmp_path, VERTS + "f 1 2 /3\n", "line 4", "no vertex index")
    expect_error(tmp_path, "v 0 0 0\nv 1 zero 0\nv 0 1 0\nf 1 2 3\n", "line 2", "'zero'")
    expect_error(tmp_path, "v 0 0 0\nv 1 0\nv 0 1 0\nf 1 2 3\n", "line 2", "at least 3")
    # continuation: the error names the editor's line, not the joined one
    expect_error(tmp_path, "v 0 0 \\\n 0\nv 1 0 0\nv 0 1 0\nf 1 2 \\\n3\nf 1 2 7\n", "line 7")
    expect_error(tmp_path, VERTS, "no faces")


def test_binary_garbage_is_refused(tmp_path):
    rng = np.random.default_rng(3)
    expect_error(tmp_path, rng.integers(0, 256, 4096, dtype=np.uint8).tobytes(), "not a text")
    expect_error(tmp_path, b"v 0 0 0\nv 1 0 0\n\x00\x01\x02", "line 3", "not a text")


def test_unknown_statements_warn_once(tmp_path):
    raw = obj.read(write(tmp_path, VERTS + "frobnicate 1\nfrobnicate 2\nf 1 2 3\n"), None)
    assert sum("frobnicate" in w for w in raw.warnings) == 1


def test_progress_is_reported(tmp_path):
    seen = []
    obj.read(write(tmp_path, CUBE_QUADS), lambda f, m: seen.append(f))
    assert seen and seen == sorted(seen) and seen[-1] == 1.0


def test_byte_order_mark_and_old_mac_line_ends(tmp_path):
    path = tmp_path / "bom.obj"
    path.write_bytes(b"\xef\xbb\xbfv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    tris = all_triangles(obj.read(str(path), None))
    np.testing.assert_allclose(tris[0], [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    path.write_bytes(b"v 0 0 0\rv 1 0 0\rv 0 1 0\rf 1 2 3\rf 1 2 4\r")
    with pytest.raises(InputError, match="line 5: face index 4 is out of range"):
        obj.read(str(path), None)


# Random OBJ-like text: any outcome but a RawScene or an InputError is a bug (a traceback).
_PIECES = ["v", "vt", "vn", "f", "o", "g", "usemtl", "mtllib", "s", "#", "\\", " ", " ", "\n",
           "\n", "\t", "\r\n", "/", "//", "-", "1", "2", "3", "-1", "0", "0.5", "1e3", "nan",
           "x", "9", "+2", "é", "\x00"]


@pytest.mark.parametrize("seed", range(3))
def test_random_obj_text_never_crashes(tmp_path, seed):
    hypothesis = pytest.importorskip("hypothesis")
    from hypothesis import strategies as st

    @hypothesis.settings(max_examples=150, deadline=None, derandomize=True,
                         suppress_health_check=list(hypothesis.HealthCheck))
    @hypothesis.given(st.lists(st.sampled_from(_PIECES), max_size=60),
                      st.integers(min_value=0, max_value=4))
    def check(pieces, n_vertices):
        text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n"[: n_vertices * 8] + " ".join(pieces)
        path = tmp_path / f"fuzz{seed}.obj"
        path.write_text(text + "\nf 1 2 3\n" * (seed % 2), encoding="utf-8")
        try:
            raw = obj.read(str(path), None)
        except InputError as exc:
            assert "\n" not in exc.one_line()
            return
        for o in raw.objects:
            for p in o.primitives:
                assert p.indices.max() < len(p.positions)
                assert p.positions.shape[1] == 3 and p.indices.shape[1] == 3

    check()


@pytest.mark.parametrize("text", [
    "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 3 2 1\n",              # collinear corners
    "v 1 1 1\nv 1 1 1\nv 1 1 1\nv 5 5 5\nf 1 2 3\nf 1 2 4\n",      # repeated corners
])
def test_an_obj_whose_triangles_all_have_zero_area_is_refused(tmp_path, text, capsys):
    from archwalk import cli

    path = write(tmp_path, text)
    assert cli.main(["info", "--no-cache", str(path)]) == 2
    assert capsys.readouterr().err.strip() == (
        f"archwalk: error: {path}: the model has no surface: all 2 triangles have zero area")


def test_one_real_triangle_among_zero_area_ones_loads(tmp_path):
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions

    path = write(tmp_path, "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 4\n")
    scene = load_scene(path, LoadOptions(use_cache=False))
    assert scene.triangle_count == 2

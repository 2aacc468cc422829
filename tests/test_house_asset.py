"""The bundled sample house (assets/house.glb + assets/house.json) and its generator.

Fast and GL-free: the GLB is parsed here with a few lines of struct/numpy (independently of
archwalk's own glTF reader) and checked against house.json by exact geometric tests: segment /
triangle intersection for open doors and solid walls, closed-surface integrals, first-hit rays
for the head-on colour views.  Lengths in metres, file frame (+Y up).
"""

from __future__ import annotations

import io
import json
import math
import struct
import subprocess
import sys
from collections import deque
from pathlib import Path

import numpy as np
import pytest

ASSETS = Path(__file__).resolve().parents[1] / "assets"
GLB_PATH = ASSETS / "house.glb"
JSON_PATH = ASSETS / "house.json"
POS_TOL = 2e-6 * 50.0          # float32 positions of up to ~50 m: a few ulps


# --- a minimal GLB reader (only what the generator writes) ------------------------------------
_COMPONENTS = {5126: np.float32, 5125: np.uint32, 5123: np.uint16, 5121: np.uint8}
_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


def parse_glb(data: bytes) -> tuple[dict, bytes]:
    magic, version, length = struct.unpack_from("<4sII", data, 0)
    assert magic == b"glTF" and version == 2 and length == len(data)
    json_len, json_type = struct.unpack_from("<I4s", data, 12)
    assert json_type == b"JSON"
    doc = json.loads(data[20:20 + json_len])
    off = 20 + json_len
    bin_len, bin_type = struct.unpack_from("<I4s", data, off)
    assert bin_type == b"BIN\x00"
    return doc, data[off + 8:off + 8 + bin_len]


def accessor(doc: dict, blob: bytes, index: int) -> np.ndarray:
    acc = doc["accessors"][index]
    view = doc["bufferViews"][acc["bufferView"]]
    assert view.get("byteStride") in (None, 0), "interleaved data is not expected here"
    dtype = np.dtype(_COMPONENTS[acc["componentType"]])
    width = _WIDTH[acc["type"]]
    start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    arr = np.frombuffer(blob, dtype=dtype, count=acc["count"] * width, offset=start)
    return arr.reshape(acc["count"], width) if width > 1 else arr


def node_meshes(doc: dict, blob: bytes) -> dict:
    """node name -> dict(positions, normals, uvs, indices (M,3), material index)."""
    out = {}
    for node in doc["nodes"]:
        if "mesh" not in node:
            continue
        prims = doc["meshes"][node["mesh"]]["primitives"]
        assert len(prims) == 1
        prim = prims[0]
        attrs = prim["attributes"]
        out[node["name"]] = {
            "positions": accessor(doc, blob, attrs["POSITION"]).astype(np.float64),
            "normals": accessor(doc, blob, attrs["NORMAL"]).astype(np.float64),
            "uvs": accessor(doc, blob, attrs["TEXCOORD_0"]).astype(np.float64)
            if "TEXCOORD_0" in attrs else None,
            "indices": accessor(doc, blob, prim["indices"]).astype(np.int64).reshape(-1, 3),
            "material": prim["material"],
        }
    return out


def decoded_images(doc: dict, blob: bytes) -> list[np.ndarray]:
    from PIL import Image

    out = []
    for img in doc["images"]:
        view = doc["bufferViews"][img["bufferView"]]
        raw = blob[view.get("byteOffset", 0):view.get("byteOffset", 0) + view["byteLength"]]
        assert img["mimeType"] == "image/png" and raw[:8] == b"\x89PNG\r\n\x1a\n"
        out.append(np.array(Image.open(io.BytesIO(raw)).convert("RGBA")))
    return out


# --- exact-enough segment / triangle tests ----------------------------------------------------
def segment_hits(p0, p1, tris: np.ndarray, eps: float = 1e-9) -> np.ndarray:
    """Boolean mask of the triangles (T,3,3) that the closed segment p0-p1 touches
    (Moller-Trumbore with a small tolerance, so grazing an edge counts as a hit)."""
    p0 = np.asarray(p0, dtype=np.float64)
    d = np.asarray(p1, dtype=np.float64) - p0
    t_all = ray_params(p0, d, tris, eps)
    return (t_all >= -eps) & (t_all <= 1.0 + eps)


def ray_params(origin, direction, tris: np.ndarray, eps: float = 1e-9) -> np.ndarray:
    """Ray parameter t of the hit with each triangle (inf where the ray line misses it)."""
    v0, e1, e2 = tris[:, 0], tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    pvec = np.cross(direction, e2)
    det = np.einsum("ij,ij->i", e1, pvec)
    ok = np.abs(det) > 1e-15
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    tvec = origin - v0
    u = np.einsum("ij,ij->i", tvec, pvec) * inv
    qvec = np.cross(tvec, e1)
    v = (qvec @ direction) * inv
    t = np.einsum("ij,ij->i", e2, qvec) * inv
    hit = ok & (u >= -eps) & (v >= -eps) & (u + v <= 1.0 + eps)
    return np.where(hit, t, np.inf)


# --- fixtures ---------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def desc() -> dict:
    return json.loads(JSON_PATH.read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def glb():
    doc, blob = parse_glb(GLB_PATH.read_bytes())
    return doc, blob, node_meshes(doc, blob)


@pytest.fixture(scope="module")
def soup(glb):
    """All triangles (T,3,3) with the node name of each."""
    _, _, meshes = glb
    tris, owner = [], []
    for name, m in meshes.items():
        tris.append(m["positions"][m["indices"]])
        owner += [name] * len(m["indices"])
    return np.concatenate(tris), np.array(owner)


@pytest.fixture(scope="module")
def regenerated(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("house")
    proc = subprocess.run([sys.executable, str(ASSETS / "make_house.py"), "--out-dir", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return out


def _bounds(m) -> tuple[np.ndarray, np.ndarray]:
    return m["positions"].min(axis=0), m["positions"].max(axis=0)


# --- the generator ----------------------------------------------------------------------------
def test_generator_reproduces_committed_files(regenerated):
    assert (regenerated / "house.json").read_bytes() == JSON_PATH.read_bytes(), \
        "house.json is stale: run python assets/make_house.py"
    new, old = (regenerated / "house.glb").read_bytes(), GLB_PATH.read_bytes()
    if new == old:
        return
    # Not byte-identical (another trimesh / zlib version?): the content must still be the same.
    doc_a, blob_a = parse_glb(new)
    doc_b, blob_b = parse_glb(old)
    assert [n["name"] for n in doc_a["nodes"]] == [n["name"] for n in doc_b["nodes"]]
    assert doc_a["materials"] == doc_b["materials"]
    ma, mb = node_meshes(doc_a, blob_a), node_meshes(doc_b, blob_b)
    for name in ma:
        for key in ("positions", "normals", "uvs", "indices"):
            np.testing.assert_array_equal(ma[name][key], mb[name][key], err_msg=f"{name} {key}")
    for ia, ib in zip(decoded_images(doc_a, blob_a), decoded_images(doc_b, blob_b)):
        np.testing.assert_array_equal(ia, ib)


def test_glb_is_small_and_loads_with_trimesh(desc):
    import trimesh

    assert GLB_PATH.stat().st_size < 2 * 1024 * 1024
    scene = trimesh.load(str(GLB_PATH))
    assert isinstance(scene, trimesh.Scene)
    names = {o["name"] for o in desc["objects"]}
    assert set(scene.geometry) == names
    assert set(scene.graph.nodes_geometry) == names
    assert "spawn" in scene.graph.nodes
    total = sum(len(g.faces) for g in scene.geometry.values())
    assert total == desc["triangles"]
    assert 2000 <= total <= 100_000
    np.testing.assert_allclose(scene.bounds, [desc["bounds"]["min"], desc["bounds"]["max"]],
                               atol=POS_TOL)


# --- names, bounds, closed solids -------------------------------------------------------------
def _names_in_description(desc) -> set[str]:
    names = set()
    for wall in desc["walls"]:
        names.update(wall["objects"])
        names.update(p["object"] for p in wall["pieces"])
    names.update(w["name"] for w in desc["windows"])
    names.update(s["name"] for s in desc["stairs"]["steps"])
    names.update(r["name"] for r in desc["railings"])
    names.update(s["name"] for s in desc["slabs"])
    names.update(desc["roof"]["objects"])
    names.update(f["name"] for f in desc["furniture"])
    names.update(p["name"] for p in desc["fence"]["posts"] + desc["fence"]["rails"])
    for t in desc["trees"]:
        names.update((t["trunk"], t["crown"]))
    names.update((desc["ground"]["name"], desc["ground"]["path"]["name"]))
    for floor in desc["floors"]:
        names.update(floor["objects"])
    names.update(v["object"] for v in desc["head_on_views"])
    return names


def test_every_named_object_exists_with_matching_bounds(desc, glb):
    doc, _, meshes = glb
    node_names = [n["name"] for n in doc["nodes"]]
    assert len(node_names) == len(set(node_names)), "node names must be unique"
    assert _names_in_description(desc) <= set(meshes)
    assert {o["name"] for o in desc["objects"]} == set(meshes)
    for obj in desc["objects"]:
        lo, hi = _bounds(meshes[obj["name"]])
        np.testing.assert_allclose(lo, obj["min"], atol=POS_TOL, err_msg=obj["name"])
        np.testing.assert_allclose(hi, obj["max"], atol=POS_TOL, err_msg=obj["name"])
        assert len(meshes[obj["name"]]["indices"]) == obj["triangles"]
        assert doc["materials"][meshes[obj["name"]]["material"]]["name"] == obj["material"]
    for node in doc["nodes"]:
        if "mesh" in node:  # positions are baked in the file frame
            assert not {"matrix", "translation", "rotation", "scale"} & set(node), node["name"]


def test_walls_are_exactly_their_boxes(desc, glb):
    _, _, meshes = glb
    for wall in desc["walls"]:
        pos = np.concatenate([meshes[o]["positions"] for o in wall["objects"]])
        np.testing.assert_allclose(pos.min(axis=0), wall["min"], atol=POS_TOL, err_msg=wall["name"])
        np.testing.assert_allclose(pos.max(axis=0), wall["max"], atol=POS_TOL, err_msg=wall["name"])
        ax = {"x": 0, "z": 2}[wall["normal_axis"]]
        assert wall["thickness_m"] == pytest.approx(wall["max"][ax] - wall["min"][ax], abs=1e-9)
        expected_t = 0.30 if wall["kind"] == "exterior" else (0.1, 0.3)
        if wall["kind"] == "exterior":
            assert wall["thickness_m"] == pytest.approx(expected_t, abs=1e-9)
        else:
            assert expected_t[0] <= wall["thickness_m"] <= expected_t[1]
        for obj in wall["objects"]:
            m = meshes[obj]
            pieces = [p for p in wall["pieces"] if p["object"] == obj]
            assert len(m["indices"]) == 12 * len(pieces), obj
            corners = {tuple(np.round([(p["min"], p["max"])[i][0], (p["min"], p["max"])[j][1],
                                       (p["min"], p["max"])[k][2]], 4))
                       for p in pieces for i in (0, 1) for j in (0, 1) for k in (0, 1)}
            verts = {tuple(v) for v in np.round(m["positions"], 4)}
            assert verts == corners, f"{obj}: vertices are not exactly the corners of its pieces"
            vol = sum(np.prod(np.subtract(p["max"], p["min"])) for p in pieces)
            assert _enclosed_volume(m) == pytest.approx(vol, rel=1e-5), obj


def _enclosed_volume(m) -> float:
    tri = m["positions"][m["indices"]]
    return float(np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6.0)


def test_solids_are_closed_and_outward(desc, glb):
    """Every object but the ground planes is a closed surface (sum of area vectors = 0) with a
    positive enclosed volume, and its stored normals agree with its winding."""
    _, _, meshes = glb
    open_planes = {desc["ground"]["name"], desc["ground"]["path"]["name"]}
    for name, m in meshes.items():
        tri = m["positions"][m["indices"]]
        area_vec = 0.5 * np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        face_n = area_vec / np.linalg.norm(area_vec, axis=1, keepdims=True)
        stored = m["normals"][m["indices"][:, 0]]
        assert np.all(np.einsum("ij,ij->i", face_n, stored) > 0.999), name
        if name in open_planes:
            assert np.all(face_n[:, 1] > 0.999), name  # flat, facing up
            continue
        assert np.linalg.norm(area_vec.sum(axis=0)) < 1e-4 * np.abs(area_vec).sum(), name
        assert _enclosed_volume(m) > 1e-6, name


# --- doors, windows, walls as obstacles -------------------------------------------------------
def _axis_vec(axis: str) -> np.ndarray:
    return np.array([1.0, 0.0, 0.0]) if axis == "x" else np.array([0.0, 0.0, 1.0])


def _along_vec(axis: str) -> np.ndarray:
    return np.array([0.0, 0.0, 1.0]) if axis == "x" else np.array([1.0, 0.0, 0.0])


def test_doors_are_open_and_solid_walls_are_not(desc, soup):
    tris, owner = soup
    walls = {w["name"]: w for w in desc["walls"]}
    assert any(d["name"] == "Door_Front" for d in desc["doors"])
    for door in desc["doors"]:
        wall = walls[door["wall"]]
        assert door["axis"] == wall["normal_axis"]
        assert door["width_m"] == pytest.approx(0.9) and door["height_m"] == pytest.approx(2.1)
        n, a = _axis_vec(door["axis"]), _along_vec(door["axis"])
        half = 0.5 * wall["thickness_m"] + 0.3
        centre = np.asarray(door["centre"])
        assert centre[1] == pytest.approx(desc["levels"][door["level"]]["y_top"])
        for lateral in (-0.3, 0.0, 0.3):
            for dy in np.arange(0.1, 2.0001, 0.1):
                mid = centre + lateral * a + np.array([0.0, dy, 0.0])
                hit = segment_hits(mid - half * n, mid + half * n, tris)
                assert not hit.any(), f"{door['name']} blocked by {sorted(set(owner[hit]))} at " \
                                      f"lateral {lateral} height {dy:.1f}"
        # Control: the same segment moved into the biggest full-height piece is blocked.
        solid = max((p for p in wall["pieces"] if p["min"][1] <= centre[1] + 1.0 <= p["max"][1]),
                    key=lambda p: np.dot(np.subtract(p["max"], p["min"]), a))
        mid = 0.5 * (np.asarray(solid["min"]) + np.asarray(solid["max"]))
        mid[1] = centre[1] + 1.0
        hit = segment_hits(mid - half * n, mid + half * n, tris)
        assert set(owner[hit]) & set(wall["objects"]), door["wall"]


def test_windows_hold_only_glass(desc, soup, glb):
    tris, owner = soup
    doc, _, meshes = glb
    walls = {w["name"]: w for w in desc["walls"]}
    assert len(desc["windows"]) >= 8
    assert len({w["wall"] for w in desc["windows"]}) >= 6
    for win in desc["windows"]:
        wall = walls[win["wall"]]
        n = _axis_vec(win["normal_axis"])
        half = 0.5 * wall["thickness_m"] + 0.2
        c = np.asarray(win["centre"])
        hit = segment_hits(c - half * n, c + half * n, tris)
        assert set(owner[hit]) == {win["name"]}, win["name"]
        mat = doc["materials"][meshes[win["name"]]["material"]]
        assert mat["alphaMode"] == "BLEND" and mat.get("doubleSided") is True
        assert 0.25 <= mat["pbrMetallicRoughness"]["baseColorFactor"][3] <= 0.3
        g = win["glass"]
        assert win["sill_y"] == pytest.approx(g["min"][1]) and win["head_y"] == pytest.approx(g["max"][1])


# --- stairs -----------------------------------------------------------------------------------
def test_stair_steps_rise_evenly_to_the_upper_floor(desc, glb, soup):
    _, _, meshes = glb
    st = desc["stairs"]
    steps = st["steps"]
    assert [s["name"] for s in steps] == [f"Stair_Step_{k:02d}" for k in range(1, len(steps) + 1)]
    upper = next(f for f in desc["floors"] if f["level"] == 1)["y_top"]
    assert 2.8 <= upper <= 3.0
    tops = np.array([0.0] + [s["top_y"] for s in steps] + [upper])
    rises = np.diff(tops)
    assert rises == pytest.approx(np.full(len(rises), st["rise_m"]), abs=1e-6)
    assert st["rise_m"] == pytest.approx(0.17, abs=0.01) and len(rises) == st["risers"]
    direction = np.asarray(st["direction"])
    for prev, cur in zip(steps, steps[1:]):
        lo, hi = _bounds(meshes[cur["name"]])
        np.testing.assert_allclose(lo, cur["min"], atol=POS_TOL)
        np.testing.assert_allclose(hi, cur["max"], atol=POS_TOL)
        assert hi[1] == pytest.approx(cur["top_y"], abs=POS_TOL)
        shift = (np.asarray(cur["min"]) - np.asarray(prev["min"])) * np.abs(direction)
        assert float(np.dot(shift, direction)) == pytest.approx(st["going_m"], abs=1e-6)
        depth = float(np.dot(np.subtract(cur["max"], cur["min"]), np.abs(direction)))
        assert depth == pytest.approx(st["going_m"], abs=1e-6)
    assert st["going_m"] == pytest.approx(0.28, abs=0.02)
    # Headroom: nothing but the step itself and the handrail within 2.1 m above any step
    # (the well is really open), and the floor slab meets the last riser.
    tris, owner = soup
    for s in steps:
        for fx in (0.3, 0.5, 0.7):
            p = np.asarray(s["min"]) + np.multiply([fx, 0.0, 0.5], np.subtract(s["max"], s["min"]))
            hit = segment_hits([p[0], s["top_y"] + 0.05, p[2]], [p[0], s["top_y"] + 2.1, p[2]], tris)
            assert not hit.any(), f"{s['name']}: {sorted(set(owner[hit]))} within headroom"
    top = st["top"]["arrival"]
    hit = segment_hits([top[0], upper + 0.5, top[2]], [top[0], upper - 0.01, top[2]], tris)
    assert "Floor_Upper" in set(owner[hit])


def test_railings_guard_the_stair_and_the_well(desc, soup):
    tris, owner = soup
    rails = {r["name"]: r for r in desc["railings"]}
    assert {r["kind"] for r in rails.values()} == {"stair", "well"}
    for r in rails.values():
        assert r["height_m"] == pytest.approx(1.0, abs=0.1)
    well = desc["stairs"]["well"]
    upper = next(f for f in desc["floors"] if f["level"] == 1)["y_top"]
    # A walker on the upper landing heading into the well from the west or the south meets the
    # top rail at hand height, and below it balusters too close together for a body to pass.
    well_rails = {n for n in rails if rails[n]["kind"] == "well"}
    for x, z, d in [(well["min"][0] - 0.4, 1.0, [1.0, 0, 0]),
                    (0.5 * (well["min"][0] + well["max"][0]), well["max"][2] + 0.4, [0, 0, -1.0])]:
        sideways = np.array([abs(d[2]), 0.0, abs(d[0])])
        for dy in (0.3, 0.6, 0.97):
            blocked = []
            for jitter in np.linspace(-0.3, 0.3, 61):   # 1 cm apart
                p = np.array([x, upper + dy, z]) + jitter * sideways
                hit = segment_hits(p, p + 0.8 * np.asarray(d), tris)
                blocked.append(bool(set(owner[hit]) & well_rails))
            if dy > 0.95:
                assert all(blocked), (x, z, dy)
            longest_gap, run = 0, 0
            for b in blocked:
                run = 0 if b else run + 1
                longest_gap = max(longest_gap, run)
            assert any(blocked) and longest_gap * 0.01 < 0.12, (x, z, dy, longest_gap)


# --- the walkable model: rooms, connections, spawn, garden -------------------------------------
def _room_at(desc, point, level) -> str:
    for r in desc["rooms"]:
        if r["level"] == level and all(r["min"][i] < point[i] < r["max"][i] for i in (0, 2)):
            return r["name"]
    lo, hi = desc["ground"]["holes"][0]["min"], desc["ground"]["holes"][0]["max"]
    inside = lo[0] < point[0] < hi[0] and lo[1] < point[2] < hi[1]
    return "Outside" if not inside else "?"


def test_doors_join_the_rooms_they_name_and_every_room_is_reachable(desc):
    graph = {r["name"]: set() for r in desc["rooms"]}
    graph["Outside"] = set()
    for door in desc["doors"]:
        n = _axis_vec(door["axis"])
        c = np.asarray(door["centre"])
        sides = [_room_at(desc, c - 0.5 * n, door["level"]), _room_at(desc, c + 0.5 * n, door["level"])]
        assert sides == door["rooms"], door["name"]
        graph[sides[0]].add(sides[1])
        graph[sides[1]].add(sides[0])
    st = desc["stairs"]
    low = _room_at(desc, st["bottom"]["foot"], 0)
    high = _room_at(desc, st["top"]["arrival"], 1)
    graph[low].add(high)
    graph[high].add(low)
    seen, todo = {"Outside"}, deque(["Outside"])
    while todo:
        for nxt in graph[todo.popleft()] - seen:
            seen.add(nxt)
            todo.append(nxt)
    assert seen == set(graph)
    assert sum(r["level"] == 0 for r in desc["rooms"]) >= 3
    assert sum(r["level"] == 1 for r in desc["rooms"]) >= 3


def test_spawn_node_stands_outside_facing_the_front_door(desc, glb, soup):
    doc, _, _ = glb
    tris, owner = soup
    sp = desc["spawn"]
    node = next(n for n in doc["nodes"] if n["name"] == sp["node"])
    assert "mesh" not in node
    m = np.asarray(node["matrix"], dtype=np.float64).reshape(4, 4).T   # glTF is column-major
    np.testing.assert_allclose(m[:3, 3], sp["eye"], atol=1e-9)
    yaw = math.radians(sp["yaw_deg"])
    np.testing.assert_allclose(m[:3, :3] @ [0.0, 0.0, -1.0], [math.sin(yaw), 0.0, -math.cos(yaw)],
                               atol=1e-9)
    eye = np.asarray(sp["eye"])
    down = segment_hits(eye, eye - [0.0, 3.0, 0.0], tris)
    ground_y = min(t[:, 1].max() for t in tris[down])
    assert eye[1] - ground_y == pytest.approx(1.7, abs=1e-6)
    door = next(d for d in desc["doors"] if d["name"] == sp["looking_at"])
    target = np.asarray(door["centre"]) + [0.0, 1.5, 0.0]
    to_door = (target - eye) / np.linalg.norm(target - eye)
    assert np.dot(to_door, [math.sin(yaw), 0.0, -math.cos(yaw)]) > 0.99
    assert not segment_hits(eye, target, tris).any()   # a clear view through the open doorway


def test_fence_posts_and_gate(desc, soup):
    tris, owner = soup
    fence = desc["fence"]
    assert len(fence["posts"]) >= 20
    for p in fence["posts"]:
        assert p["max"][1] - p["min"][1] == pytest.approx(1.1, abs=0.1)
        assert max(p["max"][0] - p["min"][0], p["max"][2] - p["min"][2]) <= 0.15
    gate = fence["gate"]
    c = np.asarray(gate["centre"])
    n = _axis_vec(gate["axis"])
    for lateral in np.linspace(-0.4, 0.4, 5):
        for dy in (0.1, 0.45, 0.95, 1.05):
            p = c + [lateral, dy, 0.0]
            assert not segment_hits(p - 0.5 * n, p + 0.5 * n, tris).any()
    # Between two ordinary posts the rails close the fence.
    a, b = fence["posts"][2], fence["posts"][3]
    mid = 0.5 * (np.add(a["min"], a["max"]) + np.add(b["min"], b["max"])) * 0.5
    across = np.array([0.0, 0.0, 1.0]) if abs(a["min"][2] - b["min"][2]) < 1e-9 else np.array([1.0, 0, 0])
    for dy in (0.45, 0.95):
        p = np.array([mid[0], dy, mid[2]])
        hit = segment_hits(p - 0.3 * across, p + 0.3 * across, tris)
        assert any(o.startswith("Fence_Rail_") for o in owner[hit])


def test_head_on_views_see_their_wall_first(desc, soup, glb):
    tris, owner = soup
    doc, _, meshes = glb
    assert len(desc["head_on_views"]) >= 3
    for view in desc["head_on_views"]:
        eye, target = np.asarray(view["eye"]), np.asarray(view["target"])
        fwd = (target - eye) / np.linalg.norm(target - eye)
        right = np.cross(fwd, [0.0, 1.0, 0.0])
        right /= np.linalg.norm(right)
        up = np.cross(right, fwd)
        lim = math.tan(math.radians(view["clear_half_angle_deg"]))
        for sx in np.linspace(-lim, lim, 5):
            for sy in np.linspace(-lim, lim, 5):
                d = fwd + sx * right + sy * up
                t = ray_params(eye, d, tris)
                t[t <= 1e-9] = np.inf
                first = owner[int(np.argmin(t))]
                assert first == view["object"], f"{view['wall']}: ray hits {first}"
        mat = doc["materials"][meshes[view["object"]]["material"]]
        assert mat["name"] == view["material"] and "baseColorTexture" not in mat["pbrMetallicRoughness"]
        np.testing.assert_allclose(mat["pbrMetallicRoughness"]["baseColorFactor"][:3],
                                   view["base_color_linear"], atol=1e-6)
        wall = next(w for w in desc["walls"] if w["name"] == view["wall"])
        assert view["object"] in wall["objects"]


# --- materials and textures -------------------------------------------------------------------
def test_materials_textures_and_uvs(desc, glb):
    doc, blob, meshes = glb
    by_name = {m["name"]: m for m in doc["materials"]}
    assert len(by_name) == len(doc["materials"])
    for spec in desc["materials"]:
        mat = by_name[spec["name"]]
        pbr = mat["pbrMetallicRoughness"]
        np.testing.assert_allclose(pbr["baseColorFactor"], spec["base_color_linear"], atol=1e-6)
        assert mat.get("alphaMode", "OPAQUE") == spec["alpha_mode"]
        assert bool(mat.get("doubleSided", False)) == spec["double_sided"]
        assert ("baseColorTexture" in pbr) == (spec["texture"] is not None), spec["name"]
        assert pbr.get("metallicFactor", 1.0) == 0.0
    for needed in ("Plaster", "Render", "Wood_Floor", "Tiles", "Roof_Tiles", "Glass", "Grass",
                   "Bark", "Leaves", "Fence_Wood", "Metal_Railing"):
        assert needed in by_name
    assert by_name["Plaster"]["pbrMetallicRoughness"]["baseColorFactor"][:3] != \
        by_name["Render"]["pbrMetallicRoughness"]["baseColorFactor"][:3]
    images = decoded_images(doc, blob)
    assert len(images) >= 2
    for img in images:
        assert img.shape[0] >= 64 and img.shape[1] >= 64 and img[..., :3].std() > 2.0
    for name in ("Grass", "Wood_Floor"):
        assert "baseColorTexture" in by_name[name]["pbrMetallicRoughness"]
    # World-scaled uvs: the texture repeats every texture_tile_m metres on the ground.
    ground = meshes[desc["ground"]["name"]]
    tile = desc["ground"]["texture_tile_m"]
    span_uv = ground["uvs"].max(axis=0) - ground["uvs"].min(axis=0)
    span_m = np.subtract(desc["ground"]["max"], desc["ground"]["min"])
    np.testing.assert_allclose(span_uv, span_m / tile, rtol=1e-5)
    assert 1.0 <= tile <= 2.0
    for floor in ("Floor_Ground", "Floor_Upper"):
        m = meshes[floor]
        top = m["normals"][:, 1] > 0.5
        spec = next(s for s in desc["materials"] if s["name"] == "Wood_Floor")
        np.testing.assert_allclose(m["uvs"][top, 0] * spec["texture_tile_m"], m["positions"][top, 0],
                                   atol=1e-4)

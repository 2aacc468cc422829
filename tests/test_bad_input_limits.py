"""The scene-size limit against amplification: a mesh reused by many nodes (glTF), a geometry
reused by many objects (three.js), an accessor reused by many primitives (glTF), one mesh placed
by many build items (3MF) — each copy costs memory, so a small file could expand to gigabytes.
`archwalk.loaders.gltf_mesh.MAX_SCENE_VERTICES` (33.5M) caps the total; here it is lowered so
that both sides of the limit are tested with tiny files (the corpus holds full-size bombs)."""

from __future__ import annotations

import json
import struct

import pytest

from archwalk.errors import InputError
from archwalk.loaders import gltf, gltf_mesh, load_scene, threejs, trimesh_formats
from archwalk.loaders.options import LoadOptions
from corpus.corpus_gltf import glb
from corpus.make_corpus import _3mf

LIMIT = 3000
NO_CACHE = LoadOptions(use_cache=False)


@pytest.fixture(autouse=True)
def small_limit(monkeypatch):
    for module in (gltf, gltf_mesh, threejs, trimesh_formats):
        monkeypatch.setattr(module, "MAX_SCENE_VERTICES", LIMIT)


def reuse_glb(nodes: int, primitives: int, vertices: int = 300) -> bytes:
    data = b"".join(struct.pack("<3f", 2 * (i // 3 % 10) + (i % 3 == 1), i % 3 == 2, i // 30)
                    for i in range(vertices))
    doc = {"asset": {"version": "2.0"}, "scenes": [{"nodes": list(range(nodes))}],
           "nodes": [{"mesh": 0, "translation": [30 * i, 0, 0]} for i in range(nodes)],
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}] * primitives}],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": vertices,
                          "type": "VEC3"}],
           "bufferViews": [{"buffer": 0, "byteLength": len(data)}],
           "buffers": [{"byteLength": len(data)}]}
    return glb(doc, data)


def reuse_threejs(objects: int, vertices: int = 300) -> str:
    array = [float(v) for i in range(vertices)
             for v in (2 * (i // 3 % 10) + (i % 3 == 1), i % 3 == 2, i // 30)]
    return json.dumps({
        "metadata": {"version": 4.5, "type": "Object"},
        "geometries": [{"uuid": "g", "type": "BufferGeometry", "data": {"attributes": {
            "position": {"itemSize": 3, "type": "Float32Array", "array": array}}}}],
        "object": {"type": "Scene", "children": [
            {"type": "Mesh", "geometry": "g",
             "matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 30 * i, 0, 0, 1]}
            for i in range(objects)]}})


@pytest.mark.parametrize("nodes, primitives", [(10, 1), (1, 10), (5, 2)])
def test_gltf_at_the_limit_loads(nodes, primitives, tmp_path):
    path = tmp_path / "m.glb"
    path.write_bytes(reuse_glb(nodes, primitives))
    scene = load_scene(str(path), NO_CACHE)
    assert scene.triangle_count == nodes * primitives * 100


@pytest.mark.parametrize("nodes, primitives, message", [
    (11, 1, "nodes place more than 3000"), (1, 11, "primitives hold more than 3000"),
    (4, 3, "more than 3000")])
def test_gltf_past_the_limit_is_refused(nodes, primitives, message, tmp_path):
    path = tmp_path / "m.glb"
    path.write_bytes(reuse_glb(nodes, primitives))
    with pytest.raises(InputError, match=message) as info:
        load_scene(str(path), NO_CACHE)
    assert info.value.source == str(path)


def test_threejs_at_and_past_the_limit(tmp_path):
    path = tmp_path / "m.json"
    path.write_text(reuse_threejs(10))
    assert load_scene(str(path), NO_CACHE).triangle_count == 1000
    path.write_text(reuse_threejs(11))
    with pytest.raises(InputError, match="more than 3000"):
        load_scene(str(path), NO_CACHE)


def test_3mf_at_and_past_the_limit(tmp_path):
    path = tmp_path / "m.3mf"
    path.write_bytes(_3mf(300, 10))
    assert load_scene(str(path), NO_CACHE).triangle_count == 1000
    path.write_bytes(_3mf(300, 11))
    with pytest.raises(InputError, match="3300 vertices"):
        load_scene(str(path), NO_CACHE)

"""Loading a file never reaches the network, never reads files outside the model's folder where
the reader's policy forbids it, and never runs code from the file or from a cache entry.

* glTF / three.js URIs (`archwalk.loaders.gltf_uri`): http(s) never fetched; ``..`` and absolute
  paths refused — an image becomes a warning (base colour), a buffer an error — even when the
  file they name exists and is valid.
* OBJ/MTL references (`archwalk.loaders.mtl.resolve_asset_path`) follow what exporters write:
  relative paths may use ``..`` and absolute paths on this machine are tried (documented); URLs
  are never fetched.
* The scene cache loads with ``allow_pickle=False``: an entry holding a pickled object is
  dropped and the scene rebuilt from the file, without running the pickle.
"""

from __future__ import annotations

import json
import os
import urllib.request

import numpy as np
import pytest

from archwalk.errors import InputError
from archwalk.loaders import cache, load_scene
from archwalk.loaders.options import LoadOptions
from corpus.corpus_gltf import BIN, glb, png_rgb, triangle_doc
from corpus.harness import NetworkGuard

NO_CACHE = LoadOptions(use_cache=False)
TRI_OBJ = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n"


@pytest.fixture
def guard(monkeypatch, tmp_path):
    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(tmp_path / "cache"))
    return NetworkGuard(monkeypatch)


def textured_glb(folder, uri: str) -> str:
    doc = triangle_doc()
    doc["images"] = [{"uri": uri}]
    doc["textures"] = [{"source": 0}]
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {"index": 0}
    path = folder / "model.glb"
    path.write_bytes(glb(doc))
    return str(path)


def test_guard_records_network_attempts(guard):
    """The guard sees an attempt even when the caller swallows the error (as a loader that
    turns every exception into a warning would); otherwise 'no calls' below would prove nothing."""
    try:
        urllib.request.urlopen("http://example.invalid/x.png", timeout=1)
    except OSError:
        pass
    import socket
    try:
        socket.create_connection(("example.invalid", 80), timeout=1)
    except OSError:
        pass
    assert len(guard.calls) == 2


@pytest.mark.parametrize("uri", ["http://127.0.0.1:9/wood.png", "https://example.invalid/w.png",
                                 "HTTP://EXAMPLE.INVALID/w.png", "ftp://example.invalid/w.png",
                                 "//example.invalid/w.png"])
def test_remote_images_are_never_fetched(uri, tmp_path, guard):
    scene = load_scene(textured_glb(tmp_path, uri), NO_CACHE)
    assert guard.calls == []
    assert scene.materials[0].base_color_texture is None
    assert scene.materials[0].missing_texture
    assert len(scene.warnings) == 1


def test_remote_buffer_is_never_fetched(tmp_path, guard):
    path = tmp_path / "model.gltf"
    path.write_text(json.dumps(triangle_doc("http://127.0.0.1:9/tri.bin")))
    with pytest.raises(InputError, match="remote URLs are never fetched"):
        load_scene(str(path), NO_CACHE)
    assert guard.calls == []


def test_obj_urls_are_never_fetched(tmp_path, guard):
    (tmp_path / "remote.mtl").write_text("newmtl t\nmap_Kd http://127.0.0.1:9/tex.png\n")
    obj = tmp_path / "model.obj"
    obj.write_text("mtllib remote.mtl\nmtllib https://127.0.0.1:9/x.mtl\nusemtl t\n" + TRI_OBJ)
    scene = load_scene(str(obj), NO_CACHE)
    assert guard.calls == []
    assert scene.materials[0].base_color_texture is None
    assert len(scene.warnings) >= 2


@pytest.mark.parametrize("how", ["dotdot", "absolute", "file_url", "dotdot_percent",
                                 "dotdot_backslash"])
def test_gltf_image_outside_the_folder_is_not_read(how, tmp_path, guard):
    """A valid PNG sits outside the model's folder: a reader that followed the URI would load
    it, so 'no texture + a warning' shows the refusal (documented in gltf_uri)."""
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "real.png").write_bytes(png_rgb(2, 2))
    model_dir = tmp_path / "model"
    model_dir.mkdir()
    target = str(outside / "real.png")
    uri = {"dotdot": "../outside/real.png", "absolute": target, "file_url": "file://" + target,
           "dotdot_percent": "%2E%2E/outside/real.png",
           "dotdot_backslash": "sub\\..\\..\\outside\\real.png"}[how]
    scene = load_scene(textured_glb(model_dir, uri), NO_CACHE)
    assert scene.materials[0].base_color_texture is None
    assert any("refused" in w for w in scene.warnings), scene.warnings


def test_gltf_image_beside_the_file_is_read(tmp_path, guard):
    """The control for the test above: the same PNG inside the folder is used."""
    (tmp_path / "real.png").write_bytes(png_rgb(2, 2, (10, 20, 30)))
    scene = load_scene(textured_glb(tmp_path, "real.png"), NO_CACHE)
    tex = scene.materials[0].base_color_texture
    assert tex is not None and tex.rgba.shape == (2, 2, 4)
    assert tuple(tex.rgba[0, 0]) == (10, 20, 30, 255)


@pytest.mark.parametrize("uri", ["../outside/tri.bin", "OUTSIDE_ABS"])
def test_gltf_buffer_outside_the_folder_is_refused(uri, tmp_path, guard):
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "tri.bin").write_bytes(BIN)
    model_dir = tmp_path / "model"
    model_dir.mkdir()
    uri = str(outside / "tri.bin") if uri == "OUTSIDE_ABS" else uri
    path = model_dir / "model.gltf"
    path.write_text(json.dumps(triangle_doc(uri)))
    with pytest.raises(InputError, match="refused") as info:
        load_scene(str(path), NO_CACHE)
    assert info.value.source == str(path)


def test_three_js_image_outside_the_folder_is_not_read(tmp_path, guard):
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "real.png").write_bytes(png_rgb(2, 2))
    model_dir = tmp_path / "model"
    model_dir.mkdir()
    doc = {"metadata": {"version": 4.5, "type": "Object"},
           "geometries": [{"uuid": "g", "type": "BufferGeometry", "data": {"attributes": {
               "position": {"itemSize": 3, "type": "Float32Array",
                            "array": [0, 0, 0, 1, 0, 0, 0, 1, 0]},
               "uv": {"itemSize": 2, "type": "Float32Array", "array": [0, 0, 1, 0, 0, 1]}}}}],
           "materials": [{"uuid": "m", "type": "MeshBasicMaterial", "map": "t"}],
           "textures": [{"uuid": "t", "image": "i"}],
           "images": [{"uuid": "i", "url": "../outside/real.png"}],
           "object": {"uuid": "o", "type": "Mesh", "geometry": "g", "material": "m"}}
    path = model_dir / "model.json"
    path.write_text(json.dumps(doc))
    scene = load_scene(str(path), NO_CACHE)
    assert scene.materials[0].base_color_texture is None
    assert any("refused" in w for w in scene.warnings), scene.warnings


def test_obj_texture_paths_follow_the_documented_policy(tmp_path, guard):
    """OBJ/MTL: ``../tex/x.png`` (what exporters write for a shared texture folder) is read, as
    `resolve_asset_path` documents — unlike glTF, whose policy is strict."""
    (tmp_path / "tex").mkdir()
    (tmp_path / "tex" / "wood.png").write_bytes(png_rgb(2, 2))
    model_dir = tmp_path / "model"
    model_dir.mkdir()
    (model_dir / "m.mtl").write_text("newmtl t\nmap_Kd ../tex/wood.png\n")
    (model_dir / "m.obj").write_text("mtllib m.mtl\nusemtl t\n" + TRI_OBJ)
    scene = load_scene(str(model_dir / "m.obj"), NO_CACHE)
    assert scene.materials[0].base_color_texture is not None


class _Payload:
    """Pickles as a call that would set an environment variable if the cache ever unpickled."""

    def __reduce__(self):
        return (exec, ("import os; os.environ['ARCHWALK_PICKLE_RAN'] = '1'",))


@pytest.mark.parametrize("slot", ["meta", "positions", "extra"])
def test_cache_entry_with_a_pickle_is_ignored(slot, tmp_path, monkeypatch):
    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("ARCHWALK_PICKLE_RAN", raising=False)
    model = tmp_path / "model.glb"
    model.write_bytes(glb(triangle_doc()))
    options = LoadOptions(use_cache=True)
    reference = load_scene(str(model), options)  # writes a genuine entry
    key = cache.cache_key(str(model), options)
    entry = cache.entry_path(key)
    assert entry.is_file()
    with np.load(entry, allow_pickle=False) as data:
        arrays = {name: data[name] for name in data.files}
    evil = np.array([_Payload()], dtype=object)
    if slot == "extra":
        arrays["extra"] = evil
    else:
        arrays[slot] = evil
    with open(entry, "wb") as fh:
        np.savez(fh, **arrays)
    scene = load_scene(str(model), options)
    assert "ARCHWALK_PICKLE_RAN" not in os.environ, "the cache ran code from an entry"
    assert scene.triangle_count == reference.triangle_count == 1
    np.testing.assert_array_equal(scene.objects[0].primitives[0].positions,
                                  reference.objects[0].primitives[0].positions)
    # The poisoned entry was replaced by a clean one, which loads without pickles.
    with np.load(entry, allow_pickle=False) as data:
        for name in data.files:
            assert data[name].dtype != object

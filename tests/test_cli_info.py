"""``archwalk info`` through ``python -m archwalk`` in a child process: JSON and text output on
small hand-written files, the loading flags, and one-line errors with exit code 2."""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from archwalk import cli

OBJ = """mtllib house.mtl
o Floor
v 0 0 0
v 10000 0 0
v 10000 0 8000
v 0 0 8000
vt 0 0
vt 1 0
vt 1 1
vt 0 1
usemtl brick
f 1/1 4/4 3/3 2/2
o Wall_3
v 0 0 0
v 10000 0 0
v 10000 3000 0
v 0 3000 0
usemtl tiles
f 1 2 3
f 5 6 7 8
"""
MTL = """newmtl brick
Kd 0.8 0.2 0.1
map_Kd brick.png
newmtl tiles
Kd 0.5 0.5 0.5
d 0.25
map_Kd tiles.jpg
"""


def needs_reader(module):
    if importlib.util.find_spec(module) is None:
        pytest.skip(f"{module} is not written yet")


@pytest.fixture
def obj_house(tmp_path):
    """A 10 x 3 x 8 m floor + wall in millimetres with one found and one missing texture."""
    needs_reader("archwalk.loaders.obj")
    from PIL import Image

    (tmp_path / "house.obj").write_text(OBJ.replace("f 1 2 3\n", ""))
    (tmp_path / "house.mtl").write_text(MTL)
    Image.new("RGB", (4, 2), (200, 10, 10)).save(tmp_path / "brick.png")
    return tmp_path / "house.obj"


def run_cli(env, *args):
    return subprocess.run([sys.executable, "-m", "archwalk", *map(str, args)], env=env,
                          capture_output=True, text=True, timeout=120)


def test_info_json_on_an_obj(obj_house, subprocess_env, tmp_path):
    proc = run_cli(subprocess_env, "info", obj_house, "--json")
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout)
    assert info["file"] == str(obj_house) and info["format"] == "obj"
    assert info["units"] == "mm" and info["units_guessed"] is True
    assert info["unit_scale_m"] == pytest.approx(0.001)
    assert info["up_axis"] == "y" and isinstance(info["up_guessed"], bool)
    assert info["triangle_count"] == 4 and info["object_count"] == 2
    assert [(o["name"], o["triangle_count"]) for o in info["objects"]] == [("Floor", 2), ("Wall_3", 2)]
    np.testing.assert_allclose(info["bounds_m"]["min"], [0, 0, 0], atol=1e-6)
    np.testing.assert_allclose(info["bounds_m"]["max"], [10, 3, 8], atol=1e-6)
    np.testing.assert_allclose(info["size_m"], [10, 3, 8], atol=1e-6)
    mats = {m["name"]: m for m in info["materials"]}
    assert set(mats) == {"brick", "tiles"}
    assert mats["brick"]["texture"]["status"] == "found"
    assert mats["tiles"]["texture"]["status"] == "missing"
    assert mats["tiles"]["base_color"][3] == pytest.approx(0.25)
    assert mats["tiles"]["alpha_mode"] == "BLEND"
    assert len(mats["brick"]["base_color"]) == 4
    found = [t for t in info["textures"] if t["status"] == "found"]
    missing = [t for t in info["textures"] if t["status"] == "missing"]
    assert len(found) == 1 and os.path.samefile(found[0]["path"], obj_house.parent / "brick.png")
    assert (found[0]["width"], found[0]["height"]) == (4, 2)
    assert len(missing) == 1 and "tiles.jpg" in missing[0]["name"]
    assert any("tiles.jpg" in w for w in info["warnings"])
    assert list((tmp_path / "cache").glob("*.npz"))  # the cache was written


def test_info_flags_override(obj_house, subprocess_env, tmp_path):
    proc = run_cli(subprocess_env, "info", obj_house, "--json", "--units", "cm", "--up", "z",
                   "--no-cache")
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout)
    assert info["units"] == "cm" and info["units_guessed"] is False
    assert info["up_axis"] == "z" and info["up_guessed"] is False
    # 10000 x 3000 x 8000 cm, Z-up: (x, y, z) -> (x, z, -y).
    np.testing.assert_allclose(info["size_m"], [100, 80, 30], atol=1e-4)
    assert not (tmp_path / "cache").exists()


def test_info_text_on_an_obj(obj_house, subprocess_env):
    proc = run_cli(subprocess_env, "info", obj_house)
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    for text in ("Floor", "Wall_3", "triangles: 4", "mm", "(guessed)", "brick.png", "missing",
                 "10.000, 3.000, 8.000"):
        assert text in out, text
    assert proc.stderr == ""  # no progress bar when stderr is not a terminal


def test_info_json_on_a_glb(tmp_path, subprocess_env):
    needs_reader("archwalk.loaders.gltf")
    import trimesh

    box = trimesh.creation.box(extents=(6.0, 3.0, 4.0))
    box.apply_translation((500000.0, 1.5, 5000000.0))
    path = tmp_path / "site.glb"
    path.write_bytes(trimesh.Scene({"Block": box}).export(file_type="glb"))
    proc = run_cli(subprocess_env, "info", path, "--json")
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout)
    assert info["format"] == "gltf" and info["units"] == "m" and info["units_guessed"] is False
    assert info["triangle_count"] == 12
    np.testing.assert_allclose(info["bounds_m"]["min"], [499997, 0, 4999998], atol=1e-3)
    np.testing.assert_allclose(info["bounds_m"]["max"], [500003, 3, 5000002], atol=1e-3)
    # A closed block with no door and no ground is an interior: the start is inside it, at eye
    # height above its floor, in the file frame (georeferenced coordinates).
    spawn = info["spawn"]
    assert spawn["rule"] == "room" and spawn["entrances"] == [], spawn
    eye = np.array(spawn["eye_m"])
    assert np.all(eye[[0, 2]] > [499997, 4999998]) and np.all(eye[[0, 2]] < [500003, 5000002])
    assert eye[1] == pytest.approx(1.7, abs=1e-3)
    assert spawn["facing"] in ("north", "north-east", "east", "south-east", "south",
                               "south-west", "west", "north-west")


def test_info_spawn_on_the_sample_house(repo_root, subprocess_env):
    """The sample house's spawn marker, and its one exterior door (assets/house.json)."""
    desc = json.loads((repo_root / "assets" / "house.json").read_text())
    proc = run_cli(subprocess_env, "info", repo_root / "assets" / "house.glb", "--json")
    assert proc.returncode == 0, proc.stderr
    spawn = json.loads(proc.stdout)["spawn"]
    np.testing.assert_allclose(spawn["eye_m"], desc["spawn"]["eye"], atol=1e-5)
    assert spawn["rule"] == "marker" and spawn["facing"] == "north"
    [door] = spawn["entrances"]
    front = next(d for d in desc["doors"] if "Outside" in d["rooms"])
    assert door["facade"] == "south" and door["width_m"] == pytest.approx(front["width_m"], abs=0.03)
    text = run_cli(subprocess_env, "info", repo_root / "assets" / "house.glb").stdout
    assert "spawn:     eye (0.000, 1.700, 7.500) m (file frame), facing north" in text
    assert '"spawn" marker' in text and "exterior doors (1):" in text
    assert "0.90 m wide, south facade" in text


def assert_one_error_line(proc, path):
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith(f"archwalk: error: {path}:"), lines[0]
    assert proc.stdout == ""


def test_missing_file(tmp_path, subprocess_env):
    path = tmp_path / "nothing.glb"
    assert_one_error_line(run_cli(subprocess_env, "info", path), path)


def test_directory(tmp_path, subprocess_env):
    path = tmp_path / "folder.obj"
    path.mkdir()
    assert_one_error_line(run_cli(subprocess_env, "info", path, "--json"), path)


def test_empty_file(tmp_path, subprocess_env):
    path = tmp_path / "empty.glb"
    path.write_bytes(b"")
    proc = run_cli(subprocess_env, "info", path)
    assert_one_error_line(proc, path)
    assert "empty" in proc.stderr


def test_unknown_extension(tmp_path, subprocess_env):
    path = tmp_path / "house.skp"
    path.write_bytes(b"SketchUp")
    proc = run_cli(subprocess_env, "info", path)
    assert_one_error_line(proc, path)
    assert ".glb" in proc.stderr and ".obj" in proc.stderr


def test_no_triangles(tmp_path, subprocess_env):
    needs_reader("archwalk.loaders.obj")
    path = tmp_path / "points.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    # The OBJ reader or the normaliser refuses it, in one line either way.
    assert_one_error_line(run_cli(subprocess_env, "info", path), path)


@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0,
                    reason="root can read a chmod 000 file; see the mocked os.access test")
def test_unreadable_file_chmod(tmp_path, subprocess_env):
    path = tmp_path / "house.obj"
    path.write_text(OBJ)
    path.chmod(0)
    try:
        assert_one_error_line(run_cli(subprocess_env, "info", path), path)
    finally:
        path.chmod(0o644)


def test_unreadable_file_mocked_access(tmp_path, monkeypatch, capsys):
    path = tmp_path / "house.obj"
    path.write_text(OBJ)
    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(os, "access", lambda p, mode, **kw: False)
    assert cli.main(["info", str(path)]) == 2
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"archwalk: error: {path}:")
    assert "permission denied" in lines[0]


def test_bad_flag_value(tmp_path, subprocess_env):
    path = tmp_path / "house.obj"
    path.write_text(OBJ)
    proc = run_cli(subprocess_env, "info", path, "--units", "furlong")
    assert proc.returncode == 2 and len(proc.stderr.splitlines()) == 1

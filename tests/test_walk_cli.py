"""``archwalk walk`` end to end, in a child process, on the sample house."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest


def walk(repo_root, env, *args):
    return subprocess.run([sys.executable, "-m", "archwalk", "walk", *args], cwd=repo_root,
                          env=env, capture_output=True, text=True, timeout=300)


def test_walk_from_spawn_through_front_door(repo_root, subprocess_env):
    p = walk(repo_root, subprocess_env, "assets/house.glb", "--distance", "20", "--json")
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    assert r["start_m"] == pytest.approx([0.0, 1.7, 7.5])
    # Straight north through the front door and the hall to the north wall's lining at z=-4.2.
    assert r["blocked"] and r["blocked_by"] == "Wall_Ext_North_Lining"
    assert r["end_m"][2] - (-4.2) - 0.25 == pytest.approx(0.01, abs=0.01)
    assert r["travelled_m"] == pytest.approx(7.5 - r["end_m"][2], abs=1e-6)
    assert r["floor_y_m"] == pytest.approx(0.0, abs=1e-6)
    assert 0.0 <= r["min_clearance_m"] <= 0.02


def test_walk_up_the_stairs_text_output(repo_root, subprocess_env):
    p = walk(repo_root, subprocess_env, "assets/house.glb", "--start", "1.2,1.7,3.6",
             "--dir", "0,0,-1", "--distance", "5.68", "--fps", "15")
    assert p.returncode == 0, p.stderr
    assert "blocked     no" in p.stdout
    assert "end         (1.200, 4.590, -2.080)" in p.stdout
    assert "floor       2.890 m" in p.stdout


def test_walk_both_colliders_agree(repo_root, subprocess_env):
    p = walk(repo_root, subprocess_env, "assets/house.glb", "--start=-3,1.7,3",
             "--dir", "0.3,0,-1", "--distance", "8", "--collision", "both", "--json")
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    assert r["compared"] > 100 and r["disagreements"] == 0


def test_replay_a_recording(repo_root, subprocess_env, tmp_path):
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions
    from archwalk.walk.controller import Controller
    from archwalk.walk.input import FrameInput
    from archwalk.walk.options import WalkOptions
    from archwalk.walk.raycast import RayCaster
    from archwalk.walk.recording import Recorder

    scene = load_scene(repo_root / "assets" / "house.glb", LoadOptions(use_cache=False))
    c = Controller(WalkOptions(), RayCaster.from_scene(scene), eye_m=(0, 1.7, 7.5),
                   origin_m=scene.origin_m)
    path = tmp_path / "walk.jsonl"
    with Recorder(path, controller=c, scene_file="house.glb") as rec:
        for k in range(200):
            f = FrameInput(frame_s=1 / 50, forward=1.0, look_dx_px=3.0 if k > 100 else 0.0)
            rec.write(f)
            c.update(f)
    p = walk(repo_root, subprocess_env, "assets/house.glb", "--replay", str(path), "--json")
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["end_m"] == [float(v) for v in c.eye_m]  # bit for bit


@pytest.mark.parametrize("args, needle", [
    (["--distance", "-1"], "--distance"),
    (["--start", "1,2"], "--start"),
    (["--dir", "0,1,0"], "--dir"),
    (["--fps", "0"], "--fps"),
    (["--collision", "laser"], "invalid choice"),
])
def test_bad_arguments_one_line_exit_2(repo_root, args, needle, capsys, monkeypatch, tmp_path):
    # In-process (the same `main` the console script runs) to keep the suite quick.
    from archwalk.cli import main

    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(tmp_path))
    code = main(["walk", str(repo_root / "assets" / "house.glb"), *args])
    lines = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(lines) == 1 and lines[0].startswith("archwalk: error:") and needle in lines[0]


def test_missing_file(repo_root, subprocess_env):
    p = walk(repo_root, subprocess_env, "no/such/house.glb")
    assert p.returncode == 2 and "Traceback" not in p.stderr

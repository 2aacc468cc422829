"""``archwalk render``: argument validation and the AOV file encodings (in-process)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from archwalk.cli import main

W, H = 96, 64


@pytest.fixture(scope="module")
def house_path(request):
    from pathlib import Path

    return str(Path(__file__).resolve().parents[1] / "assets" / "house.glb")


@pytest.fixture(autouse=True)
def _isolated(tmp_path, monkeypatch):
    monkeypatch.setenv("ARCHWALK_CONFIG_DIR", str(tmp_path / "config"))
    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(tmp_path / "cache"))


@pytest.mark.parametrize("args, option", [
    (["--size", "0x0"], "--size"), (["--size", "100000x100000"], "--size"),
    (["--size", "abc"], "--size"), (["--size", "8000x8000"], "--size"), (["--size", "64x"], "--size"),
    (["--eye", "1,2"], "--eye"), (["--eye", "1,nan,3"], "--eye"), (["--eye", "1,inf,3"], "--eye"),
    (["--target", "a,b,c"], "--target"),
    (["--eye", "1,2,3", "--target", "1,2,3"], "--target"),
    (["--fov", "0"], "--fov"), (["--fov", "180"], "--fov"), (["--fov", "nan"], "--fov"),
    (["--exposure", "0"], "--exposure"), (["--exposure", "-1"], "--exposure"),
    (["--exposure", "inf"], "--exposure"),
    (["--sun-elevation", "91"], "--sun-elevation"), (["--sun-azimuth", "x"], "--sun-azimuth"),
])
def test_bad_arguments_name_the_option(house_path, tmp_path, capsys, args, option):
    code = main(["render", house_path, "-o", str(tmp_path / "x.png")] + args)
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith(f"archwalk: error: {option}:") and err.count("\n") == 1, err
    assert not (tmp_path / "x.png").exists()


def test_bad_output_paths(house_path, tmp_path, capsys):
    assert main(["render", house_path, "-o", str(tmp_path / "x.jpg")]) == 2
    assert "archwalk: error: -o:" in capsys.readouterr().err
    assert main(["render", house_path, "-o", str(tmp_path / "no" / "such" / "x.png")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["render", str(tmp_path / "missing.glb"), "-o", str(tmp_path / "x.png")]) == 2
    assert capsys.readouterr().err.startswith("archwalk: error:")


def render(house_path, out, *args):
    return main(["render", house_path, "-o", str(out), "--size", f"{W}x{H}",
                 "--eye", "0,1.5,20", "--target", "0,1.5,0", *args])


def test_aov_files(house_path, tmp_path, capsys):
    # beauty: 8-bit RGB
    assert render(house_path, tmp_path / "b.png") == 0
    b = Image.open(tmp_path / "b.png")
    assert b.mode == "RGB" and b.size == (W, H)
    # depth: 16-bit millimetres, 0 for sky; the TIFF is float32 metres with inf for sky
    assert render(house_path, tmp_path / "d.png", "--aov", "depth") == 0
    assert render(house_path, tmp_path / "d.tif", "--aov", "depth") == 0
    d16 = Image.open(tmp_path / "d.png")
    assert d16.mode in ("I;16", "I")
    mm, metres = np.asarray(d16).astype(float), np.asarray(Image.open(tmp_path / "d.tif"))
    assert metres.dtype == np.float32
    assert mm[0, 0] == 0 and np.isinf(metres[0, 0])                   # sky at the top-left
    near = np.isfinite(metres) & (metres < 60)
    assert near.any()
    assert np.max(np.abs(mm[near] - metres[near] * 1000.0)) <= 0.5
    # the south facade (its outer face at z = 4.5) ahead: 20 - 4.5 = 15.5 m along the view axis
    # (a pixel beside the front door, which is open)
    assert abs(metres[H // 2, W // 2 - 5] - 15.5) < 0.01
    # id: 16-bit PNG of index + 1, and the id -> name table on stdout
    capsys.readouterr()
    assert render(house_path, tmp_path / "i.png", "--aov", "id") == 0
    table = dict(line.split("\t") for line in capsys.readouterr().out.strip().splitlines())
    ids = np.asarray(Image.open(tmp_path / "i.png"))
    assert table[str(int(ids[H // 2, W // 2 - 5]))] == "Wall_Ext_South"
    assert ids[0, 0] == 0 and set(map(int, table)) == set(np.unique(ids)) - {0}
    # normal: [-1, 1] -> [0, 255]; the facade faces +Z -> (128, 128, 255)
    assert render(house_path, tmp_path / "n.png", "--aov", "normal") == 0
    n = np.asarray(Image.open(tmp_path / "n.png")).astype(int)
    assert np.all(np.abs(n[H // 2, W // 2 - 5] - [128, 128, 255]) <= 1)
    assert np.all(n[0, 0] == 0)
    # albedo of the facade = sRGB of its base colour (Render, 0.768627 0.580392 0.360784)
    assert render(house_path, tmp_path / "a.png", "--aov", "albedo") == 0
    a = np.asarray(Image.open(tmp_path / "a.png")).astype(int)
    assert np.all(np.abs(a[H // 2, W // 2 - 5] - [227, 200, 161]) <= 1)


def test_stats_json_and_options(house_path, tmp_path, capsys):
    assert render(house_path, tmp_path / "s.png", "--stats", "--exposure", "0.5",
                  "--sun-elevation", "10", "--sun-azimuth", "200", "--fov", "50", "--aov", "id") == 0
    stats = json.loads(capsys.readouterr().out)
    assert stats["size"] == [W, H] and stats["output"] == "id"
    assert stats["passes_run"] == ["gbuffer"] and stats["camera"]["fov_y_deg"] == 50
    assert "Wall_Ext_South" in stats["ids"].values()
    assert stats["image"].endswith("s.png")
    # exposure darkens the beauty image
    assert render(house_path, tmp_path / "e1.png") == 0
    assert render(house_path, tmp_path / "e2.png", "--exposure", "0.3") == 0
    e1 = np.asarray(Image.open(tmp_path / "e1.png")).astype(float)
    e2 = np.asarray(Image.open(tmp_path / "e2.png")).astype(float)
    assert e2.mean() < e1.mean() - 20


def test_default_camera_without_eye(house_path, tmp_path, capsys):
    assert main(["render", house_path, "-o", str(tmp_path / "v.png"), "--size", "64x48", "--stats"]) == 0
    stats = json.loads(capsys.readouterr().out)
    assert stats["camera"]["forward"] == [0.0, 0.0, -1.0]          # looking north, level
    # only --target: the default eye looks at it
    assert main(["render", house_path, "-o", str(tmp_path / "t.png"), "--size", "64x48", "--stats",
                 "--target", "0,8,0"]) == 0
    fwd = json.loads(capsys.readouterr().out)["camera"]["forward"]
    assert fwd[1] > 0.1

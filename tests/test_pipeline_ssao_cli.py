"""``archwalk render`` SSAO flags and the ``ao`` / ``ao-raw`` AOVs (in-process, sample house)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from archwalk.cli import main

W, H = 96, 64
HOUSE = str(Path(__file__).resolve().parents[1] / "assets" / "house.glb")
# inside the living room, looking into its north-west corner (floor and two walls meet)
CORNER_VIEW = ["--eye", "-2.0,1.6,3.2", "--target", "-5.2,0.3,0.1"]


@pytest.fixture(autouse=True)
def _isolated(tmp_path, monkeypatch):
    monkeypatch.setenv("ARCHWALK_CONFIG_DIR", str(tmp_path / "config"))
    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(tmp_path / "cache"))


def render(out, *args):
    return main(["render", HOUSE, "-o", str(out), "--size", f"{W}x{H}", *CORNER_VIEW, *args])


def test_ao_aovs_are_grey_pngs_darker_in_the_corner(tmp_path, capsys):
    assert render(tmp_path / "ao.png", "--aov", "ao", "--stats") == 0
    stats = json.loads(capsys.readouterr().out)
    assert "ssao" in stats["passes_run"] and "ssao_blur" in stats["passes_run"]
    ao = Image.open(tmp_path / "ao.png")
    assert ao.mode == "L" and ao.size == (W, H)
    a = np.asarray(ao)
    assert np.median(a) == 255 and a.min() < 220      # open floor and walls, dark creases
    assert render(tmp_path / "raw.png", "--aov", "ao-raw", "--ssao-samples", "8") == 0
    raw = Image.open(tmp_path / "raw.png")
    assert raw.mode == "L" and raw.size == (W // 2, H // 2)    # half resolution by default


def test_no_ssao_skips_the_passes_and_writes_all_white(tmp_path, capsys):
    assert render(tmp_path / "ao.png", "--aov", "ao", "--no-ssao", "--stats") == 0
    stats = json.loads(capsys.readouterr().out)
    assert stats["passes_skipped"].get("ssao") == "disabled"
    assert stats["passes_skipped"].get("ssao_blur") == "disabled"
    assert np.all(np.asarray(Image.open(tmp_path / "ao.png")) == 255)


def test_ssao_radius_changes_the_image(tmp_path):
    assert render(tmp_path / "small.png", "--aov", "ao", "--ssao-radius", "0.1") == 0
    assert render(tmp_path / "large.png", "--aov", "ao", "--ssao-radius", "1.5") == 0
    small = np.asarray(Image.open(tmp_path / "small.png"), np.float64)
    large = np.asarray(Image.open(tmp_path / "large.png"), np.float64)
    assert large.mean() < small.mean() - 2.0       # a larger radius finds more occluders


@pytest.mark.parametrize("args, option", [
    (["--ssao-samples", "3"], "--ssao-samples"), (["--ssao-samples", "65"], "--ssao-samples"),
    (["--ssao-samples", "ten"], "--ssao-samples"), (["--ssao-radius", "0"], "--ssao-radius"),
    (["--ssao-radius", "-1"], "--ssao-radius"), (["--ssao-radius", "nan"], "--ssao-radius"),
    (["--ssao-radius", "11"], "--ssao-radius"),
])
def test_bad_ssao_flags_name_the_option(tmp_path, capsys, args, option):
    assert render(tmp_path / "x.png", *args) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"archwalk: error: {option}:") and err.count("\n") == 1, err
    assert not (tmp_path / "x.png").exists()

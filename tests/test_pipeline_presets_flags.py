"""Quality presets and the effect flags of ``archwalk render`` (--preset, --no-shadows,
--shadow-map-size, --no-fxaa, --motion-blur, --motion-blur-samples, --prev-eye/--prev-target)."""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from archwalk.cli import main
from archwalk.commands.effects import add_effect_arguments, effect_options_from_args
from archwalk.errors import InputError
from archwalk.render.options import RenderOptions
from archwalk.render.presets import PRESET_NAMES, PRESETS, apply_preset, preset_values

W, H = 96, 64
HOUSE = str(Path(__file__).resolve().parents[1] / "assets" / "house.glb")


@pytest.fixture(autouse=True)
def _isolated(tmp_path, monkeypatch):
    monkeypatch.setenv("ARCHWALK_CONFIG_DIR", str(tmp_path / "config"))
    monkeypatch.setenv("ARCHWALK_CACHE_DIR", str(tmp_path / "cache"))


def parse(*argv):
    parser = argparse.ArgumentParser()
    add_effect_arguments(parser)
    return effect_options_from_args(parser.parse_args(list(argv)), RenderOptions())


def test_presets_order_quality_and_high_is_the_default():
    assert PRESET_NAMES == ("low", "medium", "high", "ultra")
    sizes = [apply_preset(RenderOptions(), n).shadow_map_size for n in PRESET_NAMES]
    samples = [apply_preset(RenderOptions(), n).motion_blur_samples for n in PRESET_NAMES]
    assert sizes == sorted(sizes) and sizes[0] < sizes[-1]
    assert samples == sorted(samples) and samples[0] < samples[-1]
    assert not apply_preset(RenderOptions(), "low").fxaa and apply_preset(RenderOptions(), "ultra").fxaa
    # every preset leaves motion blur off: only --motion-blur turns it on
    assert not any(apply_preset(RenderOptions(), n).motion_blur for n in PRESET_NAMES)
    defaults = dataclasses.asdict(RenderOptions())
    for key, value in preset_values("high").items():
        assert defaults[key] == value, key
    # the SSAO fields are set where RenderOptions has them
    if "ssao_samples" in defaults:
        assert apply_preset(RenderOptions(), "ultra").ssao_samples == PRESETS["ultra"]["ssao_samples"]


def test_flags_override_the_preset():
    o = parse("--preset", "low", "--shadow-map-size", "4096", "--motion-blur", "--motion-blur-samples", "5")
    assert o.shadow_map_size == 4096 and o.motion_blur and o.motion_blur_samples == 5
    assert not o.fxaa                                  # from the low preset
    o = parse("--preset", "ULTRA", "--no-fxaa", "--no-shadows")
    assert not o.fxaa and not o.shadows and o.shadow_map_size == 4096
    assert parse() == RenderOptions()


@pytest.mark.parametrize("argv, option", [
    (["--preset", "best"], "--preset"), (["--shadow-map-size", "3000"], "--shadow-map-size"),
    (["--shadow-map-size", "big"], "--shadow-map-size"), (["--motion-blur-samples", "1"], "--motion-blur-samples"),
    (["--motion-blur-samples", "65"], "--motion-blur-samples"), (["--prev-eye", "1,2"], "--prev-eye"),
    (["--prev-target", "1,nan,3"], "--prev-target"),
])
def test_bad_effect_flags_give_one_line_errors(tmp_path, capsys, argv, option):
    code = main(["render", HOUSE, "-o", str(tmp_path / "x.png")] + argv)
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith(f"archwalk: error: {option}:") and err.count("\n") == 1, err
    assert not (tmp_path / "x.png").exists()
    if option == "--preset":
        with pytest.raises(InputError):
            preset_values("best")


def render(out, *args):
    return main(["render", HOUSE, "-o", str(out), "--size", f"{W}x{H}", "--eye", "0,1.5,20",
                 "--target", "0,1.5,0", *args])


def test_render_stats_show_the_effects(tmp_path, capsys):
    assert render(tmp_path / "a.png", "--stats") == 0
    stats = json.loads(capsys.readouterr().out)
    assert stats["passes_run"][0] == "shadow_map" and "fxaa" in stats["passes_run"]
    assert stats["passes_skipped"]["motion_blur"] == "disabled"
    assert stats["shadow_draw_calls"] > 0
    assert render(tmp_path / "b.png", "--stats", "--preset", "low", "--no-shadows") == 0
    stats = json.loads(capsys.readouterr().out)
    assert stats["passes_skipped"]["fxaa"] == "disabled"
    assert stats["passes_skipped"]["shadow_map"] == "disabled"
    # --motion-blur alone: no previous camera, so nothing to blur
    assert render(tmp_path / "c.png", "--stats", "--motion-blur") == 0
    stats = json.loads(capsys.readouterr().out)
    assert stats["passes_skipped"]["motion_blur"] == "nothing to do this frame"


def test_prev_camera_makes_a_blurred_still(tmp_path, capsys):
    assert render(tmp_path / "sharp.png", "--no-fxaa") == 0
    assert render(tmp_path / "blur.png", "--no-fxaa", "--stats", "--prev-target", "1.5,1.5,0") == 0
    stats = json.loads(capsys.readouterr().out)
    assert "motion_blur" in stats["passes_run"]
    sharp = np.asarray(Image.open(tmp_path / "sharp.png")).astype(float)
    blur = np.asarray(Image.open(tmp_path / "blur.png")).astype(float)
    # a horizontal turn: horizontal detail is smeared, the image's mean colour is kept
    grad = lambda img: np.abs(np.diff(img, axis=1)).mean()
    assert grad(blur) < 0.8 * grad(sharp)
    assert np.abs(blur.mean(axis=(0, 1)) - sharp.mean(axis=(0, 1))).max() < 6

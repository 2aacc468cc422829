"""`archwalk bench`: the raycast section end to end (rows well-formed, with ratios to the
baseline and error fields), the report and plot writers on synthetic results, and bad
arguments (one line, exit code 2).  Timings are never asserted."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from archwalk.bench import SECTIONS
from archwalk.bench.measure import interleaved, row, spread
from archwalk.bench.plot import plot_results
from archwalk.bench.report import markdown, section_table
from archwalk.cli import main


def test_quick_raycast_section_writes_well_formed_json(tmp_path, capsys, monkeypatch):
    # the full code path on a smaller sphere (8000 triangles instead of 50k) to keep CI short
    import archwalk.bench.raycast as raycast

    monkeypatch.setattr(raycast, "SIZES", (("sphere 8k", 20),))
    monkeypatch.setattr(raycast, "ARCH_SCENES_QUICK", ())    # tests/test_bench_raycast_arch.py
    out = tmp_path / "out.json"
    assert main(["bench", "--quick", "--only", "raycast", "--json", str(out)]) == 0
    results = json.loads(out.read_text())
    assert set(results["sections"]) == {"raycast"}
    assert results["machine"]["cores"] >= 1 and results["machine"]["cpu"]
    rows = results["sections"]["raycast"]["rows"]
    settings = {r["setting"] for r in rows}
    assert {"archwalk BVH", "brute force (numpy)"} <= settings
    for r in rows:
        assert r["section"] == "raycast" and r["unit"] == "us" and r["triangles"] == 8000
        assert 0 < r["p25"] <= r["median"] <= r["p75"] and r["n"] >= 1
        assert r["baseline"] == "brute force (numpy)" and math.isfinite(r["ratio"])
        assert r["reference"] and {"leaks", "max_rel_dist_err"} <= set(r["errors"])
        assert r["leak_rays"] > 0 and r["batch_rays_per_s"] > 0
    brute = next(r for r in rows if r["setting"] == "brute force (numpy)")
    bvh = next(r for r in rows if r["setting"] == "archwalk BVH")
    assert brute["ratio"] == pytest.approx(1.0)
    assert bvh["ratio"] == pytest.approx(bvh["median"] / brute["median"])
    # the BVH is watertight and agrees with brute force (where brute force found hits)
    assert bvh["errors"]["leaks"] == 0 and bvh["errors"]["max_rel_dist_err"] < 1e-9
    assert "| sphere 8k | archwalk BVH |" in capsys.readouterr().out


@pytest.mark.parametrize("argv,needle", [
    (["bench", "--only", "nonsense"], "unknown section"),
    (["bench", "--only", ","], "unknown section"),
    (["bench", "--quick", "--frobnicate"], "unrecognized"),
    (["bench", "--json", "{tmp}"], "not a folder"),
    (["bench", "--md", "{tmp}/missing/x.md"], "does not exist"),
])
def test_bad_arguments_exit_2_with_one_line(tmp_path, capsys, argv, needle):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("archwalk: error:") and needle in err and "\n" not in err


def test_spread_row_and_interleaving():
    s = spread([4.0, 1.0, 3.0, 2.0, float("nan")])
    assert s == {"median": 2.5, "p25": 1.75, "p75": 3.25, "n": 4}
    r = row("x", "case", "fast", s, "ms", {"err": 0.5}, "ref", "slow", 5.0)
    assert r["ratio"] == pytest.approx(0.5) and r["errors"] == {"err": 0.5}
    assert math.isnan(row("x", "c", "s", s, "ms", {}, "ref", None, None)["ratio"])
    calls = []
    got = interleaved({"a": lambda: calls.append("a") or 1, "b": lambda: calls.append("b") or 2},
                      repeats=3, warmup=1)
    assert calls == ["a", "b"] * 4 and got == {"a": [1, 1, 1], "b": [2, 2, 2]}


def test_knee_verdict():
    from archwalk.bench.report import knee_verdict

    flat_above = {4: (0.10, 1.0), 16: (0.05, 2.0), 64: (0.049, 8.0)}
    assert knee_verdict(flat_above, 16, "samples").startswith("Verdict: at the knee")
    assert knee_verdict(flat_above, 4, "samples").startswith("Verdict: before the knee")
    assert knee_verdict(flat_above, 64, "samples").startswith("Verdict: past the knee")
    assert knee_verdict(flat_above, 8, "samples") == ""


def _fake_results():
    rows = [row("ssao", "timed at 640x360", f"{n} samples, half res, blur on",
                spread([n * 1.0, n * 1.1]), "ms", {"mean_abs": 0.1 / n, "p95": 0.3 / n,
                                                   "edge_mean_abs": 0.2 / n},
                "ray-traced AO", "G-buffer pass (pooled)", 10.0, frame_ms=50.0, samples=n,
                half_res=True, blur=True)
            for n in (4, 16, 64)]
    frame = [row("frame", "house 640x360", f"preset {p}", spread([t]), "ms", {}, "none",
                 "depth-only draw", 2.0) for p, t in (("low", 30.0), ("high", 60.0))]
    sec = lambda r: {"rows": r, "notes": ["a note"], "seconds": 1.0,  # noqa: E731
                     "load_average_after": [1.0, 1.0, 1.0]}
    return {"machine": {"cpu": "Test CPU", "cores": 2, "load_average_1_5_15": [1.0, 1.0, 1.0],
                        "python": "3.11", "platform": "test", "gl_renderer": "llvmpipe",
                        "gl_version": "4.5"},
            "quick": True, "command": "archwalk bench --quick",
            "sections": {"ssao": sec(rows), "frame": sec(frame)}}


def test_markdown_and_plots_from_results(tmp_path):
    from PIL import Image

    results = _fake_results()
    images = plot_results(results, tmp_path)
    assert set(images) == {"ssao", "frame"}
    for path in images.values():
        img = np.asarray(Image.open(path).convert("RGB"))
        assert img.shape == (560, 900, 3)
        assert (img != 255).any(axis=-1).mean() > 0.005     # axes, grid and labels drawn
        colour = (img.max(axis=-1).astype(int) - img.min(axis=-1)) > 60
        assert colour.sum() > 50                              # the coloured points and lines
    md = markdown(results, images, tmp_path)
    assert "Test CPU, 2 cores" in md and "llvmpipe" in md
    assert "![ssao: time against error](bench_ssao.png)" in md
    assert "| timed at 640x360 | 16 samples, half res, blur on | 16.8 |" in md
    assert "## Where the defaults sit" in md and "**SSAO** — default 16 samples" in md
    assert "Verdict: before the knee — 64 samples" in md      # error 0.1/n keeps falling
    lines = section_table("ssao", results["sections"]["ssao"])
    assert len({line.count("|") for line in lines}) == 1      # every row has every column
    assert set(SECTIONS) == {"ssao", "ssao-calibration", "aa", "motion", "idbuffer", "raycast",
                             "frame", "scale", "gi"}


def test_rewriting_the_report_keeps_the_hand_written_sections(tmp_path, monkeypatch):
    import archwalk.bench.raycast as raycast
    from archwalk.commands.bench import HAND_WRITTEN_MARK

    monkeypatch.setattr(raycast, "SIZES", (("sphere 8k", 20),))
    monkeypatch.setattr(raycast, "ARCH_SCENES_QUICK", ())    # tests/test_bench_raycast_arch.py
    results, md = tmp_path / "r.json", tmp_path / "report.md"
    assert main(["bench", "--quick", "--only", "raycast", "--json", str(results)]) == 0
    hand = f"{HAND_WRITTEN_MARK}\n\n## Measured by hand\n\nA table.\n"
    md.write_text("# an old generated report\n\n" + hand, encoding="utf-8")
    assert main(["bench", "--from-json", str(results), "--md", str(md)]) == 0
    text = md.read_text(encoding="utf-8")
    assert "an old generated report" not in text and "| sphere 8k |" in text
    assert text.endswith(hand) and text.count(HAND_WRITTEN_MARK) == 1
    md.write_text("# no hand-written part\n", encoding="utf-8")
    assert main(["bench", "--from-json", str(results), "--md", str(md)]) == 0
    assert HAND_WRITTEN_MARK not in md.read_text(encoding="utf-8")

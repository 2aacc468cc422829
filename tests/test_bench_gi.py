"""`archwalk bench --only gi` end to end with tiny settings: the rows' structure, finite and
mutually consistent numbers, a bake near the path tracer, no light through a 0.2 m wall, and
the report's table and verdict.  Timings are never asserted."""

from __future__ import annotations

import json
import math

import numpy as np

from archwalk.cli import main


def test_quick_gi_section_writes_consistent_rows(tmp_path, capsys, monkeypatch):
    import archwalk.bench.gi as gi
    from archwalk.bench.report import markdown

    # coarse bakes and a short reference, so the whole path runs in seconds
    monkeypatch.setattr(gi, "ROWS_QUICK", ((1.0, 128, 8), (1.0, 256, 8)))
    monkeypatch.setattr(gi, "REFERENCE_PATHS_QUICK", 600)
    monkeypatch.setattr(gi, "LIGHTING_SIZE", (160, 90))
    monkeypatch.setattr(gi, "LIGHTING_PAIRS_QUICK", 2)
    out = tmp_path / "gi.json"
    assert main(["bench", "--quick", "--only", "gi", "--json", str(out)]) == 0
    results = json.loads(out.read_text())
    assert set(results["sections"]) == {"gi"}
    rows = results["sections"]["gi"]["rows"]
    assert [r["rays_per_probe"] for r in rows] == [128, 256]
    for r in rows:
        assert r["section"] == "gi" and r["unit"] == "s" and r["case"] == "sample house"
        assert r["setting"].startswith("1 m / ") and r["reference"]
        assert math.isfinite(r["median"]) and r["median"] > 0
        # no default row among these settings: no baseline, no ratio
        assert r["baseline"] is None and math.isnan(r["ratio"])
        assert r["spacing_m"] == 1.0 and r["bounces"] == 8
        assert r["probes"] >= 8 and 0 <= r["inactive_probes"] < r["probes"]
        assert r["rays"] >= r["probes"] * r["rays_per_probe"]   # probe rays + shadow rays
        assert np.isclose(r["rays_per_s"], r["rays"] / r["median"])
        errors = r["errors"]
        assert set(errors) == {"mean_rel", "p95_rel", "leak_ratio"}
        assert all(math.isfinite(v) and v >= 0 for v in errors.values())
        assert errors["mean_rel"] <= errors["p95_rel"] * 1.5
        # a coarse bake is still of the right size against the reference
        assert errors["mean_rel"] < 0.5, errors
        # the sealed room beside the sunlit one stays dark (its exact irradiance is 0)
        assert errors["leak_ratio"] < 0.01, errors
        # the reference's own noise is reported, and is small next to the errors measured
        assert 0 < r["reference_rel_stderr_median"] < 0.2 and r["reference_paths"] == 600
        assert r["points"] >= 30
        for key in ("lighting_gi_ms", "lighting_ambient_ms", "lighting_ratio"):
            assert math.isfinite(r[key]) and r[key] > 0, key
    notes = results["sections"]["gi"]["notes"]
    assert any(n.startswith("reference: 600 paths per point") for n in notes)
    printed = capsys.readouterr().out
    assert "| sample house | 1 m / 128 rays / 8 bounces |" in printed
    assert "lighting x ambient" in printed
    report = markdown(results, {}, tmp_path)
    assert "## gi: Bounce light" in report


def test_gi_summary_gives_a_verdict_per_axis():
    from archwalk.bench.report import _gi_summary
    from archwalk.gi.bake import BakeSettings

    def fake(spacing, rays, bounces, probes, err, seconds):
        return {"setting": f"{spacing} / {rays} / {bounces}", "spacing_m": spacing,
                "rays_per_probe": rays, "bounces": bounces, "probes": probes,
                "median": seconds, "rays_per_s": 1e6, "lighting_ratio": 1.05,
                "reference_rel_stderr_median": 0.02,
                "errors": {"mean_rel": err, "p95_rel": 2 * err, "leak_ratio": 0.0}}

    rows = [fake(0.75, 128, 16, 100, 0.20, 2.0), fake(0.75, 256, 16, 100, 0.10, 3.0),
            fake(0.75, 512, 16, 100, 0.099, 6.0), fake(0.75, 256, 8, 100, 0.30, 2.5),
            fake(1.0, 256, 16, 50, 0.15, 1.5), fake(0.5, 256, 16, 300, 0.05, 9.0)]
    text = _gi_summary(rows, BakeSettings(spacing_m=0.75, rays_per_probe=256, bounces=16))[0]
    assert "Rays: Verdict: at the knee" in text
    assert "Bounces: Verdict: before the knee" not in text     # 16 is the dearest measured
    assert "Probes: Verdict: before the knee" in text          # 0.5 m halves the error

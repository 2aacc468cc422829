"""`archwalk bench --only ssao-calibration` end to end on a small grid: rows well-formed, the
"SSAO off" row per radius, the calibrated intensity closer to ray-traced AO than intensity 1
(the fact the default ssao_intensity rests on), and the "How the defaults were chosen" text.
Timings are never asserted (this section has none)."""

from __future__ import annotations

import json
import math

from archwalk.bench.report import markdown
from archwalk.cli import main
from archwalk.render.options import RenderOptions


def test_calibration_section_rows_and_defaults_text(tmp_path, monkeypatch):
    import archwalk.bench.ssao_calibration as cal

    default_k = RenderOptions().ssao_intensity
    monkeypatch.setattr(cal, "RADII", (RenderOptions().ssao_radius_m,))
    monkeypatch.setattr(cal, "INTENSITIES", (1.0, default_k))
    out = tmp_path / "cal.json"
    assert main(["bench", "--quick", "--only", "ssao-calibration", "--json", str(out)]) == 0
    results = json.loads(out.read_text())
    rows = results["sections"]["ssao-calibration"]["rows"]
    assert len(rows) == 1 + 2 * 2                     # off row, then 2 intensities x blur on/off
    off = rows[0]
    assert off["intensity"] is None and off["setting"] == "SSAO off (AO = 1)"
    for r in rows:
        assert r["section"] == "ssao-calibration" and math.isnan(r["median"])
        assert {"mean_abs", "p95", "edge_mean_abs", "bias", "interior_corner_mean_abs",
                "doorway_mean_abs", "exterior_eaves_mean_abs"} <= set(r["errors"])
        assert all(math.isfinite(v) for v in r["errors"].values())
    # with AO = 1 the error is all bias, and it is positive (the reference finds occlusion)
    assert off["errors"]["bias"] > 0.01
    assert abs(off["errors"]["mean_abs"] - off["errors"]["bias"]) < 1e-9
    for blur in (True, False):
        k1 = next(r for r in rows if r["intensity"] == 1.0 and r["blur"] is blur)
        kd = next(r for r in rows if r["intensity"] == default_k and r["blur"] is blur)
        # SSAO at intensity 1 is too light; the default intensity removes much of that bias
        assert k1["errors"]["bias"] > 0.0
        assert abs(kd["errors"]["bias"]) < 0.6 * k1["errors"]["bias"], (kd, k1)
        assert kd["errors"]["mean_abs"] < 0.85 * k1["errors"]["mean_abs"]
        assert kd["errors"]["p95"] < k1["errors"]["p95"]
        assert k1["errors"]["mean_abs"] < off["errors"]["mean_abs"]
    md = markdown(results, {}, tmp_path)
    assert "## ssao-calibration: SSAO calibration" in md
    assert "## How the defaults were chosen" in md and "**SSAO calibration**" in md
    assert f"`ssao_intensity` {default_k:g}" in md

"""Text and markdown tables of `archwalk.bench.run_bench` results, and the data-driven
"defaults" paragraph of docs/benchmarks.md."""

from __future__ import annotations

import math
import os
from pathlib import Path

from archwalk.bench.rows import find_row, percent_change

EXTRA_COLUMNS = {   # section: (row key, column title, format)
    "ssao": (("frame_ms", "frame ms", ".1f"),),
    "idbuffer": (("async_ms", "async ms/query", ".3f"),),
    "aa": (("pass_ms", "FXAA pass ms", ".2f"),),
    "motion": (("pass_ms", "blur pass ms", ".2f"),),
    "raycast": (("build_s", "build s", ".3f"), ("batch_rays_per_s", "batch rays/s", ".3g"),
                ("leak_rays", "leak rays", "d"), ("batch_vs_embree", "batch x Embree", ".2f"),
                ("bake_rays_per_s", "bake rays/s", ".3g")),
    "scale": (("triangles", "triangles", ".3g"), ("load_s", "load_scene s", ".2f"),
              ("us_per_triangle", "µs/triangle", ".2f"), ("s_per_mtri", "cached s/M tri", ".3f"),
              ("bvh_s_per_mtri", "BVH s/M tri", ".2f"),
              ("peak_mb", "peak MB", ".0f"), ("bytes_per_triangle", "peak B/triangle", ".0f")),
    "gi": (("probes", "probes", "d"), ("rays_per_s", "rays/s", ".3g"),
           ("lighting_gi_ms", "lighting pass ms", ".1f"),
           ("lighting_ratio", "lighting x ambient", ".3f")),
}
TITLES = {
    "ssao": "SSAO against ray-traced AO",
    "ssao-calibration": "SSAO calibration (intensity x radius) against ray-traced AO",
    "aa": "Anti-aliasing: FXAA and 2x2 SSAA against 8x8 supersampling",
    "motion": "Motion blur: reprojection against 32-sub-frame accumulation",
    "idbuffer": "ID-buffer collision probe against exact ray casts",
    "raycast": "Ray casting: BVH against brute force, trimesh and Embree",
    "frame": "Whole frame per quality preset, and the idle frame",
    "scale": "Loading real-size models: first and cached load, normals, BVH, memory, beside F3D",
    "gi": "Bounce light: the baked probe grid against the path tracer",
}


def section_doc(name: str) -> str:
    """How section ``name`` measures and what its reference is: its module's docstring without
    the title line (for ``aa``/``motion`` the paragraph of that half)."""
    import importlib

    module = importlib.import_module(
        f"archwalk.bench.{'aa' if name == 'motion' else name.replace('-', '_')}")
    paras = [" ".join(p.split()) for p in (module.__doc__ or "").split("\n\n")[1:] if p.strip()]
    if name in ("aa", "motion"):
        paras = [p for p in paras if p.startswith("AA" if name == "aa" else "Motion")]
    return "\n\n".join(paras)


def _fmt(value, spec=".3g") -> str:
    if value is None:
        return "-"
    if isinstance(value, float) and not math.isfinite(value):
        return "-"
    try:
        return format(value, spec)
    except (TypeError, ValueError):
        return str(value)


def _error_keys(rows) -> list[str]:
    keys: list[str] = []
    for r in rows:
        for k in r["errors"]:
            if k not in keys:
                keys.append(k)
    return keys


def section_table(name: str, section: dict) -> list[str]:
    """Markdown table lines of one section's rows."""
    rows = section["rows"]
    if not rows:
        return ["(no rows)"]
    errs = _error_keys(rows)
    extras = EXTRA_COLUMNS.get(name, ())
    unit = rows[0]["unit"]
    head = (["case", "setting", f"time {unit} (median)", f"p25..p75 {unit}", "ratio", "baseline"]
            + errs + [title for _, title, _ in extras])
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [r["case"], r["setting"], _fmt(r["median"]),
                 f"{_fmt(r['p25'])}..{_fmt(r['p75'])}", _fmt(r["ratio"], ".3g"),
                 r["baseline"] or "-"]
        cells += [_fmt(int(r["errors"][k]) if k == "leaks" and k in r["errors"] else
                       r["errors"].get(k), "d" if k == "leaks" else ".3g") for k in errs]
        cells += [_fmt(r.get(key), spec) for key, _, spec in extras]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def text_tables(results: dict) -> str:
    """All sections as markdown tables (also readable in a terminal)."""
    out = []
    for name, section in results["sections"].items():
        out.append(f"\n## {name}: {TITLES.get(name, name)} ({section['seconds']:.0f} s)")
        out += section_table(name, section)
        out += [f"- {n}" for n in section["notes"]]
    return "\n".join(out)


KNEE_GAIN = 0.05   # a step that lowers the error by less than this fraction is past the knee


def knee_verdict(curve: dict, default, what: str) -> str:
    """Where ``default`` (a key of ``curve`` = {setting number: (error, time)}) sits: at the
    knee when the next dearer setting gains less than `KNEE_GAIN` of the error and the next
    cheaper one loses more; past it when the cheaper one is within `KNEE_GAIN` too."""
    keys = sorted(curve)
    if default not in curve:
        return ""
    i = keys.index(default)
    e = {k: curve[k][0] for k in keys}
    cheaper = keys[i - 1] if i > 0 else None
    dearer = keys[i + 1] if i + 1 < len(keys) else None
    gain_up = (e[default] - e[dearer]) / e[default] if dearer else 0.0
    loss_down = (e[cheaper] - e[default]) / e[default] if cheaper else math.inf
    if gain_up >= KNEE_GAIN:
        return (f"Verdict: before the knee — {dearer} {what} lowers the error a further "
                f"{100 * gain_up:.0f} %.")
    if loss_down < KNEE_GAIN:
        return (f"Verdict: past the knee — {cheaper} {what} changes the error only "
                f"{percent_change(e[cheaper], e[default])} (for {curve[cheaper][1] / curve[default][1]:.2f}x "
                f"the time).")
    up = f"{dearer} {what} changes the error {percent_change(e[dearer], e[default])}" if dearer else \
        "no dearer setting was measured"
    return (f"Verdict: at the knee — {up}, {cheaper} {what} raises it "
            f"{100 * loss_down:.0f} %.")


def _ssao_summary(rows, o) -> list[str]:
    first = rows[0]["case"] if rows else ""
    rows = [r for r in rows if r["case"] == first]
    family = {r["samples"]: r for r in rows if r.get("samples") is not None
              and r["half_res"] == o.ssao_half_res and r["blur"] == o.ssao_blur}
    off = find_row(rows, "SSAO off (AO = 1)")
    d = family.get(o.ssao_samples)
    if d is None:
        return []
    e = lambda n: family[n]["errors"]["mean_abs"]        # noqa: E731
    t = lambda n: family[n]["median"]                    # noqa: E731
    out = [f"**SSAO** — default {d['setting']}: mean error {e(o.ssao_samples):.4f} "
           f"(p95 {d['errors']['p95']:.3f}, near edges {d['errors']['edge_mean_abs']:.3f}) "
           f"for {t(o.ssao_samples):.1f} ms ({first[9:]}, {d['ratio']:.2f}x the G-buffer pass)"
           + (f"; without SSAO the mean error is {off['errors']['mean_abs']:.4f}" if off else "")
           + "."]
    lo, hi = min(family), max(family)
    if lo < o.ssao_samples < hi:
        out.append(f"Along its curve: {lo} -> {o.ssao_samples} samples changes the mean error "
                   f"{percent_change(e(o.ssao_samples), e(lo))} for {t(o.ssao_samples) / t(lo):.2f}x the "
                   f"time; {o.ssao_samples} -> {hi} samples {percent_change(e(hi), e(o.ssao_samples))} for "
                   f"{t(hi) / t(o.ssao_samples):.2f}x.")
    twin = next((r for r in rows if r.get("samples") == o.ssao_samples
                 and r["half_res"] == o.ssao_half_res and r["blur"] != o.ssao_blur), None)
    if twin:
        te = twin["errors"]["mean_abs"]
        out.append(f"Blur {'off' if o.ssao_blur else 'on'} at the same samples: mean error "
                   f"{te:.4f} ({percent_change(te, e(o.ssao_samples))}), {twin['median']:.1f} ms.")
    full = next((r for r in rows if r.get("samples") == o.ssao_samples
                 and r["half_res"] != o.ssao_half_res and r["blur"] == o.ssao_blur), None)
    if full:
        out.append(f"{'Full' if o.ssao_half_res else 'Half'} resolution at the same samples: "
                   f"mean error {full['errors']['mean_abs']:.4f} "
                   f"({percent_change(full['errors']['mean_abs'], e(o.ssao_samples))}) for "
                   f"{full['median'] / t(o.ssao_samples):.2f}x the time.")
    out.append(knee_verdict({n: (e(n), t(n)) for n in family}, o.ssao_samples, "samples"))
    return [" ".join(out)]


def _aa_summary(rows) -> list[str]:
    parts = []
    for case in dict.fromkeys(r["case"] for r in rows):
        no, fx, ss = (find_row(rows, m, case) for m in ("no AA", "FXAA", "SSAA 2x2"))
        if not (no and fx and ss):
            continue
        gap = no["errors"]["edge_err_levels"] - ss["errors"]["edge_err_levels"]
        closed = (no["errors"]["edge_err_levels"] - fx["errors"]["edge_err_levels"]) / gap \
            if gap > 0 else math.nan
        parts.append(f"{case}: FXAA takes edge error from {no['errors']['edge_err_levels']:.1f} "
                     f"to {fx['errors']['edge_err_levels']:.1f} levels ({100 * closed:.0f} % of "
                     f"the way to 2x2 SSAA's {ss['errors']['edge_err_levels']:.1f}) for "
                     f"{fx['ratio']:.2f}x the frame time (SSAA: {ss['ratio']:.2f}x), and moves "
                     f"flat/textured pixels from {no['errors']['rest_err_levels']:.2f} to "
                     f"{fx['errors']['rest_err_levels']:.2f} levels (its blur of texture detail)")
    return ["**FXAA** — " + "; ".join(parts) + "."] if parts else []


def _motion_summary(rows, o) -> list[str]:
    parts = []
    for case in dict.fromkeys(r["case"] for r in rows):
        fam = {r["samples"]: r for r in rows if r["case"] == case and r.get("samples")}
        sharp = find_row(rows, "no blur (sharp)", case)
        if o.motion_blur_samples not in fam or not sharp:
            continue
        e = lambda n: fam[n]["errors"]["moving_err_levels"]     # noqa: E731
        d, lo, hi = o.motion_blur_samples, min(fam), max(fam)
        parts.append(f"{case}: error on moving pixels sharp {sharp['errors']['moving_err_levels']:.1f}, "
                     f"{lo} samples {e(lo):.2f}, {d} samples {e(d):.2f}, {hi} samples {e(hi):.2f} "
                     f"levels; frame time at {d} samples {fam[d]['ratio']:.2f}x the sharp frame. "
                     + knee_verdict({n: (e(n), fam[n]["median"]) for n in fam}, d, "samples"))
    return [f"**Motion blur** (off by default; {o.motion_blur_samples} samples when on) — "
            + " ".join(parts)] if parts else []


def _idbuffer_summary(rows) -> list[str]:
    from archwalk.walk.options import WalkOptions

    n = WalkOptions().idprobe_resolution
    cells = []
    for r in rows:
        if r["setting"].startswith("ID probe"):
            rays = find_row(rows, f"exact rays {r['resolution']}²")
            cells.append(f"{r['resolution']}²{' (default)' if r['resolution'] == n else ''}: "
                         f"{r['errors']['dist_err_mm_median']:.1f} mm median / "
                         f"{r['errors']['dist_err_mm_p95']:.1f} mm p95, "
                         f"{100 * r['errors']['wrong_object_rate']:.0f} % wrong object, "
                         f"{r['median']:.2f} ms per query"
                         + (f" (exact rays on the same grid: {rays['median']:.2f} ms, "
                            f"{rays['errors']['dist_err_mm_median']:.1f} mm)" if rays else ""))
    return ["**ID probe** — " + "; ".join(cells) + "."] if cells else []


def _gi_summary(rows, d=None) -> list[str]:
    """The default bake's errors and costs (``d``, a `BakeSettings`; default: the viewer's
    default quality), and a knee verdict along each of its three axes (rows that differ from
    the default in that parameter only)."""
    if d is None:
        from archwalk.bench.gi import default_settings

        d = default_settings()
    base = next((r for r in rows if (r.get("spacing_m"), r.get("rays_per_probe"),
                                     r.get("bounces")) == (d.spacing_m, d.rays_per_probe,
                                                           d.bounces)), None)
    if base is None:
        return []
    out = [f"**Bounce light** — default {base['setting']}: bake {base['median']:.1f} s, "
           f"{base['probes']} probes, {base['rays_per_s'] / 1e6:.2f} M rays/s; mean relative "
           f"error {base['errors']['mean_rel']:.3f} (p95 {base['errors']['p95_rel']:.3f}; the "
           f"reference's own median relative standard error "
           f"{base['reference_rel_stderr_median']:.3f}), leak ratio "
           f"{base['errors']['leak_ratio']:.4f}; lighting pass {base['lighting_ratio']:.2f}x "
           "the hemisphere ambient's."]
    axes = (("rays_per_probe", "rays", lambda r: r["rays_per_probe"]),
            ("bounces", "bounces", lambda r: r["bounces"]),
            ("spacing_m", "probes", lambda r: r["probes"]))    # smaller spacing = dearer
    for field, what, key in axes:
        others = [f for f, _, _ in axes if f != field]
        family = {key(r): (r["errors"]["mean_rel"], r["median"]) for r in rows
                  if all(r.get(f) == base.get(f) for f in others)}
        if len(family) > 1:
            out.append(f"{what.capitalize()}: " + knee_verdict(family, key(base), what))
    return [" ".join(out)]


def defaults_summary(results: dict) -> list[str]:
    """Sentences, computed from the rows, on where the current defaults sit on each curve."""
    from archwalk.render.options import RenderOptions

    o = RenderOptions()
    s = results["sections"]
    out = []
    if "ssao" in s:
        out += _ssao_summary(s["ssao"]["rows"], o)
    if "aa" in s:
        out += _aa_summary(s["aa"]["rows"])
    if "motion" in s:
        out += _motion_summary(s["motion"]["rows"], o)
    if "idbuffer" in s:
        out += _idbuffer_summary(s["idbuffer"]["rows"])
    if "raycast" in s:
        cells = []
        for r in s["raycast"]["rows"]:
            if r["setting"] == "archwalk BVH":
                tm = find_row(s["raycast"]["rows"], "trimesh ray_triangle", r["case"])
                cells.append(f"{r['case']}: {r['median']:.1f} µs per ray "
                             f"({r['ratio']:.1e}x brute force"
                             + (f", {tm['median'] / r['median']:.0f}x faster than trimesh"
                                if tm else "")
                             + f"), {r['batch_rays_per_s'] / 1e6:.2f} M rays/s batched, "
                             f"{int(r['errors']['leaks'])} leaks in {r['leak_rays']} aimed rays")
        if cells:
            out.append("**BVH** — " + "; ".join(cells) + ".")
    if "gi" in s:
        out += _gi_summary(s["gi"]["rows"])
    if "frame" in s:
        cells = []
        for case in dict.fromkeys(r["case"] for r in s["frame"]["rows"]):
            hi = find_row(s["frame"]["rows"], "preset high", case)
            idle = find_row(s["frame"]["rows"], "idle frame (present only)", case)
            if hi and idle:
                cells.append(f"{case}: high {hi['median']:.0f} ms "
                             f"({1000.0 / hi['median']:.1f} fps), idle {idle['median']:.2f} ms")
        if cells:
            out.append("**Frame** (preset high = the RenderOptions defaults) — "
                       + "; ".join(cells) + ".")
    return out


def markdown(results: dict, images: dict, md_dir: Path) -> str:
    """The whole report; ``images`` maps section -> PNG path, linked relative to ``md_dir``."""
    from archwalk.bench import SECTIONS

    m = results["machine"]
    from archwalk.bench import SECTIONS as ALL

    measured = "archwalk bench" + (" --quick" if results["quick"] else "")
    if set(results["sections"]) != set(ALL):
        measured += " --only " + ",".join(results["sections"])
    lines = ["# Benchmarks: run time against error", "",
             f"Measured with `{measured}` ({'quick' if results['quick'] else 'full'} run, "
             f"{sum(v['seconds'] for v in results['sections'].values()) / 60:.0f} min). "
             "Regenerate it with the first "
             "command below (measures everything again; `--quick` for a few-minute run), or "
             "re-write it from saved results with the second:", "",
             "<!-- not-run: the full benchmark takes tens of minutes -->", "```sh",
             "archwalk bench --md docs/benchmarks.md --plot docs/images --json bench.json",
             "archwalk bench --from-json bench.json --md docs/benchmarks.md --plot docs/images",
             "```", "",
             "## Machine", "",
             f"- CPU: {m['cpu']}, {m['cores']} cores; no GPU",
             f"- OpenGL: {m.get('gl_renderer', '-')}, {m.get('gl_version', '-')} (EGL, offscreen)",
             f"- Python {m['python']} on {m['platform']}",
             f"- load average (1/5/15 min) at the start: {m['load_average_1_5_15']}. The machine is "
             "shared and was busy with other work: absolute times are noisy (expect ±30 %); the "
             "ratios to a baseline measured in the same run are the numbers to compare.", "",
             "Every time is the median of repeated runs with its p25..p75 spread; *ratio* is that "
             "median over the *baseline* row's median from the same run. Errors are against the "
             "reference named in each section. Where settings are compared, their frames are "
             "measured round-robin, so that a change in the machine's load hits them alike. "
             "`--quick` uses smaller images, fewer reference rays and repeats and only the 50k "
             "mesh for ray casting; the full run takes tens of minutes here.", "",
             "The plots are drawn with Pillow (`archwalk/bench/plot.py`), which the viewer "
             "already depends on, instead of adding matplotlib for a scatter plot: time (log "
             "scale) against each section's main error, one line per case.", ""]
    for name in SECTIONS:
        if name not in results["sections"]:
            continue
        sec = results["sections"][name]
        lines += [f"## {name}: {TITLES[name]}", "", section_doc(name), "",
                  f"Reference: {sec['rows'][0]['reference'] if sec['rows'] else '-'}. "
                  f"Section time {sec['seconds']:.0f} s; load average after it "
                  f"{sec['load_average_after']}.", ""]
        lines += section_table(name, sec)
        lines += [""] + [f"- {n}" for n in sec["notes"]] + [""]
        if name in images:
            rel = os.path.relpath(images[name], md_dir)
            lines += [f"![{name}: time against error]({rel})", ""]
    lines += ["## Where the defaults sit (from the numbers above)", "",
              "Each curve's default (`RenderOptions`, = preset *high*) should sit at its knee: "
              f"the next dearer setting lowers the error by less than {100 * KNEE_GAIN:.0f} %, "
              f"the next cheaper one raises it by more. The verdicts below apply that rule to "
              "this run's numbers (errors this close to each other are within the noise of a "
              "few views, so read a verdict together with the spread of the times).", ""]
    lines += [f"- {s}" for s in defaults_summary(results)]
    from archwalk.bench.defaults_doc import how_chosen

    lines += [""] + how_chosen(results)
    lines += ["## Stress tests", "",
              "Numerical stress tests are pytest tests marked `stress`: "
              "`python -m pytest -m stress` runs them alone. Each reads "
              "`ARCHWALK_STRESS_SCALE` (default 1, the short form CI runs; "
              "`ARCHWALK_STRESS_SCALE=10` for a full run, e.g. 10^6 mouse deltas): "
              "tests/test_stress_raycast.py (1 mm walls from 1 km, grazing and in-plane rays), "
              "tests/test_stress_depth.py (depth across 0.3 m .. 5 km at offsets up to 1e6 m), "
              "tests/test_stress_controller.py (2 s hitches, mouse deltas), "
              "tests/test_stress_models.py (10 cm dollhouse and 2 km campus in mm and m), "
              "beside tests/test_raycast_watertight.py (offsets 0 .. 1e6 m, 10^6 aimed rays), "
              "tests/test_sun.py (midnight, poles, date line, leap years) and "
              "tests/test_pipeline_motion_blur.py (zero velocity at a 1e6 m origin)."]
    return "\n".join(lines) + "\n"

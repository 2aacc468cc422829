"""Text and markdown tables of `archwalk.bench.run_bench` results, and the data-driven
"defaults" paragraph of docs/benchmarks.md."""

from __future__ import annotations

import math
import os
from pathlib import Path

EXTRA_COLUMNS = {   # section: (row key, column title, format)
    "ssao": (("frame_ms", "frame ms", ".1f"),),
    "idbuffer": (("async_ms", "async ms/query", ".3f"),),
    "raycast": (("build_s", "build s", ".3f"), ("batch_rays_per_s", "batch rays/s", ".3g"),
                ("leak_rays", "leak rays", "d")),
}
TITLES = {
    "ssao": "SSAO against ray-traced AO",
    "aa": "Anti-aliasing: FXAA and 2x2 SSAA against 8x8 supersampling",
    "motion": "Motion blur: reprojection against 32-sub-frame accumulation",
    "idbuffer": "ID-buffer collision probe against exact ray casts",
    "raycast": "Ray casting: BVH against brute force, trimesh and Embree",
    "frame": "Whole frame per quality preset, and the idle frame",
}


def section_doc(name: str) -> str:
    """How section ``name`` measures and what its reference is: its module's docstring without
    the title line (for ``aa``/``motion`` the paragraph of that half)."""
    import importlib

    module = importlib.import_module(f"archwalk.bench.{'aa' if name == 'motion' else name}")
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


def _find(rows, setting, case_prefix=""):
    for r in rows:
        if r["setting"] == setting and r["case"].startswith(case_prefix):
            return r
    return None


def defaults_summary(results: dict) -> list[str]:
    """Sentences, computed from the rows, on where the current defaults sit on each curve."""
    from archwalk.render.options import RenderOptions

    o = RenderOptions()
    s = results["sections"]
    out = []
    if "ssao" in s:
        rows = [r for r in s["ssao"]["rows"] if r["case"].startswith("timed at 640x360")]
        d = _find(rows, f"{o.ssao_samples} samples, {'half' if o.ssao_half_res else 'full'} res, "
                        f"blur {'on' if o.ssao_blur else 'off'}")
        if d and rows:
            best = min(rows, key=lambda r: r["errors"]["mean_abs"])
            cheap = min(rows, key=lambda r: r["median"])
            out.append(
                f"**SSAO** default ({d['setting']}): mean error {d['errors']['mean_abs']:.3f}, "
                f"{d['median']:.1f} ms at 640x360 ({d['ratio']:.2f}x the G-buffer pass). Lowest "
                f"error measured: {best['setting']} {best['errors']['mean_abs']:.3f} at "
                f"{best['median']:.1f} ms; cheapest: {cheap['setting']} "
                f"{cheap['errors']['mean_abs']:.3f} at {cheap['median']:.1f} ms.")
    if "aa" in s:
        parts = []
        for case in dict.fromkeys(r["case"] for r in s["aa"]["rows"]):
            no, fx = (_find(s["aa"]["rows"], m, case) for m in ("no AA", "FXAA"))
            ss = _find(s["aa"]["rows"], "SSAA 2x2", case)
            if no and fx and ss:
                parts.append(f"{case}: edge error no AA {no['errors']['edge_err_levels']:.1f} / "
                             f"FXAA {fx['errors']['edge_err_levels']:.1f} / SSAA "
                             f"{ss['errors']['edge_err_levels']:.1f} levels, flat/textured "
                             f"{no['errors']['rest_err_levels']:.2f} / "
                             f"{fx['errors']['rest_err_levels']:.2f} / "
                             f"{ss['errors']['rest_err_levels']:.2f}, time x{fx['ratio']:.2f} "
                             f"(FXAA) and x{ss['ratio']:.2f} (SSAA)")
        if parts:
            out.append(f"**FXAA** (default {'on' if o.fxaa else 'off'}): " + "; ".join(parts) + ".")
    if "motion" in s:
        parts = []
        for case in dict.fromkeys(r["case"] for r in s["motion"]["rows"]):
            rows = [r for r in s["motion"]["rows"] if r["case"] == case]
            cells = ", ".join(f"{r.get('samples', 0) or 'sharp'}: "
                              f"{r['errors']['moving_err_levels']:.2f}" for r in rows)
            parts.append(f"{case} (error on moving pixels by samples) {cells}")
        out.append(f"**Motion blur** (off by default; {o.motion_blur_samples} samples when on): "
                   + "; ".join(parts) + ".")
    if "idbuffer" in s:
        cells = ", ".join(f"{r['resolution']}²: {r['errors']['dist_err_mm_median']:.1f} mm, "
                          f"{100 * r['errors']['wrong_object_rate']:.0f}% wrong, "
                          f"{r['median']:.2f} ms" for r in s["idbuffer"]["rows"]
                          if r["setting"].startswith("ID probe"))
        out.append(f"**ID probe**: {cells}.")
    if "raycast" in s:
        cells = []
        for r in s["raycast"]["rows"]:
            if r["setting"] == "archwalk BVH":
                cells.append(f"{r['case']}: {r['median']:.1f} µs/ray, {r['ratio']:.1e}x brute "
                             f"force, {r['errors']['leaks']} leaks of {r['leak_rays']}")
        out.append("**BVH**: " + "; ".join(cells) + ".")
    if "frame" in s:
        cells = []
        for case in dict.fromkeys(r["case"] for r in s["frame"]["rows"]):
            hi = _find(s["frame"]["rows"], "preset high", case)
            idle = _find(s["frame"]["rows"], "idle frame (present only)", case)
            if hi and idle:
                cells.append(f"{case}: high {hi['median']:.0f} ms, idle {idle['median']:.2f} ms")
        out.append("**Frame** (high = the defaults): " + "; ".join(cells) + ".")
    return out


def markdown(results: dict, images: dict, md_dir: Path) -> str:
    """The whole report; ``images`` maps section -> PNG path, linked relative to ``md_dir``."""
    from archwalk.bench import SECTIONS

    m = results["machine"]
    lines = ["# Benchmarks: run time against error", "",
             "Generated by `" + results.get("command", "archwalk bench") + "` "
             f"({'quick' if results['quick'] else 'full'} run). Regenerate with:", "",
             "    archwalk bench --md docs/benchmarks.md --plot docs/images", "",
             "## Machine", "",
             f"- CPU: {m['cpu']}, {m['cores']} cores; no GPU",
             f"- OpenGL: {m.get('gl_renderer', '-')}, {m.get('gl_version', '-')} (EGL, offscreen)",
             f"- Python {m['python']} on {m['platform']}",
             f"- load average (1/5/15 min) at the start: {m['load_average_1_5_15']}. The machine is "
             "shared and was busy with other work: absolute times are noisy (expect ±30 %); the "
             "ratios to a baseline measured in the same run are the numbers to compare.", "",
             "Every time is the median of repeated runs with its p25..p75 spread; *ratio* is that "
             "median over the *baseline* row's median from the same run. Errors are against the "
             "reference named in each section.", ""]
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
    lines += ["## Where the defaults sit (from the numbers above)", ""]
    lines += [f"- {s}" for s in defaults_summary(results)]
    return "\n".join(lines) + "\n"

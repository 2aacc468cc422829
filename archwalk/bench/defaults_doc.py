"""The "How the defaults were chosen" section of docs/benchmarks.md: each default of
`RenderOptions` (= preset *high*) and the preset table, with the numbers from a bench run that
they rest on (sections ssao, ssao-calibration, motion, frame)."""

from __future__ import annotations

import math

from archwalk.bench.rows import find_row, percent_change


def _calibration_lines(rows, o) -> list[str]:
    r0 = f"radius {o.ssao_radius_m:g} m"
    fam = {r["intensity"]: r for r in rows if r["case"] == f"{r0}, blur on"
           and r.get("intensity") is not None}
    if o.ssao_intensity not in fam:
        return []
    e = lambda k, key="mean_abs": fam[k]["errors"][key]      # noqa: E731
    cells = ", ".join(f"{k:g}: {e(k):.4f} / {e(k, 'p95'):.3f} / {e(k, 'edge_mean_abs'):.3f} "
                      f"(bias {e(k, 'bias'):+.3f})" for k in sorted(fam))
    best = min(fam, key=e)
    views = [k[:-9] for k in fam[best]["errors"] if k.endswith("_mean_abs") and k != "edge_mean_abs"]
    per_view = "; ".join(
        f"{v.replace('_', ' ')} lowest at {min(fam, key=lambda k: e(k, v + '_mean_abs')):g}"
        for v in views)
    out = [f"**SSAO calibration** (`ssao_intensity` {o.ssao_intensity:g}, `ssao_radius_m` "
           f"{o.ssao_radius_m:g}, `ssao_bias_m` {o.ssao_bias_m:g}; section ssao-calibration) — "
           f"at {o.ssao_samples} samples, half res, blur on, {r0}, mean / p95 / near-edge error "
           f"by intensity: {cells}. The mean error is lowest at {best:g}; per view: {per_view}. "
           f"{o.ssao_intensity:g} is the knee: "
           + (f"{min(k for k in fam if k > o.ssao_intensity):g} changes the mean error "
              f"{percent_change(e(min(k for k in fam if k > o.ssao_intensity)), e(o.ssao_intensity))} "
              "while the interior corner (the view with the most AO) gets worse"
              if any(k > o.ssao_intensity for k in fam) else "no larger intensity measured")
           + (f"; against it the old default 2 is at {percent_change(e(2.0), e(o.ssao_intensity))} mean "
              f"error and {percent_change(e(2.0, 'p95'), e(o.ssao_intensity, 'p95'))} p95 error"
              if 2.0 in fam else "") + "."]
    radii = []
    for r in rows:
        if r.get("intensity") == o.ssao_intensity and r["blur"] is True:
            off = next((x for x in rows if x.get("intensity") is None
                        and x["radius_m"] == r["radius_m"]), None)
            if off:
                radii.append(f"{r['radius_m']:g} m removes "
                             f"{100 * (1 - r['errors']['mean_abs'] / off['errors']['mean_abs']):.0f} %"
                             f" ({off['errors']['mean_abs']:.4f} -> {r['errors']['mean_abs']:.4f})")
    if radii:
        out.append("Radius: each radius has its own reference, so the radii are compared by how "
                   "much of their own no-SSAO error the intensity removes: " + ", ".join(radii)
                   + f" — the default {o.ssao_radius_m:g} m is kept (it is also the scale of "
                   "the creases one notices at walking distance).")
    return out


def _blur_lines(ssao_rows, cal_rows, o) -> list[str]:
    r0 = f"radius {o.ssao_radius_m:g} m"
    on = next((r for r in cal_rows if r["case"] == f"{r0}, blur on"
               and r.get("intensity") == o.ssao_intensity), None)
    off = next((r for r in cal_rows if r["case"] == f"{r0}, blur off"
                and r.get("intensity") == o.ssao_intensity), None)
    times = {}
    for r in ssao_rows:
        if r.get("samples") == o.ssao_samples and r.get("half_res") and r["case"].startswith("timed"):
            times.setdefault(r["case"][9:], {})[r["blur"]] = r["median"]
    if not (on and off):
        return []
    t = "; ".join(f"{size}: {v[True]:.1f} ms on, {v[False]:.1f} ms off" for size, v in times.items()
                  if True in v and False in v)
    return [f"**SSAO blur** (on) — at half res, {o.ssao_samples} samples, intensity "
            f"{o.ssao_intensity:g}: mean error {on['errors']['mean_abs']:.4f} with the 4x4 blur, "
            f"{off['errors']['mean_abs']:.4f} without ({percent_change(off['errors']['mean_abs'], on['errors']['mean_abs'])}); "
            f"p95 {on['errors']['p95']:.3f} against {off['errors']['p95']:.3f}. SSAO + blur "
            f"time: {t}. At the old intensity 2 blur-off was ~4 % more accurate (the run "
            "before this change); with the "
            "calibrated, darker AO the noise is larger and the blur wins on error as well. And "
            "without it the 4x4 rotation tile shows as a regular dither on every wall-floor crease "
            "(see the picture below: interior corner, `ao` AOV, blur on above, off below), which "
            "no error number captures; so blur stays on in every preset."]


def _motion_lines(rows, o) -> list[str]:
    parts = []
    for case in dict.fromkeys(r["case"] for r in rows):
        fam = {r["samples"]: r for r in rows if r["case"] == case and r.get("samples")}
        d = o.motion_blur_samples
        if d not in fam:
            continue
        e = lambda n: fam[n]["errors"]["moving_err_levels"]     # noqa: E731
        cmp_ = ", ".join(f"{n}: {e(n):.2f} ({percent_change(e(n), e(d))})" for n in sorted(fam) if n != d)
        parts.append(f"{case}: {d} samples {e(d):.2f} levels on moving pixels, blur pass "
                     f"{fam[d].get('pass_ms', math.nan):.1f} ms; {cmp_}")
    if not parts:
        return []
    return [f"**Motion blur samples** ({o.motion_blur_samples}, was 20) — " + "; ".join(parts)
            + ". 16 is the fewest samples within a few % of 32 in both the turn and the walk; "
            "8 is far worse in the turn (long blur paths show the taps), so 16 is the knee."]


def _preset_lines(frame_rows, ssao_rows) -> list[str]:
    from archwalk.render.presets import PRESETS

    cells = []
    for case in dict.fromkeys(r["case"] for r in frame_rows):
        hi = find_row(frame_rows, "preset high", case)
        if not hi:
            continue
        t = ", ".join(f"{p} {r['median']:.0f} ms ({r['median'] / hi['median']:.2f}x)"
                      for p in PRESETS for r in [find_row(frame_rows, f"preset {p}", case)] if r)
        cells.append(f"{case}: {t}")
    table = "; ".join(f"{p}: " + ", ".join(f"{k}={v}" for k, v in vals.items())
                      for p, vals in PRESETS.items())
    last = ssao_rows[-1]["case"] if ssao_rows else ""
    fam = {(r["samples"], r["half_res"]): r for r in ssao_rows if r["case"] == last
           and r.get("samples") is not None and r["blur"]}
    ssao = ""
    if {(4, True), (8, True), (16, True), (16, False)} <= set(fam):
        e = lambda k: fam[k]["errors"]["mean_abs"]          # noqa: E731
        t = lambda k: fam[k]["median"]                      # noqa: E731
        edge = lambda k: fam[k]["errors"]["edge_mean_abs"]  # noqa: E731
        ssao = (f" SSAO ({last[9:]}, blur on): 8 samples half res {percent_change(e((8, True)), e((16, True)))}"
                f" mean error against 16 for {t((8, True)) / t((16, True)):.2f}x the SSAO time (4 "
                f"samples: {percent_change(e((4, True)), e((16, True)))} for {t((4, True)) / t((16, True)):.2f}x),"
                " so low and medium take 8; high the knee, 16; ultra the one setting that improves"
                f" on it, full resolution: near-edge error {percent_change(edge((16, False)), edge((16, True)))}"
                f", mean {percent_change(e((16, False)), e((16, True)))}, for {t((16, False)) / t((16, True)):.1f}x "
                "the SSAO time (32 and 64 samples are not more accurate once the intensity is "
                "calibrated at 16).")
    return [f"**Presets** — {table}. Whole-frame time per preset (ratio to high): "
            + "; ".join(cells) + "." + ssao + " Medium saves only a few % of the frame against "
            "high (FXAA and the shadow map cost little once the map is cached) for its higher "
            "SSAO error; that small step is why high, not medium, is the default; low drops FXAA "
            "and halves the shadow map for ~20 % of the frame; ultra pays ~30 % more for "
            "full-resolution SSAO and a 4096² shadow map."] if cells else []


def _defaults_line(o) -> str:
    """The defaults the section is about, from ``o`` (`RenderOptions()`): never written twice."""
    on_off = lambda flag: "on" if flag else "off"                 # noqa: E731
    return (f"The defaults (`RenderOptions`, = preset *high*): SSAO {o.ssao_samples} samples, "
            f"{'half' if o.ssao_half_res else 'full'} resolution, blur {on_off(o.ssao_blur)}, "
            f"intensity {o.ssao_intensity:g}, radius {o.ssao_radius_m:g} m, depth bias "
            f"{o.ssao_bias_m:g} m; FXAA {on_off(o.fxaa)}; motion blur {on_off(o.motion_blur)}, "
            f"{o.motion_blur_samples} samples when on.")


def how_chosen(results: dict) -> list[str]:
    """The "How the defaults were chosen" section: the chosen defaults and the numbers behind
    each, computed from ``results`` (empty where a section was not run)."""
    from archwalk.render.options import RenderOptions

    o = RenderOptions()
    s = results["sections"]
    get = lambda n: s[n]["rows"] if n in s else []            # noqa: E731
    loads = ", ".join(f"{n} {v['load_average_after']}" for n, v in s.items())
    body = (_calibration_lines(get("ssao-calibration"), o)
            + _blur_lines(get("ssao"), get("ssao-calibration"), o)
            + _motion_lines(get("motion"), o) + _preset_lines(get("frame"), get("ssao")))
    if not body:
        return []
    return (["## How the defaults were chosen", "",
             "Measured on this shared machine while other work ran: load average (1/5/15 min) "
             f"{results['machine'].get('load_average_1_5_15')} at the start, after each section "
             f"{loads}. The errors do not depend on the load; the times do (±30 %), so compare "
             "times only within a section. Regenerate the numbers with the first command at the "
             "top (all sections), or only the ones the defaults rest on with:", "",
             "<!-- not-run: takes several minutes -->", "```sh",
             "archwalk bench --only ssao,ssao-calibration,motion,frame --json defaults.json "
             "--md defaults.md --plot defaults_plots",
             "PYTHONPATH=. python -m archwalk.bench.ssao_calibration --png /tmp/ao  "
             "# AO pictures (its ssao_blur_on_off.png is docs/images/ssao_blur_on_off.png); "
             "other grids: --radii, --intensities, --biases",
             "```", "", _defaults_line(o), ""]
            + [f"- {line}" for line in body]
            + ["", "![SSAO blur on (top) and off (bottom), interior corner, ao AOV]"
               "(images/ssao_blur_on_off.png)", ""])

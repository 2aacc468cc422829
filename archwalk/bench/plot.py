"""PNG plots of time against error, one per section, drawn with Pillow (no matplotlib: the
viewer already depends on Pillow, and a scatter plot with log-scaled time needs only lines,
dots and text)."""

from __future__ import annotations

import math
from pathlib import Path

PRIMARY_ERROR = {   # section: (error key, axis title)
    "ssao": ("mean_abs", "mean |AO - ray-traced AO|"),
    "ssao-calibration": ("mean_abs", "mean |AO - ray-traced AO|"),
    "aa": ("edge_err_levels", "edge error (8-bit levels) vs 8x8 SSAA"),
    "motion": ("moving_err_levels", "error on moving pixels (levels) vs accumulation"),
    "idbuffer": ("dist_err_mm_median", "median distance error (mm) vs 512² rays"),
    "raycast": ("leaks", "leaked rays (% of the rays aimed at vertices and edges)"),
    "frame": (None, "frame time (ms)"),
    "gi": ("mean_rel", "mean relative error vs the path tracer"),
}
X_TITLES = {"ssao": "SSAO + blur pass time", "aa": "time per frame", "motion": "time per frame",
            "idbuffer": "time per query", "raycast": "time per single-ray query",
            "frame": "time per frame", "gi": "bake time"}
COLOURS = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
           (140, 86, 75), (227, 119, 194), (127, 127, 127)]
W, H = 900, 560
LEFT, RIGHT, TOP, BOTTOM = 80, 260, 40, 60


def _ticks(lo: float, hi: float, log: bool) -> list[float]:
    """Tick values; for a log axis ``lo``/``hi`` are log10 and the ticks 1-2-5 per decade."""
    if log:
        steps = (1, 1.5, 2, 3, 5, 7) if hi - lo < 1.2 else (1, 2, 5) if hi - lo < 3 else (1,)
        return [m * 10.0 ** k for k in range(math.floor(lo), math.ceil(hi) + 1) for m in steps]
    step = 10 ** math.floor(math.log10(max(hi - lo, 1e-12)))
    for m in (1, 2, 5, 10):
        if (hi - lo) / (step * m) <= 6:
            step *= m
            break
    start = math.floor(lo / step) * step
    return [start + i * step for i in range(int((hi - start) / step) + 2)]


def _latin1(text: str) -> str:
    """Pillow's built-in bitmap font has Latin-1 glyphs only."""
    text = text.replace("²", "^2").replace("—", "-").replace("µ", "u")
    return text.encode("latin-1", "replace").decode("latin-1")


def scatter(path: Path, title: str, x_title: str, y_title: str, series: dict,
            x_log: bool = True) -> None:
    """``series``: {label: [(x, y, point_label), ...]}; a series' points joined by lines in
    their order (the order of the setting: samples, probe size, mesh size)."""
    from PIL import Image, ImageDraw, ImageFont

    font = ImageFont.load_default()
    img = Image.new("RGB", (W, H), "white")
    g = ImageDraw.Draw(img)
    title, x_title, y_title = _latin1(title), _latin1(x_title), _latin1(y_title)
    series = {_latin1(k): [(x, y, _latin1(t)) for x, y, t in v] for k, v in series.items()}
    pts = [(x, y) for s in series.values() for x, y, _ in s
           if x is not None and y is not None and math.isfinite(x) and math.isfinite(y)
           and (x > 0 or not x_log)]
    if not pts:
        g.text((LEFT, TOP), f"{title}: nothing to plot", fill="black", font=font)
        img.save(path)
        return
    fx = (lambda v: math.log10(v)) if x_log else (lambda v: v)
    xs, ys = [fx(x) for x, _ in pts], [y for _, y in pts]
    x0, x1 = min(xs), max(xs)
    if x1 - x0 < 1e-9:
        x0, x1 = x0 - 0.5, x1 + 0.5
    pad = 0.05 * (x1 - x0)
    x0, x1 = x0 - pad, x1 + pad
    y0, y1 = min(0.0, min(ys)), max(ys) * 1.08 or 1.0
    px = lambda v: LEFT + (fx(v) - x0) / (x1 - x0) * (W - LEFT - RIGHT)   # noqa: E731
    py = lambda v: H - BOTTOM - (v - y0) / (y1 - y0) * (H - TOP - BOTTOM)  # noqa: E731
    g.rectangle([LEFT, TOP, W - RIGHT, H - BOTTOM], outline="black")
    for t in _ticks(x0, x1, x_log):
        v = fx(t)
        if x0 <= v <= x1:
            x = LEFT + (v - x0) / (x1 - x0) * (W - LEFT - RIGHT)
            g.line([x, H - BOTTOM, x, TOP], fill=(225, 225, 225))
            g.text((x - 12, H - BOTTOM + 6), f"{t:g}", fill="black", font=font)
    for t in _ticks(y0, y1, False):
        if y0 <= t <= y1:
            y = py(t)
            g.line([LEFT, y, W - RIGHT, y], fill=(225, 225, 225))
            g.text((8, y - 6), f"{t:.3g}", fill="black", font=font)
    g.text((LEFT, 12), title, fill="black", font=font)
    g.text(((W - RIGHT + LEFT) // 2 - 80, H - 28), x_title + (" (log scale)" if x_log else ""),
           fill="black", font=font)
    g.text((8, TOP - 16), y_title, fill="black", font=font)
    for k, (label, points) in enumerate(series.items()):
        colour = COLOURS[k % len(COLOURS)]
        good = [(px(x), py(y), t) for x, y, t in points
                if x is not None and y is not None and math.isfinite(x) and math.isfinite(y)
                and (x > 0 or not x_log)]
        if len(good) > 1:
            g.line([(x, y) for x, y, _ in good], fill=colour, width=1)
        for x, y, t in good:
            g.ellipse([x - 3.5, y - 3.5, x + 3.5, y + 3.5], fill=colour)
            g.text((x + 5, y - 12), t, fill=colour, font=font)
        ly = TOP + 14 * k
        g.rectangle([W - RIGHT + 12, ly + 2, W - RIGHT + 20, ly + 10], fill=colour)
        g.text((W - RIGHT + 26, ly), label[:38], fill="black", font=font)
    img.save(path)


def _short(setting: str) -> str:
    return (setting.replace(" samples", "").replace(", half res", "h").replace(", full res", "f")
            .replace(", blur on", "+b").replace(", blur off", "").replace("reprojection ", "")
            .replace("preset ", "").replace(" (sync)", "").replace("ID probe ", ""))


def plot_results(results: dict, out_dir: Path) -> dict:
    """Write ``bench_<section>.png`` into ``out_dir`` for every section; returns {section: path}."""
    out = {}
    for name, sec in results["sections"].items():
        rows = sec["rows"]
        if not rows:
            continue
        key, y_title = PRIMARY_ERROR.get(name, (None, "time"))
        series: dict[str, list] = {}
        path = Path(out_dir) / f"bench_{name}.png"
        if name == "ssao-calibration":     # no time: error against intensity per radius/blur
            for r in rows:
                if r.get("intensity") is not None:
                    series.setdefault(r["case"], []).append(
                        (r["intensity"], r["errors"].get(key), f"{r['intensity']:g}"))
            scatter(path, f"{name}: error against SSAO intensity", "ssao_intensity", y_title,
                    series, x_log=False)
        elif key is None:    # timing only: time per setting, one line per case
            settings = list(dict.fromkeys(r["setting"] for r in rows))
            for r in rows:
                series.setdefault(r["case"], []).append(
                    (settings.index(r["setting"]) + 1, r["median"], _short(r["setting"])))
            scatter(path, f"{name}: time per setting", "setting (order of the table)", y_title,
                    series, x_log=False)
        else:
            cases = list(dict.fromkeys(r["case"] for r in rows))
            for r in rows:
                if name == "raycast":          # one line per method across mesh sizes
                    label, point = r["setting"], r["case"].replace("sphere ", "")
                elif name == "idbuffer":       # one line per method across probe sizes
                    label = "exact rays" if r["setting"].startswith("exact") else "ID probe (sync)"
                    point = r["case"]
                elif name == "ssao":           # one line per resolution and blur
                    if r.get("samples") is None or r["case"] != cases[0]:
                        continue               # the first timing size only; no "off" row
                    label = (f"{'half' if r['half_res'] else 'full'} res, blur "
                             f"{'on' if r['blur'] else 'off'} ({r['case'][9:]})")
                    point = str(r["samples"])
                else:
                    label, point = r["case"], _short(r["setting"])
                y = r["errors"].get(key)
                if name == "raycast" and y is not None:     # counts of unequal ray numbers
                    y = 100.0 * y / max(1, r.get("leak_rays", 1))
                series.setdefault(label, []).append((r["median"], y, point))
            scatter(path, f"{name}: time against error", f"{X_TITLES[name]} ({rows[0]['unit']})",
                    y_title, series)
        out[name] = path
    return out

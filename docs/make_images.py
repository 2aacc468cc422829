"""Regenerate the documentation's pictures and generated sections from the code.

    PYTHONPATH=. python docs/make_images.py [--size 480x270] [--sections-only]
                                            [--plots-from DIR | --run-benchmarks DIR]

What it writes (all from the project's own offscreen renderer, EGL, no display needed):

* ``docs/images/aov_<name>.png`` — each AOV that ``archwalk render --aov`` offers, rendered by
  that very command (``python -m archwalk render assets/house.glb ... --aov <name>``) from the
  same 3/4 view of the sample house.  16-bit AOVs are mapped to 8 bits for viewing: depth as
  grey (near = light, 0..40 m), id as one colour per object (a fixed hash).  ``aov_ao.png``
  too when the renderer has an ``ao`` output (read through `Renderer.read_aov`).
* ``docs/images/effect_<name>.png`` — before | after pairs, side by side, for each effect the
  renderer has: the effect's option off (left) and at its default (right).  An effect is
  included only if its option exists in `RenderOptions` *and* turning it off changes the
  image (so a switch that is not wired yet produces no picture).  FXAA is shown as a 4x
  enlarged crop, motion blur between two camera poses 0.25 m and 6 degrees apart.
* ``docs/images/pass_times.png`` — per-pass milliseconds of one profiled frame at two sizes.
* ``docs/images/plot_idprobe.png``, ``plot_ssao.png`` — time/error plots, with
  ``--plots-from DIR`` from the saved output of benchmarks/bench_idprobe.py and bench_ssao.py
  (``--run-benchmarks DIR`` runs them first; minutes);
* ``docs/images/panel.png`` — the real viewer window with the panel, under xvfb-run (taken by
  ``benchmarks/bench_window.py --screenshots``; skipped where xvfb-run is missing).
* the block between ``<!-- generated:framegraph -->`` markers in docs/architecture.md: the
  passes in execution order with what they read and write, from the frame graph itself;
* the blocks between ``<!-- generated:settings -->`` and ``<!-- generated:presets -->``
  markers in docs/user-guide.md: every settings field with its default, range, flag and help
  (its declaration, `archwalk.options_schema`), and the quality presets of archwalk/render/presets.py.

Deterministic apart from llvmpipe's rounding; keep docs/images under 2 MB (tests/test_docs.py
checks it).  ``--sections-only`` regenerates the two text blocks and no pictures.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DOCS = REPO / "docs"
IMAGES = DOCS / "images"
HOUSE = REPO / "assets" / "house.glb"
sys.path.insert(0, str(REPO))

# Views of the sample house (file frame, metres): a 3/4 view from the south-east, and the
# living room's south-west corner with its south window and the sun coming in.
VIEW_EXTERIOR = ((13.0, 4.5, 16.0), (0.0, 2.2, 0.0))
VIEW_INTERIOR = ((-1.3, 1.6, 0.6), (-5.2, 0.4, 4.2))


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO)] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    return env


def _vec(v) -> str:
    return ",".join(f"{c:g}" for c in v)


def _save(img: np.ndarray, name: str) -> Path:
    from PIL import Image

    IMAGES.mkdir(parents=True, exist_ok=True)
    path = IMAGES / name
    Image.fromarray(np.ascontiguousarray(img)).save(path, optimize=True)
    print(f"wrote {path.relative_to(REPO)} ({path.stat().st_size // 1024} KB)")
    return path


# -- AOVs through the CLI ------------------------------------------------------------------
def _depth_view(mm: np.ndarray) -> np.ndarray:
    m = mm.astype(np.float64) / 1000.0
    grey = np.where(mm > 0, 255.0 * (1.0 - np.clip(m / 40.0, 0.0, 1.0)) ** 1.5, 0.0)
    return np.repeat(grey.astype(np.uint8)[..., None], 3, axis=2)


def _id_view(ids: np.ndarray) -> np.ndarray:
    v = ids.astype(np.uint64)
    h = (v * np.uint64(2654435761)) & np.uint64(0xFFFFFF)
    rgb = np.stack([(h >> np.uint64(s)) & np.uint64(255) for s in (16, 8, 0)], axis=-1)
    rgb = (64 + rgb.astype(np.float64) * 0.75).astype(np.uint8)
    rgb[ids == 0] = 0
    return rgb


def _irradiance_view(path: Path) -> np.ndarray:
    """The three float32 pages of an irradiance TIFF as 8-bit sRGB, E / (1 + E) so that the
    sunlit ground (well above 1) and the shaded interior (well below) both stay readable."""
    from PIL import Image, ImageSequence

    with Image.open(path) as im:
        rgb = np.stack([np.asarray(page, np.float64) for page in ImageSequence.Iterator(im)], -1)
    mapped = np.clip(rgb / (1.0 + rgb), 0.0, 1.0) ** (1.0 / 2.2)
    return (255.0 * mapped + 0.5).astype(np.uint8)


def make_aovs(size: str) -> list[str]:
    from PIL import Image

    from archwalk.commands.render import AOV_CHOICES

    eye, target = VIEW_EXTERIOR
    made = []
    with tempfile.TemporaryDirectory() as tmp:
        for aov in AOV_CHOICES:
            # irradiance is float32 only, and shown baked (--gi) rather than the hemisphere's
            out = Path(tmp) / (f"{aov}.tif" if aov == "irradiance" else f"{aov}.png")
            cmd = [sys.executable, "-m", "archwalk", "render", str(HOUSE), "-o", str(out),
                   "--size", size, "--eye", _vec(eye), "--target", _vec(target), "--aov", aov]
            if aov == "irradiance":
                cmd.append("--gi")
            subprocess.run(cmd, check=True, env=_env(), capture_output=True)
            if aov == "irradiance":
                data = _irradiance_view(out)
            else:
                data = np.asarray(Image.open(out))
            if aov == "depth":
                data = _depth_view(data)
            elif aov == "id":
                data = _id_view(data)
            _save(data, f"aov_{aov}.png")
            made.append(aov)
    return made


# -- in-process renders ----------------------------------------------------------------------
class Session:
    """One EGL context and the sample house, for renders with chosen options."""

    def __init__(self):
        from archwalk.loaders import load_scene
        from archwalk.loaders.options import LoadOptions
        from archwalk.render.context import create_offscreen_context

        self.ctx = create_offscreen_context()
        self.scene = load_scene(HOUSE, LoadOptions(use_cache=False))

    def camera(self, view, fov=60.0, dx=(0.0, 0.0, 0.0), dyaw=0.0):
        from archwalk.camera import Camera
        from archwalk.views import far_plane_for

        eye, target = view
        cam = Camera.look_at(np.add(eye, dx), target, fov_y_deg=fov)
        cam.yaw_deg += dyaw
        cam.far_m = far_plane_for(self.scene, cam)
        return cam

    def renderer(self, **options):
        from archwalk.render.options import RenderOptions
        from archwalk.render.renderer import Renderer

        known = {f.name for f in dataclasses.fields(RenderOptions)}
        r = Renderer(self.ctx, RenderOptions(**{k: v for k, v in options.items() if k in known}))
        r.set_scene(self.scene)
        return r

    def render(self, view, size, aov="beauty", cameras=None, **options) -> np.ndarray:
        r = self.renderer(**options)
        try:
            for cam in (cameras or [self.camera(view)]):
                r.render(cam, size, output=aov)
            return r.read_aov(aov)
        finally:
            r.release()

    def release(self):
        self.ctx.release()


def _pair(left: np.ndarray, right: np.ndarray) -> np.ndarray:
    gap = np.full((left.shape[0], 6, 3), 255, np.uint8)
    return np.concatenate([left, gap, right], axis=1)


def _crop_zoom(img: np.ndarray, x: int, y: int, w: int, h: int, k: int) -> np.ndarray:
    return np.repeat(np.repeat(img[y:y + h, x:x + w], k, axis=0), k, axis=1)


def make_effects(session: Session, w: int, h: int) -> list[str]:
    from archwalk.render.options import RenderOptions

    fields = {f.name for f in dataclasses.fields(RenderOptions)}
    made = []
    size = (w, h)
    candidates = [("ssao", VIEW_INTERIOR), ("shadows", VIEW_EXTERIOR)]
    for name, view in candidates:
        if name not in fields:
            print(f"skipped effect_{name}: RenderOptions has no {name!r}")
            continue
        off = session.render(view, size, **{name: False})
        on = session.render(view, size)
        if np.array_equal(off, on):
            print(f"skipped effect_{name}: turning it off does not change the image")
            continue
        _save(_pair(off, on), f"effect_{name}.png")
        made.append(name)
    if "fxaa" in fields:
        cw, ch = w // 4, h // 4
        off = session.render(VIEW_EXTERIOR, size, fxaa=False)
        on = session.render(VIEW_EXTERIOR, size)
        if np.array_equal(off, on):
            print("skipped effect_fxaa: turning it off does not change the image")
        else:
            # the roof's edge against the sky and the gable: long, nearly straight edges
            x, y = int(w * 0.52), int(h * 0.17)
            _save(_pair(_crop_zoom(off, x, y, cw, ch, 3), _crop_zoom(on, x, y, cw, ch, 3)),
                  "effect_fxaa.png")
            made.append("fxaa")
    if "motion_blur" in fields:
        cams = [session.camera(VIEW_INTERIOR, dx=(0.25, 0.0, 0.0), dyaw=6.0),
                session.camera(VIEW_INTERIOR)]
        off = session.render(VIEW_INTERIOR, size, cameras=cams, motion_blur=False)
        on = session.render(VIEW_INTERIOR, size, cameras=cams, motion_blur=True)
        if np.array_equal(off, on):
            print("skipped effect_motion_blur: turning it on does not change the image")
        else:
            _save(_pair(off, on), "effect_motion_blur.png")
            made.append("motion_blur")
    return made


def make_ao_aov(session: Session, w: int, h: int) -> bool:
    from archwalk.render import renderer as renderer_mod

    from archwalk.commands.render import AOV_CHOICES

    if "ao" in AOV_CHOICES or "ao" not in getattr(renderer_mod, "AOVS", ()):
        return False          # made by the CLI already, or there is no AO
    ao = session.render(VIEW_EXTERIOR, (w, h), aov="ao")
    grey = np.clip(np.asarray(ao, np.float64) * 255.0, 0, 255).astype(np.uint8)
    _save(np.repeat(grey[..., None], 3, axis=2), "aov_ao.png")
    return True


# -- the panel, from the real window ---------------------------------------------------------
def make_panel_shot() -> bool:
    """docs/images/panel.png: the viewer window (1024x640) with the File, Sun and Stats sections
    open, taken by benchmarks/bench_window.py under xvfb-run (skipped without xvfb-run)."""
    import shutil

    if shutil.which("xvfb-run") is None:
        print("skipped panel.png: xvfb-run is not installed")
        return False
    with tempfile.TemporaryDirectory() as tmp:
        env = _env()
        env["ARCHWALK_CONFIG_DIR"] = str(Path(tmp) / "config")   # defaults, not your settings
        cmd = ["xvfb-run", "-a", "-s", "-screen 0 1280x800x24", sys.executable,
               str(REPO / "benchmarks" / "bench_window.py"), "--size", "1024x640",
               "--frames", "5", "--screenshots", tmp]
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
        shot = Path(tmp) / "screenshot-panel.png"
        if proc.returncode != 0 or not shot.is_file():
            print(f"skipped panel.png: bench_window.py failed ({proc.stderr.strip()[-300:]})")
            return False
        from PIL import Image

        _save(np.asarray(Image.open(shot).convert("RGB")), "panel.png")
    return True


# -- a bar chart of pass times (PIL only) ----------------------------------------------------
def make_pass_times(session: Session) -> None:
    from PIL import Image, ImageDraw

    rows = {}
    for size in ((640, 360), (1280, 720)):
        r = session.renderer()
        try:
            cam = session.camera(VIEW_EXTERIOR)
            first = r.render(cam, size, profile=True)  # warm-up: shader JIT, the shadow map
            best = None
            for _ in range(3):
                stats = r.render(session.camera(VIEW_EXTERIOR, dx=(0.0, 0.0, 1e-3 * _)), size,
                                 profile=True)
                best = stats.pass_ms if best is None else {k: min(v, best.get(k, v))
                                                           for k, v in stats.pass_ms.items()}
            if "shadow_map" in first.pass_ms:       # drawn once, then cached
                best = {"shadow_map": first.pass_ms["shadow_map"], **best}
            rows[f"{size[0]}x{size[1]}"] = best
        finally:
            r.release()
    names = list(dict.fromkeys(n for ms in rows.values() for n in ms))
    W, bar_h, left = 640, 14, 110
    H = 30 + len(names) * (len(rows) * bar_h + 8) + 20
    img = Image.new("RGB", (W, H), "white")
    d = ImageDraw.Draw(img)
    top = max(max(ms.values()) for ms in rows.values())
    scale = (W - left - 70) / max(top, 1e-6)
    colours = [(70, 110, 180), (220, 130, 50)]
    d.text((left, 6), "per-pass ms (best of 3; shadow_map: its one uncached draw), sample house, llvmpipe  "
           + "  ".join(f"[{i}] {k}" for i, k in enumerate(rows)), fill="black")
    y = 28
    for n in names:
        d.text((6, y + 4), n, fill="black")
        for i, (label, ms) in enumerate(rows.items()):
            v = ms.get(n)
            if v is not None:
                d.rectangle([left, y, left + max(1, int(v * scale)), y + bar_h - 3], fill=colours[i])
                d.text((left + int(v * scale) + 4, y), f"{v:.1f}", fill="black")
            y += bar_h
        y += 8
    IMAGES.mkdir(parents=True, exist_ok=True)
    img.save(IMAGES / "pass_times.png", optimize=True)
    print("wrote docs/images/pass_times.png;", {k: {n: round(v, 1) for n, v in ms.items()}
                                                 for k, ms in rows.items()})


# -- time/error plots from the benchmarks' output -------------------------------------------
BENCH_RUNS = {
    "idprobe.txt": ["bench_idprobe.py", "--poses", "15"],
    "ssao.txt": ["bench_ssao.py", "--rays", "64", "--repeats", "3"],
}


def run_benchmarks(out_dir: Path) -> None:
    """Run the benchmarks the plots need (minutes), writing their output into ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    for name, cmd in BENCH_RUNS.items():
        print(f"running benchmarks/{cmd[0]} ...")
        proc = subprocess.run([sys.executable, str(REPO / "benchmarks" / cmd[0])] + cmd[1:],
                              env=_env(), capture_output=True, text=True, timeout=1200)
        (out_dir / name).write_text(proc.stdout, encoding="utf-8")


def parse_idprobe(text: str) -> dict[int, dict[str, float]]:
    """resolution -> sampling error median/p95 (mm), async and CPU-ray ms."""
    out = {}
    for line in text.splitlines():
        m = re.match(r"\s*(\d+)²\s+([\d.]+) / ([\d.]+)\s+([\d.]+) / ([\d.]+) / ([\d.]+)\s+"
                     r"([\d.]+) / ([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)", line)
        if m:
            v = [float(x) for x in m.groups()]
            out[int(v[0])] = {"sampling_med": v[3], "sampling_p95": v[4], "sync_ms": v[8],
                              "async_ms": v[9], "rays_ms": v[10]}
    return out


def parse_ssao(text: str):
    """({(samples, res, blur): corner mean error}, {(size, samples, res, blur): ssao+blur ms})."""
    err, cost = {}, {}
    for line in text.splitlines():
        m = re.match(r"\s*(\d+) (full|half)\s+(on|off) \|\s+([\d.]+)", line)
        if m:
            err[(int(m.group(1)), m.group(2), m.group(3))] = float(m.group(4))
        m = re.match(r"\s*(\d+x\d+)\s+(\d+) (full|half)\s+(on|off) \|\s+[\d.]+\s+[\d.]+\s+"
                     r"[\d.]+\s+([\d.]+)", line)
        if m:
            cost[(m.group(1), int(m.group(2)), m.group(3), m.group(4))] = float(m.group(5))
    return err, cost


def line_plot(path: Path, title: str, xs: list, xlabel: str, left: list, left_label: str,
              right: list, right_label: str) -> None:
    """A small two-axis line plot with PIL: ``left``/``right`` are [(label, ys)], x on a log2
    scale (sample counts, resolutions)."""
    from PIL import Image, ImageDraw

    W, H, L, R, T, B = 640, 300, 60, 60, 40, 50
    img = Image.new("RGB", (W, H), "white")
    d = ImageDraw.Draw(img)
    d.text((L, 10), title, fill="black")
    lx = [np.log2(x) for x in xs]
    px = lambda x: L + (np.log2(x) - min(lx)) / max(max(lx) - min(lx), 1e-9) * (W - L - R)  # noqa: E731
    d.rectangle([L, T, W - R, H - B], outline=(120, 120, 120))
    for x in xs:
        d.line([px(x), H - B, px(x), H - B + 4], fill="black")
        d.text((px(x) - 8, H - B + 6), str(x), fill="black")
    d.text(((W - L - R) // 2, H - 18), xlabel, fill="black")

    def axis(series, side, colours, label):
        top = max(max(ys) for _, ys in series) * 1.1 or 1.0
        py = lambda y: H - B - y / top * (H - B - T)  # noqa: E731
        for k in range(5):
            y = top * k / 4
            xpos = L - 44 if side == "left" else W - R + 6
            d.text((xpos, py(y) - 6), f"{y:.3g}", fill="black")
        d.text((4 if side == "left" else W - R - 10, T - 16), label, fill=colours[0])
        for (name, ys), colour in zip(series, colours):
            pts = [(px(x), py(y)) for x, y in zip(xs, ys)]
            d.line(pts, fill=colour, width=2)
            for p in pts:
                d.ellipse([p[0] - 3, p[1] - 3, p[0] + 3, p[1] + 3], fill=colour)
            legend.append((f"{name} ({label})", colour))

    legend: list = []
    axis(left, "left", [(40, 90, 200), (110, 170, 240)], left_label)
    axis(right, "right", [(220, 110, 40), (240, 180, 100)], right_label)
    x = L + 6
    for text, colour in legend:          # a legend inside the plot's top edge
        d.line([x, T + 10, x + 16, T + 10], fill=colour, width=3)
        d.text((x + 20, T + 4), text, fill="black")
        x += 30 + int(d.textlength(text))
    IMAGES.mkdir(parents=True, exist_ok=True)
    img.save(path, optimize=True)
    print(f"wrote {path.relative_to(REPO)}")


def make_plots(bench_dir: Path) -> None:
    probe_file, ssao_file = bench_dir / "idprobe.txt", bench_dir / "ssao.txt"
    if probe_file.is_file():
        t = parse_idprobe(probe_file.read_text(encoding="utf-8"))
        if t:
            xs = sorted(t)
            line_plot(IMAGES / "plot_idprobe.png",
                      "ID-buffer probe: sampling error (blue, mm) and cost (orange, ms) vs resolution",
                      xs, "probe resolution (pixels per side)",
                      [("p95", [t[x]["sampling_p95"] for x in xs]),
                       ("median", [t[x]["sampling_med"] for x in xs])], "error mm",
                      [("CPU rays", [t[x]["rays_ms"] for x in xs]),
                       ("probe, async", [t[x]["async_ms"] for x in xs])], "ms")
    if ssao_file.is_file():
        err, cost = parse_ssao(ssao_file.read_text(encoding="utf-8"))
        xs = sorted({k[0] for k in err})
        if xs and all((x, "half", "on") in err and ("640x360", x, "half", "on") in cost for x in xs):
            line_plot(IMAGES / "plot_ssao.png",
                      "SSAO: mean error vs ray-traced AO (blue) and ssao+blur ms at 640x360 (orange)",
                      xs, "samples per pixel",
                      [("full res", [err[(x, "full", "on")] for x in xs]),
                       ("half res", [err[(x, "half", "on")] for x in xs])], "mean |error|",
                      [("full res", [cost.get(("640x360", x, "full", "on"), 0.0) for x in xs]),
                       ("half res", [cost[("640x360", x, "half", "on")] for x in xs])], "ms")


# -- generated text sections -----------------------------------------------------------------
def _replace_block(path: Path, tag: str, body: str) -> None:
    text = path.read_text(encoding="utf-8")
    pattern = re.compile(rf"(<!-- generated:{tag} -->\n).*?(<!-- /generated:{tag} -->)", re.S)
    if not pattern.search(text):
        raise SystemExit(f"{path}: no <!-- generated:{tag} --> ... <!-- /generated:{tag} --> block")
    path.write_text(pattern.sub(lambda m: m.group(1) + body + m.group(2), text), encoding="utf-8")
    print(f"updated the {tag} block of {path.relative_to(REPO)}")


def settings_table() -> str:
    """Every settings field from its declaration (`archwalk.options_schema.markdown_table`)."""
    from archwalk.options_schema import markdown_table
    from archwalk.settings import Settings

    return markdown_table([(f.name, f.default_factory) for f in dataclasses.fields(Settings)])


def presets_table() -> str:
    """The quality presets of archwalk/render/presets.py as a Markdown table."""
    from archwalk.render.options import RenderOptions
    from archwalk.render.presets import PRESETS

    keys = list(dict.fromkeys(k for values in PRESETS.values() for k in values))
    defaults = RenderOptions()
    lines = ["| `--preset` | " + " | ".join(f"`{k}`" for k in keys) + " |",
             "|---" * (len(keys) + 1) + "|"]
    for name, values in PRESETS.items():
        same = all(getattr(defaults, k, None) == v for k, v in values.items())
        label = f"`{name}`" + (" (= the defaults)" if same else "")
        lines.append(f"| {label} | " + " | ".join(f"{values.get(k, '')!r}" for k in keys) + " |")
    return "\n".join(lines) + "\n"


def framegraph_block(session: Session) -> str:
    """The passes of one default frame of the sample house's default view, as a text diagram."""
    from archwalk.views import default_exterior_camera

    r = session.renderer()
    try:
        cam = default_exterior_camera(session.scene)
        stats = r.render(cam, (320, 180))
        rows = []
        for p in r.graph.passes:      # what each pass declared in its setup for this frame
            d = r.graph.declaration(p)
            reads = list(d.reads) + [f"{n}?" for n in d.optional_reads]
            writes = [f"{w.name} ({w.format}{'' if w.size == 'full' else ', ' + w.size})"
                      for w in d.writes]
            writes += [f"{i.name} (imported: drawn again when its cache key changes)"
                       if i.cached_reason else f"{i.name} (imported: the pass's own state, "
                       "drawn every frame the pass runs)" for i in d.imports]
            rows.append((p.name, ", ".join(reads) or "scene", ", ".join(writes)))
        run = stats.passes_run
        skipped = stats.passes_skipped
    finally:
        r.release()
    width = max(len(n) for n, _, _ in rows)
    out = ["```text", f"{'pass':<{width}}  reads -> writes    (default options, one still frame)"]
    for name, reads, writes in rows:
        status = "" if name in run else f"   [skipped: {skipped.get(name, 'not run')}]"
        out.append(f"{name:<{width}}  {reads} -> {writes}{status}")
    out.append("```")
    out.append("")
    out.append("`?` marks an optional read (used when some pass produces it this frame). "
               "Passes run this frame, in order: " + ", ".join(f"`{n}`" for n in run) + ".")
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--size", default="480x270", help="AOV and effect image size (WxH)")
    parser.add_argument("--sections-only", action="store_true",
                        help="regenerate the text blocks only, no pictures")
    parser.add_argument("--plots-from", type=Path, default=None, metavar="DIR",
                        help="draw the time/error plots from benchmark output saved in DIR "
                        "(idprobe.txt, ssao.txt)")
    parser.add_argument("--run-benchmarks", type=Path, default=None, metavar="DIR",
                        help="first run the benchmarks the plots need (minutes) into DIR")
    args = parser.parse_args(argv)
    w, h = (int(v) for v in args.size.lower().split("x"))
    if args.run_benchmarks is not None:
        run_benchmarks(args.run_benchmarks)
        args.plots_from = args.plots_from or args.run_benchmarks
    if args.plots_from is not None:
        make_plots(args.plots_from)
    _replace_block(DOCS / "user-guide.md", "settings", settings_table())
    _replace_block(DOCS / "user-guide.md", "presets", presets_table())
    session = Session()
    try:
        _replace_block(DOCS / "architecture.md", "framegraph", framegraph_block(session))
        if not args.sections_only:
            made = make_aovs(args.size)
            if make_ao_aov(session, w, h):
                made.append("ao")
            effects = make_effects(session, w, h)
            make_pass_times(session)
            make_panel_shot()
            print("AOVs:", made, "effects:", effects)
    finally:
        session.release()
    total = sum(p.stat().st_size for p in IMAGES.glob("*") if p.is_file()) if IMAGES.is_dir() else 0
    print(f"docs/images: {total / 1024:.0f} KB")
    return 0


if __name__ == "__main__":
    sys.exit(main())

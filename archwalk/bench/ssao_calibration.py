"""`archwalk bench` section ``ssao-calibration``: SSAO's ``ssao_intensity`` x ``ssao_radius_m``
(blur on and off, half resolution, the default sample count) against ray-traced AO over the
same radius, on the ``ssao`` section's fixed views.

The ``ssao`` section shows that SSAO's error is mostly bias (too light), which more samples
cannot remove; this sweep measures the calibration that can.  Reference: as in ``ssao``
(`reference_ao`: cosine-weighted BVH rays per pixel from the G-buffer positions), cast up to
each radius under test, so each radius has its own reference and its own "SSAO off" row (AO = 1:
how much AO there is to get right at that radius).  Errors averaged over the three views: mean
|SSAO - reference|, 95th percentile, mean within 2 px of a depth edge, bias (mean SSAO -
reference; < 0 = too dark), and each view's mean error (to see whether a darker setting
over-darkens one view while it helps another).  No time column: intensity is one ``pow`` per
pixel and the radius does not change the work, so the time is the ``ssao`` section's.

Run alone, with other grids: ``PYTHONPATH=. python -m archwalk.bench.ssao_calibration
[--quick] [--json OUT] [--png DIR] [--radii 0.3,0.5,0.8] [--intensities 1,2,3,4,5,6,7,8]
[--biases 0.025]`` (``--png DIR`` writes each view's AO at 640x360, blur on and off).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np

from archwalk.bench.ssao import _cameras, _render_views, edge_mask, pixel_rays, reference_ao

INTENSITIES = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0)
RADII = (0.3, 0.5, 0.8)


def _references(caster, scene, base, size, radius, rays):
    refs = {}
    for name, cam in _cameras().items():
        depth, normal = base[name]["depth"], base[name]["normal"]
        surf = np.isfinite(depth)
        points = (cam.position_m - scene.origin_m) + pixel_rays(cam, size)[surf] \
            * depth[surf][:, None]
        ao = np.ones(depth.shape)
        ao[surf] = reference_ao(caster, points, normal[surf].astype(np.float64), radius, rays)
        refs[name] = (ao, surf, edge_mask(depth) & surf)
    return refs


def _errors(got, refs) -> dict:
    """{view or "mean": {error: value}} of AO images ``got`` against ``refs``."""
    out = {}
    for name, (ref, surf, edges) in refs.items():
        a = got[name]["ao"]
        err = np.abs(a - ref)
        out[name] = {"mean_abs": float(err[surf].mean()),
                     "p95": float(np.percentile(err[surf], 95)),
                     "edge_mean_abs": float(err[edges].mean()) if edges.any() else math.nan,
                     "bias": float(np.mean(a[surf] - ref[surf]))}
    out["mean"] = {k: float(np.nanmean([out[n][k] for n in refs])) for k in out[next(iter(refs))]}
    return out


def sweep(ctx, scene, quick: bool = False, log=print, samples: int | None = None,
          radii=RADII, intensities=INTENSITIES, biases=(None,)) -> list[dict]:
    """Rows {radius_m, intensity, blur, samples, errors: {view|mean: {...}}} at half resolution;
    per radius first a row with SSAO off (AO = 1, ``intensity`` None), the error every setting
    at that radius starts from (the radius sets how much AO there is to get right)."""
    from archwalk.render.options import RenderOptions
    from archwalk.walk.raycast import RayCaster

    size = (160, 90) if quick else (320, 180)
    rays = 144 if quick else 256
    samples = samples or RenderOptions().ssao_samples
    caster = RayCaster.from_scene(scene)
    base = _render_views(ctx, scene, size, RenderOptions(ssao=False), ("depth", "normal"))
    rows = []
    for radius in radii:
        t0 = time.perf_counter()
        refs = _references(caster, scene, base, size, radius, rays)
        log(f"  reference radius {radius} m: {time.perf_counter() - t0:.0f} s")
        ones = {n: {"ao": np.ones(ref[0].shape)} for n, ref in refs.items()}
        rows.append({"radius_m": radius, "intensity": None, "blur": None, "samples": 0,
                     "bias_m": None,
                     "size": list(size), "rays": rays, "errors": _errors(ones, refs)})
        for bias_m in biases:
            bias_m = RenderOptions().ssao_bias_m if bias_m is None else bias_m
            for blur in (True, False):
                for k in intensities:
                    opts = RenderOptions(ssao_samples=samples, ssao_half_res=True,
                                         ssao_blur=blur, ssao_radius_m=radius,
                                         ssao_intensity=k, ssao_bias_m=bias_m)
                    e = _errors(_render_views(ctx, scene, size, opts, ("ao",)), refs)
                    rows.append({"radius_m": radius, "intensity": k, "blur": blur,
                                 "bias_m": bias_m, "samples": samples, "size": list(size),
                                 "rays": rays, "errors": e})
                    m = e["mean"]
                    log(f"  r={radius} k={k} depth bias={bias_m} blur={blur}: mean "
                        f"{m['mean_abs']:.4f} p95 {m['p95']:.3f} edge "
                        f"{m['edge_mean_abs']:.4f} bias {m['bias']:+.4f}")
    return rows


SECTION = "ssao-calibration"
VIEW_NAMES = ("interior_corner", "doorway", "exterior_eaves")


def run(ctx, scene, quick: bool, log=print) -> tuple[list[dict], list[str]]:
    """The sweep as `archwalk.bench.measure.row` rows (no timing: median NaN)."""
    from archwalk.bench.measure import row, spread

    raw = sweep(ctx, scene, quick, log, radii=RADII, intensities=INTENSITIES)
    rows = []
    for r in raw:
        m = dict(r["errors"]["mean"])
        m.update({f"{v}_mean_abs": r["errors"][v]["mean_abs"] for v in VIEW_NAMES
                  if v in r["errors"]})
        blur = "SSAO off" if r["blur"] is None else f"blur {'on' if r['blur'] else 'off'}"
        setting = "SSAO off (AO = 1)" if r["intensity"] is None else f"intensity {r['intensity']:g}"
        rows.append(row(SECTION, f"radius {r['radius_m']:g} m, {blur}", setting, spread([]),
                        "ms", m, f"ray-traced AO ({r['rays']} cosine-weighted BVH rays/pixel, "
                        f"radius of the row)", None, None, radius_m=r["radius_m"],
                        intensity=r["intensity"], blur=r["blur"], samples=r["samples"],
                        half_res=True, accuracy_size=r["size"]))
    n = raw[-1]
    notes = [f"accuracy at {n['size'][0]}x{n['size'][1]}, {n['samples']} samples, half "
             f"resolution, depth bias {n['bias_m']} m; reference {n['rays']} "
             "rays/pixel at each row's radius",
             "compare radii by how much of their own 'SSAO off' error a setting removes, not by "
             "the raw error: a larger radius has more AO to get right"]
    return rows, notes


def markdown_table(rows) -> list[str]:
    views = [k for k in rows[0]["errors"] if k != "mean"]
    head = ("| radius m | intensity | depth bias m | blur | mean_abs | p95 | edge_mean_abs | bias | "
            + " | ".join(f"{v} mean / bias" for v in views) + " |")
    lines = [head, "|" + "---|" * (8 + len(views))]
    for r in rows:
        m = r["errors"]["mean"]
        per = " | ".join(f"{r['errors'][v]['mean_abs']:.4f} / {r['errors'][v]['bias']:+.4f}"
                         for v in views)
        k = "SSAO off" if r["intensity"] is None else r["intensity"]
        blur = "-" if r["blur"] is None else ("on" if r["blur"] else "off")
        db = r.get("bias_m")
        lines.append(f"| {r['radius_m']} | {k} | {'-' if db is None else db} | {blur} | "
                     f"{m['mean_abs']:.4f} | {m['p95']:.3f} | {m['edge_mean_abs']:.4f} | "
                     f"{m['bias']:+.4f} | {per} |")
    return lines


def write_pngs(ctx, scene, out_dir, size=(640, 360)) -> list[str]:
    """Each view's AO (``ao`` AOV) at half res with the default calibration, blur on and off,
    and ``ssao_blur_on_off.png``: the interior corner with blur on above, off below."""
    from pathlib import Path

    from PIL import Image

    from archwalk.render.options import RenderOptions

    paths, images = [], {}
    for blur in (True, False):
        got = _render_views(ctx, scene, size, RenderOptions(ssao_blur=blur), ("ao",))
        for name in got:
            a = np.clip(got[name]["ao"], 0.0, 1.0)
            images[name, blur] = Image.fromarray((a * 255 + 0.5).astype(np.uint8))
            p = Path(out_dir) / f"ao_{name}_blur_{'on' if blur else 'off'}.png"
            images[name, blur].save(p)
            paths.append(str(p))
    both = Image.new("L", (size[0], 2 * size[1] + 4), 0)
    both.paste(images["interior_corner", True], (0, 0))
    both.paste(images["interior_corner", False], (0, size[1] + 4))
    p = Path(out_dir) / "ssao_blur_on_off.png"
    both.save(p)
    return paths + [str(p)]


def _floats(text: str, flag: str) -> tuple[float, ...]:
    from archwalk.errors import InputError

    try:
        values = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise InputError(flag, f"{text!r} is not a comma-separated list of numbers") from None
    if any(not math.isfinite(v) or v <= 0 for v in values):
        raise InputError(flag, f"{text!r}: every value must be a positive number")
    return values


def main(argv=None) -> int:
    from archwalk.app.assets import sample_house_path
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions
    from archwalk.render.context import create_offscreen_context

    ap = argparse.ArgumentParser(prog="python -m archwalk.bench.ssao_calibration")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", metavar="OUT")
    ap.add_argument("--png", metavar="DIR")
    ap.add_argument("--radii", default=",".join(map(str, RADII)), help="metres, comma-separated")
    ap.add_argument("--intensities", default=",".join(map(str, INTENSITIES)))
    ap.add_argument("--biases", default="", help="ssao_bias_m values (default: the default)")
    args = ap.parse_args(argv)
    from archwalk.errors import InputError

    try:
        grid = dict(radii=_floats(args.radii, "--radii"),
                    intensities=_floats(args.intensities, "--intensities"),
                    biases=_floats(args.biases, "--biases") or (None,))
    except InputError as exc:
        print(f"{ap.prog}: error: {exc}", file=sys.stderr)
        return 2
    scene = load_scene(str(sample_house_path()), LoadOptions(use_cache=False))
    ctx = create_offscreen_context()
    try:
        rows = sweep(ctx, scene, args.quick, log=lambda s: print(s, file=sys.stderr, flush=True),
                     **grid)
        if args.png:
            print("\n".join(write_pngs(ctx, scene, args.png)), file=sys.stderr)
    finally:
        ctx.release()
    print("\n".join(markdown_table(rows)))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(rows, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())

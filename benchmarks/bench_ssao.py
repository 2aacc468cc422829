"""SSAO against a ray-traced AO reference, and the time of the SSAO and blur passes.

    PYTHONPATH=. python benchmarks/bench_ssao.py [--size 320x180] [--rays 256] [--repeats 5]
                                                [--images DIR]

Three fixed views of the sample house (assets/house.glb): an interior corner of the living
room, the hall-to-living-room doorway (door-frame edges against the far wall), and the south
eaves from the garden.

* **Reference**: per pixel, the surface point and normal from the renderer's depth and normal
  AOVs; ``--rays`` cosine-weighted hemisphere rays (stratified, fixed seed) cast with the
  project's BVH (`archwalk.walk.raycast.RayCaster.occluded_batch`) up to the SSAO radius;
  AO = the fraction that escapes.  SSAO estimates the same quantity from the depth buffer.
* **Error**: mean |SSAO - reference|, its 95th percentile, and the mean near depth edges
  (pixels within 2 px of a relative depth jump > 10 %), at 4, 8, 16, 32, 64 samples, with and
  without the blur, at full and half resolution, and by ``ssao_intensity`` at 16 samples.
  Sky pixels are left out.
* **Time**: medians of ``--repeats`` frames with ``profile=True`` (ctx.finish() before and
  after each pass) at 640x360 and 1280x720, printed with the ratio to the G-buffer pass of the
  same frames (the baseline measured in the same run).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from archwalk.camera import Camera  # noqa: E402
from archwalk.loaders import load_scene  # noqa: E402
from archwalk.loaders.options import LoadOptions  # noqa: E402
from archwalk.render.context import create_offscreen_context  # noqa: E402
from archwalk.render.options import RenderOptions  # noqa: E402
from archwalk.render.renderer import Renderer  # noqa: E402
from archwalk.walk.raycast import RayCaster  # noqa: E402
# the measuring code shared with `archwalk bench` (section ssao)
from archwalk.bench.ssao import SAMPLES, VIEWS, edge_mask, pixel_rays, reference_ao  # noqa: E402

INTENSITIES = (1.0, 1.5, 2.0, 3.0, 4.0)
TIME_SIZES = ((640, 360), (1280, 720))


def render_views(ctx, scene, size, options: RenderOptions, outputs=("ao", "depth", "normal")):
    r = Renderer(ctx, options)
    try:
        r.set_scene(scene)
        out = {}
        for name, (eye, target) in VIEWS.items():
            cam = Camera.look_at(np.array(eye), np.array(target))
            r.render(cam, size, output=outputs[0], extra_outputs=tuple(outputs[1:]))
            out[name] = (cam, {o: r.read_aov(o) for o in outputs})
        return out
    finally:
        r.release()


def accuracy(ctx, scene, size, rays, images):
    caster = RayCaster.from_scene(scene)
    defaults = RenderOptions()
    base = render_views(ctx, scene, size, RenderOptions(ssao=False), ("depth", "normal", "id"))
    refs = {}
    for name, (cam, aov) in base.items():
        t0 = time.perf_counter()
        depth, normal = aov["depth"], aov["normal"]
        surf = np.isfinite(depth)
        dirs = pixel_rays(cam, size)
        points = (cam.position_m - scene.origin_m) + dirs[surf] * depth[surf][:, None]
        ao = np.ones(depth.shape)
        ao[surf] = reference_ao(caster, points, normal[surf].astype(np.float64),
                                defaults.ssao_radius_m, rays)
        refs[name] = (ao, surf, edge_mask(depth) & surf)
        print(f"reference {name}: {surf.sum()} pixels x {rays} rays in "
              f"{time.perf_counter() - t0:.1f} s; mean AO {ao[surf].mean():.3f}, "
              f"{(edge_mask(depth) & surf).sum()} edge pixels")
        if images:
            save_grey(images / f"{name}_reference.png", ao)
    print(f"\nAO error vs ray-traced reference ({size[0]}x{size[1]}, radius "
          f"{defaults.ssao_radius_m} m, intensity {defaults.ssao_intensity:g}), "
          "mean abs / p95 / mean near depth edges:")
    header = f"{'samples':>7} {'res':>4} {'blur':>4} | " + " | ".join(f"{n:^24}" for n in VIEWS)
    print(header)
    print("-" * len(header))
    for half in (False, True):
        for blur in (True, False):
            for n in SAMPLES:
                opts = RenderOptions(ssao_samples=n, ssao_blur=blur, ssao_half_res=half)
                got = render_views(ctx, scene, size, opts, ("ao",))
                cells = []
                for name in VIEWS:
                    ref, surf, edges = refs[name]
                    err = np.abs(got[name][1]["ao"] - ref)
                    cells.append(f"{err[surf].mean():.3f} {np.percentile(err[surf], 95):.3f} "
                                 f"{err[edges].mean() if edges.any() else float('nan'):.3f}")
                    if images and n == 16:
                        save_grey(images / f"{name}_ssao16_{'half' if half else 'full'}_"
                                  f"{'blur' if blur else 'raw'}.png", got[name][1]["ao"])
                print(f"{n:>7} {'half' if half else 'full':>4} {'on' if blur else 'off':>4} | "
                      + " | ".join(f"{c:^24}" for c in cells))
    print("\nThe same at 16 samples, half resolution, blur on, by ssao_intensity (exponent):")
    for intensity in INTENSITIES:
        opts = RenderOptions(ssao_samples=16, ssao_intensity=intensity)
        got = render_views(ctx, scene, size, opts, ("ao",))
        cells = []
        for name in VIEWS:
            ref, surf, edges = refs[name]
            err = np.abs(got[name][1]["ao"] - ref)
            cells.append(f"{err[surf].mean():.3f} {np.percentile(err[surf], 95):.3f} "
                         f"{err[edges].mean() if edges.any() else float('nan'):.3f}")
        print(f"{'x' + format(intensity, 'g'):>17} | " + " | ".join(f"{c:^24}" for c in cells))


def timing(ctx, scene, repeats):
    eye, target = VIEWS["interior_corner"]
    cam = Camera.look_at(np.array(eye), np.array(target))
    print(f"\nPass times, interior corner, medians of {repeats} frames "
          "(ctx.finish() before and after each pass); ratio = ms / G-buffer ms of the same frames")
    print(f"{'size':>9} {'samples':>7} {'res':>4} {'blur':>4} | {'gbuffer':>8} {'lighting':>8} "
          f"{'ssao':>8} {'blur':>8} {'ssao+blur':>9} {'ratio':>6} | {'frame':>8} "
          f"{'frame no-AO':>11}")
    for size in TIME_SIZES:
        off = _times(ctx, scene, cam, size, RenderOptions(ssao=False), repeats)
        for half in (True, False):
            for n in SAMPLES:
                for blur in ((True, False) if n == 16 else (True,)):
                    t = _times(ctx, scene, cam, size, RenderOptions(
                        ssao_samples=n, ssao_half_res=half, ssao_blur=blur), repeats)
                    ao_ms = t["ssao"] + t.get("ssao_blur", 0.0)
                    print(f"{size[0]:>4}x{size[1]:<4} {n:>7} {'half' if half else 'full':>4} "
                          f"{'on' if blur else 'off':>4} | {t['gbuffer']:8.2f} "
                          f"{t['lighting']:8.2f} {t['ssao']:8.2f} "
                          f"{t.get('ssao_blur', 0.0):8.2f} {ao_ms:9.2f} "
                          f"{ao_ms / t['gbuffer']:6.2f} | {t['frame']:8.2f} {off['frame']:11.2f}")


def _times(ctx, scene, cam, size, options, repeats) -> dict:
    r = Renderer(ctx, options)
    try:
        r.set_scene(scene)
        r.render(cam, size, profile=True)          # warm-up: compile, allocate, shadow map
        per: dict[str, list] = {}
        for _ in range(repeats):
            stats = r.render(cam, size, profile=True)
            for k, v in stats.pass_ms.items():
                per.setdefault(k, []).append(v)
            per.setdefault("frame", []).append(sum(stats.pass_ms.values()))
        return {k: statistics.median(v) for k, v in per.items()}
    finally:
        r.release()


def save_grey(path: Path, ao: np.ndarray) -> None:
    from PIL import Image

    Image.fromarray(np.clip(np.round(ao * 255.0), 0, 255).astype(np.uint8), "L").save(path)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", default="320x180", help="accuracy image size WxH (default 320x180)")
    ap.add_argument("--rays", type=int, default=256, help="reference rays per pixel (default 256)")
    ap.add_argument("--repeats", type=int, default=5, help="frames per timing (default 5)")
    ap.add_argument("--images", type=Path, default=None, help="write reference/SSAO PNGs here")
    ap.add_argument("--skip-accuracy", action="store_true")
    ap.add_argument("--skip-timing", action="store_true")
    args = ap.parse_args()
    w, h = (int(v) for v in args.size.lower().split("x"))
    if args.images:
        args.images.mkdir(parents=True, exist_ok=True)
    scene = load_scene(str(ROOT / "assets" / "house.glb"), LoadOptions(use_cache=False))
    ctx = create_offscreen_context()
    print(f"GL: {ctx.info.get('GL_RENDERER')}; house: {scene.triangle_count} triangles")
    try:
        if not args.skip_accuracy:
            accuracy(ctx, scene, (w, h), args.rays, args.images)
        if not args.skip_timing:
            timing(ctx, scene, args.repeats)
    finally:
        ctx.release()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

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
import math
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

VIEWS = {   # name: (eye, target), file frame, metres
    "interior_corner": ((-2.0, 1.6, 3.2), (-5.2, 0.3, 0.1)),
    "doorway": ((0.3, 1.5, 2.2), (-4.0, 1.1, 1.9)),
    "exterior_eaves": ((3.0, 1.7, 10.0), (2.0, 5.3, 4.5)),
}
SAMPLES = (4, 8, 16, 32, 64)
INTENSITIES = (1.0, 1.5, 2.0, 3.0, 4.0)
TIME_SIZES = ((640, 360), (1280, 720))
SEED = 12345


def pixel_rays(camera: Camera, size) -> np.ndarray:
    """(H, W, 3) world directions through pixel centres (rows top-first), scaled so that
    ``eye + depth * d`` is the point at view-axis distance ``depth``."""
    w, h = size
    t = math.tan(math.radians(camera.fov_y_deg) / 2.0)
    xs = ((np.arange(w) + 0.5) / w * 2.0 - 1.0) * t * w / h
    ys = (1.0 - (np.arange(h) + 0.5) / h * 2.0) * t
    view = np.stack(np.broadcast_arrays(xs[None, :], ys[:, None], -np.ones((h, w))), axis=-1)
    rot = camera.rotation_matrix()[:3, :3]          # world -> view; its transpose goes back
    return view @ rot


def reference_ao(caster: RayCaster, points: np.ndarray, normals: np.ndarray, radius_m: float,
                 rays: int, seed: int = SEED) -> np.ndarray:
    """(N,) fraction of ``rays`` cosine-weighted rays from each point (scene frame) that travel
    ``radius_m`` without a hit.  Stratified over a sqrt(rays)^2 grid, one jitter per cell."""
    rng = np.random.default_rng(seed)
    k = max(1, int(round(math.sqrt(rays))))
    n = normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    # orthonormal basis per point (Duff et al. 2017)
    sign = np.where(n[:, 2] >= 0.0, 1.0, -1.0)
    a = -1.0 / (sign + n[:, 2])
    b = n[:, 0] * n[:, 1] * a
    b1 = np.stack([1.0 + sign * n[:, 0] ** 2 * a, sign * b, -sign * n[:, 0]], axis=1)
    b2 = np.stack([b, sign + n[:, 1] ** 2 * a, -n[:, 1]], axis=1)
    origins = points + n * 2e-3        # off the surface: the hit at t = 0 would count
    open_count = np.zeros(len(points))
    for i in range(k):
        for j in range(k):
            u1 = (i + rng.random(len(points))) / k
            u2 = (j + rng.random(len(points))) / k
            r, phi = np.sqrt(u1), 2.0 * math.pi * u2       # Malley: cosine-weighted
            x, y, z = r * np.cos(phi), r * np.sin(phi), np.sqrt(np.maximum(0.0, 1.0 - u1))
            d = b1 * x[:, None] + b2 * y[:, None] + n * z[:, None]
            open_count += ~caster.occluded_batch(origins, d, radius_m)
    return open_count / (k * k)


def edge_mask(depth: np.ndarray, px: int = 2, jump: float = 0.1) -> np.ndarray:
    """Pixels within ``px`` of a neighbour pair whose depths differ by more than ``jump``
    relative (sky counts as infinitely far)."""
    d = np.where(np.isfinite(depth), depth, 1e9)
    e = np.zeros(d.shape, bool)
    for axis in (0, 1):
        a = np.take(d, range(d.shape[axis] - 1), axis=axis)
        c = np.take(d, range(1, d.shape[axis]), axis=axis)
        big = np.abs(a - c) > jump * np.minimum(a, c)
        pad = [(0, 0), (0, 0)]
        pad[axis] = (0, 1)
        e |= np.pad(big, pad)
        pad[axis] = (1, 0)
        e |= np.pad(big, pad)
    grown = e.copy()
    for _ in range(px):
        g = grown.copy()
        g[1:] |= grown[:-1]
        g[:-1] |= grown[1:]
        g[:, 1:] |= grown[:, :-1]
        g[:, :-1] |= grown[:, 1:]
        grown = g
    return grown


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

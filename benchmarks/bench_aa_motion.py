"""Anti-aliasing and motion blur: quality against supersampled / accumulated references, and time.

    PYTHONPATH=. python benchmarks/bench_aa_motion.py [--size 320x180] [--mb-size 640x360] [--repeats 5]

Anti-aliasing, on the sample house (textured floors, fences, a roof edge; default exterior view
and an interior view) and on a tilted white square before a dark wall:
* reference: the frame rendered at 8x the width and height (no AA) and box-downsampled 8x8 in
  display (sRGB) values;
* methods: no AA, FXAA (the pipeline's pass), 2x2 SSAA (rendered at 2x, box-downsampled);
* error: mean absolute difference from the reference in 8-bit levels, separately on *edge*
  pixels (no-AA differs from the reference by more than 4 levels) and on the rest (flat and
  textured regions, where an AA filter should change nothing);
* time: median frame time (render + ctx.finish()) and, for FXAA, the pass's own time
  (ctx.finish() bracketing).  Ratios are against the no-AA frame of the same run.

Motion blur, on the sample house, for a turn (yaw 3 degrees) and a forward walk (0.4 m):
* reference: the average of 32 sub-frames rendered at camera poses evenly spaced along the path
  from the previous to the current camera (both ends included), shutter 1;
* the pass with 4 / 8 / 16 / 20 / 32 samples (clamp 64 px); error as above, on all pixels and on
  pixels the motion changed (reference differs from the sharp frame by more than 4 levels);
* time: the motion_blur pass's own time and the frame time, against the frame without blur.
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
from archwalk.render.context import create_offscreen_context  # noqa: E402
from archwalk.render.options import RenderOptions  # noqa: E402
from archwalk.render.renderer import Renderer  # noqa: E402
from archwalk.scene import Material, Primitive, Scene, SceneObject  # noqa: E402
from archwalk.views import default_exterior_camera  # noqa: E402


def quad(center, right, up, material):
    c, r, u = (np.asarray(v, np.float64) for v in (center, right, up))
    pos = np.array([c - r - u, c + r - u, c + r + u, c - r + u], np.float32)
    n = np.cross(r, u)
    n /= np.linalg.norm(n)
    return Primitive(pos, np.tile(n, (4, 1)).astype(np.float32), None,
                     np.array([[0, 1, 2], [0, 2, 3]], np.uint32), material)


def panel_scene():
    a = math.radians(25.0)
    c, s = math.cos(a), math.sin(a)
    return Scene([SceneObject("wall", [quad((0, 1.7, -10), (50, 0, 0), (0, 50, 0), 0)]),
                  SceneObject("panel", [quad((0, 1.7, -9), (2 * c, 2 * s, 0), (-2 * s, 2 * c, 0), 1)])],
                 [Material("dark", (0.05, 0.05, 0.05, 1)), Material("white", (0.9, 0.9, 0.9, 1))])


def render(renderer, camera, size, previous=None, profile=False):
    if previous is not None:
        renderer.pass_named("motion_blur").previous_camera = previous
    else:
        renderer.pass_named("motion_blur").previous_camera = None
    stats = renderer.render(camera, size, profile=profile)
    renderer.ctx.finish()
    return renderer.read_aov("beauty").astype(np.float64), stats


def timed(renderer, camera, size, repeats, previous=None):
    """(median frame ms, median per-pass ms dict) over ``repeats`` renders."""
    frames, passes = [], {}
    for _ in range(repeats):
        t0 = time.perf_counter()
        render(renderer, camera, size, previous)
        frames.append((time.perf_counter() - t0) * 1000.0)
    for _ in range(repeats):
        _, stats = render(renderer, camera, size, previous, profile=True)
        for k, v in stats.pass_ms.items():
            passes.setdefault(k, []).append(v)
    return statistics.median(frames), {k: statistics.median(v) for k, v in passes.items()}


def box_down(img, k):
    h, w = img.shape[0] // k, img.shape[1] // k
    return img.reshape(h, k, w, k, -1).mean(axis=(1, 3))


def aa_case(ctx, name, scene, camera, size, repeats):
    w, h = size
    base = dict(motion_blur=False)
    plain_r = Renderer(ctx, RenderOptions(fxaa=False, **base))
    fxaa_r = Renderer(ctx, RenderOptions(fxaa=True, **base))
    try:
        for r in (plain_r, fxaa_r):
            r.set_scene(scene)
        plain, _ = render(plain_r, camera, size)
        smooth, _ = render(fxaa_r, camera, size)
        big, _ = render(plain_r, camera, (w * 8, h * 8))
        ssaa2, _ = render(plain_r, camera, (w * 2, h * 2))
        reference = box_down(big, 8)
        ssaa2 = box_down(ssaa2, 2)
        edge = np.abs(plain - reference).max(axis=-1) > 4.0
        t_plain, _ = timed(plain_r, camera, size, repeats)
        t_fxaa, p_fxaa = timed(fxaa_r, camera, size, repeats)
        t0 = time.perf_counter()
        for _ in range(repeats):
            render(plain_r, camera, (w * 2, h * 2))
            box_down(plain_r.read_aov("beauty").astype(np.float64), 2)
        t_ssaa2 = (time.perf_counter() - t0) * 1000.0 / repeats
    finally:
        plain_r.release()
        fxaa_r.release()
    print(f"\n[AA] {name} {w}x{h}: {int(edge.sum())} edge pixels of {w * h}")
    print(f"  {'method':10s} {'edge err':>9s} {'rest err':>9s} {'frame ms':>9s} {'x no-AA':>8s}")
    for label, img, t in (("no AA", plain, t_plain), ("FXAA", smooth, t_fxaa), ("SSAA 2x2", ssaa2, t_ssaa2)):
        e_edge = np.abs(img - reference)[edge].mean()
        e_rest = np.abs(img - reference)[~edge].mean()
        print(f"  {label:10s} {e_edge:9.2f} {e_rest:9.3f} {t:9.1f} {t / t_plain:8.2f}")
    print(f"  fxaa pass alone: {p_fxaa.get('fxaa', float('nan')):.2f} ms")


def lerp_camera(a, b, t):
    yaw = a.yaw_deg + (((b.yaw_deg - a.yaw_deg) + 180.0) % 360.0 - 180.0) * t
    return Camera(position_m=a.position_m + (b.position_m - a.position_m) * t, yaw_deg=yaw,
                  pitch_deg=a.pitch_deg + (b.pitch_deg - a.pitch_deg) * t, fov_y_deg=a.fov_y_deg,
                  near_m=a.near_m, far_m=a.far_m)


def motion_case(ctx, name, scene, previous, camera, size, repeats):
    opts = dict(fxaa=False, motion_blur=True, motion_blur_shutter=1.0, motion_blur_max_px=64.0)
    r = Renderer(ctx, RenderOptions(motion_blur=False, fxaa=False))
    try:
        r.set_scene(scene)
        sharp, _ = render(r, camera, size)
        subs = [render(r, lerp_camera(previous, camera, i / 31.0), size)[0] for i in range(32)]
        reference = np.mean(subs, axis=0)
        t_sharp, _ = timed(r, camera, size, repeats)
    finally:
        r.release()
    moving = np.abs(sharp - reference).max(axis=-1) > 4.0
    print(f"\n[motion blur] {name} {size[0]}x{size[1]}: {int(moving.sum())} pixels changed by the motion")
    print(f"  {'samples':>8s} {'err all':>8s} {'err moving':>10s} {'pass ms':>8s} {'frame ms':>9s} {'x sharp':>8s}")
    print(f"  {'sharp':>8s} {np.abs(sharp - reference).mean():8.2f} "
          f"{np.abs(sharp - reference)[moving].mean():10.2f} {'-':>8s} {t_sharp:9.1f} {1.0:8.2f}")
    for samples in (4, 8, 16, 20, 32):
        r = Renderer(ctx, RenderOptions(motion_blur_samples=samples, **opts))
        try:
            r.set_scene(scene)
            img, _ = render(r, camera, size, previous)
            t_frame, passes = timed(r, camera, size, repeats, previous)
        finally:
            r.release()
        err = np.abs(img - reference)
        print(f"  {samples:8d} {err.mean():8.2f} {err[moving].mean():10.2f} "
              f"{passes.get('motion_blur', float('nan')):8.2f} {t_frame:9.1f} {t_frame / t_sharp:8.2f}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="320x180", help="AA frame size (the reference is 8x)")
    parser.add_argument("--mb-size", default="640x360", help="motion blur frame size")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    size = tuple(int(v) for v in args.size.lower().split("x"))
    mb_size = tuple(int(v) for v in args.mb_size.lower().split("x"))
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions

    house = load_scene(str(ROOT / "assets" / "house.glb"), LoadOptions(use_cache=False))
    ctx = create_offscreen_context()
    print(f"renderer: {ctx.info.get('GL_RENDERER')}; times: median of {args.repeats}")
    exterior = default_exterior_camera(house)
    interior = Camera.look_at([-1.7, 1.6, 2.8], [-1.0, 0.0, 0.0], fov_y_deg=75)
    aa_case(ctx, "tilted square", panel_scene(), Camera(position_m=[0, 1.7, 0]), size, args.repeats)
    aa_case(ctx, "house exterior", house, exterior, size, args.repeats)
    aa_case(ctx, "house interior", house, interior, size, args.repeats)
    turned = Camera(position_m=exterior.position_m.copy(), yaw_deg=exterior.yaw_deg + 3.0,
                    pitch_deg=exterior.pitch_deg, fov_y_deg=exterior.fov_y_deg)
    motion_case(ctx, "turn 3 deg", house, turned, exterior, mb_size, args.repeats)
    walked = Camera(position_m=exterior.position_m - 0.4 * exterior.forward_flat(),
                    yaw_deg=exterior.yaw_deg, pitch_deg=exterior.pitch_deg, fov_y_deg=exterior.fov_y_deg)
    fwd_int = Camera.look_at([-1.7, 1.6, 2.8], [-1.7, 1.2, 0.0], fov_y_deg=75)
    back_int = Camera(position_m=fwd_int.position_m - 0.4 * fwd_int.forward_flat(),
                      yaw_deg=fwd_int.yaw_deg, pitch_deg=fwd_int.pitch_deg, fov_y_deg=75)
    motion_case(ctx, "walk 0.4 m (exterior)", house, walked, exterior, mb_size, args.repeats)
    motion_case(ctx, "walk 0.4 m (interior)", house, back_int, fwd_int, mb_size, args.repeats)
    ctx.release()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

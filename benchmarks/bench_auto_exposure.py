"""What automatic exposure costs per frame, and what it does on a walk into the sample house.

    python benchmarks/bench_auto_exposure.py [--rounds 15] [--size 1280x720] [--walk] [--gi]

1. Cost: three renderers in one process on assets/house.glb, the default exterior view, frames
   interleaved (the order rotates each round): ``fixed`` (``auto_exposure`` off: the tone
   map folded into lighting), ``unfolded`` (fixed exposure, ``fold_tonemap`` off: what the
   auto-exposure frame pays for the separate tone map alone) and ``auto`` (``auto_exposure``
   on, a live view).  Wall milliseconds per frame with ctx.finish(), median of the rounds, and each
   configuration's per-pass medians (profiled frames, ctx.finish() bracketing).
2. ``--walk``: a 16 s walk at 30 frames/s from the garden through the front door, along the
   hall and into the living room (``--gi``: lit by the baked bounce light), printing the
   target and adapted EV every half second.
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
from archwalk.views import default_exterior_camera  # noqa: E402

HOUSE = ROOT / "assets" / "house.glb"
# (time s, eye in the file frame m, yaw deg): garden -> front door -> hall -> living room
WALK = [(0.0, (0.5, 1.7, 12.0), 0.0), (5.0, (0.5, 1.7, 5.0), 0.0), (7.0, (0.5, 1.7, 2.0), 0.0),
        (8.0, (0.5, 1.7, 2.0), -90.0), (10.0, (-3.0, 1.7, 2.0), -90.0),
        (16.0, (-3.0, 1.7, 2.0), -90.0)]


def frame_ms(ctx, renderer, camera, size) -> float:
    ctx.finish()
    t0 = time.perf_counter()
    renderer.render(camera, size)
    ctx.finish()
    return (time.perf_counter() - t0) * 1000.0


def cost(ctx, scene, size, rounds: int) -> None:
    configs = {"fixed": RenderOptions(auto_exposure="off"),
               "unfolded": RenderOptions(auto_exposure="off", fold_tonemap=False),
               "auto": RenderOptions(auto_exposure="on")}
    renderers = {}
    for name, options in configs.items():
        r = Renderer(ctx, options)
        r.set_scene(scene)
        r.advance_time(1 / 60)        # a live view (auto: adapting, never a still)
        renderers[name] = r
    camera = default_exterior_camera(scene)
    names = list(configs)
    for r in renderers.values():      # compile, allocate, draw the shadow map
        for _ in range(2):
            r.render(camera, size)
    times = {n: [] for n in names}
    passes: dict[str, dict[str, list[float]]] = {}
    for i in range(rounds):
        order = names[i % len(names):] + names[:i % len(names)]
        for n in order:
            times[n].append(frame_ms(ctx, renderers[n], camera, size))
        for n in order:
            stats = renderers[n].render(camera, size, profile=True)
            for p, ms in stats.pass_ms.items():
                passes.setdefault(n, {}).setdefault(p, []).append(ms)
    med = {n: statistics.median(t) for n, t in times.items()}
    print(f"frame at {size[0]}x{size[1]}, median of {rounds} rounds (wall ms, ctx.finish):")
    for n in names:
        print(f"  {n:9s} {med[n]:7.2f} ms   ({med[n] - med['fixed']:+.2f} vs fixed)")
    for n in names:
        print(f"  {n} per pass (median ms):",
              ", ".join(f"{p} {statistics.median(v):.2f}" for p, v in passes[n].items()))
    for r in renderers.values():
        r.release()


def pose(t: float):
    for (t0, p0, y0), (t1, p1, y1) in zip(WALK, WALK[1:]):
        if t <= t1:
            a = (t - t0) / (t1 - t0)
            return np.array(p0) + a * (np.array(p1) - np.array(p0)), y0 + a * (y1 - y0)
    return np.array(WALK[-1][1]), WALK[-1][2]


def walk(ctx, scene, gi: bool) -> None:
    options = RenderOptions(gi=gi)          # auto_exposure "window": adapts in a live view
    grid = None
    if gi:
        from archwalk.commands.gi_render import bake_for_render

        grid, _ = bake_for_render(scene, options, use_cache=True)
    r = Renderer(ctx, options)
    r.set_scene(scene)
    r.set_irradiance(grid)
    ae = r.pass_named("auto_exposure")
    dt = 1 / 30
    print(f"walk{' with --gi' if gi else ''}: t, eye, yaw, target EV, adapted EV")
    for i in range(int(WALK[-1][0] / dt) + 1):
        t = i * dt
        eye, yaw = pose(t)
        r.advance_time(dt)
        r.render(Camera(position_m=eye, yaw_deg=yaw), (320, 180))
        adapted, target = ae.state_ev()
        if i % 15 == 0:
            print(f"  {t:5.1f} s  ({eye[0]:5.2f}, {eye[2]:5.2f})  {yaw:6.1f}  "
                  f"{target:+.2f}  {adapted:+.2f}")
    r.release()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=15)
    parser.add_argument("--size", default="1280x720")
    parser.add_argument("--walk", action="store_true")
    parser.add_argument("--gi", action="store_true")
    args = parser.parse_args()
    size = tuple(int(v) for v in args.size.split("x"))
    scene = load_scene(HOUSE, LoadOptions())
    ctx = create_offscreen_context()
    try:
        if args.walk:
            walk(ctx, scene, args.gi)
        else:
            cost(ctx, scene, size, args.rounds)
    finally:
        ctx.release()


if __name__ == "__main__":
    main()

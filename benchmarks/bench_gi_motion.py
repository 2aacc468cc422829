"""The baked bounce light's cost while walking and looking around: lighting + ``gi_irradiance``
against the lighting pass without a grid, at 1280x720 inside the sample house's largest room
(`archwalk.bench.gi.interior_camera`, the default bake), the camera turning ``--turn-deg`` a
frame and walking forward at ``--walk-m-s`` (1.4 m/s) at ``--fps`` (``--turn-deg 0 --walk-m-s
0``: a still view rendered again, the ``gi_irradiance`` pass cached); two renderers (with the
grid and without) draw every view of the path, alternating which goes first, per-pass timing (``profile=True``);
per frame the ratio of the two, the first ``--warmup`` frames left out; the median of ratios.

``--cpu-time``: each pass timed by the process's CPU time (every llvmpipe thread) between the
two ``ctx.finish()`` calls instead of wall time: on a machine shared with other work, their load
stretches wall time (the rounds' ratios spread 0.7-2.4 at a load average of 10) but hardly the
CPU time the passes themselves use.  Only where the passes are timed by ``ctx.finish()``
bracketing (llvmpipe: `gpu_timing` finds no working timer queries).

``--against DIR``: the same in another checkout (a baseline worktree) in turns with this one,
each round a child process per checkout (order alternating), so both see the same machine load:

    PYTHONPATH=. python benchmarks/bench_gi_motion.py --against /tmp/wt-base --rounds 9

Prints one JSON line per child and a summary (median of the rounds' median ratios).
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SIZE = (1280, 720)


def use_cpu_time() -> None:
    """Time the renderer's passes by process CPU time (see the module's ``--cpu-time``)."""
    import time

    from archwalk.render import gpu_timing

    wall_begin, wall_end = gpu_timing.PassTimer.begin, gpu_timing.PassTimer.end

    def begin(self, name: str) -> None:
        if self.use_queries:
            return wall_begin(self, name)
        self.ctx.finish()
        self._t0 = time.process_time()

    def end(self, name: str) -> None:
        if self.use_queries:
            return wall_end(self, name)
        self.ctx.finish()
        self._ms[name] = (time.process_time() - self._t0) * 1000.0

    gpu_timing.PassTimer.begin, gpu_timing.PassTimer.end = begin, end


def child(args) -> dict:
    import numpy as np

    from archwalk.app.assets import sample_house_path
    from archwalk.bench.gi import default_settings, interior_camera
    from archwalk.gi.bake import bake
    from archwalk.gi.extent import bake_bounds
    from archwalk.gi.lights import SunSky
    from archwalk.gi.surfaces import LightScene
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions
    from archwalk.render.context import create_offscreen_context
    from archwalk.render.frame import sun_direction
    from archwalk.render.options import RenderOptions
    from archwalk.render.renderer import Renderer

    if args.cpu_time:
        use_cpu_time()
    house_path = sample_house_path()
    house = load_scene(str(house_path), LoadOptions(use_cache=False))
    rooms = json.loads(house_path.with_suffix(".json").read_text(encoding="utf-8"))["rooms"]
    options = RenderOptions()
    ls = LightScene.from_scene(house)
    light = SunSky.from_sun(sun_direction(options.sun_azimuth_deg, options.sun_elevation_deg))
    grid = bake(ls, light, default_settings(), bake_bounds(ls)).grid
    ctx = create_offscreen_context()
    with_grid, without = Renderer(ctx, RenderOptions()), Renderer(ctx, RenderOptions())
    for r in (with_grid, without):
        r.set_scene(house)
    with_grid.set_irradiance(grid)
    camera = interior_camera(house, rooms)
    step_m = args.walk_m_s / args.fps
    gi_ms, plain_ms, ratios = [], [], []
    for k in range(args.frames + args.warmup):
        view = copy.deepcopy(camera)
        view.yaw_deg += args.turn_deg * k
        view.position_m = (np.asarray(camera.position_m, np.float64)
                           + step_m * k * camera.forward() * np.array([1.0, 0.0, 1.0]))
        order = (with_grid, without) if k % 2 == 0 else (without, with_grid)
        cost = {}
        for r in order:
            ms = r.render(view, SIZE, profile=True).pass_ms
            cost[id(r)] = ms.get("lighting", math.nan) + ms.get("gi_irradiance", 0.0)
        if k >= args.warmup:
            gi_ms.append(cost[id(with_grid)])
            plain_ms.append(cost[id(without)])
            ratios.append(cost[id(with_grid)] / cost[id(without)])
    for r in (with_grid, without):
        r.release()
    return {"checkout": str(Path(__import__("archwalk").__file__).parent.parent),
            "clock": "cpu" if args.cpu_time else "wall",
            "gi_ms": statistics.median(gi_ms), "plain_ms": statistics.median(plain_ms),
            "ratio": statistics.median(ratios), "ratios": [round(x, 3) for x in ratios]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--turn-deg", type=float, default=2.0)
    ap.add_argument("--fps", type=float, default=30.0)
    ap.add_argument("--walk-m-s", type=float, default=1.4)
    ap.add_argument("--frames", type=int, default=12)
    ap.add_argument("--warmup", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=9)
    ap.add_argument("--cpu-time", action="store_true",
                    help="time the passes by process CPU time instead of wall time")
    ap.add_argument("--against", default=None, help="another checkout, measured in turns")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child(args)), flush=True)
        return
    checkouts = [ROOT] + ([Path(args.against).resolve()] if args.against else [])
    passed = ["--turn-deg", str(args.turn_deg), "--fps", str(args.fps),
              "--frames", str(args.frames), "--warmup", str(args.warmup),
              "--walk-m-s", str(args.walk_m_s)] + (["--cpu-time"] if args.cpu_time else [])
    results = {str(c): [] for c in checkouts}
    for k in range(args.rounds):
        for c in (checkouts if k % 2 == 0 else checkouts[::-1]):
            env = {**os.environ, "PYTHONPATH": str(c)}
            run = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child",
                                  *passed], cwd=c, env=env, capture_output=True, text=True,
                                 check=True)
            got = json.loads(run.stdout.strip().splitlines()[-1])
            print(json.dumps({"round": k, **got}), flush=True)
            results[str(c)].append(got)
    for c, got in results.items():
        print(f"{c}: median ratio {statistics.median(g['ratio'] for g in got):.3f} "
              f"(rounds {', '.join('%.2f' % g['ratio'] for g in got)}), with grid "
              f"{statistics.median(g['gi_ms'] for g in got):.1f} ms, without "
              f"{statistics.median(g['plain_ms'] for g in got):.1f} ms")


if __name__ == "__main__":
    main()

"""The viewer while bounce light is baked again after the sun moved: frame times during the bake
against frame times without one, and how long the new light takes to reach the screen.

    xvfb-run -s "-screen 0 1280x800x24" env PYTHONPATH=. python benchmarks/bench_bounce_light.py \
        [--size 1280x720] [--moves 3] [--quality medium]

A real window (glfw) on the sample house, bounce light on, automatic exposure and motion blur off
(so every frame costs the same), the eye inside the hall.  Every frame is rendered (the loop's
still-view shortcut is defeated with `Viewer.invalidate`), so the frame time is what walking
costs.  Per move: ``set:render.sun_azimuth_deg`` turns the sun by 20 degrees, the bake runs in
its background process without the GI cache (`archwalk.app.bounce_light`), and the frames until
the new grid is shown are the "during" sample; the same number of frames after it the "after"
sample.  Latency = sun change to the new grid's first frame (the 0.3 s settling included).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _frames(viewer, count: int) -> list[float]:
    times = []
    for _ in range(count):
        viewer.invalidate()
        t0 = time.perf_counter()
        viewer.step()
        times.append((time.perf_counter() - t0) * 1000.0)
    return times


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--moves", type=int, default=3)
    ap.add_argument("--quality", default="medium")
    args = ap.parse_args()
    w, h = (int(v) for v in args.size.split("x"))
    os.environ.setdefault("ARCHWALK_CONFIG_DIR", tempfile.mkdtemp(prefix="archwalk_bench_cfg_"))
    os.environ.setdefault("ARCHWALK_CACHE_DIR", tempfile.mkdtemp(prefix="archwalk_bench_cache_"))

    from archwalk.app.assets import sample_house_path
    from archwalk.app.events import set_event, start_at_event
    from archwalk.app.viewer import RunOptions, Viewer
    from archwalk.loaders import load_scene
    from archwalk.settings import Settings

    settings = Settings()
    settings.viewer.width, settings.viewer.height, settings.viewer.vsync = w, h, False
    settings.render.gi, settings.render.gi_quality = "on", args.quality
    settings.render.auto_exposure, settings.render.motion_blur = "off", False
    settings.load.use_cache = False          # every move bakes (the scene is loaded once)
    scene = load_scene(str(sample_house_path()))
    run = RunOptions(gamepad=False, ui=False, wait_for_walking=True)
    rows = []
    with Viewer(scene, settings, run, title_name="bench") as v:
        v.step()
        v.push(start_at_event((0.5, 1.7, 2.0), 0.0))      # in the hall, facing north
        deadline = time.perf_counter() + 600.0
        while v.bounce.shown is None and time.perf_counter() < deadline:
            _frames(v, 1)                                  # the first bake (numba warm-up too)
        for move in range(args.moves):
            v.push(set_event("render", "sun_azimuth_deg", 135.0 + 20.0 * (move + 1)))
            before = v.bounce.shown
            t0 = time.perf_counter()
            during = []
            while v.bounce.shown == before and time.perf_counter() < deadline:
                during += _frames(v, 1)
            latency_s = time.perf_counter() - t0
            after = _frames(v, max(10, len(during)))
            stats = v.bounce.status().stats
            rows.append((move, latency_s, stats.get("bake_s"), during, after))
    print(f"sample house, {w}x{h}, quality {args.quality}, every frame rendered\n")
    print("| move | latency s | bake s | frames during | median ms during | p90 during | "
          "median ms after | p90 after |")
    print("|---|---|---|---|---|---|---|---|")
    for move, latency, bake_s, during, after in rows:
        q = lambda xs, f: sorted(xs)[min(len(xs) - 1, int(f * len(xs)))]
        print(f"| {move + 1} | {latency:.2f} | {bake_s} | {len(during)} | "
              f"{statistics.median(during):.1f} | {q(during, 0.9):.1f} | "
              f"{statistics.median(after):.1f} | {q(after, 0.9):.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())

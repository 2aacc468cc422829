"""Bounce light at model open under the live viewer: seconds from the model read to the baked
light on screen, and the frame rate meanwhile, with the view still or turning.

    xvfb-run -s "-screen 0 1600x900x24" env PYTHONPATH=. python benchmarks/bench_bake_at_open.py \
        [--runs 3] [--turn-px-s 0,300] [--quality medium]

Each run is a fresh process (``--one``) doing what ``archwalk --gi`` does on the sample house:
the bake's process started before the model is read (`archwalk.app.bounce_light.prestart`), the
model read, a 1280x720 window with the panel shown (as a start without a FILE shows it), walking
prepared in the background; no cache (every run bakes and builds its levels of detail, as a
model's first open does).  Turning: the mouse moves ``--turn-px-s`` pixels a second to the right
every frame (the input collector's motion, as glfw's cursor callback adds it).  The run ends a
few frames after the light is shown (``gi_shown_s``).  Printed per run: read_to_shown_s, the
bake in its process (``bake_s``, and ``seconds`` with its BVH), frames rendered per second while
it ran, and the load average beside it.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
TIMEOUT_S = 90.0


def one(turn_px_s: float, quality: str) -> dict:
    os.environ["ARCHWALK_CONFIG_DIR"] = tempfile.mkdtemp(prefix="archwalk_bench_cfg_")
    os.environ["ARCHWALK_CACHE_DIR"] = tempfile.mkdtemp(prefix="archwalk_bench_cache_")
    from archwalk.app import bounce_light
    from archwalk.app.assets import sample_house_path
    from archwalk.app.startup import process_age_s
    from archwalk.app.viewer import RunOptions, Viewer
    from archwalk.loaders import load_scene
    from archwalk.settings import Settings

    settings = Settings()
    settings.viewer.width, settings.viewer.height, settings.viewer.vsync = 1280, 720, False
    settings.render.gi, settings.render.gi_quality = "on", quality
    settings.load.use_cache = False
    bounce_light.prestart()
    scene = load_scene(str(sample_house_path()), settings.load)
    read_s = process_age_s()
    run = RunOptions(gamepad=False, panel_visible=True, wait_for_walking=False)
    with Viewer(scene, settings, run, title_name="bench") as v:
        rendered0, t0 = v.stats.rendered, time.perf_counter()
        while v.gi_shown_s is None and time.perf_counter() - t0 < TIMEOUT_S:
            v.collector._dx += turn_px_s * max(time.perf_counter() - v._last_time_s, 0.0)
            v.step()
        seconds = time.perf_counter() - t0
        rendered = v.stats.rendered - rendered0
        stats = v.bounce.status().stats
    shown = v.gi_shown_s
    return {"read_to_shown_s": None if shown is None else round(shown - read_s, 2),
            "bake_s": stats.get("bake_s"), "worker_seconds": stats.get("seconds"),
            "rendered_fps": round(rendered / seconds, 1)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--turn-px-s", default="0,300")
    ap.add_argument("--quality", default="medium")
    ap.add_argument("--one", type=float, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one is not None:
        print(json.dumps(one(args.one, args.quality)))
        return 0
    for turn in (float(t) for t in args.turn_px_s.split(",")):
        rows = []
        for _ in range(args.runs):
            load = os.getloadavg()[0]
            out = subprocess.run([sys.executable, __file__, "--one", str(turn), "--quality",
                                  args.quality], capture_output=True, text=True, check=True)
            row = json.loads(out.stdout.strip().splitlines()[-1])
            row["load"] = round(load, 2)
            rows.append(row)
            print(json.dumps({"turn_px_s": turn, **row}), flush=True)
        done = [r["read_to_shown_s"] for r in rows if r["read_to_shown_s"] is not None]
        print(f"turn {turn:g} px/s: median read_to_shown_s "
              f"{statistics.median(done) if done else None} ({len(done)}/{len(rows)} shown "
              f"within {TIMEOUT_S:g} s), median fps "
              f"{statistics.median(r['rendered_fps'] for r in rows)}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

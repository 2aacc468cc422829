"""Viewer frame time with ID-buffer collision: the synchronous probe against the asynchronous one.

    xvfb-run -s "-screen 0 1920x1080x24" env PYTHONPATH=. python benchmarks/bench_viewer_collision.py \
        [--size 480x270] [--frames 120] [--rounds 3]

Runs `archwalk.app.viewer.Viewer` on the sample house in this process (vsync off), replaying a
scripted walk (``--replay``: ``--frames`` frames of 1/60 s from the spawn point, W held, the
mouse turning 1 px a frame, the collision method set by the first frame's
``set:walk.collision=...`` event), so every variant walks the same frames with 2 physics steps
each, as at 60 fps.  One fresh viewer per variant and round, the order alternating each round
(ray, sync, async, then async, sync, ray, ...) so the machine's drift falls on every variant:

* ``ray``: the exact CPU ray collider (the reference; no GPU probe);
* ``sync``: `IdProbeCollider`, each physics step's probes read back at once (a stall each);
* ``async``: `AsyncIdProbeCollider`, probes submitted each frame, read back 2 frames later.

Each frame is timed whole (events, controller, render, present, swap, then ``ctx.finish()``
so llvmpipe's / the GPU's work is inside the measurement), and the controller's update alone.
Prints median and p95 per variant over every round (the first ``WARMUP_FRAMES`` frames of each
run left out), the path walked, and the async collider's holds (queries answered "hold
still") and measured latency as the viewer's stats show them.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

VARIANTS = {"ray": ("ray", True), "sync": ("idbuffer", False), "async": ("idbuffer", True)}
WARMUP_FRAMES = 5   # the switch and the async probe's first answers (it holds 2 frames)
FRAME_S = 1.0 / 60.0


def _p95(values) -> float:
    return float(np.percentile(np.asarray(values, dtype=np.float64), 95))


def write_walk(path: Path, kind: str, frames: int) -> None:
    """A recording from the spawn point: W held, turning 1 px a frame, collision ``kind``."""
    from archwalk.walk.input import FrameInput
    from archwalk.walk.recording import Recorder

    with Recorder(path, scene_file="house.glb") as rec:
        for i in range(frames):
            rec.write(FrameInput(frame_s=FRAME_S, forward=1.0, look_dx_px=1.0,
                                 events=[f"set:walk.collision={kind}"] if i == 0 else []))


def _timed(update, out: list):
    """``update`` (a `Controller.update`) that appends its run time in ms to ``out``."""
    def timed(frame):
        t0 = time.perf_counter()
        update(frame)
        out.append((time.perf_counter() - t0) * 1000.0)
    return timed


def run_variant(scene, settings, walk: Path, asynchronous: bool) -> dict:
    """Replay ``walk`` in a fresh viewer; per-frame times in ms and what the stats showed."""
    from archwalk.app.viewer import RunOptions, Viewer

    run = RunOptions(replay_path=walk, gamepad=False)
    with Viewer(scene, settings, run, title_name="house.glb") as v:
        v.collision_probe_async = asynchronous
        frame_ms, update_ms, start, holds0 = [], [], None, None
        while True:
            t0 = time.perf_counter()
            if not v.step():
                break
            v.surface.ctx.finish()
            frame = v.stats.frames
            if frame == WARMUP_FRAMES:
                # The first frame's event switched the collider: time its controller from here.
                v.controller.update = _timed(v.controller.update, update_ms)
                start, holds0 = v.controller.eye_m, v.controller.stats.get("holds")
            elif frame > WARMUP_FRAMES:
                frame_ms.append((time.perf_counter() - t0) * 1000.0)
        stats = v.controller.stats
        return {"frame_ms": frame_ms, "update_ms": update_ms,
                "walked_m": float(np.linalg.norm((v.controller.eye_m - start)[[0, 2]])),
                "holds": None if holds0 is None else stats["holds"] - holds0,
                "latency": v.stats.collision_latency_frames, "label": v.stats.collision,
                "error": v.collision_error, "renderer": v.surface.ctx.info.get("GL_RENDERER", "?")}


def main() -> int:
    from archwalk.app.assets import sample_house_path
    from archwalk.commands.view import parse_size
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions
    from archwalk.settings import Settings

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=parse_size, default=(480, 270))
    ap.add_argument("--frames", type=int, default=120)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    if not os.environ.get("DISPLAY"):
        print("needs a display: run under xvfb-run (see the docstring)", file=sys.stderr)
        return 2
    scene = load_scene(sample_house_path(), LoadOptions())
    settings = Settings()
    settings.viewer.width, settings.viewer.height = args.size
    settings.viewer.vsync = False
    results = {name: [] for name in VARIANTS}
    with tempfile.TemporaryDirectory() as tmp:
        walks = {}
        for kind in ("ray", "idbuffer"):
            walks[kind] = Path(tmp) / f"walk-{kind}.jsonl"
            write_walk(walks[kind], kind, WARMUP_FRAMES + args.frames)
        for r in range(args.rounds):
            order = list(VARIANTS) if r % 2 == 0 else list(reversed(VARIANTS))
            for name in order:
                kind, asynchronous = VARIANTS[name]
                out = run_variant(scene, settings, walks[kind], asynchronous)
                if out["error"]:
                    print(f"{name}: {out['error']}", file=sys.stderr)
                    return 1
                results[name].append(out)
    w, h = args.size
    print(f"sample house, {w}x{h}, {results['ray'][0]['renderer']}, {args.rounds} rounds x "
          f"{args.frames} frames of 1/60 s per variant, order alternating")
    print("variant  frame median  frame p95  update median  update p95  walked  holds  "
          "latency  collider (the viewer's stats)")
    for name, runs in results.items():
        frame = [t for r in runs for t in r["frame_ms"]]
        upd = [t for r in runs for t in r["update_ms"]]
        last = runs[-1]
        holds = "-" if last["holds"] is None else f"{statistics.mean(r['holds'] for r in runs):.0f}"
        latency = "-" if last["latency"] is None else f"{last['latency']:g}"
        print(f"{name:<7} {statistics.median(frame):9.1f} ms {_p95(frame):8.1f} ms "
              f"{statistics.median(upd):10.2f} ms {_p95(upd):8.2f} ms "
              f"{statistics.mean(r['walked_m'] for r in runs):6.2f} m {holds:>5}  {latency:>5}    "
              f"{last['label']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

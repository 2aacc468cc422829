"""Soak run: many offscreen frames while walking a replayed path through the sample house,
reporting memory growth, live GL objects and frame times.

    PYTHONPATH=. python benchmarks/soak.py                 # 10 000 frames at 160x120
    PYTHONPATH=. python benchmarks/soak.py --frames 2000 --size 320x240 --every 250

The path: a visitor steered (by `make_path`) from the front garden, round the house, in through
the front door, along the hall and up the stairs to the landing, recorded with
`archwalk.walk.recording.Recorder` and replayed with `Replayer` (as a recorded session would be)
through a `Controller` against the ray caster; the replay loops until the frame count is
reached.  Each frame renders the beauty image (every effect of the defaults on, motion blur
on) and reads one pixel back (so the GPU really finishes it).

Reported: RSS (/proc/self/statm) every ``--every`` frames, the growth after the first report
(the warm-up), live GL objects counted by the driver after the warm-up and at the end, and frame-time
percentiles (wall clock of render + read-back).  tests/test_long_soak.py runs a short version.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
FPS = 30.0
# Waypoints (file frame, metres, x/z) from the front garden round the house and up the stairs;
# assets/house.json: front door at z ~ 4.2 near x = 0, stair foot (1.2, 3.6), arrival (1.2, -2.08).
WAYPOINTS = [(0.0, 9.0), (8.5, 9.0), (8.5, -8.5), (-8.5, -8.5), (-8.5, 9.0), (0.0, 9.0),
             (0.0, 5.5), (0.0, 4.6), (1.2, 3.9), (1.2, 3.6), (1.2, -2.0)]
ARRIVE_M = 0.35
LOOK_DEG_PER_PX = 0.12


def _yaw_towards(eye, target) -> float:
    """Yaw (degrees; 0 looks along -Z, +90 along +X) from ``eye`` to ``target`` (x, z)."""
    dx, dz = target[0] - eye[0], target[1] - eye[2]
    return math.degrees(math.atan2(dx, -dz))


def make_path(scene, caster, path, max_frames: int = 4000) -> int:
    """Steer a walking visitor through WAYPOINTS (turning with mouse look, walking forward) and
    record the inputs to ``path`` (a walk recording).  Returns the number of frames."""
    from archwalk.walk.controller import Controller
    from archwalk.walk.input import FrameInput
    from archwalk.walk.options import WalkOptions
    from archwalk.walk.recording import Recorder

    start = WAYPOINTS[0]
    ctrl = Controller(WalkOptions(), caster, eye_m=(start[0], 1.7, start[1] + 2.0),
                      yaw_deg=0.0, look_deg_per_px=LOOK_DEG_PER_PX, origin_m=scene.origin_m)
    frames = 0
    with Recorder(path, controller=ctrl, scene_file="house.glb") as rec:
        for target in WAYPOINTS:
            stuck = 0
            while frames < max_frames:
                eye = ctrl.eye_m
                if math.hypot(target[0] - eye[0], target[1] - eye[2]) < ARRIVE_M:
                    break
                turn = (_yaw_towards(eye, target) - ctrl.yaw_deg + 180.0) % 360.0 - 180.0
                turn = max(-12.0, min(12.0, turn))       # a smooth turn, at most 12 deg a frame
                frame = FrameInput(frame_s=1.0 / FPS, forward=1.0 if abs(turn) < 45 else 0.3,
                                   look_dx_px=turn / LOOK_DEG_PER_PX)
                rec.write(frame)
                before = np.array(ctrl.eye_m)
                ctrl.update(frame)
                frames += 1
                stuck = stuck + 1 if np.linalg.norm(ctrl.eye_m - before) < 1e-3 else 0
                if stuck > 60:          # blocked (a wall): go on to the next waypoint
                    break
    return frames


def _parse_size(text: str) -> tuple[int, int]:
    w, h = text.lower().split("x")
    return int(w), int(h)


def soak(frames: int = 10_000, size=(160, 120), every: int = 500, out=print) -> dict:
    """Run the soak; returns the report (also written line by line through ``out``)."""
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions
    from archwalk.render import gldebug
    from archwalk.render.context import create_offscreen_context
    from archwalk.render.options import RenderOptions
    from archwalk.render.renderer import Renderer
    from archwalk.walk.raycast import RayCaster
    from archwalk.walk.recording import Replayer

    scene = load_scene(REPO / "assets" / "house.glb", LoadOptions(use_cache=False))
    caster = RayCaster.from_scene(scene)
    ctx = create_offscreen_context()
    renderer = Renderer(ctx, RenderOptions(motion_blur=True))
    renderer.set_scene(scene)
    with tempfile.TemporaryDirectory() as tmp:
        recording = Path(tmp) / "soak_walk.jsonl"
        path_frames = make_path(scene, caster, recording)
        replay = Replayer(recording)
        inputs = list(replay)
    ctrl = replay.make_controller(caster, origin_m=scene.origin_m)
    top_y = float(ctrl.eye_m[1])
    names_start = None     # counted after the warm-up (programs are compiled on first use)
    rss_mb, frame_ms = [], np.empty(frames)
    t_start = time.perf_counter()
    for i in range(frames):
        k = i % len(inputs)
        if k == 0 and i > 0:
            ctrl = replay.make_controller(caster, origin_m=scene.origin_m)   # loop the walk
        ctrl.update(inputs[k])
        top_y = max(top_y, float(ctrl.eye_m[1]))
        t0 = time.perf_counter()
        renderer.render(ctrl.camera(renderer.options.fov_y_deg), size)
        renderer.object_at(size[0] // 2, size[1] // 2)     # a read-back: the frame is done
        frame_ms[i] = (time.perf_counter() - t0) * 1000.0
        if ctx.error != "GL_NO_ERROR":
            raise RuntimeError(f"GL error at frame {i}")
        if i % every == 0 or i == frames - 1:
            rss_mb.append((i, gldebug.rss_bytes() / 2**20))
            if names_start is None and i > 0:
                names_start = gldebug.live_gl_names(ctx)
            out(f"frame {i:6d}  RSS {rss_mb[-1][1]:8.1f} MB  "
                f"last {every} frames median {np.median(frame_ms[max(0, i - every):i + 1]):6.2f} ms")
    wall_s = time.perf_counter() - t_start
    names_end = gldebug.live_gl_names(ctx)
    renderer.release()
    ctx.release()
    base = rss_mb[1][1] if len(rss_mb) > 2 else rss_mb[0][1]
    report = {
        "frames": frames, "size": list(size), "path_frames": path_frames,
        "highest_eye_y_m": round(top_y, 3),
        "rss_mb": [[i, round(m, 1)] for i, m in rss_mb],
        "rss_growth_after_warmup_mb": round(rss_mb[-1][1] - base, 2),
        "rss_max_minus_min_after_warmup_mb": round(max(m for _, m in rss_mb[1:] or rss_mb)
                                                   - min(m for _, m in rss_mb[1:] or rss_mb), 2),
        "gl_objects_after_warmup": names_start, "gl_objects_end": names_end,
        "frame_ms": {"median": round(float(np.median(frame_ms)), 3),
                     "p95": round(float(np.percentile(frame_ms, 95)), 3),
                     "p99": round(float(np.percentile(frame_ms, 99)), 3),
                     "max": round(float(frame_ms.max()), 3),
                     "first_100_median": round(float(np.median(frame_ms[:100])), 3),
                     "last_100_median": round(float(np.median(frame_ms[-100:])), 3)},
        "wall_s": round(wall_s, 1),
    }
    return report


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=10_000)
    parser.add_argument("--size", default="160x120")
    parser.add_argument("--every", type=int, default=500, help="report RSS every N frames")
    args = parser.parse_args(argv)
    report = soak(args.frames, _parse_size(args.size), args.every)
    print(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(REPO))
    sys.exit(main())

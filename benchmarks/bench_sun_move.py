"""While the sun moves: the shadow-map pass against the G-buffer pass of the same frame, on a
big estate from the street and on the house alone, two archwalk trees alternating.

    python benchmarks/bench_sun_move.py --baseline /path/to/other/worktree \\
        [--estate PATH] [--size 1280x720] [--rounds 6] [--frames 3] [--json out.json]

Each tree runs in a process of its own (``PYTHONPATH`` = the tree), loads the estate (default
the 5 M one of ``benchmarks/bench_scale.py``) and the 556k house of ``benchmarks/bench_lod.py``,
attaches their levels of detail (``lod_pixel_error`` 1, from the scene cache when made before)
and looks from `bench_lod.street_camera` (the house from the same place relative to it).
Rounds alternate between the trees; in a round each renders ``frames`` frames of the estate
and then of the house with ``profile=True`` (ctx.finish() around each pass), the sun's azimuth
moved 0.5 degrees before every frame (the day animated, a drag of the slider).  Reported per
tree, medians over all frames: the ``shadow_map`` pass, the ``gbuffer`` pass, the whole frame
(every pass), each map drawn (timed on its own with ctx.finish() around it) and its
triangles, and the estate / house frame ratio.  Without
``--baseline`` only this tree is measured.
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

HERE = Path(__file__).resolve().parent
FOLDER = Path(tempfile.gettempdir()) / "archwalk_bench_scale"
STEP_DEG = 0.5


def time_maps(ctx, shadow) -> dict:
    """Wrap ``shadow``'s map drawing: each frame the returned dict holds {"whole" or "near":
    (ms with ctx.finish() around it, triangles)} of the maps it drew."""
    maps = {}
    draw = shadow._draw

    def timed(frame, target, fit, key):
        ctx.finish()
        t0, triangles = time.perf_counter(), frame.shadow_triangles
        draw(frame, target, fit, key)
        ctx.finish()
        maps["whole" if target is shadow.whole else "near"] = (
            (time.perf_counter() - t0) * 1000.0, frame.shadow_triangles - triangles)

    shadow._draw = timed
    return maps


def serve(estate_path: Path, size) -> None:
    """Child: load both models, then answer each ``round <frames>`` line on stdin with one
    JSON line of per-frame numbers."""
    import archwalk     # from PYTHONPATH's tree, before bench_lod puts this one first
    from archwalk.loaders import load_scene
    from archwalk.render.context import create_offscreen_context
    from archwalk.render.options import RenderOptions
    from archwalk.render.renderer import Renderer

    sys.path.insert(0, str(HERE))
    import bench_lod

    ctx = create_offscreen_context()
    views = {}
    for name, path in (("estate", estate_path), ("house", bench_lod.house_file())):
        scene = load_scene(path)
        renderer = Renderer(ctx, RenderOptions(lod_pixel_error=1.0))
        renderer.set_scene(scene)
        renderer.wait_for_lod()
        camera = bench_lod.street_camera(*bench_lod.view_of(scene))
        maps = time_maps(ctx, renderer.shadow_pass)
        for _ in range(6):                 # programs, the occlusion culler's visible set
            renderer.options.sun_azimuth_deg += STEP_DEG
            renderer.render(camera, size, profile=True)
        views[name] = (renderer, camera, maps)
    print(json.dumps({"ready": archwalk.__file__}), flush=True)
    for line in sys.stdin:
        if not line.startswith("round"):
            break
        frames = int(line.split()[1])
        out = {}
        for name, (renderer, camera, maps) in views.items():
            rows = []
            for _ in range(frames):
                renderer.options.sun_azimuth_deg += STEP_DEG
                maps.clear()
                st = renderer.render(camera, size, profile=True)
                whole, near = maps.get("whole", (0.0, 0)), maps.get("near", (0.0, 0))
                rows.append({"shadow_ms": st.pass_ms.get("shadow_map", 0.0),
                             "whole_ms": whole[0], "whole_triangles": whole[1],
                             "near_ms": near[0], "near_triangles": near[1],
                             "gbuffer_ms": st.pass_ms.get("gbuffer", 0.0),
                             "frame_ms": sum(st.pass_ms.values()),
                             "shadow_triangles": st.shadow_triangles,
                             "triangles": st.triangles})
            out[name] = rows
        print(json.dumps(out), flush=True)
    for renderer, _, _ in views.values():
        renderer.release()
    ctx.release()


def summary(rows: dict) -> dict:
    med = {name: {k: statistics.median(r[k] for r in frames) for k in frames[0]}
           for name, frames in rows.items()}
    med["estate_over_house_frame"] = med["estate"]["frame_ms"] / med["house"]["frame_ms"]
    med["estate_whole_over_gbuffer"] = med["estate"]["whole_ms"] / med["estate"]["gbuffer_ms"]
    return med


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--estate", type=Path, default=FOLDER / "estate_5M_normals.glb")
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--rounds", type=int, default=6)
    ap.add_argument("--frames", type=int, default=3)
    ap.add_argument("--baseline", type=Path, help="another archwalk tree, measured alternating")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--serve", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    size = tuple(int(v) for v in args.size.split("x"))
    if args.serve:
        serve(args.estate, size)
        return 0
    if not args.estate.exists():
        print(f"{args.estate}: no such estate (make it with benchmarks/bench_scale.py)")
        return 2
    trees = {"this": HERE.parent}
    if args.baseline is not None:
        trees = {"baseline": args.baseline.resolve(), "this": HERE.parent}
    children = {}
    for name, tree in trees.items():
        env = dict(os.environ, PYTHONPATH=str(tree))
        children[name] = subprocess.Popen(
            [sys.executable, str(HERE / "bench_sun_move.py"), "--serve", "--estate",
             str(args.estate), "--size", args.size], cwd=str(tree), env=env,
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        ready = json.loads(children[name].stdout.readline())["ready"]    # loaded, warmed up
        print(f"{name}: {ready}", flush=True)
    rows = {name: {"estate": [], "house": []} for name in trees}
    for _ in range(args.rounds):
        for name, child in children.items():
            child.stdin.write(f"round {args.frames}\n")
            child.stdin.flush()
            for model, frames in json.loads(child.stdout.readline()).items():
                rows[name][model] += frames
    for child in children.values():
        child.stdin.write("quit\n")
        child.stdin.close()
        child.wait()
    result = {name: summary(r) for name, r in rows.items()}
    for name, med in result.items():
        e, h = med["estate"], med["house"]
        print(f"{name}: estate whole map {e['whole_ms']:.1f} ms ({e['whole_triangles']:.0f} "
              f"triangles), near map {e['near_ms']:.1f} ms ({e['near_triangles']:.0f}), "
              f"shadow_map pass {e['shadow_ms']:.1f} ms, G-buffer {e['gbuffer_ms']:.1f} ms "
              f"({e['triangles']:.0f}), frame {e['frame_ms']:.1f} ms; house shadow_map "
              f"{h['shadow_ms']:.1f} ms ({h['shadow_triangles']:.0f}), frame {h['frame_ms']:.1f} "
              f"ms; whole map / G-buffer {med['estate_whole_over_gbuffer']:.2f}x, estate / house "
              f"frame {med['estate_over_house_frame']:.2f}x")
    if args.json:
        args.json.write_text(json.dumps({"medians": result, "frames": rows}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

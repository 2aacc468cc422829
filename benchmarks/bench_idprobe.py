"""Object-ID probe accuracy and cost against exact CPU ray casts, on the sample house.

    PYTHONPATH=. python benchmarks/bench_idprobe.py [--poses 40]

For 16^2, 32^2, 64^2 and 128^2 probes of the body's motion box (0.52 m x 1.45 m, 1.5 m deep)
at random poses in the house's rooms it prints:
* same-ray error: |probe nearest distance - nearest of the CPU rays through the same pixel
  centres| (depth precision alone);
* sampling error: |probe nearest distance - a 512^2 ray grid's| and the same for the round-body
  travel (`round_travel`), i.e. what the coarse grid misses between its samples;
* cost: a synchronous probe (render + read back, a stall) and an asynchronous one (submit +
  map the slot written ``latency`` frames earlier), against the CPU ray grid at the same
  resolution measured in the same run (ratio = probe / rays).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from archwalk.bench.idbuffer import body_boxes  # shared with `archwalk bench`
from archwalk.loaders import load_scene
from archwalk.loaders.options import LoadOptions
from archwalk.render.context import create_offscreen_context
from archwalk.probe.idprobe import IdProbe
from archwalk.walk.collide import RayCollider
from archwalk.walk.raycast import RayCaster

ROOT = Path(__file__).resolve().parents[1]


def poses(desc, scene, count, seed=1):
    return body_boxes(desc, scene, count, seed)


def timed(fn, repeat):
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return float(np.median(ts))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--poses", type=int, default=40)
    args = ap.parse_args()
    desc = json.loads((ROOT / "assets" / "house.json").read_text())
    scene = load_scene(ROOT / "assets" / "house.glb", LoadOptions(use_cache=False))
    caster = RayCaster.from_scene(scene)
    boxes = poses(desc, scene, args.poses)
    ref = RayCollider(caster, sweep_resolution=512)
    refs = [ref.sweep(b) for b in boxes]
    ctx = create_offscreen_context()
    print(f"sample house: {scene.triangle_count} triangles, {len(boxes)} poses, "
          f"{ctx.info['GL_RENDERER']}")
    print(f"{'res':>5} {'same-ray err mm (med/max)':>26} {'sampling err mm (med/p95/max)':>30} "
          f"{'travel err mm (med/max)':>24} {'sync ms':>8} {'async ms':>8} {'rays ms':>8} "
          f"{'sync/rays':>9} {'async/rays':>10}")
    for n in (16, 32, 64, 128):
        probe = IdProbe(ctx, scene, resolution=n)
        rays = RayCollider(caster, sweep_resolution=n)
        same, samp, trav = [], [], []
        for box, r in zip(boxes, refs):
            hp = probe.sweep(box)
            hr = rays.sweep(box)
            if hp is not None and hr is not None:
                same.append(abs(hp.distance_m - hr.distance_m))
            if hp is not None and r is not None:
                samp.append(abs(hp.distance_m - r.distance_m))
                trav.append(abs(hp.travel_m - r.travel_m))
        sync = timed(lambda: [probe.sweep(b) for b in boxes], 3) / len(boxes)

        def async_frames():
            for b in boxes:
                probe.submit_sweep(b)
                probe.poll()
        asyn = timed(async_frames, 3) / len(boxes)
        cpu = timed(lambda: [rays.sweep(b) for b in boxes], 3) / len(boxes)
        mm = lambda v, q: 1e3 * float(np.percentile(v, q)) if v else float("nan")
        print(f"{n:>4}² {mm(same, 50):>12.4f} / {mm(same, 100):<11.4f} "
              f"{mm(samp, 50):>9.2f} / {mm(samp, 95):.2f} / {mm(samp, 100):<8.2f} "
              f"{mm(trav, 50):>10.2f} / {mm(trav, 100):<10.2f} {sync * 1e3:>8.3f} {asyn * 1e3:>8.3f} "
              f"{cpu * 1e3:>8.3f} {sync / cpu:>9.2f} {asyn / cpu:>10.2f}")
        latency = probe.latency_frames
        probe.release()
    print(f"latency of the asynchronous read-back: {latency} frames (ring of {latency + 1} "
          "pixel-pack buffers); the synchronous sweep used for collision has 0 frames of latency "
          "and stalls until the GPU is done")
    walk_costs(ctx, scene, caster)
    ctx.release()


def walk_costs(ctx, scene, caster):
    """Controller cost per 60 fps frame, 4 s along the hall and up the stairs, per collider."""
    from archwalk.probe.sync_collider import IdProbeCollider
    from archwalk.probe.async_collider import AsyncIdProbeCollider
    from archwalk.walk.collide import BothCollider
    from archwalk.walk.controller import Controller
    from archwalk.walk.input import FrameInput
    from archwalk.walk.options import WalkOptions

    results = {}
    for name in ("ray", "idbuffer (sync)", "idbuffer (async)", "both"):
        probe = None
        if name == "ray":
            collider = RayCollider(caster)
        elif name == "idbuffer (async)":
            collider = AsyncIdProbeCollider(ctx, scene)
        else:
            probe = IdProbe(ctx, scene)
            collider = IdProbeCollider(probe)
            if name == "both":
                collider = BothCollider(RayCollider(caster), collider)
        c = Controller(WalkOptions(), collider, eye_m=(1.2, 1.7, 3.6), origin_m=scene.origin_m)
        t = time.perf_counter()
        for _ in range(240):
            c.update(FrameInput(frame_s=1 / 60, forward=1.0))
        results[name] = (time.perf_counter() - t) / 240
        end = c.eye_m
        if probe is not None:
            probe.release()
        elif hasattr(collider, "release"):
            collider.release()
        print(f"walk, {name:<17} {results[name] * 1e3:7.3f} ms/frame  "
              f"({results[name] / results['ray']:.2f} x ray)  end {np.round(end, 3).tolist()}")


if __name__ == "__main__":
    main()

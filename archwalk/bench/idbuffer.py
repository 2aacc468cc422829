"""`archwalk bench` section ``idbuffer``: the GPU object-ID probe (`archwalk.probe.idprobe`)
against exact CPU ray casts, on the sample house, after benchmarks/bench_idprobe.py.

At random body poses in the house's rooms the body's motion box (0.52 m x 1.45 m, 1.5 m deep)
is probed at 16², 32², 64² and 128².  Reference: a 512² grid of exact BVH rays over the same box
(`RayCollider(sweep_resolution=512)`).  Errors: |nearest distance - reference| in mm (median and
p95) and the wrong-object rate (the nearest object differs, or one side found nothing).  Time
per query: a synchronous probe (render, read back, decode: it waits for the GPU, so it includes
the read-back latency) and, beside it, the asynchronous submit + poll; the ratio is against
exact rays on the same n² grid measured in the same run (also listed, with its own error).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from archwalk.bench.measure import row, spread, time_calls

SECTION = "idbuffer"
RESOLUTIONS = (16, 32, 64, 128)
REFERENCE = "exact BVH rays on a 512² grid over the same motion box"


def body_boxes(desc: dict, scene, count: int, seed: int = 1) -> list:
    """``count`` motion boxes at random places and headings in the rooms of ``desc``
    (assets/house.json), scene frame."""
    from archwalk.walk.collide import SweepBox

    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        room = desc["rooms"][int(rng.integers(len(desc["rooms"])))]
        p = rng.uniform(np.array(room["min"]) + 0.3, np.array(room["max"]) - 0.3)
        p[1] = room["min"][1] + 0.35 + 0.725
        a = rng.uniform(0, 2 * np.pi)
        f = np.array([np.sin(a), 0.0, -np.cos(a)])
        out.append(SweepBox(scene.to_scene_frame(p), f, np.array([0.0, 1.0, 0.0]),
                            0.26, 0.725, 1.5))
    return out


def _errors(hits, refs) -> dict:
    dist, wrong = [], 0
    for h, r in zip(hits, refs):
        if (h is None) != (r is None):
            wrong += 1
        elif h is not None:
            dist.append(abs(h.distance_m - r.distance_m) * 1e3)
            wrong += int(h.object_index != r.object_index)
    s = spread(dist)
    return {"dist_err_mm_median": s["median"],
            "dist_err_mm_p95": float(np.percentile(dist, 95)) if dist else math.nan,
            "wrong_object_rate": wrong / max(1, len(refs))}


def run(ctx, scene, house_json: Path, quick: bool, log=print) -> tuple[list[dict], list[str]]:
    from archwalk.probe.idprobe import IdProbe
    from archwalk.walk.collide import RayCollider
    from archwalk.walk.raycast import RayCaster

    count = 20 if quick else 60
    repeats = 3 if quick else 5
    boxes = body_boxes(json.loads(Path(house_json).read_text()), scene, count)
    caster = RayCaster.from_scene(scene)
    reference = RayCollider(caster, sweep_resolution=512)
    refs = [reference.sweep(b) for b in boxes]
    rows, latency = [], 0
    # A Renderer frame with reversed-Z leaves depth_func ">" set and IdProbe does not set its
    # own, so after one the probe finds nothing; set GL's default for it (reported upstream).
    ctx.depth_func = "<"
    # IdProbe.release deletes its framebuffer even while bound: bind a live one first
    from archwalk.bench.frame import live_binding

    bound = live_binding(ctx)
    for n in RESOLUTIONS:
        rays = RayCollider(caster, sweep_resolution=n)
        probe = IdProbe(ctx, scene, resolution=n)
        try:
            per_query = 1e3 / len(boxes)       # ms per query from the time of all poses
            t_rays = time_calls(lambda: [rays.sweep(b) for b in boxes], repeats,
                                scale=per_query)
            t_sync = time_calls(lambda: [probe.sweep(b) for b in boxes], repeats,
                                scale=per_query)

            def async_queries():
                for b in boxes:
                    probe.submit_sweep(b)
                    probe.poll()
            t_async = time_calls(async_queries, repeats, scale=per_query)
            probe_hits = [probe.sweep(b) for b in boxes]
            latency = probe.latency_frames
        finally:
            bound.use()
            probe.release()
        ray_hits = [rays.sweep(b) for b in boxes]
        base = f"exact rays {n}²"
        rows.append(row(SECTION, f"{n}²", base, t_rays, "ms", _errors(ray_hits, refs),
                        REFERENCE, base, t_rays["median"], resolution=n))
        rows.append(row(SECTION, f"{n}²", f"ID probe {n}² (sync)", t_sync, "ms",
                        _errors(probe_hits, refs), REFERENCE, base, t_rays["median"],
                        resolution=n, async_ms=t_async["median"]))
        log(f"  idbuffer {n}²: done")
    return rows, ["the depth test is reset to GL's default before probing: IdProbe does not set "
                  "it, and after a reversed-Z Renderer frame (depth_func '>') it finds nothing",
                  f"{count} poses; the asynchronous read-back answers {latency} frames later "
                  "(a ring of pixel-pack buffers); the viewer's collision uses it, "
                  "`archwalk walk` the synchronous sweep"]

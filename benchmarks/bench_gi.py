"""Benchmark of the bounce-light bake (`archwalk.gi`) on the sample house.

For a few probe spacings, rays per probe and bounce counts it bakes assets/house.glb (bounds:
``--bounds building``, the default, is what ``archwalk render --gi`` and the viewer bake,
`archwalk.gi.extent.bake_bounds`; ``--bounds rooms`` the rooms of assets/house.json grown by
0.3 m, the table before the grid was cut to the building) and prints bake seconds (and their
split, `BakeResult.timings`), probe count, rays/s (probe rays + shadow rays over the bake's
wall time) and the error of `probes.sample` against
the reference path tracer (`pathtrace.irradiance`, 8000 paths, its own standard error printed)
at interior points: each room's floor, ceiling and four walls at their centres (mean and 95th
percentile relative error over all three channels of the points the light reaches).  The leak row
is the two-room scene of tests/test_gi_bake.py: the dark room's largest irradiance over the lit
room's mean.  ``--triangles N`` also bakes the house with every triangle split in four until it
has at least N triangles (the same surfaces, a deeper BVH).

    PYTHONPATH=. python benchmarks/bench_gi.py [--quick] [--triangles 500000] [--bounds rooms]
        [--rows 0.75:256:16,0.75:256:8]

The first bake includes numba's compile of `probes.sample` unless its disk cache is warm; the
rows are run after one warm-up bake.  Times on a shared machine: expect +-30 % noise.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from archwalk.gi import pathtrace  # noqa: E402
from archwalk.gi.bake import BakeSettings, bake  # noqa: E402
from archwalk.gi.extent import bake_bounds  # noqa: E402
from archwalk.gi.lights import SunSky  # noqa: E402
from archwalk.gi.probes import sample  # noqa: E402
from archwalk.gi.quality import settings_for  # noqa: E402
from archwalk.gi.surfaces import LightScene  # noqa: E402
from archwalk.loaders import load_scene  # noqa: E402
from archwalk.render.frame import sun_direction  # noqa: E402


def interior_points(scene, rooms):
    pts, nrm, boxes = [], [], []
    e = 0.01
    for room in rooms:
        lo = scene.to_scene_frame(room["min"])
        hi = scene.to_scene_frame(room["max"])
        c = 0.5 * (lo + hi)
        boxes.append((lo, hi))
        for p, n in (((c[0], lo[1] + e, c[2]), (0, 1, 0)), ((c[0], hi[1] - e, c[2]), (0, -1, 0)),
                     ((lo[0] + e, c[1], c[2]), (1, 0, 0)), ((hi[0] - e, c[1], c[2]), (-1, 0, 0)),
                     ((c[0], c[1], lo[2] + e), (0, 0, 1)), ((c[0], c[1], hi[2] - e), (0, 0, -1))):
            pts.append(p)
            nrm.append(n)
    lo = np.min([b[0] for b in boxes], axis=0) - 0.3
    hi = np.max([b[1] for b in boxes], axis=0) + 0.3
    return np.array(pts, float), np.array(nrm, float), (lo, hi)


def subdivide(tris, albedo, at_least):
    while tris.shape[0] < at_least:
        a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
        ab, bc, ca = 0.5 * (a + b), 0.5 * (b + c), 0.5 * (c + a)
        tris = np.concatenate([np.stack(t, axis=1) for t in
                               ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))])
        albedo = np.tile(albedo, (4, 1))
    return tris.astype(np.float32).astype(np.float64), albedo


def leak_ratio(settings):
    import test_gi_bake as scenes

    tris = np.concatenate([scenes._room_walls(0.0, 4.0, True),
                           scenes._room_walls(-4.2, -0.2, False, east_wall=False)])
    ls = LightScene(tris, np.full((len(tris), 3), 0.8))
    light = SunSky.from_sun(scenes.EAST_SUN)
    grid = bake(ls, light, settings, bounds=((-4.2, 0, 0), (4, 3, 4))).grid
    lit = sample(grid, *scenes._wall_points(0.0, 4.0))
    dark = sample(grid, *scenes._wall_points(-4.2, -0.2))
    return float(dark.max() / lit.mean())


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--triangles", type=int, default=0)
    ap.add_argument("--bounds", choices=("building", "rooms"), default="building")
    ap.add_argument("--rows", default="", help="spacing:rays:bounces,... instead of the table")
    args = ap.parse_args(argv)
    print(f"cores {os.cpu_count()}, load {os.getloadavg()[0]:.1f}")
    scene = load_scene(ROOT / "assets" / "house.glb")
    rooms = json.loads((ROOT / "assets" / "house.json").read_text())["rooms"]
    ls = LightScene.from_scene(scene)
    light = SunSky.from_sun(sun_direction(160.0, 35.0))
    pts, nrm, bounds = interior_points(scene, rooms)
    if args.bounds == "building":
        bounds = bake_bounds(ls)
    print(f"bounds ({args.bounds}): {np.round(bounds[0], 2)} .. {np.round(bounds[1], 2)}")
    t = time.perf_counter()
    ref = pathtrace.irradiance(ls, light, pts, nrm, paths=1000 if args.quick else 8000, seed=7)
    ok = ref.irradiance.min(axis=1) > 1e-3  # points the light reaches at all
    print(f"reference: {len(pts)} points ({int(ok.sum())} lit), {ref.paths} paths, "
          f"{time.perf_counter() - t:.1f} s, median relative stderr "
          f"{np.median(ref.stderr[ok] / ref.irradiance[ok]):.3f}")
    bake(ls, light, BakeSettings(spacing_m=1.0, rays_per_probe=32, bounces=2), bounds)  # warm-up
    rows = [(0.5, 256, 8), (0.75, 128, 8), (0.75, 256, 4), (0.75, 256, 6), (0.75, 256, 8),
            (0.75, 256, 16), (0.75, 512, 8), (0.75, 512, 16), (1.0, 256, 8)]
    if args.quick:
        rows = rows[1:3]
    if args.rows:
        rows = [(float(a), int(b), int(c)) for a, b, c in
                (row.split(":") for row in args.rows.split(","))]
    print("spacing_m rays bounces | probes inactive bake_s Mrays/s | mean_rel p95_rel | leak | "
          "split")
    for spacing, rays, bounces in rows:
        s = BakeSettings(spacing_m=spacing, rays_per_probe=rays, bounces=bounces)
        res = bake(ls, light, s, bounds)
        timings = f"trace {res.timings['trace_s']:.2f} s, bounces {res.timings['bounces_s']:.2f} s"
        got = sample(res.grid, pts, nrm)
        rel = (np.abs(got - ref.irradiance) / np.maximum(ref.irradiance, 1e-9))[ok]
        print(f"{spacing:9.2f} {rays:4d} {bounces:7d} | {res.grid.probe_count:6d} {res.inactive:8d} "
              f"{res.seconds:6.2f} {res.rays / res.seconds / 1e6:7.2f} | {rel.mean():8.3f} "
              f"{np.percentile(rel, 95):7.3f} | {leak_ratio(s):.4f} | {timings}")
    if args.triangles:
        big, albedo = subdivide(ls.triangles, ls.albedo, args.triangles)
        t = time.perf_counter()
        big_ls = LightScene(big, albedo)
        build_s = time.perf_counter() - t
        t = time.perf_counter()
        big_bounds = bake_bounds(big_ls) if args.bounds == "building" else bounds
        bounds_s = time.perf_counter() - t
        res = bake(big_ls, light, settings_for("medium"), big_bounds)
        print(f"{big.shape[0]} triangles: BVH {build_s:.1f} s, bounds {bounds_s:.2f} s, bake "
              f"{res.seconds:.1f} s (trace {res.timings['trace_s']:.1f} s, bounces "
              f"{res.timings['bounces_s']:.1f} s; quality medium), {res.grid.probe_count} probes, "
              f"{res.rays / res.seconds / 1e6:.2f} Mrays/s")


if __name__ == "__main__":
    main()

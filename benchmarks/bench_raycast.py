"""Benchmark of the BVH ray caster (`archwalk.walk.raycast.RayCaster`).

For closed noisy geodesic spheres of about 50k, 500k and 2M triangles (robustness: watertightness
is tested on them), and for real architecture (archwalk/bench/raycast_arch.py): assets/house.glb,
the house with every triangle split in four until it has at least 500k ("house split"), and the
house placed 3x3 on a ground plane ("site 3x3"), rays starting inside the rooms of
assets/house.json; spheres with the vertices rounded to float32 as a loaded scene's positions are
(the caster then stores its triangles float32), plus one 500k row with the float64 values (its
float64 storage path), it measures: build seconds, microseconds per 9-ray collision query (a 3x3
patch of parallel rays: one cast_batch of 9 at random places ("cold": every query misses the
caches), the same patch moving 1 cm per query as the controller moves ("path"), 9 cast() calls, and
the same call with 9 zero directions, answered without any traversal ("call": the Python and
dispatch cost inside every query)), batch rays/s (random interior origins and directions), bytes
per triangle, and the leak count of the watertightness test (rays from inside aimed exactly at
vertices and edge points).  Baselines measured in the same run: trimesh's pure-numpy ray module
(trimesh.ray.ray_triangle, needs rtree; small batches), a brute-force numpy Möller–Trumbore (small
sizes), and Embree through embreex when importable (`pip install embreex`): its build, its 9-ray
query (cold and along the path) and its batch are timed in alternating rounds with archwalk's, and
the median of the rounds' ratios is reported, which a slow stretch of the shared machine moves less
than either time; its leaks are counted on the same aimed rays, and its batch hits are compared
with archwalk's ray by ray (hit mismatch: one hits and the other misses, or the distances differ by
more than 1 mm + 1e-5 of the distance).  On the architecture scenes also the rays per second of a
bounce-light bake (quality low) of the same triangles, the caster's real workload, next to both.
Also the JIT cost: first run with a fresh numba cache, then import + first calls with it warm.

    PYTHONPATH=. python benchmarks/bench_raycast.py [--quick] [--json OUT]

Timings are the best of a few repeats; on a shared machine expect +-30 % noise.  The `cores`
line says how much a 2-thread numba loop actually gained over one thread during the run, and the
load average is printed at the start and the end.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from archwalk.walk.raycast import RayCaster  # noqa: E402


# ---------------------------------------------------------------- scenes
# shared with `archwalk bench` (section raycast)
from archwalk.bench.raycast import aimed_rays, embree_query, embree_scene  # noqa: E402
from archwalk.bench.raycast import geodesic_sphere  # noqa: E402
from archwalk.bench.raycast import brute_force as brute_force_numpy  # noqa: E402
from archwalk.bench import raycast_arch  # noqa: E402


def _unit(v):
    return v / np.linalg.norm(v)


def best_of(fn, repeats=5):
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def paired(fa, fb, repeats=5):
    """Rounds that time fa, then fb: (best a, best b, median of the rounds' a/b ratios).  A slow
    stretch of the shared machine hits both halves of a round, so the ratio is steadier than
    either time."""
    ta, tb = [], []
    for _ in range(repeats):
        ta.append(best_of(fa, 1))
        tb.append(best_of(fb, 1))
    return min(ta), min(tb), float(np.median(np.array(ta) / np.array(tb)))


# ---------------------------------------------------------------- baselines
def trimesh_caster(verts, faces):
    try:
        import rtree  # noqa: F401  trimesh's ray_triangle needs it for its broad phase
        import trimesh
        from trimesh.ray.ray_triangle import RayMeshIntersector
    except ImportError:
        return None
    mesh = trimesh.Trimesh(verts, faces, process=False)
    return RayMeshIntersector(mesh)


def effective_cores() -> float:
    from numba import njit, prange

    @njit(parallel=True)
    def work(n, parts):
        s = np.zeros(parts)
        for w in prange(parts):
            x = 0.0
            for i in range(n):
                x += np.sqrt(i + w + 1.0)
            s[w] = x
        return s

    work(10, 2)
    one = best_of(lambda: work(20_000_000, 1))
    two = best_of(lambda: work(20_000_000, 2))
    return 2.0 * one / two


# ---------------------------------------------------------------- measurements
def time_queries(row, key, embree_key, ratio_key, caster, em, origins, dirs):
    """Microseconds per 9-ray query (origins/dirs (Q, 9, 3)) into row[key]; with an Embree scene
    also Embree's time and the rounds' median ratio, timed in alternating rounds."""
    n_q = origins.shape[0]

    def ours():
        for i in range(n_q):
            caster.cast_batch(origins[i], dirs[i])

    if em is None:
        row[key] = best_of(ours) / n_q * 1e6
        return
    a, b, ratio = paired(ours, lambda: [embree_query(em, origins[i], dirs[i])
                                        for i in range(n_q)])
    row[key] = a / n_q * 1e6
    row[embree_key] = b / n_q * 1e6
    row[ratio_key] = ratio


def measure(name, tris, verts, faces, args, rng, rooms=None):
    """One scene's row.  ``rooms`` ((R, 2, 3) boxes, scene frame): rays start inside them (the
    architecture scenes, open meshes: no leak test); None: inside the central 30 % of the box
    (the closed spheres)."""
    row = {"scene": name, "triangles": int(len(tris))}
    closed = rooms is None
    build = []
    for _ in range(2):
        t = time.perf_counter()
        caster = RayCaster(tris)
        build.append(time.perf_counter() - t)
    row["build_s"] = min(build)
    row["bytes_per_triangle"] = caster.bvh.nbytes / max(1, len(tris))
    row["storage"] = str(caster.bvh.triangles.dtype)
    lo, hi = tris.reshape(-1, 3).min(0), tris.reshape(-1, 3).max(0)
    centre, half = (lo + hi) / 2, (hi - lo) / 2
    # 9-ray collision query: a 3x3 patch of parallel rays 0.1 m apart, one random direction, from
    # a random interior point (like the controller's ground and wall probes).
    n_q = 500
    if closed:
        q_o = centre + rng.uniform(-0.3, 0.3, size=(n_q, 1, 3)) * half
        q_o = q_o + (np.stack(np.meshgrid([-0.1, 0, 0.1], [-0.1, 0, 0.1], [0.0]), -1)
                     .reshape(9, 3))
        q_d = np.repeat(rng.normal(size=(n_q, 1, 3)), 9, axis=1)
        q_o, q_d = np.ascontiguousarray(q_o), np.ascontiguousarray(q_d)
    else:
        q_o, q_d = raycast_arch.query_patches(rooms, n_q, rng)
    caster.cast_batch(q_o[0], q_d[0])
    em = None
    if verts is not None:
        t = time.perf_counter()
        em = embree_scene(verts, faces)
        if em is not None:
            embree_query(em, q_o[0], q_d[0])       # Embree builds lazily, on the first query
            row["embree_build_s"] = time.perf_counter() - t

    time_queries(row, "query9_batch_us", "embree_query9_us", "query9_vs_embree", caster, em,
                 q_o, q_d)
    zero = np.zeros((9, 3))
    row["query9_call_us"] = best_of(
        lambda: [caster.cast_batch(q_o[i], zero) for i in range(n_q)]) / n_q * 1e6
    row["query9_cast_us"] = best_of(
        lambda: [caster.cast(q_o[i, k], q_d[i, k]) for i in range(n_q) for k in range(9)]) \
        / n_q * 1e6
    # The same query as the controller issues it: the patch moves 1 cm per physics step along a
    # path (1.2 m/s at 120 Hz), so consecutive queries find the nodes they need in cache.
    start = (centre + rng.uniform(-0.2, 0.2, size=3) * half if closed
             else raycast_arch.room_origins(rooms, 1, rng)[0])
    path = start + np.linspace(0, 0.01 * n_q, n_q)[:, None] * _unit(rng.normal(size=3))
    p_o = np.ascontiguousarray(path[:, None, :] + q_o[0] - q_o[0].mean(axis=0))
    p_d = np.ascontiguousarray(np.repeat(q_d[:1], n_q, axis=0))
    time_queries(row, "query9_path_us", "embree_query9_path_us", "query9_path_vs_embree", caster,
                 em, p_o, p_d)
    n = args.batch if closed else args.arch_batch
    o = (centre + rng.uniform(-0.3, 0.3, size=(n, 3)) * half if closed
         else raycast_arch.room_origins(rooms, n, rng))
    d = rng.normal(size=(n, 3))
    dist, tri, _ = caster.cast_batch(o, d)
    if em is None:
        row["batch_rays_per_s"] = n / best_of(lambda: caster.cast_batch(o, d))
    else:
        a, b, ratio = paired(lambda: caster.cast_batch(o, d), lambda: embree_query(em, o, d))
        row["batch_rays_per_s"] = n / a
        row["embree_rays_per_s"] = n / b
        row["batch_vs_embree"] = 1.0 / ratio        # > 1: archwalk casts more rays per second
        # embreex traces a batch on one thread; archwalk's batch above used every core.
        threads = numba.get_num_threads()
        numba.set_num_threads(1)
        try:
            a, b, ratio = paired(lambda: caster.cast_batch(o, d), lambda: embree_query(em, o, d),
                                 3)
        finally:
            numba.set_num_threads(threads)
        row["batch_rays_per_s_1thread"] = n / a
        row["batch_1thread_vs_embree"] = 1.0 / ratio
        tfar, prim, _ = embree_query(em, o, d)
        row["embree_hit_mismatch"], row["embree_other_triangle"] = raycast_arch.hit_agreement(
            dist, tri, tfar.astype(np.float64) * np.linalg.norm(d, axis=1), prim)
    row["batch_hit_fraction"] = float(np.mean(tri >= 0))
    if not closed:
        row["bake_rays_per_s"] = raycast_arch.bake_rays_per_s(tris)
    if verts is not None and closed:
        lo_, ld = aimed_rays(verts, faces, args.leak_rays, 5)
        row["leaks"] = int(np.count_nonzero(caster.cast_batch(lo_, ld)[1] < 0))
        row["leak_rays"] = args.leak_rays
    # Baselines on small batches.
    small = 20 if len(tris) > 100_000 else 200
    tm = trimesh_caster(verts, faces) if verts is not None and closed else None
    if tm is not None:
        tm.intersects_location(o[:2], d[:2], multiple_hits=False)
        dt = best_of(lambda: tm.intersects_location(o[:small], d[:small], multiple_hits=False), 1)
        row["trimesh_rays_per_s"] = small / dt
        row["trimesh_query9_us"] = best_of(
            lambda: tm.intersects_location(q_o[0], q_d[0], multiple_hits=False), 1) * 1e6
        n_l = 2000 if len(tris) <= 100_000 else 200
        idx, ray_idx, _ = tm.intersects_id(lo_[:n_l], ld[:n_l], multiple_hits=False,
                                           return_locations=True)
        row["trimesh_leaks"] = int(n_l - len(np.unique(ray_idx)))
        row["trimesh_leak_rays"] = n_l
    if len(tris) <= 100_000:
        du = d[:small] / np.linalg.norm(d[:small], axis=1, keepdims=True)
        t = time.perf_counter()
        ref = brute_force_numpy(tris, o[:small], du)
        row["numpy_brute_rays_per_s"] = small / (time.perf_counter() - t)
        both = np.isfinite(ref)
        row["max_rel_distance_error_vs_brute"] = float(np.max(
            np.abs(dist[:small][both] - ref[both]) / ref[both])) if both.any() else 0.0
    if em is not None and closed:
        row["embree_leaks"] = int(np.count_nonzero(embree_query(em, lo_, ld)[1] < 0))
    return row


def jit_cost() -> dict:
    """First-run JIT (fresh numba cache) and warm import + first calls, in child processes."""
    code = (
        "import time; t0 = time.perf_counter()\n"
        "import numpy as np\n"
        "from archwalk.walk.raycast import RayCaster\n"
        "t1 = time.perf_counter()\n"
        "rng = np.random.default_rng(0)\n"
        "small = rng.normal(size=(1000, 3, 3))\n"
        "big = rng.normal(size=(70000, 3, 3))\n"
        "c = RayCaster(small); RayCaster(big)\n"
        "c32 = RayCaster(small.astype(np.float32).astype(float))\n"
        "c32.cast_batch(np.zeros((4, 3)), np.ones((4, 3)))\n"
        "c32.cast_batch(np.zeros((100, 3)), np.ones((100, 3)))\n"
        "c.cast([0, 0, 0], [1, 0, 0]); c.cast_batch(np.zeros((4, 3)), np.ones((4, 3)))\n"
        "c.cast_batch(np.zeros((100, 3)), np.ones((100, 3)))\n"
        "c.occluded_batch(np.zeros((4, 3)), np.ones((4, 3)), 1.0)\n"
        "c.occluded_batch(np.zeros((100, 3)), np.ones((100, 3)), 1.0)\n"
        "c.capsule_contacts([0, 0, 0], [0, 1, 0], 0.5)\n"
        "print(t1 - t0, time.perf_counter() - t1)\n")
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache,
                   PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
        for label in ("fresh_cache", "warm_cache"):
            t = time.perf_counter()
            res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                                 text=True, check=True)
            total = time.perf_counter() - t
            imp, calls = (float(x) for x in res.stdout.split())
            out[label] = {"process_s": total, "import_s": imp, "first_calls_s": calls}
    return out


def fmt(v, spec):
    return "-" if v is None else format(v, spec)


def fmt_leaks(r, key, rays_key):
    return f"{r[key]}/{r[rays_key]}" if key in r else "-"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="50k and 500k spheres, the house and the 500k house only, fewer rays")
    ap.add_argument("--batch", type=int, default=1_000_000, help="rays per batch measurement")
    ap.add_argument("--leak-rays", type=int, default=100_000)
    ap.add_argument("--arch-batch", type=int, default=200_000,
                    help="rays per batch measurement on the architecture scenes")
    ap.add_argument("--no-jit", action="store_true", help="skip the JIT cost measurement")
    ap.add_argument("--json", metavar="OUT", help="also write the results as JSON")
    args = ap.parse_args()
    if args.quick:
        args.batch = min(args.batch, 200_000)
    rng = np.random.default_rng(1)
    results = {"cores": effective_cores(), "rows": []}
    sizes = [("sphere 50k", 50), ("sphere 500k", 158), ("sphere 2M", 316)]
    if args.quick:
        sizes = sizes[:2]
    RayCaster(np.random.default_rng(0).normal(size=(100_000, 3, 3)))  # compile outside timings
    results["load_start"] = list(os.getloadavg())
    for name, m in sizes:
        verts, faces = geodesic_sphere(m)
        if m == 158:
            # float64 values: the caster's float64 storage path
            results["rows"].append(measure(name + " f64", verts[faces], verts, faces, args, rng))
        verts = verts.astype(np.float32).astype(np.float64)     # as a loaded scene's positions
        results["rows"].append(measure(name, verts[faces], verts, faces, args, rng))
        print(f"done {name}", file=sys.stderr)
    cache = {}
    for name in ("house", "house split", "site 3x3"):
        if args.quick and name == "site 3x3":
            continue
        tris, rooms = raycast_arch.scene_named(name, cache)
        verts = tris.reshape(-1, 3)
        faces = np.arange(len(verts)).reshape(-1, 3)
        results["rows"].append(measure(name, tris, verts, faces, args, rng, rooms=rooms))
        print(f"done {name}", file=sys.stderr)
    results["load_end"] = list(os.getloadavg())
    if not args.no_jit:
        results["jit"] = jit_cost()
    print(f"\ncores: a 2-thread numba loop ran {results['cores']:.2f}x one thread; load average "
          f"(1/5/15 min) {results['load_start']} at the start, {results['load_end']} at the end\n")
    print("| scene | tris | storage | build s | B/tri | 9-ray us (cold) | 9-ray us (path) "
          "| 9-ray call us | 9x cast us | batch Mrays/s | leaks | trimesh rays/s "
          "| trimesh 9-ray us | trimesh leaks | numpy brute rays/s | embree Mrays/s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in results["rows"]:
        leaks = f"{r['leaks']}/{r['leak_rays']}" if "leaks" in r else "-"
        tleaks = (f"{r['trimesh_leaks']}/{r['trimesh_leak_rays']}" if "trimesh_leaks" in r
                  else "-")
        emb = r.get("embree_rays_per_s")
        print(f"| {r['scene']} | {r['triangles']} | {r['storage']} | {r['build_s']:.3f} "
              f"| {r['bytes_per_triangle']:.0f} | {r['query9_batch_us']:.1f} "
              f"| {r['query9_path_us']:.1f} | {r['query9_call_us']:.1f} "
              f"| {r['query9_cast_us']:.1f} | {r['batch_rays_per_s'] / 1e6:.2f} | {leaks} "
              f"| {fmt(r.get('trimesh_rays_per_s'), '.0f')} "
              f"| {fmt(r.get('trimesh_query9_us'), '.0f')} | {tleaks} "
              f"| {fmt(r.get('numpy_brute_rays_per_s'), '.0f')} "
              f"| {fmt(None if emb is None else emb / 1e6, '.2f')} |")
    if any("embree_query9_us" in r for r in results["rows"]):
        print("\nAgainst Embree (embreex, float32, not watertight, one thread), timed in "
              "alternating rounds; ratio = the rounds' median archwalk/Embree time (batch: rays/s "
              "archwalk/Embree, archwalk on every core and on one)\n")
        print("| scene | Embree build s | Embree 9-ray us (cold) | ratio | Embree 9-ray us (path) "
              "| ratio | Embree Mrays/s | ratio | archwalk 1-thread Mrays/s | ratio "
              "| Embree leaks | hit mismatch | other triangle | bake Mrays/s |")
        print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
        for r in results["rows"]:
            if "embree_query9_us" not in r:
                continue
            print(f"| {r['scene']} | {r['embree_build_s']:.3f} | {r['embree_query9_us']:.1f} "
                  f"| {r['query9_vs_embree']:.2f} | {r['embree_query9_path_us']:.1f} "
                  f"| {r['query9_path_vs_embree']:.2f} | {r['embree_rays_per_s'] / 1e6:.2f} "
                  f"| {r['batch_vs_embree']:.2f} | {r['batch_rays_per_s_1thread'] / 1e6:.2f} "
                  f"| {r['batch_1thread_vs_embree']:.2f} "
                  f"| {fmt_leaks(r, 'embree_leaks', 'leak_rays')} "
                  f"| {r['embree_hit_mismatch']:.2e} | {r['embree_other_triangle']:.2e} "
                  f"| {fmt(r.get('bake_rays_per_s') and r['bake_rays_per_s'] / 1e6, '.2f')} |")
    for r in results["rows"]:
        if "max_rel_distance_error_vs_brute" in r:
            print(f"\n{r['scene']}: max relative distance error vs numpy brute force "
                  f"{r['max_rel_distance_error_vs_brute']:.1e}")
    if "jit" in results:
        j = results["jit"]
        print(f"\nJIT: fresh cache {j['fresh_cache']['process_s']:.1f} s per process "
              f"(import {j['fresh_cache']['import_s']:.1f} s + first calls "
              f"{j['fresh_cache']['first_calls_s']:.1f} s); warm cache "
              f"{j['warm_cache']['process_s']:.2f} s (import {j['warm_cache']['import_s']:.2f} s"
              f" + first calls {j['warm_cache']['first_calls_s']:.2f} s)")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())

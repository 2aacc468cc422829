"""The collision BVH's build time and memory on the scale estates, optionally against another
checkout of archwalk in alternating fresh processes.

    python benchmarks/bench_bvh_build.py [--models A.glb,B.glb] [--rounds 3]
        [--kinds from_scene,walk_caster] [--against /path/to/other/checkout]

Each measurement is one fresh process: it loads the model (the scene cache makes that fast),
builds two small casters first (from a scene and from a triangle soup) so that numba's cache
loading is not timed, then resets its peak
resident size (``/proc/self/clear_refs`` 5) and times ``RayCaster.from_scene`` or the viewer's
``walk_caster``.  Reported per triangle: wall seconds per million, CPU seconds per million (all
threads: on a shared machine the wall time depends on what else runs, the CPU time much less),
the peak resident growth during the build (VmHWM after minus VmRSS before), what stays resident
with the caster, and the BVH's own arrays (nodes, triangles, slot map, object ids).  With
``--against`` every round runs the other checkout too, the order alternating, and the medians
are printed side by side.  The estates are those of `benchmarks/bench_scale.py` (run it once
to write them).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

ONE = r"""
import gc, json, sys, time
def status(key):
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(key + ":"):
                return float(line.split()[1]) * 1024.0
from archwalk.loaders import load_scene
from archwalk.walk.raycast import RayCaster
from archwalk.walk.warmup import _triangles
from archwalk.scene import Material, Primitive, Scene, SceneObject
import numpy as np
warm = _triangles(70_000).reshape(-1, 3)           # numba's cache loading, not timed: a scene
RayCaster.from_scene(Scene([SceneObject("w", [Primitive(
    warm, np.zeros_like(warm), None, np.arange(len(warm), dtype=np.uint32).reshape(-1, 3), 0)])],
    [Material("m")]))                              # (from_scene's path) and a triangle soup
RayCaster(_triangles(70_000))
from archwalk.errors import InputError
try:
    scene = load_scene(sys.argv[1])
except InputError as exc:
    sys.exit(str(exc))                             # one line: the model and what is wrong
gc.collect()
with open("/proc/self/clear_refs", "w") as fh:
    fh.write("5")                                  # VmHWM := VmRSS
rss0 = status("VmRSS")
t0, c0 = time.perf_counter(), time.process_time()
if sys.argv[2] == "walk_caster":
    from archwalk.walk.door_caster import walk_caster
    from archwalk.walk.options import WalkOptions
    caster = walk_caster(scene, WalkOptions())
else:
    caster = RayCaster.from_scene(scene)
wall, cpu = time.perf_counter() - t0, time.process_time() - c0
gc.collect()
n = scene.triangle_count
bvh = caster.bvh
print(json.dumps({"triangles": n, "wall_s_per_M": wall / n * 1e6, "cpu_s_per_M": cpu / n * 1e6,
                  "peak_B_per_tri": (status("VmHWM") - rss0) / n,
                  "kept_B_per_tri": (status("VmRSS") - rss0) / n,
                  "bvh_B_per_tri": (bvh.nbytes + caster.object_ids.nbytes) / n}))
"""


def measure(checkout: Path, model: str, kind: str) -> dict:
    env = dict(os.environ, PYTHONPATH=str(checkout))
    out = subprocess.run([sys.executable, "-c", ONE, model, kind], env=env, cwd=tempfile.gettempdir(),
                         capture_output=True, text=True, timeout=600)
    if out.returncode != 0:
        raise SystemExit(f"{checkout}: {out.stderr.strip().splitlines()[-1]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    folder = Path(tempfile.gettempdir()) / "archwalk_bench_scale"
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", default=",".join(
        str(folder / f"estate_{s}_normals.glb") for s in ("1M", "5M")))
    ap.add_argument("--kinds", default="from_scene,walk_caster")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--against", type=Path, default=None, help="another archwalk checkout")
    args = ap.parse_args()
    for model in args.models.split(","):
        if not Path(model).is_file():
            raise SystemExit(f"{model}: no such file (benchmarks/bench_scale.py makes the "
                             "estates)")
    trees = {"this": ROOT} | ({"other": args.against.resolve()} if args.against else {})
    results: dict = {}
    for r in range(args.rounds):
        for model in args.models.split(","):
            for kind in args.kinds.split(","):
                names = list(trees) if r % 2 == 0 else list(trees)[::-1]
                for name in names:
                    got = measure(trees[name], model, kind)
                    results.setdefault((Path(model).name, kind, name), []).append(got)
                    print(Path(model).name, kind, name, json.dumps(got), flush=True)
    print("\n| model | build | checkout | wall s/M | CPU s/M | peak B/tri | kept B/tri "
          "| BVH B/tri |\n|---|---|---|---|---|---|---|---|")
    for (model, kind, name), runs in results.items():
        med = {k: statistics.median(x[k] for x in runs) for k in runs[0]}
        print(f"| {model} ({med['triangles'] / 1e6:.2f} M) | {kind} | {name} "
              f"| {med['wall_s_per_M']:.2f} | {med['cpu_s_per_M']:.2f} "
              f"| {med['peak_B_per_tri']:.0f} | {med['kept_B_per_tri']:.0f} "
              f"| {med['bvh_B_per_tri']:.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())

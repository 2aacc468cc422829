"""Opening IFC beside its floor and its peer: archwalk's IFC load against ifcopenshell's own
geometry iteration (the floor a wrapper cannot beat) and against converting to GLB with
ifcopenshell's GLB serializer (the one IfcConvert uses) and then opening the GLB.

    PYTHONPATH=. python benchmarks/bench_ifc.py [--copies 36] [--rounds 3] [--json OUT]

The model is the two-storey test house of tests/ifc_authoring.py placed ``--copies`` times side
by side in one file (16 elements, 3 spaces and 8 openings each), written once to a temp folder.
Each measurement is one fresh process (its wall time from the start of the measured call to its
end, imports excluded; peak memory = VmHWM of that process, so it includes Python and the
libraries), and the rounds alternate the cases so that load on a shared machine hits them alike:

* ``iterate``: ``ifcopenshell.open`` + the geometry iterator with archwalk's settings (world
  coordinates, the loader's thread count, openings and annotations excluded), every shape fetched;
* ``archwalk``: ``load_scene(path)`` without the scene cache (open, iterate, materials, rooms,
  storeys, site, normalise);
* ``convert``: ``ifcopenshell.open`` + iterator + the GLB serializer writing a .glb (IfcConvert's
  path; IfcSpace left out as IfcConvert does by default), then ``open GLB``: archwalk's
  ``load_scene`` of that GLB without the cache; ``convert + open`` is their sum;
* ``cached``: ``load_scene(path)`` of a second process that finds the scene cache.

Prints a markdown table of medians (and the spread) and, with ``--json``, writes the rows.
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

_CHILD = r'''
import json, os, sys, time
sys.path.insert(0, {root!r}); sys.path.insert(0, {tests!r})
case, path, out = sys.argv[1], sys.argv[2], sys.argv[3]

def peak_mib():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")

import ifcopenshell, ifcopenshell.geom
from archwalk.loaders import load_scene
from archwalk.loaders import ifc as ifc_loader
from archwalk.loaders.options import LoadOptions

def iterate(f, exclude, serializer=None):
    threads = max(1, min(ifc_loader._THREADS_MAX, os.cpu_count() or 1))
    it = ifcopenshell.geom.iterator(ifc_loader._settings(), f, threads, exclude=exclude)
    n = 0
    if it.initialize():
        while True:
            shape = it.get()
            if serializer is not None:
                serializer.write(shape)
            n += 1
            if not it.next():
                break
    return n

t0 = time.perf_counter()
extra = {{}}
if case == "iterate":
    f = ifcopenshell.open(path)
    extra["shapes"] = iterate(f, [e for c in ifc_loader._NOT_BUILT for e in f.by_type(c)])
elif case in ("archwalk", "cached"):
    scene = load_scene(path, LoadOptions(use_cache=(case == "cached")))
    extra["triangles"] = int(scene.triangle_count)
elif case == "convert":
    f = ifcopenshell.open(path)
    serializer = ifcopenshell.geom.serializers.glb(out, ifc_loader._settings())
    serializer.setFile(f)
    serializer.setUnitNameAndMagnitude("METER", 1.0)
    serializer.writeHeader()
    exclude = [e for c in ifc_loader._NOT_BUILT + ("IfcSpace",) for e in f.by_type(c)]
    extra["shapes"] = iterate(f, exclude, serializer)
    serializer.finalize()
elif case == "open_glb":
    scene = load_scene(out, LoadOptions(use_cache=False))
    extra["triangles"] = int(scene.triangle_count)
print(json.dumps({{"seconds": time.perf_counter() - t0, "peak_mib": peak_mib(), **extra}}))
'''


def write_estate(path: Path, copies: int) -> None:
    sys.path.insert(0, str(ROOT / "tests"))
    import ifc_authoring as house

    builder = house.HouseBuilder()
    side = int(round(copies ** 0.5)) or 1
    for k in range(copies):
        builder.offset_m = ((k % side) * 16.0, (k // side) * 16.0)
        builder.build()
    builder.f.write(str(path))


def run_case(case: str, path: Path, glb: Path, cache_dir: Path) -> dict:
    env = dict(os.environ, ARCHWALK_CACHE_DIR=str(cache_dir),
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    code = _CHILD.format(root=str(ROOT), tests=str(ROOT / "tests"))
    done = subprocess.run([sys.executable, "-c", code, case, str(path), str(glb)], env=env,
                          capture_output=True, text=True, timeout=1800)
    if done.returncode != 0:
        raise SystemExit(f"{case} failed: {done.stderr.strip().splitlines()[-1:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--copies", type=int, default=36)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="archwalk_bench_ifc_"))
    path, glb = folder / f"estate_{args.copies}.ifc", folder / "converted.glb"
    write_estate(path, args.copies)
    results: dict[str, list[dict]] = {c: [] for c in
                                      ("iterate", "archwalk", "convert", "open_glb", "cached")}
    for r in range(args.rounds):
        cache = folder / f"cache_{r}"
        order = list(results)[r % 3:3] + list(results)[:r % 3]   # rotate the first three
        for case in order + ["open_glb", "cached"]:
            if case == "cached":
                run_case("cached", path, glb, cache)               # fills this round's cache
            results[case].append(run_case(case, path, glb, cache))
    rows = []
    print(f"{args.copies} copies of the test house ({path.stat().st_size / 1e6:.1f} MB IFC), "
          f"{args.rounds} rounds, medians (min-max)\n")
    print("| case | seconds | peak memory (MiB) | shapes / triangles |")
    print("|---|---|---|---|")
    for case, runs in results.items():
        secs = [x["seconds"] for x in runs]
        mem = [x["peak_mib"] for x in runs]
        count = runs[0].get("shapes", runs[0].get("triangles"))
        rows.append({"case": case, "seconds": secs, "peak_mib": mem, "count": count})
        print(f"| {case} | {statistics.median(secs):.2f} ({min(secs):.2f}-{max(secs):.2f}) | "
              f"{statistics.median(mem):.0f} | {count} |")
    convert_open = [a["seconds"] + b["seconds"] for a, b in zip(results["convert"],
                                                                 results["open_glb"])]
    print(f"| convert + open | {statistics.median(convert_open):.2f} | - | - |")
    if args.json is not None:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

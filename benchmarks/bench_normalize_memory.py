"""A first open's normalisation: wall time and peak memory of `loaders.normalize.normalize` on a
model's raw scene, this checkout against another, the two sides alternating.

    python3 benchmarks/bench_normalize_memory.py MODEL... [--baseline DIR] [--rounds 3]

Each run is a fresh process with ``PYTHONPATH`` set to its side: it reads MODEL with its reader,
resets the kernel's high-water mark (``/proc/self/clear_refs``, Linux), normalises, and reports
the seconds, the resident size after the read, the peak during `normalize` and a SHA-1 over
every primitive's positions, normals and indices (the two sides must agree).  Prints one line
per run and a JSON line at the end.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

_CHILD = r"""
import hashlib, json, sys, time
def kb(field):
    for line in open('/proc/self/status'):
        if line.startswith(field + ':'):
            return int(line.split()[1])
from archwalk import loaders
from archwalk.loaders.normalize import normalize
from archwalk.loaders.options import LoadOptions
path = sys.argv[1]
raw = loaders._reader(loaders.check_input_file(path)).read(path, None)
after_read = kb('VmRSS')
open('/proc/self/clear_refs', 'w').write('5')
t0 = time.perf_counter()
scene = normalize(raw, path, LoadOptions(), None)
seconds = time.perf_counter() - t0
digest = hashlib.sha1()
for _, p in scene.primitives():
    for a in (p.positions, p.normals, p.indices):
        digest.update(a.tobytes())
print(json.dumps({'seconds': seconds, 'after_read_mib': after_read / 1024,
                  'peak_mib': kb('VmHWM') / 1024, 'sha1': digest.hexdigest()[:16]}))
"""


def _run(side: Path, model: str) -> dict:
    # run in the side's root: ``-c`` puts the working directory ahead of PYTHONPATH
    env = dict(os.environ, PYTHONPATH=str(side))
    out = subprocess.run([sys.executable, "-c", _CHILD, os.path.abspath(model)], env=env,
                         cwd=side, capture_output=True, text=True, check=True, timeout=900)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("models", nargs="+")
    ap.add_argument("--baseline", help="another checkout's root, run alternately")
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args(argv)
    sides = {"this": Path(__file__).resolve().parents[1]}
    if args.baseline:
        sides["baseline"] = Path(args.baseline).resolve()
    results: dict = {}
    for model in args.models:
        for r in range(args.rounds):
            for label, side in (sides.items() if r % 2 == 0 else reversed(sides.items())):
                run = _run(side, model)
                results.setdefault(model, {}).setdefault(label, []).append(run)
                print(f"{Path(model).name} {label}: {run['seconds']:.2f} s, read "
                      f"{run['after_read_mib']:.0f} MiB, peak {run['peak_mib']:.0f} MiB, "
                      f"sha1 {run['sha1']}", flush=True)
        for label, runs in results[model].items():
            print(f"{Path(model).name} {label}: median "
                  f"{statistics.median(x['seconds'] for x in runs):.2f} s, peak "
                  f"{max(x['peak_mib'] for x in runs):.0f} MiB")
    print(json.dumps(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Loading real-size models beside F3D: the ``scale`` section of `archwalk bench` on estates of
1, 5 and 10 M triangles (``--with-20m`` adds 20 M: about 8 GB of memory at its peak).

    python benchmarks/bench_scale.py [--sizes 1,5,10] [--with-20m] [--formats glb,obj]
        [--no-f3d] [--json OUT]

The estates (the sample house subdivided to ~556k triangles, in a grid; GLB and OBJ, with and
without normals) are written once into ``<temp>/archwalk_bench_scale`` (``--folder``); what is
measured and how is described in `archwalk.bench.scale`.  Prints the rows as a markdown table
and, with ``--json``, writes them.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main() -> int:
    from archwalk.bench import scale
    from archwalk.bench.measure import load_average, machine
    from archwalk.bench.report import section_table

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1,5,10", help="estate sizes in millions of triangles")
    ap.add_argument("--with-20m", action="store_true", help="also the 20 M estate")
    ap.add_argument("--formats", default="glb,obj")
    ap.add_argument("--no-f3d", action="store_true")
    ap.add_argument("--folder", type=Path, default=None)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",") if s.strip()]
    if args.with_20m and 20 not in sizes:
        sizes.append(20)
    formats = tuple(f.strip() for f in args.formats.split(",") if f.strip())
    unknown = [f for f in formats if f not in scale.FORMATS]
    if unknown:
        raise SystemExit(f"unknown format(s) {', '.join(unknown)} (glb, obj)")
    info = machine()
    rows, notes = scale.run(False, print, sizes_m=sizes, formats=formats, f3d=not args.no_f3d,
                            folder=args.folder)
    section = {"rows": rows, "notes": notes, "seconds": 0.0}
    print(f"\nmachine: {info['cpu']}, {info['cores']} cores, load average at the start "
          f"{info['load_average_1_5_15']}, after {load_average()}")
    print("\n".join(section_table("scale", section)))
    print("\n".join(f"- {n}" for n in notes))
    if args.json:
        args.json.write_text(json.dumps({"machine": info, "rows": rows, "notes": notes},
                                        indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

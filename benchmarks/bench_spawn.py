"""The spawn search (`archwalk.walk.spawn.find_spawn`) on a 504k-triangle site, and its share of
the collision structure's build.

    PYTHONPATH=.:tests python benchmarks/bench_spawn.py [--repeats N]

The site: a 14 x 10 m house (eaves 0.4 m, a south and a north door, three windows) on a ground
plane, with 42 000 small boxes inside it in 100 objects (504 248 triangles; the house builder
of tests/spawn_houses.py).  Prints the BVH build time (the baseline, measured in the same run),
the median search time over ``--repeats`` runs after one warm-up, their ratio, and the rule and
reason found (the south door is expected: both are 1 m wide, the south one wins the tie).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from spawn_houses import Door, House, add_house, ground

from archwalk.walk.options import WalkOptions
from archwalk.walk.raycast import RayCaster
from archwalk.walk.shapes import SceneBuilder, box_triangles
from archwalk.walk.spawn import find_spawn


def site():
    windows = [Door("s", -3.0, 1.2, 2.1, 0.9), Door("e", 1.5, 1.0, 2.0, 1.0),
               Door("w", 0.0, 1.4, 2.1, 0.8)]
    house = House((14.0, 10.0), eaves_m=0.4,
                  openings=[Door("s", 0.0, 1.0), Door("n", 2.0, 1.0)] + windows)
    sb = SceneBuilder()
    ground(sb)
    add_house(sb, house)
    rng = np.random.default_rng(3)
    corner = rng.uniform([-6, 0.0, -4], [6, 2.0, 2.5], (42000, 3))
    size = rng.uniform(0.02, 0.1, (42000, 1))
    tris = corner[:, None, None, :] + box_triangles((0, 0, 0), (1, 1, 1))[None] \
        * size[:, None, None, :]
    for k in range(0, 42000, 420):
        sb.add(f"clutter{k}", tris[k:k + 420])
    return sb.build()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    scene = site()
    t0 = time.perf_counter()
    caster = RayCaster.from_scene(scene)
    build_s = time.perf_counter() - t0
    find_spawn(scene, WalkOptions(), caster)   # warm-up: kernels loaded from numba's cache
    times = []
    for _ in range(max(1, args.repeats)):
        t0 = time.perf_counter()
        spawn = find_spawn(scene, WalkOptions(), caster)
        times.append(time.perf_counter() - t0)
    search_s = statistics.median(times)
    print(f"triangles {scene.triangle_count}  BVH build {build_s:.3f} s  "
          f"spawn search median {search_s:.3f} s (min {min(times):.3f}, max {max(times):.3f})  "
          f"search / build {search_s / build_s:.2f}")
    print(f"rule {spawn.rule}: {spawn.reason}")


if __name__ == "__main__":
    main()

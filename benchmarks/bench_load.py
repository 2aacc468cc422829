"""Load timing: first load (read + normalise + cache write) against a cached load, for a
generated 500 000-triangle OBJ (with vt/vn, as Blender writes it) and the same mesh as GLB.

    PYTHONPATH=. python benchmarks/bench_load.py [--triangles 500000] [--repeat 3] [--no-normals]

Prints, per file: its size, the first load, the cached load (median of --repeat), the load with
the cache off, and the ratio first / cached (the cache's goal: >= 10 for the OBJ).  Also times
`compute_normals` alone on the mesh.  Everything runs in a temporary folder (the user's cache is
not touched).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def grid_mesh(triangles: int):
    """A wavy 40 x 40 m terrain-like grid with about ``triangles`` triangles: (positions (N,3),
    uvs (N,2), normals (N,3), quads (Q,4) 0-based, counter-clockwise seen from +Y)."""
    side = max(2, int(round(np.sqrt(triangles / 2.0))))
    n = side + 1
    u, v = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n), indexing="xy")
    x, z = 40.0 * u, 40.0 * v
    y = 0.5 * np.sin(x * 0.7) * np.cos(z * 0.5)
    pos = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    dydx = 0.35 * np.cos(x * 0.7) * np.cos(z * 0.5)
    dydz = -0.25 * np.sin(x * 0.7) * np.sin(z * 0.5)
    nrm = np.column_stack([-dydx.ravel(), np.ones(n * n), -dydz.ravel()])
    nrm /= np.linalg.norm(nrm, axis=1)[:, None]
    uv = np.column_stack([u.ravel(), v.ravel()])
    i, j = np.meshgrid(np.arange(side), np.arange(side), indexing="xy")
    a = (j * n + i).ravel()
    quads = np.column_stack([a, a + n, a + n + 1, a + 1])
    return pos, uv, nrm, quads


def write_obj(path: Path, pos, uv, nrm, quads, with_normals: bool) -> None:
    with open(path, "w") as fh:
        fh.write("# archwalk benchmark mesh\no Terrain\n")
        np.savetxt(fh, pos, fmt="v %.6f %.6f %.6f")
        np.savetxt(fh, uv, fmt="vt %.6f %.6f")
        if with_normals:
            np.savetxt(fh, nrm, fmt="vn %.4f %.4f %.4f")
            q = np.repeat(quads + 1, 3, axis=1)
            np.savetxt(fh, q, fmt="f %d/%d/%d %d/%d/%d %d/%d/%d %d/%d/%d")
        else:
            q = np.repeat(quads + 1, 2, axis=1)
            np.savetxt(fh, q, fmt="f %d/%d %d/%d %d/%d %d/%d")


def write_glb(path: Path, pos, uv, nrm, quads) -> None:
    import trimesh

    tris = np.vstack([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    mesh = trimesh.Trimesh(vertices=pos, faces=tris, vertex_normals=nrm, process=False)
    path.write_bytes(trimesh.Scene({"Terrain": mesh}).export(file_type="glb"))


def timed(fn):
    t = time.perf_counter()
    result = fn()
    return time.perf_counter() - t, result


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--triangles", type=int, default=500_000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--no-normals", action="store_true",
                        help="write the OBJ without vn (the loader computes normals)")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory(prefix="archwalk-bench-") as tmp:
        tmp = Path(tmp)
        os.environ["ARCHWALK_CACHE_DIR"] = str(tmp / "cache")
        from archwalk.loaders import cache, load_scene
        from archwalk.loaders.normals import compute_normals
        from archwalk.loaders.options import LoadOptions

        pos, uv, nrm, quads = grid_mesh(args.triangles)
        files = [tmp / "terrain.obj", tmp / "terrain.glb"]
        gen_s, _ = timed(lambda: write_obj(files[0], pos, uv, nrm, quads, not args.no_normals))
        try:
            write_glb(files[1], pos, uv, nrm, quads)
        except Exception as exc:  # noqa: BLE001 - the benchmark still runs the OBJ
            print(f"(GLB not written: {exc})")
            files.pop()
        print(f"mesh: {2 * len(quads)} triangles, {len(pos)} vertices "
              f"(OBJ written in {gen_s:.1f} s)")

        tris = np.vstack([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
        normal_times = [timed(lambda: compute_normals(pos, tris))[0] for _ in range(args.repeat)]
        print(f"compute_normals alone: {statistics.median(normal_times):.3f} s (median of "
              f"{args.repeat})")

        for path in files:
            size_mb = path.stat().st_size / 1e6
            hash_s, _ = timed(lambda: cache.file_digest(path))
            first_s, scene = timed(lambda: load_scene(path))
            cached = [timed(lambda: load_scene(path))[0] for _ in range(args.repeat)]
            nocache = timed(lambda: load_scene(path, LoadOptions(use_cache=False)))[0]
            cached_s = statistics.median(cached)
            print(f"{path.name}: {size_mb:.1f} MB, {scene.triangle_count} triangles")
            print(f"  first load (read+normalise+cache write): {first_s:8.3f} s")
            print(f"  load with --no-cache:                    {nocache:8.3f} s")
            print(f"  cached load (median of {args.repeat}):             {cached_s:8.3f} s"
                  f"   (of which hashing the file {hash_s:.3f} s)")
            print(f"  ratio first / cached:                    {first_s / cached_s:8.1f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""A bake in a process of its own: ``python -m archwalk.gi.worker JOB.npz OUT.npz``.

The viewer bakes bounce light while the visitor walks (`archwalk.app.bounce_light`).  numba's
kernels hold the interpreter lock while they run, so a bake on a thread of the viewer would
stall its frames; in a process it only shares the cores.

JOB.npz (`write_job`): ``triangles`` (K, 3, 3) and ``albedo`` (K, 3) of the scattering
triangles (`archwalk.gi.surfaces.scattering_triangles`, scene frame, metres), ``sun_dir`` (3,)
towards the sun (scene frame), ``quality`` (a `archwalk.gi.quality` level) and ``use_cache``.
The bake covers `archwalk.gi.extent.bake_bounds` and goes through the cache
(`archwalk.gi.cache`) unless ``use_cache`` is false.  OUT.npz is the grid (`cache.write_grid`).

Standard output, one line each: ``progress FRACTION MESSAGE`` while baking, then ``done
STATS_JSON``: probes, active_probes, spacing_m, rays (traced; 0 from the cache), seconds (the
whole job: the BVH, the bake or the cache read), bake_s (the bake alone; None from the cache),
cached.  Exit code 0 on
success; otherwise the last line of standard error is the reason.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np


def write_job(path, triangles, albedo, sun_dir, quality: str, use_cache: bool) -> None:
    """Write JOB.npz for `main` (see the module)."""
    np.savez(path, triangles=np.ascontiguousarray(triangles, np.float64),
             albedo=np.ascontiguousarray(albedo, np.float64),
             sun_dir=np.asarray(sun_dir, np.float64), quality=np.array(quality),
             use_cache=np.array(bool(use_cache)))


def run_job(job_path: str, out_path: str, say=print) -> dict:
    """Bake the job at ``job_path`` into ``out_path``; returns the stats (see the module)."""
    from .bake import bake
    from .cache import bake_or_load, write_grid
    from .extent import bake_bounds
    from .lights import SunSky
    from .quality import settings_for
    from .surfaces import LightScene

    started = time.perf_counter()
    with np.load(job_path, allow_pickle=False) as job:
        light_scene = LightScene(job["triangles"], job["albedo"])
        light = SunSky.from_sun(job["sun_dir"])
        settings = settings_for(str(job["quality"]))
        use_cache = bool(job["use_cache"])
    bounds = bake_bounds(light_scene)

    def progress(fraction: float, message: str) -> None:
        say(f"progress {float(fraction):.4f} {message}")

    if use_cache:
        grid, result = bake_or_load(light_scene, light, settings, bounds, progress)
    else:
        result = bake(light_scene, light, settings, bounds, progress)
        grid = result.grid
    write_grid(out_path, grid)
    return {"probes": int(grid.probe_count), "active_probes": int(np.count_nonzero(grid.active)),
            "spacing_m": float(grid.spacing_m), "rays": 0 if result is None else int(result.rays),
            "seconds": round(time.perf_counter() - started, 3), "cached": result is None,
            "bake_s": None if result is None else round(result.seconds, 3)}


def main(argv=None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print("usage: python -m archwalk.gi.worker JOB.npz OUT.npz", file=sys.stderr)
        return 2

    def say(line: str) -> None:
        print(line, flush=True)

    try:
        stats = run_job(args[0], args[1], say)
    except MemoryError:
        print("not enough memory for the bake", file=sys.stderr)
        return 1
    except Exception as exc:  # noqa: BLE001 - the viewer shows this line; it keeps walking
        print(f"internal error in the bake: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    say("done " + json.dumps(stats))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""A bake in a process of its own: ``python -m archwalk.gi.worker JOB.npz OUT.npz``, or a
process that waits for bakes: ``python -m archwalk.gi.worker --serve``.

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

``--serve`` (the viewer starts it with the window, before the model is read: the interpreter,
numba and the bake's compiled kernels then load while the window opens instead of after the
model is shown): the kernels are loaded by a bake of a tiny box (`warm_up`), ``ready`` is
printed, then each line read from standard input is a job, the JSON list ``[JOB, OUT]``, answered
as above (progress lines, then ``done``); the process waits for the next job, and ends at the end
of its input (exit code 0) or at the first job that fails (1, the reason on standard error).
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


def warm_up() -> None:
    """Load (or, on a cold numba cache, compile) every kernel a bake calls, by baking a closed
    1 m box at a few probes and rays: the first real job then starts tracing at once."""
    from archwalk.walk.shapes import box_triangles

    from .bake import BakeSettings, bake
    from .extent import bake_bounds
    from .lights import SunSky
    from .surfaces import LightScene

    triangles = np.asarray(box_triangles((0.0, 0.0, 0.0), (1.0, 1.0, 1.0)), np.float64)
    light_scene = LightScene(triangles.reshape(-1, 3, 3), np.full((len(triangles), 3), 0.5))
    tiny = BakeSettings(spacing_m=0.5, rays_per_probe=16, bounces=2, chunk_probes=64)
    bake(light_scene, SunSky.from_sun(np.array([0.3, 0.8, 0.5])), tiny,
         bake_bounds(light_scene))


def _say(line: str) -> None:
    print(line, flush=True)


def _one_job(job_path: str, out_path: str) -> bool:
    """Run one job, answering on standard output; False (the reason on standard error) when
    it failed."""
    try:
        stats = run_job(job_path, out_path, _say)
    except MemoryError:
        print("not enough memory for the bake", file=sys.stderr)
        return False
    except Exception as exc:  # noqa: BLE001 - the viewer shows this line; it keeps walking
        print(f"internal error in the bake: {type(exc).__name__}: {exc}", file=sys.stderr)
        return False
    _say("done " + json.dumps(stats))
    return True


def serve(lines) -> int:
    """``--serve`` (see the module): warm up, say ``ready``, run each job of ``lines``."""
    try:
        warm_up()
    except Exception as exc:  # noqa: BLE001 - as a failed job: the viewer shows the line
        print(f"internal error in the bake: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    _say("ready")
    for line in lines:
        try:
            job_path, out_path = json.loads(line)
        except (ValueError, TypeError):
            print("the viewer sent a job that is not [JOB, OUT]", file=sys.stderr)
            return 1
        if not _one_job(str(job_path), str(out_path)):
            return 1
    return 0


def main(argv=None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if args == ["--serve"]:
        return serve(sys.stdin)
    if len(args) != 2:
        print("usage: python -m archwalk.gi.worker JOB.npz OUT.npz | --serve", file=sys.stderr)
        return 2
    return 0 if _one_job(args[0], args[1]) else 1


if __name__ == "__main__":
    sys.exit(main())

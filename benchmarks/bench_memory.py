"""Where the viewer's peak memory goes: resident memory (VmRSS) after, and peak (VmHWM) during,
each phase the viewer goes through when it opens a model and makes it walkable, in the order it
does them (`archwalk.app.viewer`): the cached scene read, the GPU upload and first frame (on
llvmpipe the GL buffers live in this process), the collision BVH, the spawn search.

    python3 benchmarks/bench_memory.py MODEL [--size 1280x720]

The peak of each phase is its own: the kernel's high-water mark is reset before it
(``/proc/self/clear_refs``, Linux).  Prints one line per phase (MB and bytes per triangle) and a
JSON line at the end.  The viewer's own number is ``archwalk MODEL --quit-when-walkable`` under
``/usr/bin/time -v`` (maximum resident set size).
"""

from __future__ import annotations

import argparse
import json
import sys


def _status_kb(field: str) -> int:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(field + ":"):
                return int(line.split()[1])
    return 0


def _reset_peak() -> None:
    with open("/proc/self/clear_refs", "w") as fh:
        fh.write("5")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("model")
    ap.add_argument("--size", default="1280x720")
    args = ap.parse_args(argv)
    w, h = (int(v) for v in args.size.split("x"))

    import numpy as np

    from archwalk.app.loading import precompile
    from archwalk.app.walker import make_controller
    from archwalk.camera import Camera
    from archwalk.loaders import load_scene
    from archwalk.render.context import create_offscreen_context
    from archwalk.render.renderer import Renderer
    from archwalk.settings import Settings
    from archwalk.walk.door_caster import walk_caster

    rows = []
    triangles = [0]   # known once the scene is read

    def phase(name, fn):
        _reset_peak()
        out = fn()
        rss, hwm = _status_kb("VmRSS") / 1024, _status_kb("VmHWM") / 1024
        rows.append({"phase": name, "rss_mb": round(rss, 1), "peak_mb": round(hwm, 1)})
        per = 1024 * 1024 / triangles[0] if triangles[0] else None
        tail = "" if per is None else f"  ({rss * per:6.1f} / {hwm * per:6.1f} B/tri)"
        print(f"{name:28s} rss {rss:8.1f} MB   peak {hwm:8.1f} MB{tail}", flush=True)
        return out

    settings = Settings()
    phase("start (imports)", lambda: None)
    precompile()
    phase("collision kernels loaded", lambda: None)
    def read():
        scene = load_scene(args.model)
        triangles[0] = scene.triangle_count
        return scene

    scene = phase("scene read (cache)", read)
    ctx = phase("GL context", create_offscreen_context)
    renderer = phase("renderer (passes)", lambda: Renderer(ctx, settings.render))
    phase("GPU upload", lambda: renderer.set_scene(scene))
    lo, hi = scene.bounds_file()
    cam = Camera.look_at(np.array([0.5 * (lo[0] + hi[0]), lo[1] + 1.7, hi[2] + 2.0]),
                         0.5 * (lo + hi))   # from eye height outside, as the viewer starts
    phase("first frame", lambda: renderer.render(cam, (w, h)))
    caster = phase("collision BVH", lambda: walk_caster(scene, settings.walk))
    phase("spawn search + controller",
          lambda: make_controller(scene, settings, caster=caster))
    phase("second frame", lambda: renderer.render(cam, (w, h)))
    print(json.dumps({"model": args.model, "triangles": scene.triangle_count, "phases": rows}))
    renderer.release()
    ctx.release()
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Time to the first frame and to walking in the desktop viewer, cold and warm, beside F3D.

    xvfb-run -s "-screen 0 1920x1080x24" python benchmarks/bench_first_frame.py \
        [--models house,500k] [--size 1280x720] [--runs 1] [--no-f3d]

For each model — the sample house (assets/house.glb) and ``500k``, the same house with every
primitive subdivided to about 500 000 triangles (`bench_frame.subdivided_house`, written once to
a GLB in the temp folder) — it starts ``python -m archwalk FILE --quit-when-walkable
--print-stats`` in a fresh process, which reports ``first_frame_s`` (process start to the first
image swapped into the window) and ``walk_ready_s`` (to walking switched on), both read from the
process's own start time:
* cold: an empty ``NUMBA_CACHE_DIR`` and an empty scene cache (``ARCHWALK_CACHE_DIR``), as on a
  fresh machine: the collision kernels compile (in the warm-up process) while the window shows
  the model;
* warm: the same caches again, right after.
Beside them, F3D: the wall time of a process that loads the same file and renders one offscreen
frame at the same size with F3D's Python package (``pip install f3d``; its PyPI wheel has no
command-line binary), the same measure as FACTS.md's "F3D shows the first frame 1.4 s after
launch".  Prints one line per run and a JSON summary (medians over ``--runs``).

``--loop`` also measures how the window's loop runs while a cold start prepares collision (the
sample house, the view turning 0.5 degrees a frame so that every frame renders): frame times
(median, 95th percentile, longest; and the median of 60 more once walking is ready, nothing
compiling) with the kernels compiled in the warm-up process, as the viewer does, and with them
compiled on the viewer's worker thread instead (what happens when that process cannot run),
each in a fresh process with an empty numba cache.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

F3D_SCRIPT = """
import sys
import f3d
f3d.Engine.autoload_plugins()
engine = f3d.Engine.create(True)
engine.window.size = (int(sys.argv[2]), int(sys.argv[3]))
engine.scene.add(sys.argv[1])
engine.window.render_to_image().save(sys.argv[4])
"""


LOOP_SCRIPT = """
import json, sys, time
import numpy as np
from archwalk.app import loading
from archwalk.app.viewer import RunOptions, Viewer
from archwalk.loaders import load_scene
from archwalk.settings import Settings
if sys.argv[2] == "thread":
    loading._precompile = lambda progress: False      # as if the warm-up process failed
settings = Settings()
settings.viewer.width, settings.viewer.height = int(sys.argv[3]), int(sys.argv[4])
settings.viewer.vsync = False
def frame_ms(v):
    v.controller.yaw_deg += 0.5                        # a turning view: every frame renders
    t0 = time.perf_counter()
    v.step()
    v.surface.ctx.finish()
    return (time.perf_counter() - t0) * 1000.0
with Viewer(load_scene(sys.argv[1]), settings, RunOptions(wait_for_walking=False, ui=True,
                                                          gamepad=False)) as v:
    times = []
    while not v.walkable and v.collision_job is not None:
        times.append(frame_ms(v))
    after = [frame_ms(v) for _ in range(60)]           # the same frames, nothing compiling
t = np.array(times)
print(json.dumps({"frames": len(t), "median_ms": round(float(np.median(t)), 1),
                  "p95_ms": round(float(np.percentile(t, 95)), 1),
                  "max_ms": round(float(t.max()), 1), "over_250ms": int((t > 250).sum()),
                  "after_median_ms": round(float(np.median(after)), 1)}))
"""


def loop_run(path: Path, size, where: str) -> dict:
    with tempfile.TemporaryDirectory(prefix="archwalk-first-frame-loop-") as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / "numba"),
                   ARCHWALK_CACHE_DIR=str(Path(tmp) / "scenes"),
                   ARCHWALK_CONFIG_DIR=str(Path(tmp) / "config"), PYTHONPATH=str(ROOT))
        result = subprocess.run([sys.executable, "-c", LOOP_SCRIPT, str(path), where,
                                 str(size[0]), str(size[1])], env=env, capture_output=True,
                                text=True, timeout=900)
    if result.returncode != 0:
        raise SystemExit(f"loop run failed: {result.stderr.strip()[-500:]}")
    return json.loads(result.stdout.strip().splitlines()[-1])


def write_glb(scene, path: Path) -> None:
    """``scene`` (an `archwalk.scene.Scene`) as a GLB: one mesh per primitive, file frame,
    materials with their base colour, texture and alpha mode (trimesh's glTF exporter)."""
    import numpy as np
    import trimesh
    from PIL import Image

    materials = []
    for m in scene.materials:
        texture = m.base_color_texture
        materials.append(trimesh.visual.material.PBRMaterial(
            name=m.name, baseColorFactor=[float(c) for c in m.base_color],
            baseColorTexture=None if texture is None else Image.fromarray(texture.rgba),
            alphaMode=m.alpha_mode.value.upper(), doubleSided=m.double_sided,
            roughnessFactor=m.roughness, metallicFactor=m.metallic))
    out = trimesh.Scene()
    for obj in scene.objects:
        for k, p in enumerate(obj.primitives):
            uv = p.uvs if p.uvs is not None else np.zeros((len(p.positions), 2), np.float32)
            mesh = trimesh.Trimesh(vertices=p.positions.astype(np.float64) + scene.origin_m,
                                   faces=p.indices.astype(np.int64), vertex_normals=p.normals,
                                   visual=trimesh.visual.TextureVisuals(
                                       uv=uv, material=materials[p.material]),
                                   process=False)
            out.add_geometry(mesh, geom_name=f"{obj.name}_{k}")
    path.write_bytes(out.export(file_type="glb"))


def model_path(name: str) -> Path:
    if name == "house":
        return ROOT / "assets" / "house.glb"
    if name != "500k":
        raise SystemExit(f"unknown model {name!r} (house or 500k)")
    path = Path(tempfile.gettempdir()) / "archwalk_bench_first_frame_500k.glb"
    if not path.is_file():
        from bench_frame import subdivided_house

        from archwalk.loaders import load_scene
        from archwalk.loaders.options import LoadOptions

        house = load_scene(ROOT / "assets" / "house.glb", LoadOptions(use_cache=False))
        write_glb(subdivided_house(house), path)
    return path


def archwalk_run(path: Path, size, caches: Path) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(caches / "numba"),
               ARCHWALK_CACHE_DIR=str(caches / "scenes"),
               ARCHWALK_CONFIG_DIR=str(caches / "config"),
               PYTHONPATH=os.pathsep.join([str(ROOT)] + ([os.environ["PYTHONPATH"]]
                                                        if os.environ.get("PYTHONPATH") else [])))
    t0 = time.perf_counter()
    result = subprocess.run([sys.executable, "-m", "archwalk", str(path), "--quit-when-walkable",
                             "--print-stats", "--no-vsync", "--size", f"{size[0]}x{size[1]}"],
                            env=env, capture_output=True, text=True, timeout=900)
    wall_s = time.perf_counter() - t0
    if result.returncode != 0:
        raise SystemExit(f"archwalk failed: {result.stderr.strip()}")
    stats = json.loads([ln for ln in result.stdout.splitlines() if ln.startswith("{")][-1])
    return {"first_frame_s": round(stats["first_frame_s"], 2),
            "walk_ready_s": round(stats["walk_ready_s"], 2), "process_s": round(wall_s, 2)}


def f3d_run(path: Path, size, out_dir: Path) -> float | None:
    t0 = time.perf_counter()
    result = subprocess.run([sys.executable, "-c", F3D_SCRIPT, str(path), str(size[0]),
                             str(size[1]), str(out_dir / "f3d.png")], capture_output=True,
                            text=True, timeout=300)
    if result.returncode != 0:
        print(f"f3d failed: {result.stderr.strip()[-300:]}", file=sys.stderr)
        return None
    return round(time.perf_counter() - t0, 2)


def main() -> int:
    from archwalk.commands.view import parse_size

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", default="house,500k")
    ap.add_argument("--size", type=parse_size, default=(1280, 720))
    ap.add_argument("--runs", type=int, default=1)
    ap.add_argument("--no-f3d", action="store_true")
    ap.add_argument("--loop", action="store_true",
                    help="also time the window's frames while a cold start prepares collision")
    args = ap.parse_args()
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise SystemExit("no display: run under xvfb-run (see the docstring)")
    summary = {}
    for name in args.models.split(","):
        path = model_path(name)
        rows: dict[str, list] = {"cold": [], "warm": [], "f3d_s": []}
        for run in range(args.runs):
            with tempfile.TemporaryDirectory(prefix="archwalk-first-frame-") as tmp:
                caches = Path(tmp)
                for kind in ("cold", "warm"):
                    row = archwalk_run(path, args.size, caches)
                    rows[kind].append(row)
                    print(f"{name} run {run + 1} {kind}: first frame {row['first_frame_s']:.2f} s, "
                          f"walking {row['walk_ready_s']:.2f} s, process {row['process_s']:.2f} s",
                          flush=True)
                if not args.no_f3d:
                    f3d_s = f3d_run(path, args.size, caches)
                    rows["f3d_s"].append(f3d_s)
                    print(f"{name} run {run + 1} F3D first frame (process): {f3d_s} s", flush=True)
        summary[name] = {
            kind: {key: statistics.median(r[key] for r in rows[kind]) for key in rows[kind][0]}
            for kind in ("cold", "warm")}
        f3d_times = [t for t in rows["f3d_s"] if t is not None]
        summary[name]["f3d_s"] = statistics.median(f3d_times) if f3d_times else None
    loops = {}
    if args.loop:
        for where in ("process", "thread"):
            loops[where] = loop_run(model_path("house"), args.size, where)
            print(f"frames while preparing collision, kernels compiled in the {where}: "
                  f"{loops[where]}", flush=True)
    print(json.dumps({"size": list(args.size), "runs": args.runs, "models": summary,
                      "loop_while_preparing": loops}))
    return 0


if __name__ == "__main__":
    sys.exit(main())

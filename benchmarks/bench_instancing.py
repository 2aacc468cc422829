"""Instanced against flattened: the 556k-triangle house (`archwalk.bench.scale.big_house`, with
normals) placed 9 times 60 m apart in a 3 x 3 grid, written twice as GLB:

* *instanced*: one glTF mesh per material, used by 9 nodes (translations), so the loader makes
  `InstanceGroup`s and the GPU scene uploads each mesh once (`archwalk.render.instancing`);
* *flattened*: the `bench_scale.py` estate, the 9 copies baked into one mesh per material;
* *expanded* (with ``--expand``): the instanced file drawn with its instance groups dropped
  (the GPU scene uploads and draws every copy by itself, as before instancing; 117 primitives);
* a baseline (with ``--baseline DIR``, another checkout, its row named ``--baseline-label``):
  the instanced file read and drawn by that checkout.

With ``--lod PX`` the frame-time process draws with levels of detail at ``PX`` pixels
(``render.lod_pixel_error``; made or read from the cache before the timed frames): instances
then take their own level (`archwalk.render.lod.instance_levels_for_view`); after the timed
frames it renders the view once more at full detail for the levels' image error (8-bit beauty,
largest channel difference per pixel: mean, p95, p99).  ``archwalk
render`` (the peak RSS and first-frame process) never attaches levels.

Per file, alternating, ``--rounds`` times, with the scene cache warm (one ``archwalk info``
first): the peak RSS of an ``archwalk render --stats`` process (its own VmHWM) and its frame's
draw calls, time (``cpu_ms``, shadow map included) and per-pass times; then, in one more process,
the GPU geometry buffer bytes (`GpuScene.buffer_bytes`: vertices, uvs, indices, instance rows)
and the median wall time of ``--frames`` re-renders of the same view (shadow map cached after
the first, ctx.finish() each) — the frame time.  Medians are printed; ``--json`` writes all.

    python benchmarks/bench_instancing.py --rounds 3 --baseline ../before --json instancing.json
    python benchmarks/bench_instancing.py --cases instanced --expand --lod 1 --baseline ../base
"""

from __future__ import annotations

import argparse
import json
import os
import struct
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from archwalk.bench import scale  # noqa: E402

COPIES = 9
EYE = "-20,1.7,70"        # file frame: the street west of the grid, eye height
TARGET = "60,1.7,60"

FRAME_SCRIPT = """
import json, sys, time
import numpy as np
from archwalk.camera import Camera
from archwalk.loaders import load_scene
from archwalk.render.context import create_offscreen_context
from archwalk.render.options import RenderOptions
from archwalk.render.renderer import Renderer
eye, target = (np.array([float(c) for c in s.split(",")]) for s in sys.argv[2:4])
lod_px, expand = float(sys.argv[5]), sys.argv[6] == "1"
scene = load_scene(sys.argv[1])
if expand:
    scene.instance_groups = []       # every copy uploaded and drawn by itself
ctx = create_offscreen_context()
r = Renderer(ctx, RenderOptions(lod_pixel_error=lod_px))
r.set_scene(scene)
lod_attached = lod_px > 0 and r.wait_for_lod(900.0)
cam = Camera.look_at(eye, target)
first = stats = r.render(cam, (1280, 720))      # the shadow maps: drawn here, then cached
ctx.finish()
times = []
for _ in range(int(sys.argv[4])):
    t0 = time.perf_counter()
    stats = r.render(cam, (1280, 720))
    ctx.finish()
    times.append((time.perf_counter() - t0) * 1000.0)
lod_error = None
if lod_attached:
    # the levels' image error: this view's beauty against full detail (lod_pixel_error 0)
    with_levels = r.read_aov("beauty").astype(np.float64)
    r.options.lod_pixel_error = 0.0
    r.render(cam, (1280, 720))
    diff = np.abs(with_levels - r.read_aov("beauty").astype(np.float64)).max(axis=2)
    lod_error = {"mean_levels": float(diff.mean()), "p95_levels": float(np.percentile(diff, 95)),
                 "p99_levels": float(np.percentile(diff, 99))}
gs = r.gpu_scene
# (a checkout from before instancing has no buffer_bytes: the same three buffers then)
gpu_bytes = getattr(gs, "buffer_bytes", None)
if gpu_bytes is None:
    gpu_bytes = sum(b.size for b in (gs.vbo, gs.ibo, gs.uv_vbo) if b is not None)
lod = getattr(gs, "lod", None)
print(json.dumps({"gpu_buffer_bytes": int(gpu_bytes), "frame_ms": times,
                  "draw_calls": stats.draw_calls, "triangles": stats.triangles,
                  "shadow_draw_calls": first.shadow_draw_calls,
                  "shadow_triangles": first.shadow_triangles,
                  "lod_attached": bool(lod_attached), "lod_image_error": lod_error,
                  "lod_index_bytes": int(getattr(lod, "extra_bytes", 0) or 0),
                  "instance_groups": len(getattr(gs, "instance_groups", []))}))
"""


def _glb_chunks(data: bytes) -> tuple[dict, bytes]:
    length = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20:20 + length])
    rest = data[20 + length:]
    return doc, rest[8:8 + struct.unpack_from("<I", rest, 0)[0]]


def _glb(doc: dict, binary: bytes) -> bytes:
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    binary += b"\0" * (-len(binary) % 4)
    body = (struct.pack("<II", len(js), 0x4E4F534A) + js
            + struct.pack("<II", len(binary), 0x004E4942) + binary)
    return struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body


def write_instanced(house: dict, materials, path: Path) -> None:
    """The house once (`scale.write_glb`, one mesh per material), its mesh nodes copied to the
    ``COPIES`` grid positions of `scale.estate`."""
    single = path.with_suffix(".single.glb")
    scale.write_glb(house, materials, single, normals=True)
    doc, binary = _glb_chunks(single.read_bytes())
    single.unlink()
    side = int(np.ceil(np.sqrt(COPIES)))
    mesh_nodes = [n for n in doc["nodes"] if "mesh" in n]
    nodes, roots = [], []
    for k in range(COPIES):
        shift = [scale.SPACING_M * (k % side), 0.0, scale.SPACING_M * (k // side)]
        for n in mesh_nodes:
            if any(key in n for key in ("matrix", "rotation", "scale", "translation")):
                raise SystemExit("the house's nodes carry transforms; expected none")
            roots.append(len(nodes))
            nodes.append({"name": f"{n.get('name', 'mesh')}.{k}", "mesh": n["mesh"],
                          "translation": shift})
    doc["nodes"], doc["scenes"], doc["scene"] = nodes, [{"nodes": roots}], 0
    path.write_bytes(_glb(doc, binary))


def files(folder: Path) -> dict:
    folder.mkdir(parents=True, exist_ok=True)
    out = {"instanced": folder / "estate_9x_instanced_normals.glb",
           "flattened": folder / "estate_9x_flattened_normals.glb"}
    if not all(p.is_file() for p in out.values()):
        print("generating the big house", flush=True)
        house, materials = scale.big_house()
        if not out["instanced"].is_file():
            write_instanced(house, materials, out["instanced"])
        if not out["flattened"].is_file():
            scale.write_glb(scale.estate(house, COPIES), materials, out["flattened"], True)
    return out


# the expanded case of `render_process`: the GPU scene makes no instance groups
EXPAND_PATCH = ("from archwalk.render.gpu_scene import GpuScene\n"
                "GpuScene._instanced_members = lambda self, scene: {}\n")


def render_process(path: Path, png: Path, checkout: Path, expand: bool = False) -> dict:
    """``archwalk render --stats`` of ``checkout`` in a process of its own, with its peak RSS;
    ``expand``: with every copy uploaded and drawn by itself."""
    code = ("import json, resource, runpy, sys\n"
            + (EXPAND_PATCH if expand else "")
            + "sys.argv = ['archwalk'] + sys.argv[1:]\n"
            "try:\n    runpy.run_module('archwalk', run_name='__main__')\n"
            "finally:\n"
            "    hwm = [l.split()[1] for l in open('/proc/self/status') if l.startswith('VmHWM:')]\n"
            "    sys.stderr.write('PEAK_KB=' + hwm[0] + '\\n')\n")
    proc = subprocess.run([sys.executable, "-c", code, "render", str(path), "-o", str(png),
                           "--stats", "--eye", EYE, "--target", TARGET],
                          capture_output=True, text=True, cwd=checkout, env=_env(checkout))
    if proc.returncode != 0:
        raise SystemExit(f"archwalk render {path.name} failed: {proc.stderr.strip()[-400:]}")
    peak = [line for line in proc.stderr.splitlines() if line.startswith("PEAK_KB=")]
    stats = json.loads(proc.stdout)
    stats["peak_rss_mb"] = float(peak[-1].split("=")[1]) / 1024.0
    return stats


def _env(checkout: Path) -> dict:
    return dict(os.environ, PYTHONPATH=str(checkout))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--frames", type=int, default=5)
    parser.add_argument("--folder", type=Path,
                        default=Path(tempfile.gettempdir()) / "archwalk_bench_scale")
    parser.add_argument("--cases", default="instanced,flattened",
                        help="comma-separated: instanced, flattened")
    parser.add_argument("--expand", action="store_true",
                        help="adds the 'expanded' row: the instanced file without its groups")
    parser.add_argument("--baseline", type=Path,
                        help="another checkout: adds a row of the instanced file drawn by it")
    parser.add_argument("--baseline-label", default="baseline")
    parser.add_argument("--lod", type=float, default=0.0,
                        help="lod_pixel_error of the frame-time process (0: full detail)")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    paths = files(args.folder)
    wanted = [c.strip() for c in args.cases.split(",") if c.strip()]
    if any(c not in paths for c in wanted):
        parser.error(f"--cases: choose among {', '.join(paths)}")
    # name -> (file, checkout, expanded)
    cases = {name: (paths[name], REPO, False) for name in wanted}
    if args.expand:
        cases["expanded"] = (paths["instanced"], REPO, True)
    if args.baseline is not None:
        if args.baseline_label in cases:
            parser.error(f"--baseline-label {args.baseline_label!r} names another row")
        cases[args.baseline_label] = (paths["instanced"], args.baseline.resolve(), False)
    for path, checkout, _ in cases.values():          # the scene cache, written once
        subprocess.run([sys.executable, "-m", "archwalk", "info", str(path)], cwd=checkout,
                       env=_env(checkout), capture_output=True, check=True)
    runs = {name: [] for name in cases}
    pngs = {name: args.folder / f"bench_instancing_{name}.png" for name in cases}
    for _ in range(args.rounds):
        for name, (path, checkout, expand) in cases.items():
            stats = render_process(path, pngs[name], checkout, expand)
            proc = subprocess.run([sys.executable, "-c", FRAME_SCRIPT, str(path), EYE, TARGET,
                                   str(args.frames), str(args.lod), "1" if expand else "0"],
                                  capture_output=True, text=True, cwd=checkout,
                                  env=_env(checkout))
            if proc.returncode != 0:
                raise SystemExit(f"frame timing of {path.name} failed: {proc.stderr[-400:]}")
            stats.update(json.loads(proc.stdout.strip().splitlines()[-1]))
            runs[name].append(stats)
    print(f"{'':10} {'GPU MB':>8} {'LOD MB':>7} {'peak RSS MB':>11} {'draws':>6} "
          f"{'shadow draws':>12} {'triangles':>10} {'shadow tris':>11} {'1st frame ms':>12} "
          f"{'gbuffer ms':>10} {'shadow ms':>9} {'frame ms':>9}")
    summary = {}
    for name, rs in runs.items():
        # draws and triangles: the frame-time process's later frames (with --lod, levels)
        row = {"gpu_buffer_mb": rs[0]["gpu_buffer_bytes"] / 2**20,
               "lod_index_mb": rs[0].get("lod_index_bytes", 0) / 2**20,
               "lod_attached": rs[0].get("lod_attached", False),
               "lod_image_error": rs[0].get("lod_image_error"),
               "peak_rss_mb": float(np.median([r["peak_rss_mb"] for r in rs])),
               "draw_calls": rs[0]["draw_calls"],
               "shadow_draw_calls": rs[0]["shadow_draw_calls"],
               "triangles": rs[0]["triangles"],
               "shadow_triangles": rs[0].get("shadow_triangles", 0),
               "frame_ms": float(np.median([np.median(r["frame_ms"]) for r in rs])),
               "first_frame_ms": float(np.median([r["cpu_ms"] for r in rs])),
               "gbuffer_ms": float(np.median([r["pass_ms"].get("gbuffer", np.nan) for r in rs])),
               "shadow_ms": float(np.median([r["pass_ms"].get("shadow_map", np.nan)
                                             for r in rs]))}
        summary[name] = row
        print(f"{name:10} {row['gpu_buffer_mb']:8.1f} {row['lod_index_mb']:7.1f} "
              f"{row['peak_rss_mb']:11.0f} {row['draw_calls']:6d} {row['shadow_draw_calls']:12d} "
              f"{row['triangles']:10d} {row['shadow_triangles']:11d} "
              f"{row['first_frame_ms']:12.1f} {row['gbuffer_ms']:10.1f} {row['shadow_ms']:9.1f} "
              f"{row['frame_ms']:9.1f}" + ("" if row["lod_attached"] or args.lod <= 0
                                           else "  (no levels attached)"))
    for name, row in summary.items():
        if row["lod_image_error"]:
            e = row["lod_image_error"]
            print(f"{name}: beauty with levels against full detail: mean {e['mean_levels']:.3f} "
                  f"levels, p95 {e['p95_levels']:.1f}, p99 {e['p99_levels']:.1f}")
    from PIL import Image

    summary["image_difference"] = {}
    instanced = np.asarray(Image.open(pngs["instanced"]).convert("RGB"), np.float64) \
        if "instanced" in pngs else None
    for other in [n for n in cases if n != "instanced" and instanced is not None]:
        diff = np.abs(instanced - np.asarray(Image.open(pngs[other]).convert("RGB"),
                                             np.float64)).max(axis=2)
        summary["image_difference"][other] = {
            "mean_levels": float(diff.mean()), "p99_levels": float(np.percentile(diff, 99)),
            "pixels_over_8_levels": float(np.mean(diff > 8))}
        print(f"beauty, instanced against {other}: mean {diff.mean():.3f} levels, "
              f"p99 {np.percentile(diff, 99):.1f}, {100 * np.mean(diff > 8):.2f} % of pixels > 8")
    if args.json:
        args.json.write_text(json.dumps({"summary": summary, "runs": runs}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

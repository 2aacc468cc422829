"""Level of detail on a big site: G-buffer and shadow-map times and triangles with LOD off and
on, the image error of LOD against full detail, and the single house from the same relative
view (the estate / house ratio of issue 20's "frame cost follows visibility").

    PYTHONPATH=. python benchmarks/bench_lod.py [--estate PATH] [--size 1280x720]
        [--thresholds 0.5,1,2] [--repeats 5] [--json out.json]

Models: the estates of `archwalk.bench.scale` (default the 5 M one with normals, made by
``benchmarks/bench_scale.py`` in the temp folder), and the same subdivided house alone (made
here once, ``house_556k_normals.glb`` beside the estates).  View: eye 1.6 m above the lowest
point, in the street halfway between the first two columns of houses (30 m from the first
house's centre), 5 m in front of the first row, looking down the street (+Z) turned 10 degrees
towards the first column; the house alone is seen from the same place relative to it.
Per repeat each setting (``lod_pixel_error`` 0 = full detail, then each threshold) renders one
frame with ``profile=True`` (ctx.finish() around each pass), settings alternating; the shadow
map is redrawn on every frame (its cache key holds the setting).  Levels are made (or read from
the scene cache folder) before timing: the generation time and the memory they add are
reported, and the triangles the chosen levels alone would draw (``triangles_levels_only``:
the G-buffer also skips clusters outside the view frustum).  Image error: |LOD - full| of the 8-bit beauty (mean and 95th percentile over all
pixel channels) and of the depth AOV (metres, over pixels covered in both).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from archwalk.camera import Camera  # noqa: E402
from archwalk.loaders import load_scene  # noqa: E402
from archwalk.render.context import create_offscreen_context  # noqa: E402
from archwalk.render.lod import levels_for_view  # noqa: E402
from archwalk.render.options import RenderOptions  # noqa: E402
from archwalk.render.renderer import Renderer  # noqa: E402

FOLDER = Path(tempfile.gettempdir()) / "archwalk_bench_scale"


def house_file() -> Path:
    """The 556k-triangle house alone, as the estates are made (written once)."""
    from archwalk.bench.scale import big_house, write_glb

    path = FOLDER / "house_556k_normals.glb"
    if not path.exists():
        FOLDER.mkdir(parents=True, exist_ok=True)
        meshes, materials = big_house()
        write_glb(meshes, materials, path, normals=True)
    return path


def street_camera(first_house_centre_xz, ground_y: float, front_z: float) -> Camera:
    """The street view (file frame) for a first house centred at ``first_house_centre_xz``."""
    x0, _ = first_house_centre_xz
    eye = np.array([x0 + 30.0, ground_y + 1.6, front_z - 5.0])
    turn = np.radians(10.0)
    return Camera.look_at(eye, eye + np.array([-np.sin(turn), 0.0, np.cos(turn)]))


def view_of(scene) -> tuple:
    """(house centre x/z, ground y, front z) of the first (lowest x and z) house of ``scene``,
    file frame: its lot is the first 40 x 36 m of the bounds (the estates' 60 m grid)."""
    prims = [p for _, p in scene.primitives()]
    lo = np.min([p.positions.min(axis=0) for p in prims], axis=0) + scene.origin_m
    return (lo[0] + 20.0, lo[2] + 18.0), float(lo[1]), float(lo[2])


def frame(renderer, camera, size, threshold: float):
    renderer.options.lod_pixel_error = threshold
    stats = renderer.render(camera, size, profile=True)
    return stats


def measure(path: Path, size, thresholds, repeats: int, camera=None, log=print) -> dict:
    t0 = time.perf_counter()
    scene = load_scene(path)
    load_s = time.perf_counter() - t0
    ctx = create_offscreen_context()
    renderer = Renderer(ctx, RenderOptions(lod_pixel_error=max(thresholds)))
    renderer.set_scene(scene)
    t0 = time.perf_counter()
    renderer.wait_for_lod()
    job = renderer.lod_job
    lod = renderer.gpu_scene.lod
    out = {"model": path.name, "triangles": scene.triangle_count, "load_s": load_s,
           "lod_s": time.perf_counter() - t0, "lod_from_cache": job.from_cache,
           "lod_build_s": job.seconds,
           "lod_extra_bytes": 0 if lod is None else lod.extra_bytes,
           "clusters": 0 if lod is None else len(lod.lod.lo)}
    if camera is None:
        centre, ground, front = view_of(scene)
        camera = street_camera(centre, ground, front)
    settings = [0.0] + list(thresholds)
    times = {t: {"gbuffer": [], "shadow_map": []} for t in settings}
    counts, images, lod_only = {}, {}, {}
    if lod is not None:
        # the triangles the levels alone would draw (no cluster culled by the frustum)
        eye = np.asarray(camera.position_m, np.float64) - renderer.gpu_scene.origin_m
        full = scene.triangle_count - int(lod.lod.full_count.sum())
        near_m, _ = renderer.near_far(camera)
        for t in settings:
            levels = levels_for_view(lod, eye, camera.fov_y_deg, size[1], near_m, t)
            lod_only[t] = full + int((lod.count[np.arange(len(levels)), levels] // 3).sum())
    frame(renderer, camera, size, 0.0)                      # warm-up: programs, occlusion set
    for _ in range(repeats):
        for t in settings:
            st = frame(renderer, camera, size, t)
            for name in ("gbuffer", "shadow_map"):
                times[t][name].append(st.pass_ms.get(name, float("nan")))
            counts[t] = (st.triangles, st.shadow_triangles, st.draw_calls)
    for t in settings:
        renderer.options.lod_pixel_error = t
        renderer.render(camera, size, extra_outputs=("depth",))
        images[t] = (renderer.read_aov("beauty").astype(np.int16), renderer.read_aov("depth"))
    rows = []
    for t in settings:
        beauty = np.abs(images[t][0] - images[0.0][0])
        d0, d1 = images[0.0][1], images[t][1]
        both = np.isfinite(d0) & np.isfinite(d1) & (d0 > 0) & (d1 > 0)
        depth = np.abs(d1[both] - d0[both]) if both.any() else np.zeros(1)
        rows.append({"lod_pixel_error": t,
                     "gbuffer_ms": statistics.median(times[t]["gbuffer"]),
                     "shadow_map_ms": statistics.median(times[t]["shadow_map"]),
                     "triangles": counts[t][0], "shadow_triangles": counts[t][1],
                     "draw_calls": counts[t][2],
                     "triangles_levels_only": lod_only.get(t),
                     "beauty_mean": float(beauty.mean()),
                     "beauty_p95": float(np.percentile(beauty, 95)),
                     "depth_mean_m": float(depth.mean()),
                     "depth_p95_m": float(np.percentile(depth, 95))})
        log(json.dumps({k: (round(v, 4) if isinstance(v, float) else v)
                        for k, v in rows[-1].items()}))
    out["rows"] = rows
    renderer.release()
    ctx.release()
    return out, camera


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--estate", type=Path, default=FOLDER / "estate_5M_normals.glb")
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--thresholds", default="0.5,1,2")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    size = tuple(int(v) for v in args.size.split("x"))
    thresholds = [float(v) for v in args.thresholds.split(",")]
    estate, _ = measure(args.estate, size, thresholds, args.repeats)
    print(json.dumps({k: v for k, v in estate.items() if k != "rows"}))
    house_path = house_file()
    house_scene_view = view_of(load_scene(house_path))
    house, _ = measure(house_path, size, thresholds, args.repeats,
                       camera=street_camera(*house_scene_view))
    print(json.dumps({k: v for k, v in house.items() if k != "rows"}))
    for e, h in zip(estate["rows"], house["rows"]):
        print(f"lod_pixel_error {e['lod_pixel_error']}: estate/house G-buffer "
              f"{e['gbuffer_ms'] / h['gbuffer_ms']:.2f}x, shadow map "
              f"{e['shadow_map_ms'] / h['shadow_map_ms']:.2f}x, "
              f"G-buffer + shadow {(e['gbuffer_ms'] + e['shadow_map_ms']) / (h['gbuffer_ms'] + h['shadow_map_ms']):.2f}x")
    if args.json:
        args.json.write_text(json.dumps({"estate": estate, "house": house}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

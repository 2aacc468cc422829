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
Per repeat each setting (``lod_pixel_error`` 0 = full detail, then each threshold with
occlusion culling per object and per LOD cluster, `render.occlusion`) renders one frame with
``profile=True`` (ctx.finish() around each pass), settings alternating; each setting has its
own occlusion culler (its own visible set, warmed up over 4 frames) and both shadow maps are
redrawn on every frame, each timed on its own (ctx.finish() around it): the whole-site map is
drawn in the viewer only when the sun (or a door leaf) moves, the near map each time the
visitor crosses a step of its window.  Levels are made (or read from the scene cache folder)
before timing: the generation time and the memory they add are reported, and the triangles the
chosen levels alone would draw (``triangles_levels_only``: the G-buffer also skips clusters
outside the view frustum and hidden ones).  Image error: |LOD - full| of the 8-bit beauty (mean
and 95th percentile over all pixel channels) and of the depth AOV (metres, over pixels covered
in both); ``occlusion_beauty_max_diff``: the largest |culled - not culled| of the beauty at the
same threshold (must be 0).  Ratios estate / house: the G-buffer, the frame without shadow
maps (every pass but them: standing or walking), with the near map (a step frame) and with
both maps (the sun moved).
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
from archwalk.render.occlusion import _RETEST_TURNS  # noqa: E402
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


class Bench:
    """A renderer with one occlusion culler per setting (each keeps its own visible set, so
    settings can alternate frame by frame) and the shadow maps timed one by one."""

    def __init__(self, ctx, renderer, settings):
        from archwalk.render.occlusion import OcclusionCuller

        self.ctx, self.renderer = ctx, renderer
        self.gbuffer = renderer.pass_named("gbuffer")
        self.shadow = renderer.pass_named("shadow_map")
        self.own_culler = self.gbuffer.occlusion
        self.cullers = {}
        for s in settings:
            self.cullers[s] = OcclusionCuller(ctx)
            self.cullers[s].per_cluster = s[1]
        self.map_ms: dict = {}
        draw = self.shadow._draw

        def timed_draw(frame_, target, fit, key):
            ctx.finish()
            t0, tri0 = time.perf_counter(), frame_.shadow_triangles
            draw(frame_, target, fit, key)
            ctx.finish()
            name = "whole" if target is self.shadow.whole else "near"
            self.map_ms[name] = ((time.perf_counter() - t0) * 1000.0,
                                 frame_.shadow_triangles - tri0)

        self.shadow._draw = timed_draw

    def frame(self, camera, size, setting, profile=True, **kw):
        """One frame at ``setting`` = (lod_pixel_error, occlusion per cluster), both shadow
        maps redrawn."""
        self.renderer.options.lod_pixel_error = setting[0]
        self.gbuffer.occlusion = self.cullers[setting]
        self.renderer.graph.forget_imported("shadow_map")
        self.shadow.whole.key = self.shadow.near.key = None
        self.map_ms = {}
        return self.renderer.render(camera, size, profile=profile, **kw)

    def release(self):
        self.gbuffer.occlusion = self.own_culler
        for c in self.cullers.values():
            c.release()


def images_of(bench, camera, size, setting, culling=True):
    bench.renderer.options.occlusion_culling = culling
    bench.frame(camera, size, setting, profile=False, extra_outputs=("depth",))
    bench.renderer.options.occlusion_culling = True
    return (bench.renderer.read_aov("beauty").astype(np.int16),
            bench.renderer.read_aov("depth"))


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
    # (lod_pixel_error, occlusion per cluster): full detail has no clusters to test
    settings = [(0.0, False)] + [(t, pc) for t in thresholds for pc in (False, True)]
    names = ("gbuffer", "frame_without_shadow", "whole_map", "near_map")
    times = {s: {n: [] for n in names} for s in settings}
    counts, lod_only, passes = {}, {}, {s: {} for s in settings}
    if lod is not None:
        # the triangles the levels alone would draw (no cluster culled by the frustum)
        eye = np.asarray(camera.position_m, np.float64) - renderer.gpu_scene.origin_m
        full = scene.triangle_count - int(lod.lod.full_count.sum())
        near_m, _ = renderer.near_far(camera)
        for t, _ in settings:
            levels = levels_for_view(lod, eye, camera.fov_y_deg, size[1], near_m, t)
            lod_only[t] = full + int((lod.count[np.arange(len(levels)), levels] // 3).sum())
    bench = Bench(ctx, renderer, settings)
    for _ in range(_RETEST_TURNS):         # warm-up: programs; each culler's visible set
        for s in settings:
            bench.frame(camera, size, s)
    for _ in range(repeats):
        for s in settings:
            st = bench.frame(camera, size, s)
            times[s]["gbuffer"].append(st.pass_ms.get("gbuffer", float("nan")))
            times[s]["frame_without_shadow"].append(
                sum(v for k, v in st.pass_ms.items() if k != "shadow_map"))
            for name, ms in st.pass_ms.items():
                passes[s].setdefault(name, []).append(ms)
            for m in ("whole", "near"):
                times[s][m + "_map"].append(bench.map_ms.get(m, (0.0, 0))[0])
            counts[s] = (st.triangles, st.draw_calls, st.objects_occluded,
                         st.clusters_occluded,
                         {m: bench.map_ms.get(m, (0.0, 0))[1] for m in ("whole", "near")})
    images = {s: images_of(bench, camera, size, s) for s in settings}
    unculled = {t: images_of(bench, camera, size, (t, False), culling=False)[0]
                for t, _ in settings}
    rows = []
    for s in settings:
        t = s[0]
        beauty = np.abs(images[s][0] - images[(0.0, False)][0])
        d0, d1 = images[(0.0, False)][1], images[s][1]
        both = np.isfinite(d0) & np.isfinite(d1) & (d0 > 0) & (d1 > 0)
        depth = np.abs(d1[both] - d0[both]) if both.any() else np.zeros(1)
        med = {n: statistics.median(times[s][n]) for n in names}
        rows.append({"lod_pixel_error": t, "occlusion_per_cluster": s[1],
                     "gbuffer_ms": med["gbuffer"],
                     "frame_without_shadow_ms": med["frame_without_shadow"],
                     "whole_map_ms": med["whole_map"], "near_map_ms": med["near_map"],
                     "shadow_map_ms": med["whole_map"] + med["near_map"],
                     "triangles": counts[s][0], "draw_calls": counts[s][1],
                     "objects_occluded": counts[s][2], "clusters_occluded": counts[s][3],
                     "whole_map_triangles": counts[s][4]["whole"],
                     "near_map_triangles": counts[s][4]["near"],
                     "triangles_levels_only": lod_only.get(t),
                     "occlusion_beauty_max_diff": int(np.abs(images[s][0]
                                                             - unculled[t]).max()),
                     "beauty_mean": float(beauty.mean()),
                     "beauty_p95": float(np.percentile(beauty, 95)),
                     "depth_mean_m": float(depth.mean()),
                     "depth_p95_m": float(np.percentile(depth, 95)),
                     "passes_ms": {k: round(statistics.median(v), 1)
                                   for k, v in passes[s].items()}})
        log(json.dumps({k: (round(v, 4) if isinstance(v, float) else v)
                        for k, v in rows[-1].items()}))
    out["rows"] = rows
    bench.release()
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
        def ratio(*keys):
            return sum(e[k] for k in keys) / sum(h[k] for k in keys)

        print(f"lod_pixel_error {e['lod_pixel_error']}, occlusion per cluster "
              f"{'on' if e['occlusion_per_cluster'] else 'off'}: estate/house G-buffer "
              f"{ratio('gbuffer_ms'):.2f}x, frame without shadow maps "
              f"{ratio('frame_without_shadow_ms'):.2f}x, + near map "
              f"{ratio('frame_without_shadow_ms', 'near_map_ms'):.2f}x, + both maps "
              f"{ratio('frame_without_shadow_ms', 'shadow_map_ms'):.2f}x; image difference "
              f"to culling off {e['occlusion_beauty_max_diff']} / "
              f"{h['occlusion_beauty_max_diff']}")
    if args.json:
        args.json.write_text(json.dumps({"estate": estate, "house": house}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

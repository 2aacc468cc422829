"""Whole-frame and per-pass times of the deferred pipeline, each effect on and off, against a
bare depth-only pass of the same mesh measured in the same run (llvmpipe or whatever EGL gives).

    PYTHONPATH=. python benchmarks/bench_frame.py [--models house,500k] [--sizes 640x360,1280x720]
        [--repeats 9] [--configs all,no_ssao,...] [--json out.json]
    xvfb-run -s "-screen 0 1920x1080x24" env PYTHONPATH=. python benchmarks/bench_frame.py \
        --window 1280x720 [--frames 30]        # the viewer's idle-frame cost

Models:
* ``house``: the sample house (assets/house.glb, ~5.6k triangles, textured, glass);
* ``house_noglass`` / ``500k_noglass``: the same without the glass (lets the tone map fold);
* ``500k``: the same house with every primitive midpoint-subdivided (trimesh.remesh.subdivide,
  shared edge midpoints, uvs and normals interpolated) until the whole scene has >= 500 000
  triangles — same materials, textures, glass and view, so it is "a 500k-triangle house".
Both from the default exterior view (`archwalk.views.default_exterior_camera`).

Configs (RenderOptions; the shadow map is drawn once before timing, then cached):
``all`` every effect on, motion blur included, the camera turning 0.2 degrees per frame so
motion blur has work; ``default`` the defaults (motion blur off), static camera; ``no_<effect>``
``all`` with that effect off; ``no_fold`` ``all`` with ``fold_tonemap`` off (a separate
tone-map pass); ``walk`` ``all`` with the eye stepping 5 cm forward instead of turning (the
blur's length then depends on depth, and the pixels near the view's centre stay still).
Repeats are interleaved round-robin across configs, and every frame is timed right after a
depth-only pass of its own, so each ratio compares two passes that saw the same load on this
shared machine.

Reported per (model, size, config): median frame ms (render + ctx.finish(), no profiling),
median per-pass ms (profile=True: ctx.finish() before and after each pass), the median of the
frame / depth-only ratios of the pairs with their interquartile range, and the ratio of the
median frame to the F3D 4.0 SSAO+FXAA reference of /work/shared/FACTS.md
(844 / 2534 ms at 640x360 / 1280x720 on a 556k-triangle house: targets 0.15x = 127 / 380 ms).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from archwalk.camera import Camera  # noqa: E402
from archwalk.render.context import create_offscreen_context  # noqa: E402
from archwalk.render.frame import Frame  # noqa: E402
from archwalk.render.options import RenderOptions  # noqa: E402
from archwalk.render.renderer import Renderer  # noqa: E402
from archwalk.render.shaders import build_program  # noqa: E402
from archwalk.scene import Primitive, Scene, SceneObject  # noqa: E402
from archwalk.views import default_exterior_camera  # noqa: E402

F3D_MS = {(640, 360): 844.0, (1280, 720): 2534.0}     # FACTS.md, 556k-triangle house
ALL = RenderOptions(motion_blur=True)
CONFIGS = {
    "all": ALL,
    "default": RenderOptions(),
    "no_ssao": replace(ALL, ssao=False),
    "no_ssao_blur": replace(ALL, ssao_blur=False),
    "full_res_ssao": replace(ALL, ssao_half_res=False),
    "no_shadows": replace(ALL, shadows=False),
    "no_fxaa": replace(ALL, fxaa=False),
    "no_motion_blur": replace(ALL, motion_blur=False),
    "nothing": RenderOptions(ssao=False, shadows=False, fxaa=False, motion_blur=False),
    "no_fold": replace(ALL, fold_tonemap=False),
    "no_occlusion": replace(ALL, occlusion_culling=False),
    "walk": ALL,
}
MOVING = {"all", "no_ssao", "no_ssao_blur", "full_res_ssao", "no_shadows", "no_fxaa", "no_fold",
          "no_occlusion"}
WALKING = {"walk"}            # the eye steps 5 cm forward and back: paths depend on depth


def _subdivide_primitive(p: Primitive, levels: int) -> Primitive:
    import trimesh.remesh

    v, f = p.positions.astype(np.float64), p.indices.astype(np.int64)
    attrs = {"n": p.normals.astype(np.float64)}
    if p.uvs is not None:
        attrs["uv"] = p.uvs.astype(np.float64)
    for _ in range(levels):
        v, f, attrs = trimesh.remesh.subdivide(v, f, vertex_attributes=attrs)
    n = attrs["n"]
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    uv = attrs["uv"].astype(np.float32) if "uv" in attrs else None
    return Primitive(v.astype(np.float32), n.astype(np.float32), uv, f.astype(np.uint32), p.material)


def subdivided_house(house: Scene, target: int = 500_000) -> Scene:
    """``house`` with each primitive split 4^k-fold: k = 3 for all, 4 for the largest (by area)
    until the total reaches ``target`` triangles.  Deterministic."""
    prims = [(oi, pi, p) for oi, o in enumerate(house.objects) for pi, p in enumerate(o.primitives)]

    def area(p):
        t = p.positions[p.indices].astype(np.float64)
        return float(np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1).sum())

    levels = {(oi, pi): 3 for oi, pi, _ in prims}
    total = sum(p.triangle_count * 64 for _, _, p in prims)
    for oi, pi, p in sorted(prims, key=lambda t: -area(t[2])):
        if total >= target:
            break
        levels[(oi, pi)] = 4
        total += p.triangle_count * (256 - 64)
    objects = []
    for oi, o in enumerate(house.objects):
        new = [_subdivide_primitive(p, levels[(oi, pi)]) for pi, p in enumerate(o.primitives)]
        objects.append(SceneObject(o.name, new, o.world_transform.copy()))
    return Scene(objects, house.materials, origin_m=house.origin_m.copy(),
                 source_path=house.source_path, source_format=house.source_format)


def without_glass(house: Scene) -> Scene:
    """``house`` without its BLEND (glass) primitives."""
    from archwalk.scene import AlphaMode

    blend = {i for i, m in enumerate(house.materials) if m.alpha_mode == AlphaMode.BLEND}
    objects = [SceneObject(o.name, [p for p in o.primitives if p.material not in blend],
                           o.world_transform.copy()) for o in house.objects]
    return Scene(objects, house.materials, origin_m=house.origin_m.copy(),
                 source_path=house.source_path, source_format=house.source_format)


class DepthOnly:
    """A bare depth-only pass of the whole mesh: one draw, back faces culled, standard depth."""

    def __init__(self, ctx, renderer, camera, size):
        self.ctx = ctx
        self.program = build_program(ctx, "mesh.vert.glsl", "depth_only.frag.glsl")
        scene = renderer.gpu_scene
        self.vao = scene.vertex_array(self.program, textured=False)
        self.depth = ctx.depth_texture(size)
        self.fbo = ctx.framebuffer(depth_attachment=self.depth)
        near, far = renderer.near_far(camera)
        common = Frame.build(size, camera, scene, renderer.options, False, near, far).common_uniforms()
        self.program["u_view_proj_rot"].write(common["u_view_proj_rot"])
        self.program["u_eye_offset"].value = common["u_eye_offset"]
        self.count = sum(d.count for d in scene.draws)

    def time_ms(self) -> float:
        ctx = self.ctx
        ctx.finish()
        t0 = time.perf_counter()
        self.fbo.use()
        self.fbo.clear(depth=1.0)
        ctx.enable(ctx.DEPTH_TEST | ctx.CULL_FACE)
        self.vao.render(ctx.TRIANGLES, vertices=self.count)
        ctx.finish()
        ms = (time.perf_counter() - t0) * 1000.0
        ctx.disable(ctx.DEPTH_TEST | ctx.CULL_FACE)
        return ms

    def release(self):
        for o in (self.fbo, self.depth, self.program):
            o.release()


def _stepped(camera, metres: float) -> Camera:
    return Camera(position_m=np.array(camera.position_m, float) + metres * camera.forward_flat(),
                  yaw_deg=camera.yaw_deg, pitch_deg=camera.pitch_deg, fov_y_deg=camera.fov_y_deg,
                  near_m=camera.near_m, far_m=camera.far_m)


def _turned(camera, deg: float) -> Camera:
    return Camera(position_m=np.array(camera.position_m, float), yaw_deg=camera.yaw_deg + deg,
                  pitch_deg=camera.pitch_deg, fov_y_deg=camera.fov_y_deg, near_m=camera.near_m,
                  far_m=camera.far_m)


def bench(ctx, scene, camera, sizes, configs, repeats) -> list[dict]:
    rows = []
    renderers = {}
    for name in configs:
        cls = Renderer
        r = cls(ctx, replace(CONFIGS[name]))
        r.set_scene(scene)
        renderers[name] = r
    try:
        for size in sizes:
            base = DepthOnly(ctx, renderers[configs[0]], camera, size)
            frames = {n: [] for n in configs}
            passes = {n: {} for n in configs}
            cpu = {n: [] for n in configs}
            stats = {}
            depth = []
            turn = {n: 0 for n in configs}

            def cam_for(n):
                if n in WALKING:
                    turn[n] += 1
                    return _stepped(camera, 0.05 * (turn[n] % 2))
                if n not in MOVING:
                    return camera
                turn[n] += 1
                return _turned(camera, 0.2 * (turn[n] % 2))

            for n in configs:                       # warm-up: JIT, allocation, shadow map
                for _ in range(2):
                    renderers[n].render(cam_for(n), size)
                ctx.finish()
            base.time_ms()
            paired = {n: [] for n in configs}
            for _ in range(repeats):
                for n in configs:
                    r = renderers[n]
                    # the baseline right before each frame: the ratio of the pair sees the same
                    # load, where one baseline per repeat drifts from the configs timed later
                    depth.append(base.time_ms())
                    ctx.finish()
                    t0 = time.perf_counter()
                    s = r.render(cam_for(n), size)
                    ctx.finish()
                    frames[n].append((time.perf_counter() - t0) * 1000.0)
                    paired[n].append(frames[n][-1] / depth[-1])
                    cpu[n].append(s.cpu_ms)
                    s = r.render(cam_for(n), size, profile=True)
                    stats[n] = s
                    for k, v in s.pass_ms.items():
                        passes[n].setdefault(k, []).append(v)
            d = statistics.median(depth)
            base.release()
            for n in configs:
                f = statistics.median(frames[n])
                q1, _, q3 = (statistics.quantiles(paired[n], n=4) if len(paired[n]) > 1
                             else paired[n] * 3)
                rows.append({
                    "size": list(size), "config": n, "frame_ms": round(f, 2),
                    "cpu_submit_ms": round(statistics.median(cpu[n]), 2),
                    "depth_only_ms": round(d, 2),
                    "ratio_depth_only": round(statistics.median(paired[n]), 2),
                    "ratio_depth_only_iqr": [round(q1, 2), round(q3, 2)],
                    "ratio_f3d": round(f / F3D_MS[tuple(size)], 3) if tuple(size) in F3D_MS else None,
                    "pass_ms": {k: round(statistics.median(v), 2) for k, v in passes[n].items()},
                    "pass_sum_ms": round(sum(statistics.median(v) for v in passes[n].values()), 2),
                    "passes_run": stats[n].passes_run, "draw_calls": stats[n].draw_calls,
                    "triangles": stats[n].triangles, "timing_method": stats[n].timing_method,
                })
    finally:
        for r in renderers.values():
            r.release()
    return rows


def bench_window(size, frames: int) -> None:
    """Idle-frame cost of the desktop viewer (needs DISPLAY, e.g. under xvfb-run): median wall
    ms of `Viewer.step` + ctx.finish() for moving frames (camera turning), still frames that
    re-present and swap (``present_every_frame``, the behaviour before) and still frames that
    keep the window's image (no GL work).  Still frames are timed with the event wait set to
    0, so the figure is the frame's work, not the sleep; the CPU time per still frame with the
    real wait (glfw.wait_events_timeout) is printed too."""
    from archwalk.app.viewer import RunOptions, Viewer
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions
    from archwalk.settings import Settings

    if not os.environ.get("DISPLAY"):
        raise SystemExit("--window needs a display: run under xvfb-run -s '-screen 0 1920x1080x24'")
    scene = load_scene(str(ROOT / "assets" / "house.glb"), LoadOptions(use_cache=False))
    settings = Settings()
    settings.viewer.width, settings.viewer.height = size
    settings.viewer.vsync = False
    with Viewer(scene, settings, RunOptions(gamepad=False, ui=False), title_name="house.glb") as v:
        ctx = v.surface.ctx

        def run(n, turn_px, wait=False):
            times = []
            for _ in range(n):
                if turn_px:
                    v.collector.captured = True          # mouse-look without a real grab
                    v.collector._last_cursor = (0.0, 0.0)
                    v.collector.on_cursor_pos(turn_px, 0.0)
                    v.collector.captured = False
                if not wait:
                    v._wait_s = lambda: 0.0
                t0 = time.perf_counter()
                v.step()
                ctx.finish()
                times.append((time.perf_counter() - t0) * 1000.0)
                v.__dict__.pop("_wait_s", None)
            return times

        run(8, 0.0)
        moving = run(frames, 2.0)
        results = {"moving": statistics.median(moving)}
        for label, every in (("still, present + swap (before)", True),
                             ("still, no GL work (after)", False)):
            v.present_every_frame = every
            run(5, 0.0)
            results[label] = statistics.median(run(frames, 0.0))
        v.present_every_frame = False
        run(5, 0.0)
        c0, t0, kept0 = time.process_time(), time.perf_counter(), v.kept_frames
        run(frames, 0.0, wait=True)
        cpu_ms = (time.process_time() - c0) * 1000.0 / frames
        wall_ms = (time.perf_counter() - t0) * 1000.0 / frames
        kept = v.kept_frames - kept0
    w, h = size
    print(f"\nwindow {w}x{h}, sample house, {frames} frames each, medians (load {os.getloadavg()})")
    for label, ms in results.items():
        print(f"  {label:<32} {ms:8.2f} ms/frame   {100.0 * ms / results['moving']:6.2f} % of moving")
    print(f"  still with the real event wait: {cpu_ms:.2f} ms CPU per frame "
          f"({100.0 * cpu_ms / results['moving']:.2f} % of a moving frame), {wall_ms:.1f} ms wall "
          f"per loop iteration, {kept}/{frames} frames kept the image without GL work")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", default="house,500k")
    ap.add_argument("--sizes", default="640x360,1280x720")
    ap.add_argument("--configs", default=",".join(CONFIGS))
    ap.add_argument("--repeats", type=int, default=9)
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--window", default=None, metavar="WxH",
                    help="only the viewer's idle-frame cost at this window size (needs DISPLAY)")
    ap.add_argument("--frames", type=int, default=30, help="frames per case with --window")
    args = ap.parse_args()
    if args.window:
        bench_window(tuple(int(x) for x in args.window.split("x")), args.frames)
        return 0
    sizes = [tuple(int(x) for x in s.split("x")) for s in args.sizes.split(",")]
    configs = [c for c in args.configs.split(",") if c]
    bad = [c for c in configs if c not in CONFIGS]
    if bad:
        ap.error(f"unknown configs {bad} (one of {', '.join(CONFIGS)})")
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions

    ctx = create_offscreen_context()
    print(f"GL: {ctx.info['GL_RENDERER']}   load average {os.getloadavg()}")
    house = load_scene(str(ROOT / "assets" / "house.glb"), LoadOptions(use_cache=False))
    camera = default_exterior_camera(house)
    out = {}
    for model in args.models.split(","):
        scene = house
        if model.endswith("noglass"):         # no BLEND materials: the tone map can fold
            scene = without_glass(house)
        if model.startswith("500k"):
            scene = subdivided_house(scene)
        print(f"\n== {model}: {scene.triangle_count} triangles")
        rows = bench(ctx, scene, camera, sizes, configs, args.repeats)
        out[model] = rows
        for row in rows:
            w, h = row["size"]
            f3d = f"  x{row['ratio_f3d']:.3f} of F3D" if row["ratio_f3d"] is not None else ""
            print(f"  {w}x{h} {row['config']:<15} frame {row['frame_ms']:7.1f} ms  "
                  f"depth-only {row['depth_only_ms']:6.1f}  x{row['ratio_depth_only']:4.2f} "
                  f"({row['ratio_depth_only_iqr'][0]:.2f}-{row['ratio_depth_only_iqr'][1]:.2f}){f3d}  "
                  f"draws {row['draw_calls']} tris {row['triangles']}")
            print("      " + "  ".join(f"{k} {v:.1f}" for k, v in row["pass_ms"].items())
                  + f"  (sum {row['pass_sum_ms']:.1f})")
    print(f"\nload average at the end {os.getloadavg()}")
    if args.json is not None:
        args.json.write_text(json.dumps(out, indent=1))
    ctx.release()
    return 0


if __name__ == "__main__":
    sys.exit(main())

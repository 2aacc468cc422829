"""Frame time of the renderer on llvmpipe (or whatever EGL gives), against a depth-only baseline.

    PYTHONPATH=. python benchmarks/bench_render.py [--repeats 9] [--skip-cli]

For the sample house (assets/house.glb) and a generated 500k-triangle scene (a grid of
subdivided boxes), at 640x360 and 1280x720:
* frame: median wall time of ``Renderer.render`` + ``ctx.finish()`` (all passes);
* per pass: medians with ``profile=True`` (ctx.finish() before and after each pass);
* baseline: a depth-only pass of the same mesh (one draw, back faces culled) in the same run;
  the ratio frame / baseline is the number to compare between machines.
Finally the wall time of ``python -m archwalk render assets/house.glb --size 1280x720``
(process start, load, context, compile, one frame, PNG) and that frame's own ``cpu_ms``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from archwalk.camera import Camera  # noqa: E402
from archwalk.render.context import create_offscreen_context  # noqa: E402
from archwalk.render.options import RenderOptions  # noqa: E402
from archwalk.render.renderer import Renderer  # noqa: E402
from archwalk.render.shaders import build_program  # noqa: E402
from archwalk.bench.frame import synthetic_scene  # noqa: E402  shared with `archwalk bench`
from archwalk.views import default_exterior_camera  # noqa: E402

SIZES = ((640, 360), (1280, 720))


def depth_only_ms(ctx, renderer, camera, size, repeats) -> float:
    """Median ms of one depth-only draw of the whole mesh (same buffers, back faces culled)."""
    from archwalk.bench.frame import depth_only_ms as depth_only_times

    program = build_program(ctx, "mesh.vert.glsl", "depth_only.frag.glsl")
    try:
        return statistics.median(depth_only_times(ctx, renderer, camera, size, repeats, program))
    finally:
        program.release()


def bench_scene(ctx, name, scene, camera, repeats) -> None:
    renderer = Renderer(ctx, RenderOptions())
    renderer.set_scene(scene)
    print(f"\n{name}: {scene.triangle_count} triangles, {len(renderer.gpu_scene.draws)} draws")
    for size in SIZES:
        renderer.render(camera, size)            # warm-up: shader JIT, allocation
        ctx.finish()
        frames, per_pass = [], {}
        for _ in range(repeats):
            t0 = time.perf_counter()
            stats = renderer.render(camera, size)
            ctx.finish()
            frames.append((time.perf_counter() - t0) * 1000.0)
        for _ in range(repeats):
            stats = renderer.render(camera, size, profile=True)
            for k, v in stats.pass_ms.items():
                per_pass.setdefault(k, []).append(v)
        frame = statistics.median(frames)
        base = depth_only_ms(ctx, renderer, camera, size, repeats)
        passes = "  ".join(f"{k} {statistics.median(v):.1f}" for k, v in per_pass.items())
        print(f"  {size[0]}x{size[1]}: frame {frame:7.1f} ms   depth-only {base:6.1f} ms   "
              f"ratio {frame / base:4.2f}   draws {stats.draw_calls}  culled {stats.objects_culled}")
        print(f"      per pass (ms): {passes}")
    renderer.release()


def bench_cli(repeats: int) -> None:
    house = ROOT / "assets" / "house.glb"
    walls, cpu = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeats):
            t0 = time.perf_counter()
            proc = subprocess.run([sys.executable, "-m", "archwalk", "render", str(house), "-o",
                                   f"{tmp}/h.png", "--size", "1280x720", "--stats"],
                                  capture_output=True, text=True, cwd=ROOT,
                                  env={**__import__("os").environ, "PYTHONPATH": str(ROOT)})
            walls.append((time.perf_counter() - t0) * 1000.0)
            if proc.returncode != 0:
                raise SystemExit(proc.stderr)
            cpu.append(json.loads(proc.stdout)["cpu_ms"])
    print(f"\narchwalk render assets/house.glb --size 1280x720: process {statistics.median(walls):.0f} ms "
          f"(median of {repeats}), of which the frame (first, incl. shader JIT) {statistics.median(cpu):.0f} ms")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=9)
    parser.add_argument("--skip-cli", action="store_true")
    args = parser.parse_args()
    ctx = create_offscreen_context()
    print(f"GL: {ctx.info['GL_RENDERER']} ({ctx.info['GL_VERSION']})")
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions

    house = load_scene(str(ROOT / "assets" / "house.glb"), LoadOptions(use_cache=False))
    bench_scene(ctx, "sample house (default exterior view)", house, default_exterior_camera(house),
                args.repeats)
    synth = synthetic_scene()
    cam = Camera.look_at([0.0, 25.0, 15.0], [0.0, 0.0, -40.0])
    bench_scene(ctx, "synthetic grid of boxes", synth, cam, args.repeats)
    if not args.skip_cli:
        bench_cli(max(3, args.repeats // 3))
    ctx.release()


if __name__ == "__main__":
    main()

"""What a fragment shader's uniforms cost on llvmpipe, and what passing them as flat varyings
saves (`archwalk.render.shaders.flat_uniforms`, used by every full-screen pass).

    python benchmarks/bench_flat_uniforms.py [--rounds 15] [--sizes 1280x720] [--no-pipeline]

1. Synthetic, at each size: a full-screen pass that copies an RGBA8 image and adds a
   term of one float texture fetch and 16 other float values.  The 16 values come as 4 vec4
   uniforms, as 4 flat varyings from the vertex shader (the values of the same uniforms), or
   as compile-time constants.  Baseline: the same pass without the term.
2. The pipeline (unless --no-pipeline): two renderers in one process, full-screen programs
   built with and without flat uniforms, frames interleaved (alternating which goes
   first).  Config ``all`` of bench_frame.py,
   on its 500k model, at each size: every effect, the camera turning.  It reports per-pass
   medians (ctx.finish() bracketing) and whether the two final images are identical.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from archwalk.render.context import create_offscreen_context  # noqa: E402

VERTEX = """#version 330 core
uniform vec4 u_c0; uniform vec4 u_c1; uniform vec4 u_c2; uniform vec4 u_c3;
flat out vec4 f_c0; flat out vec4 f_c1; flat out vec4 f_c2; flat out vec4 f_c3;
void main() {
    f_c0 = u_c0; f_c1 = u_c1; f_c2 = u_c2; f_c3 = u_c3;
    vec2 uv = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
    gl_Position = vec4(uv * 2.0 - 1.0, 0.0, 1.0);
}
"""
FRAGMENT = """#version 330 core
uniform sampler2D u_image;
uniform sampler2D u_depth;
#if MODE == 1
uniform vec4 u_c0; uniform vec4 u_c1; uniform vec4 u_c2; uniform vec4 u_c3;
#elif MODE == 2
flat in vec4 f_c0; flat in vec4 f_c1; flat in vec4 f_c2; flat in vec4 f_c3;
#define u_c0 f_c0
#define u_c1 f_c1
#define u_c2 f_c2
#define u_c3 f_c3
#else
const vec4 u_c0 = vec4(0.1, 0.2, 0.3, 0.4); const vec4 u_c1 = vec4(0.5, 0.6, 0.7, 0.8);
const vec4 u_c2 = vec4(0.9, 1.0, 1.1, 1.2); const vec4 u_c3 = vec4(1.3, 1.4, 1.5, 1.6);
#endif
out vec4 out_color;
void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    vec4 c = texelFetch(u_image, px, 0);
#if MODE > 0
    float d = texelFetch(u_depth, px, 0).r;
    c += 1e-6 * (u_c0 * gl_FragCoord.x + u_c1 * gl_FragCoord.y + u_c2 + u_c3 * d);
#endif
    out_color = c;
}
"""
MODES = {"copy (baseline)": 0, "16 uniform floats": 1, "16 flat varyings": 2,
         "16 constants": 3}


def _time(ctx, fn) -> float:
    ctx.finish()
    t = time.perf_counter()
    fn()
    ctx.finish()
    return (time.perf_counter() - t) * 1000.0


def synthetic(ctx, size, rounds) -> dict:
    w, h = size
    rng = np.random.default_rng(0)
    image = ctx.texture(size, 4, rng.integers(0, 256, (h, w, 4), np.uint8).tobytes())
    depth = ctx.texture(size, 1, rng.uniform(0, 1, (h, w)).astype(np.float32).tobytes(),
                        dtype="f4")
    target = ctx.texture(size, 4)
    fbo = ctx.framebuffer([target])
    runs = {}
    for name, mode in MODES.items():
        prog = ctx.program(vertex_shader=VERTEX,
                           fragment_shader=FRAGMENT.replace("#version 330 core",
                                                            f"#version 330 core\n#define MODE {mode}"))
        for k in range(4):
            if f"u_c{k}" in prog:
                prog[f"u_c{k}"].value = tuple(0.1 * (4 * k + i + 1) for i in range(4))
        if "u_depth" in prog:
            prog["u_depth"].value = 1
        vao = ctx.vertex_array(prog, [])
        runs[name] = (prog, vao)
    image.use(0)
    depth.use(1)

    def draw(name):
        fbo.use()
        runs[name][1].render(vertices=3)

    times = {n: [] for n in runs}
    for n in runs:
        _time(ctx, lambda: draw(n))
    for _ in range(rounds):
        for n in runs:
            times[n].append(_time(ctx, lambda: draw(n)))
    out = {n: statistics.median(v) for n, v in times.items()}
    for prog, vao in runs.values():
        vao.release()
        prog.release()
    for o in (fbo, target, image, depth):
        o.release()
    return out


def pipeline(ctx, size, rounds) -> dict:
    import bench_frame as bf

    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions
    from archwalk.render.passes.base import FullscreenProgram
    from archwalk.render.renderer import Renderer
    from archwalk.views import default_exterior_camera

    house = load_scene(str(ROOT / "assets" / "house.glb"), LoadOptions(use_cache=False))
    camera = default_exterior_camera(house)
    scene = bf.subdivided_house(house)
    renderers = {}
    for flat in (False, True):
        r = Renderer(ctx, replace(bf.CONFIGS["all"]))
        r.set_scene(scene)
        renderers[flat] = r

    def render(flat, *args, **kw):
        # passes make some programs on first use: each renderer builds all of its own one way
        FullscreenProgram.FLAT_UNIFORMS = flat
        try:
            return renderers[flat].render(*args, **kw)
        finally:
            FullscreenProgram.FLAT_UNIFORMS = True

    frames = {f: [] for f in renderers}
    passes = {f: {} for f in renderers}
    turn = [0]

    def cam():
        turn[0] += 1
        return bf._turned(camera, 0.2 * (turn[0] % 2))

    for f in renderers:
        render(f, cam(), size)
        render(f, cam(), size)
    for i in range(rounds):
        for f in ((False, True) if i % 2 == 0 else (True, False)):     # no order bias
            frames[f].append(_time(ctx, lambda: render(f, cam(), size)))
            for k, v in render(f, cam(), size, profile=True).pass_ms.items():
                passes[f].setdefault(k, []).append(v)
    # the same camera pair on both: the images must match bit for bit
    images = []
    for f, r in renderers.items():
        render(f, bf._turned(camera, 0.0), size)
        render(f, bf._turned(camera, 0.2), size)
        images.append(r.read_aov("beauty"))
    for r in renderers.values():
        r.release()
    return {"frame_ms": {f: statistics.median(v) for f, v in frames.items()},
            "pass_ms": {f: {k: statistics.median(v) for k, v in p.items()}
                        for f, p in passes.items()},
            "identical": bool(np.array_equal(images[0], images[1]))}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--sizes", default="640x360,1280x720")
    ap.add_argument("--no-pipeline", action="store_true")
    args = ap.parse_args()
    sizes = [tuple(int(x) for x in s.split("x")) for s in args.sizes.split(",")]
    ctx = create_offscreen_context()
    print(f"GL: {ctx.info['GL_RENDERER']}")
    for size in sizes:
        res = synthetic(ctx, size, args.rounds)
        base = res["copy (baseline)"]
        print(f"\n{size[0]}x{size[1]} synthetic pass, median ms (ratio to the copy):")
        for n, ms in res.items():
            print(f"  {n:<18} {ms:6.2f}  x{ms / base:.2f}")
        per = (res["16 uniform floats"] - res["16 flat varyings"]) / 16
        print(f"  uniform cost over flat: {per:.3f} ms per float component")
    if not args.no_pipeline:
        for size in sizes:
            res = pipeline(ctx, size, args.rounds)
            print(f"\n{size[0]}x{size[1]} pipeline 'all' on the 500k model, median ms "
                  f"(uniforms -> flat varyings); images identical: {res['identical']}")
            print(f"  frame {res['frame_ms'][False]:6.1f} -> {res['frame_ms'][True]:6.1f}")
            for k in res["pass_ms"][True]:
                print(f"  {k:<12} {res['pass_ms'][False][k]:6.1f} -> {res['pass_ms'][True][k]:6.1f}")
    ctx.release()
    return 0


if __name__ == "__main__":
    sys.exit(main())

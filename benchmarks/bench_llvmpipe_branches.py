"""Whether the GL driver skips a fragment shader's untaken branch, and what drawing a full-screen
pass as one point sprite per tile costs: the two facts that decide whether a cheap common path
in a per-pixel shader can pay (docs/algorithms.md, "What did not pay on llvmpipe").

    python benchmarks/bench_llvmpipe_branches.py [--rounds 7] [--size 1280x720]

1. Branches: a full-screen pass whose fragment shader does 16 textureGather calls, plain and
   inside an ``if`` that is a uniform false, false on every pixel, true on every other 32-pixel
   column (whole 4 x 4 blocks agree) or always true, and inside a loop of 0 trips (a uniform
   bound, and a bound that is 0 on every pixel); and the pass without the gathers.  On a
   driver that skips a branch no pixel of a block takes, the false ones cost about the empty
   pass; on llvmpipe (Mesa 22.3) every variant costs the same as the plain one.
2. Tiles: a shader of two gathers and some arithmetic drawn as one full-screen triangle, and as
   point sprites of 8, 16 and 64 pixels covering the same pixels (all of them, and in two
   complementary draws of half the tiles each).

Each pass is timed by the process's CPU time between two ``ctx.finish()`` calls (every
llvmpipe thread counts), variants interleaved; medians of ``--rounds`` after a warm-up.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

VERTEX_TRIANGLE = """#version 450
void main() {
    vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
    gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
"""
# one sprite per TILE x TILE tile, the tiles taken by ``u_keep`` (0, 1: a checkerboard's two
# halves; 2: all); the viewport is the tiles' extent, so that every centre lies inside it
VERTEX_SPRITES = """#version 450
uniform int u_keep;
uniform ivec2 u_tiles;
uniform float u_tile_px;
void main() {
    ivec2 t = ivec2(gl_VertexID % u_tiles.x, gl_VertexID / u_tiles.x);
    bool kept = u_keep == 2 || ((t.x + t.y) & 1) == u_keep;
    vec2 centre = (vec2(t) + 0.5) / vec2(u_tiles) * 2.0 - 1.0;
    gl_Position = kept ? vec4(centre, 0.0, 1.0) : vec4(2.0, 2.0, 2.0, 1.0);
    gl_PointSize = u_tile_px;
}
"""
FRAGMENT = """#version 450
#extension GL_ARB_texture_gather : enable
uniform usampler2D u_words;
uniform int u_zero;
out vec4 out_color;
void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    vec2 texel = 1.0 / vec2(textureSize(u_words, 0));
    vec3 r = vec3(0.0);
    %s
    out_color = vec4(r, 1.0);
}
"""
SIXTEEN_GATHERS = """for (int i = 0; i < 16; ++i) {
        r += vec3(textureGather(u_words, (vec2(px / 4) + 1.0 + float(i)) * texel).xyz);
    }"""
TWO_GATHERS = """uvec4 a = textureGather(u_words, (vec2(px / 4) + 1.0) * texel);
    uvec4 b = textureGather(u_words, (vec2(px / 4) + 1.5) * texel);
    for (int k = 0; k < 4; ++k) {
        r += vec3(float(a[k] & 255u), float(b[k] >> 8), sqrt(float(a[k] ^ b[k])));
    }"""
BRANCHES = {
    "no gathers": "r = vec3(px, 0.0);",
    "16 gathers": SIXTEEN_GATHERS,
    "if (uniform false)": "if (u_zero != 0) { %s }" % SIXTEEN_GATHERS,
    "if (false everywhere)": "if (px.x < 0) { %s }" % SIXTEEN_GATHERS,
    "if (half the blocks)": "if (((px.x >> 5) & 1) == 0) { %s }" % SIXTEEN_GATHERS,
    "if (always true)": "if (px.x >= 0) { %s }" % SIXTEEN_GATHERS,
    "loop of 0 trips (uniform)": "for (int j = 0; j < u_zero; ++j) { %s }" % SIXTEEN_GATHERS,
    "loop of 0 trips (every pixel)":
        "for (int j = 0; j < (px.x < 0 ? 1 : 0); ++j) { %s }" % SIXTEEN_GATHERS,
}


def _time_ms(ctx, draw) -> float:
    ctx.finish()
    t0 = time.process_time()
    draw()
    ctx.finish()
    return (time.process_time() - t0) * 1000.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--size", default="1280x720", help="WIDTHxHEIGHT in pixels")
    args = ap.parse_args()
    try:
        w, h = (int(v) for v in args.size.lower().split("x"))
        if w < 64 or h < 64 or args.rounds < 1:
            raise ValueError
    except ValueError:
        ap.error(f"--size {args.size!r}: WIDTHxHEIGHT of at least 64x64, --rounds at least 1")

    from archwalk.render.context import create_offscreen_context

    ctx = create_offscreen_context()
    print(ctx.info["GL_RENDERER"], ctx.info["GL_VERSION"])
    low = (-(-w // 4), -(-h // 4))
    words = ctx.texture(low, 1, np.random.default_rng(1).integers(
        0, 2**31, (low[1], low[0]), dtype=np.uint32).tobytes(), dtype="u4")
    words.filter = (ctx.NEAREST, ctx.NEAREST)
    words.use(0)
    target = ctx.texture((w, h), 4, dtype="f2")
    fbo = ctx.framebuffer(color_attachments=[target])

    def program(vertex, body):
        p = ctx.program(vertex_shader=vertex, fragment_shader=FRAGMENT % body)
        for name in ("u_words", "u_zero"):
            if name in p:
                p[name].value = 0
        return p, ctx.vertex_array(p, [])

    def triangle(vao):
        fbo.viewport = (0, 0, w, h)
        fbo.use()
        vao.render(ctx.TRIANGLES, vertices=3)

    variants = {f"branch: {name}": (lambda vao=program(VERTEX_TRIANGLE, body)[1]: triangle(vao))
                for name, body in BRANCHES.items()}
    _, heavy = program(VERTEX_TRIANGLE, TWO_GATHERS)
    variants["tiles: one triangle"] = lambda: triangle(heavy)
    ctx.enable(ctx.PROGRAM_POINT_SIZE)
    for tile_px in (8, 16, 64):
        sprites, vao = program(VERTEX_SPRITES, TWO_GATHERS)
        tiles = (-(-w // tile_px), -(-h // tile_px))

        def draw(keeps, sprites=sprites, vao=vao, tiles=tiles, tile_px=tile_px):
            fbo.viewport = (0, 0, tiles[0] * tile_px, tiles[1] * tile_px)
            fbo.use()
            sprites["u_tiles"].value = tiles
            sprites["u_tile_px"].value = float(tile_px)
            for keep in keeps:
                sprites["u_keep"].value = keep
                vao.render(ctx.POINTS, vertices=tiles[0] * tiles[1])

        variants[f"tiles: {tile_px}-pixel sprites"] = lambda draw=draw: draw((2,))
        variants[f"tiles: {tile_px}-pixel sprites, two halves"] = lambda draw=draw: draw((0, 1))
    times = {name: [] for name in variants}
    for k in range(args.rounds + 1):
        for name, draw in (variants.items() if k % 2 == 0 else reversed(variants.items())):
            ms = _time_ms(ctx, draw)
            if k > 0:
                times[name].append(ms)
    print(f"{w}x{h}, CPU ms per pass, medians of {args.rounds} rounds:")
    for name, got in times.items():
        print(f"  {name:40s} {statistics.median(got):7.2f}")


if __name__ == "__main__":
    main()

"""The low-resolution bounce-light texel's words (inc_gi_pack.glsl), written by the GPU and
checked bit for bit against their definitions computed here: the surface key (the plane offset
as a half float in bits 0-15; the normal per axis in bits 16-31, x and z as round(15 n) + 15, y
as round(31 n) + 31) and RGB9E5 (GL_EXT_texture_shared_exponent's encoding), plus what the
upsample and the reprojection read back from a key: the offset, and |n - key normal|^2 as the
angle's 2 (1 - cos) within the bounds the shader's comment states.  The half float is checked
both through GL_ARB_shading_language_packing and through the shader's own bits (GI_PACK_BY_HAND,
what a driver without the extension runs)."""

from __future__ import annotations

import numpy as np
import pytest

from archwalk.render import shaders

N = 64 * 32                   # values tested, one a pixel of a 64 x 32 target
W, H = 64, 32
FRAGMENT = """
#include "inc_gi_pack.glsl"
uniform sampler2D u_surface;   // xyz unit normal n, w plane offset (m)
uniform sampler2D u_other;     // xyz another unit normal m
uniform sampler2D u_colour;    // rgb: a colour to pack
layout(location = 0) out uvec4 out_words;
void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    vec4 s = texelFetch(u_surface, px, 0);
    vec3 m = texelFetch(u_other, px, 0).xyz;
    uint key = gi_pack_key(s.w, s.xyz);
    out_words = uvec4(key, gi_pack_rgb9e5(texelFetch(u_colour, px, 0).rgb),
                      floatBitsToUint(gi_key_offset(key)),
                      floatBitsToUint(gi_key_normal_distance2(gi_pack_key(0.0, m), s.xyz)));
}
"""


def _unit(v: np.ndarray) -> np.ndarray:
    return (v / np.linalg.norm(v, axis=1, keepdims=True)).astype(np.float32)


def _away_from_rounding_ties(n: np.ndarray) -> np.ndarray:
    """Rows of n whose per-axis codes are not within 1e-3 of a rounding boundary (where float
    rounding of n * levels could fall either way)."""
    scaled = n.astype(np.float64) * np.array([15.0, 31.0, 15.0]) + 0.5
    frac = scaled - np.floor(scaled)
    return np.all((frac > 1e-3) & (frac < 1 - 1e-3), axis=1)


def _inputs():
    rng = np.random.default_rng(19)
    axes = np.concatenate([np.eye(3), -np.eye(3)]).astype(np.float32)
    n = _unit(rng.normal(size=(4 * N, 3)))
    n = np.concatenate([axes, n[_away_from_rounding_ties(n)]])[:N]
    # the other normal: near n (the tests' interesting range, up to ~30 deg) or anywhere
    near = _unit(n + rng.normal(scale=0.25, size=n.shape))
    m = np.where(rng.random((N, 1)) < 0.7, near, _unit(rng.normal(size=(N, 3))))
    offsets = rng.choice([-1.0, 1.0], N) * np.exp(rng.uniform(np.log(1e-3), np.log(5e4), N))
    offsets[:4] = (0.0, 1.0, -2.5, 60000.0)          # 60000: the sky's GI_NO_SURFACE
    offsets = offsets.astype(np.float32)
    bits = offsets.view(np.uint32)
    offsets[(bits & 0x1FFF) == 0x1000] += np.float32(1e-3)   # no exact half-way ties
    colours = np.exp(rng.uniform(np.log(1e-6), np.log(6e4), (N, 3))).astype(np.float32)
    colours[rng.random((N, 3)) < 0.1] = 0.0
    # the largest channel a power of two or just below one: where a log2 would round up
    k = rng.integers(-14, 15, 64).astype(np.float32)
    top = np.exp2(k)
    colours[:64, 0] = np.where(np.arange(64) % 2 == 0, top, np.nextafter(top, np.float32(0)))
    colours[:64, 1:] = colours[:64, :1] * np.float32(0.37)
    colours[64:68] = ((65408.0, 1.0, 0.0), (7e4, 0.0, 0.0), (0.0, 0.0, 0.0), (1e-9, 0, 0))
    return n, m, offsets, colours


def _gpu_words(ctx, n, m, offsets, colours, by_hand=False) -> np.ndarray:
    real = shaders.read_shader_file
    defines = {"GI_PACK_BY_HAND": 1} if by_hand else None
    try:
        shaders.read_shader_file = lambda name: FRAGMENT if name == "pack_test.frag.glsl" else real(name)
        prog = shaders.build_program(ctx, "fullscreen.vert.glsl", "pack_test.frag.glsl", defines,
                                     flat=True)
    finally:
        shaders.read_shader_file = real
    textures = [ctx.texture((W, H), 4, np.ascontiguousarray(a, np.float32).tobytes(), dtype="f4")
                for a in (np.column_stack([n, offsets]), np.column_stack([m, np.zeros(N)]),
                          np.column_stack([colours, np.zeros(N)]))]
    target = ctx.texture((W, H), 4, dtype="u4")
    fbo = ctx.framebuffer([target])
    vao = ctx.vertex_array(prog, [])
    try:
        for unit, (name, tex) in enumerate(zip(("u_surface", "u_other", "u_colour"), textures)):
            tex.filter = (ctx.NEAREST, ctx.NEAREST)
            tex.use(location=unit)
            prog[name].value = unit
        fbo.use()
        ctx.viewport = (0, 0, W, H)
        vao.render(vertices=3)
        return np.frombuffer(target.read(), np.uint32).reshape(N, 4).copy()
    finally:
        for obj in (vao, fbo, target, prog, *textures):
            obj.release()


def rgb9e5_reference(c: np.ndarray) -> np.ndarray:
    """uint32 RGB9E5 words of colours (N, 3), the GL_EXT_texture_shared_exponent algorithm in
    float64 (exact exponent from frexp)."""
    c = np.clip(c.astype(np.float64), 0.0, 65408.0)
    top = np.maximum(c.max(axis=1), 1e-30)
    floor_log2 = np.frexp(top)[1] - 1                      # top = f 2^(e), f in [0.5, 1)
    e = np.maximum(-16, floor_log2) + 16
    top_mantissa = np.floor(top / np.exp2(e - 24.0) + 0.5)
    e = np.where(top_mantissa >= 512, e + 1, e)
    mant = np.minimum(np.floor(c / np.exp2(e - 24.0)[:, None] + 0.5), 511).astype(np.uint32)
    return (e.astype(np.uint32) << 27) | (mant[:, 2] << 18) | (mant[:, 1] << 9) | mant[:, 0]


@pytest.fixture(scope="module", params=[False, True], ids=["packHalf2x16", "by_hand"])
def packed(ctx, request):
    n, m, offsets, colours = _inputs()
    return n, m, offsets, colours, _gpu_words(ctx, n, m, offsets, colours, request.param)


def test_key_holds_the_offset_as_half_float_and_the_normal_per_axis(packed):
    n, _, offsets, _, words = packed
    key = words[:, 0]
    np.testing.assert_array_equal(key & 0xFFFF, offsets.astype(np.float16).view(np.uint16))
    levels = np.floor(n.astype(np.float64) * (15, 31, 15) + 0.5) + (15, 31, 15)
    codes = np.stack([(key >> 16) & 31, (key >> 21) & 63, key >> 27], axis=1)
    np.testing.assert_array_equal(codes, levels.astype(np.uint32))
    # what the upsample and the reprojection read back: the half float's value
    back = words[:, 2].view(np.float32)
    np.testing.assert_array_equal(back, offsets.astype(np.float16).astype(np.float32))


def test_key_normal_distance_stands_for_the_angle(packed):
    n, m, _, _, words = packed
    got = words[:, 3].view(np.float32).astype(np.float64)
    exact = 2.0 * (1.0 - np.clip(np.sum(n.astype(np.float64) * m, axis=1), -1.0, 1.0))
    # per axis within 1/30 (x, z) and 1/62 (y): |e| <= 0.0500
    e_max = np.sqrt(2.0 / 30.0 ** 2 + 1.0 / 62.0 ** 2)
    bound = e_max ** 2 + 2.0 * np.sqrt(exact) * e_max + 1e-6
    assert np.all(np.abs(got - exact) <= bound), np.max(np.abs(got - exact) - bound)
    # the stated numbers: 0.0025 where the normals agree, 0.05 at 25 deg
    assert e_max ** 2 <= 0.0025
    assert e_max ** 2 + 2.0 * np.sqrt(2.0 * (1.0 - np.cos(np.radians(25.0)))) * e_max <= 0.05


def test_axis_normals_are_exact(ctx):
    axes = np.concatenate([np.eye(3), -np.eye(3)]).astype(np.float32)
    n = np.resize(axes, (N, 3))
    words = _gpu_words(ctx, n, n, np.ones(N, np.float32), np.ones((N, 3), np.float32))
    np.testing.assert_array_equal(words[:, 3].view(np.float32), 0.0)


def test_rgb9e5_is_the_shared_exponent_encoding(packed):
    _, _, _, colours, words = packed
    expected = rgb9e5_reference(colours)
    mismatch = np.flatnonzero(words[:, 1] != expected)
    assert mismatch.size == 0, (f"{mismatch.size} of {N} words differ, e.g. colour "
                                f"{colours[mismatch[0]]}: {words[mismatch[0], 1]:#x} against "
                                f"{expected[mismatch[0]]:#x}")

// One texel of the low-resolution baked irradiance (gi_irradiance.py) as two 32-bit words in
// two R32UI textures, so that the upsample and the reprojection read the four texels around a
// point with two textureGather calls (gi_gather) instead of eight texelFetch calls: on
// llvmpipe every texture call is a function call, and at 1280 x 720 two gathers cost about a
// third of eight fetches.
// key: the plane offset dot(p, n) (metres) as a half float (11 significant bits, the precision
//    RGBA16F kept; GL_ARB_shading_language_packing's packHalf2x16, else, or with
//    GI_PACK_BY_HAND (tests/test_gi_pack.py), the same bits by hand)
//    in the lower 16 bits, and the unit normal quantized per axis in the upper 16: x and z to
//    31 levels (5 bits each, round(15 n) + 15), y (up: floors and ceilings) to 63 (6 bits,
//    round(31 n) + 31), so 0 and +-1 are exact.  A per-axis code needs no octahedral fold and
//    no normalize to compare (the upsample and the reprojection read four keys a pixel):
//    |n - key normal|^2 stands for 2 (1 - cos) of the angle, off by at most 0.0025 where the
//    normals agree and 0.05 at 25 deg (each axis within 1/30);
// irradiance: E / pi, linear RGB, as RGB9E5 (GL_RGB9_E5's layout: three 9-bit mantissas and a
//    shared 5-bit exponent), within 1/512 of the largest channel.
#extension GL_ARB_texture_gather : enable
#extension GL_ARB_shading_language_packing : enable
const vec3 GI_KEY_LEVELS = vec3(15.0, 31.0, 15.0);    // levels either side of 0: x, y, z
const float GI_KEY_OFFSET_MAX = 65000.0;              // metres: below the half float's largest

// The half-float bits of x (|x| <= GI_KEY_OFFSET_MAX), rounded to nearest.
uint gi_pack_half(float x) {
#if defined(GL_ARB_shading_language_packing) && !defined(GI_PACK_BY_HAND)
    return packHalf2x16(vec2(x, 0.0));
#else
    uint bits = floatBitsToUint(x);
    uint magnitude = bits & 0x7fffffffu;
    // below 2^-14 (half's smallest normal) flushed to 0: 6e-5 m, far under any tolerance
    uint h = magnitude < 0x38800000u ? 0u : ((magnitude + 0x1000u) >> 13) - (112u << 10);
    return h | ((bits >> 16) & 0x8000u);
#endif
}

// The value of the half float in the low 16 bits of h (the high 16 are ignored).
float gi_unpack_half(uint h) {
#if defined(GL_ARB_shading_language_packing) && !defined(GI_PACK_BY_HAND)
    return unpackHalf2x16(h).x;
#else
    uint magnitude = h & 0x7fffu;
    float x = magnitude == 0u ? 0.0 : uintBitsToFloat((magnitude << 13) + (112u << 23));
    return (h & 0x8000u) != 0u ? -x : x;
#endif
}

// The key of a surface at plane offset ``offset`` (metres) with unit normal n.
uint gi_pack_key(float offset, vec3 n) {
    vec3 level = clamp(floor(n * GI_KEY_LEVELS + 0.5), -GI_KEY_LEVELS, GI_KEY_LEVELS)
                 + GI_KEY_LEVELS;
    uvec3 code = uvec3(level);
    float clamped = clamp(offset, -GI_KEY_OFFSET_MAX, GI_KEY_OFFSET_MAX);
    return gi_pack_half(clamped) | (code.x << 16) | (code.y << 21) | (code.z << 27);
}

// The plane offset (metres) of a key.
float gi_key_offset(uint key) {
    return gi_unpack_half(key);
}

// The normal of a key: the axes exactly, else within 1/30 per axis (not normalized).
vec3 gi_key_normal(uint key) {
    uvec3 code = uvec3(key >> 16, key >> 21, key >> 27) & uvec3(31u, 63u, 31u);
    return vec3(code) / GI_KEY_LEVELS - 1.0;
}

// |n - the key's normal|^2 for unit n: 2 (1 - cos) of the angle between them (see above).
float gi_key_normal_distance2(uint key, vec3 n) {
    vec3 d = n - gi_key_normal(key);
    return dot(d, d);
}

// RGB9E5 of a non-negative colour (clamped to the format's largest value, 65408).  The shared
// exponent and the step are read from and built as float bits, not by log2 and exp2: exact, and
// a few instructions instead of two transcendental calls and three divisions a texel.
uint gi_pack_rgb9e5(vec3 c) {
    c = clamp(c, vec3(0.0), vec3(65408.0));
    float m = max(max(c.r, c.g), max(c.b, 1e-30));
    // floor(log2(m)) is m's unbiased float exponent; e is it biased by 15, plus 1, at least 0
    int e = max(int(floatBitsToUint(m) >> 23) - 127, -16) + 16;
    float inv_step = uintBitsToFloat(uint(151 - e) << 23);      // 2^(24 - e)
    bool carry = floor(m * inv_step + 0.5) >= 512.0;            // m rounds up to 2^(e - 15)
    inv_step = carry ? inv_step * 0.5 : inv_step;
    e = carry ? e + 1 : e;
    uvec3 mant = uvec3(min(floor(c * inv_step + 0.5), vec3(511.0)));
    return (uint(e) << 27) | (mant.b << 18) | (mant.g << 9) | mant.r;
}

// The step 2^(e - 24) of an RGB9E5 word (its mantissas times it are the colour).
float gi_rgb9e5_step(uint v) {
    // 2^(e - 24) built from its bits: e - 24 + 127 in the float exponent
    return uintBitsToFloat(((v >> 27) + 103u) << 23);
}

// The three 9-bit mantissas of an RGB9E5 word.
vec3 gi_rgb9e5_mantissas(uint v) {
    return vec3(uvec3(v, v >> 9, v >> 18) & 511u);
}

vec3 gi_unpack_rgb9e5(uint v) {
    return gi_rgb9e5_mantissas(v) * gi_rgb9e5_step(v);
}

// The four texels t + (0, 0), (1, 0), (0, 1), (1, 1) of ``tex`` (clamped to its edges, as its
// CLAMP_TO_EDGE sampler does) as (x, y, z, w).
uvec4 gi_gather(usampler2D tex, ivec2 t) {
#ifdef GL_ARB_texture_gather
    // textureGather's order: (0, 1), (1, 1), (1, 0), (0, 0) around the point between the four
    uvec4 g = textureGather(tex, (vec2(t) + 1.0) / vec2(textureSize(tex, 0)));
    return g.wzxy;
#else
    ivec2 last = textureSize(tex, 0) - 1;
    return uvec4(texelFetch(tex, clamp(t, ivec2(0), last), 0).r,
                 texelFetch(tex, clamp(t + ivec2(1, 0), ivec2(0), last), 0).r,
                 texelFetch(tex, clamp(t + ivec2(0, 1), ivec2(0), last), 0).r,
                 texelFetch(tex, clamp(t + ivec2(1, 1), ivec2(0), last), 0).r);
#endif
}

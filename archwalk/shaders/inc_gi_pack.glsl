// One texel of the low-resolution baked irradiance (gi_irradiance.py) as two 32-bit words in
// two R32UI textures, so that the upsample and the reprojection read the four texels around a
// point with two textureGather calls (gi_gather) instead of eight texelFetch calls: on
// llvmpipe every texture call is a function call, and at 1280 x 720 two gathers cost about a
// third of eight fetches.
// key: the plane offset dot(p, n) (metres, float32 rounded to 11 mantissa bits, the precision
//    RGBA16F kept) in the upper 20 bits, the unit normal octahedrally encoded (6 + 6 bits, 63
//    levels a side: the axes exact) in the lower 12;
// irradiance: E / pi, linear RGB, as RGB9E5 (GL_RGB9_E5's layout: three 9-bit mantissas and a
//    shared 5-bit exponent), within 1/512 of the largest channel.
#extension GL_ARB_texture_gather : enable
const uint GI_KEY_NORMAL_BITS = 0xfffu;

vec2 gi_sign_not_zero(vec2 v) {
    return vec2(v.x >= 0.0 ? 1.0 : -1.0, v.y >= 0.0 ? 1.0 : -1.0);
}

// The key of a surface at plane offset ``offset`` (metres) with unit normal n.
uint gi_pack_key(float offset, vec3 n) {
    vec3 a = n / max(abs(n.x) + abs(n.y) + abs(n.z), 1e-20);
    vec2 e = a.z >= 0.0 ? a.xy : (1.0 - abs(a.yx)) * gi_sign_not_zero(a.xy);
    uvec2 level = uvec2(clamp(floor((e * 0.5 + 0.5) * 62.0 + 0.5), 0.0, 62.0));
    uint rounded = (floatBitsToUint(offset) + 0x800u) & ~GI_KEY_NORMAL_BITS;
    return rounded | (level.x << 6) | level.y;
}

// The plane offset (metres) of a key.
float gi_key_offset(uint key) {
    return uintBitsToFloat(key & ~GI_KEY_NORMAL_BITS);
}

// The unit normal of a key (the axes exactly, else within ~1.5 deg).
vec3 gi_key_normal(uint key) {
    vec2 e = vec2(uvec2(key >> 6, key) & 63u) * (2.0 / 62.0) - 1.0;
    vec3 n = vec3(e, 1.0 - abs(e.x) - abs(e.y));
    if (n.z < 0.0) {
        n.xy = (1.0 - abs(n.yx)) * gi_sign_not_zero(n.xy);
    }
    return normalize(n);
}

// RGB9E5 of a non-negative colour (clamped to the format's largest value, 65408).
uint gi_pack_rgb9e5(vec3 c) {
    c = clamp(c, vec3(0.0), vec3(65408.0));
    float m = max(max(c.r, c.g), max(c.b, 1e-30));
    int e = max(-16, int(floor(log2(m)))) + 16;      // biased by 15, plus 1
    float step_ = exp2(float(e - 24));
    if (floor(m / step_ + 0.5) >= 512.0) {
        step_ *= 2.0;
        e += 1;
    }
    uvec3 mant = uvec3(min(floor(c / step_ + 0.5), vec3(511.0)));
    return (uint(e) << 27) | (mant.b << 18) | (mant.g << 9) | mant.r;
}

vec3 gi_unpack_rgb9e5(uint v) {
    // 2^(e - 24) built from its bits: e - 24 + 127 in the float exponent
    float step_ = uintBitsToFloat(((v >> 27) + 103u) << 23);
    return vec3(uvec3(v, v >> 9, v >> 18) & 511u) * step_;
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

// The upsample of the low-resolution baked irradiance (gi_irradiance.frag.glsl,
// gi_upsample.frag.glsl): texel t stands for full-size pixel GI_SCALE t (2, or 4 with
// GI_QUARTER: gi_irradiance.py's low_res_scale), so full-size pixel px interpolates bilinearly
// between the texels q = px / GI_SCALE and q + 1 on each axis (a coordinate that is a multiple
// of GI_SCALE takes texel q alone), keeping only texels on the pixel's own surface: normal
// within ~25 deg (the normal of pixel GI_SCALE t, in the texel's key: nearer in memory than the
// full-size G-buffer's) and, given that, the pixel's plane offset dot(p, n) within
// GI_PLANE_TOLERANCE x depth of the texel's stored one.  With no texel on the surface (a sliver
// narrower than GI_SCALE pixels) the best-matching texel is taken.
#ifdef GI_QUARTER
#define GI_SCALE 4
#else
#define GI_SCALE 2
#endif
#include "inc_gi_pack.glsl"
uniform usampler2D u_gi_half_key;          // low resolution: surface keys (inc_gi_pack.glsl)
uniform usampler2D u_gi_half_irradiance;   // low resolution: E / pi as RGB9E5
const float GI_NO_SURFACE = 60000.0;   // the plane offset of sky texels: never matches
const float GI_PLANE_TOLERANCE = 0.01; // metres per metre of depth: weight 0 from here

// The baked irradiance at full-size pixel px, whose surface is at camera-relative point p
// (metres) with unit normal n, view depth z (metres).
vec3 gi_upsample(ivec2 px, vec3 p, vec3 n, float z) {
    ivec2 q = px / GI_SCALE;
    vec2 f = vec2(px - GI_SCALE * q) * (1.0 / float(GI_SCALE));
    // the four texels q + (0, 0), (1, 0), (0, 1), (1, 1), clamped to the last row and column
    uvec4 keys = gi_gather(u_gi_half_key, q);
    uvec4 light = gi_gather(u_gi_half_irradiance, q);
    // the texel's plane is the pixel's own when its normal is (the facing test), so the pixel's
    // own offset stands for dot(p, n_t): one dot product for the four texels
    float offset = dot(p, n);
    float inv_tolerance = 1.0 / (GI_PLANE_TOLERANCE * z);
    vec4 bilinear = vec4((1.0 - f.x) * (1.0 - f.y), f.x * (1.0 - f.y), (1.0 - f.x) * f.y,
                         f.x * f.y);
    vec3 sum = vec3(0.0);
    float weight = 0.0;
    float best_score = 1e30;
    uint best = 0u;
    for (int k = 0; k < 4; ++k) {
        float plane = abs(offset - gi_key_offset(keys[k])) * inv_tolerance;
        // 10 (1 - cos): 1 at ~25 deg
        float facing = gi_key_normal_distance2(keys[k], n) * 5.0;
        float w = bilinear[k] * clamp(1.0 - plane, 0.0, 1.0) * clamp(1.0 - facing, 0.0, 1.0);
        // the texel's step folded into its weight: the mantissas need no scaling of their own
        sum += (w * gi_rgb9e5_step(light[k])) * gi_rgb9e5_mantissas(light[k]);
        weight += w;
        // the best-matching word kept, unpacked once at the end; selects, not a branch
        float score = plane + facing;
        bool better = score < best_score;
        best_score = better ? score : best_score;
        best = better ? light[k] : best;
    }
    return weight > 1e-3 ? sum / weight : gi_unpack_rgb9e5(best);
}

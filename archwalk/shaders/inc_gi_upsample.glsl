// The upsample of the half-size baked irradiance (gi_irradiance.frag.glsl, gi_upsample.frag.glsl):
// full-size pixel px interpolates bilinearly between the texels q = px / 2 and q + 1 on each
// axis (texel t stands for pixel 2t, so an even coordinate takes texel q alone and an odd one
// the two neighbours half and half), keeping only texels on the pixel's own surface: normal
// within ~25 deg (the G-buffer normal of pixel 2t, kept at half size beside it: nearer in
// memory than the full-size G-buffer's) and, given that, the pixel's plane offset
// dot(p, n) within GI_PLANE_TOLERANCE x depth of the texel's stored one.  With no texel on the
// surface (a one- or two-pixel sliver) the best-matching texel is taken.
uniform sampler2D u_gi_half;          // half size: (E / pi, plane offset dot(p, n))
uniform sampler2D u_gi_half_normal;   // half size: the G-buffer normal texel of pixel 2t
const float GI_NO_SURFACE = 60000.0;   // the plane offset of sky texels: never matches
const float GI_PLANE_TOLERANCE = 0.01; // metres per metre of depth: weight 0 from here

// The baked irradiance at full-size pixel px, whose surface is at camera-relative point p
// (metres) with unit normal n, view depth z (metres).
vec3 gi_upsample(ivec2 px, vec3 p, vec3 n, float z) {
    ivec2 low = textureSize(u_gi_half, 0);
    ivec2 q = px / 2;
    vec2 f = vec2(px - 2 * q) * 0.5;
    // the texel's plane is the pixel's own when its normal is (the facing test), so the pixel's
    // own offset stands for dot(p, n_t): one dot product for the four texels
    float offset = dot(p, n);
    float inv_tolerance = 1.0 / (GI_PLANE_TOLERANCE * z);
    vec3 sum = vec3(0.0);
    float weight = 0.0;
    float best_score = 1e30;
    vec3 best = vec3(0.0);
    for (int j = 0; j <= 1; ++j) {
        for (int i = 0; i <= 1; ++i) {
            ivec2 t = min(q + ivec2(i, j), low - 1);
            vec4 tap = texelFetch(u_gi_half, t, 0);
            // 8-bit normals decode to length 1 +- 0.01: no normalize needed for this test
            vec3 nt = gbuffer_normal(u_gi_half_normal, t);
            float plane = abs(offset - tap.w) * inv_tolerance;
            float facing = (1.0 - dot(n, nt)) * 10.0;     // ~0 on the same plane, 1 at ~25 deg
            float w = (i == 0 ? 1.0 - f.x : f.x) * (j == 0 ? 1.0 - f.y : f.y)
                    * clamp(1.0 - plane, 0.0, 1.0) * clamp(1.0 - facing, 0.0, 1.0);
            sum += w * tap.rgb;
            weight += w;
            float score = plane + facing;
            if (score < best_score) {
                best_score = score;
                best = tap.rgb;
            }
        }
    }
    return weight > 1e-3 ? sum / weight : best;
}

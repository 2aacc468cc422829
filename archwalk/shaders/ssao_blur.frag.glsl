// Depth-aware (bilateral) blur of the raw SSAO over a 4x4 window — the noise tile, so that every
// output pixel averages all 16 kernel rotations — and, when the AO was computed at half size,
// depth-aware upsampling to full size in the same pass.
//
// Each tap's weight falls off with its depth's distance from the centre pixel's surface
// *plane*: 1/depth is affine in screen space on a plane, so the centre's 1/depth is extrapolated
// with the smaller one-sided slope (robust at silhouettes) and compared with the tap's, relative
// to depth.  Taps on another surface (a door frame vs. the wall behind it) get weight 0; taps on
// the same plane keep weight 1 even where a grazing floor changes depth by metres per pixel.
#include "inc_depth.glsl"

uniform sampler2D u_ao_raw;    // full or half size, 1 = unoccluded
uniform sampler2D u_depth;     // full size
uniform int u_step;            // full-size texels per u_ao_raw texel: 1 or 2
uniform int u_tap_lo;          // tap window in u_ao_raw texels: -1..2 (4x4 blur) or 0..1
uniform int u_tap_hi;          //   (2x2, upsampling only)
uniform float u_tolerance;     // relative depth difference at which a tap's weight reaches 0

out float out_ao;

// 1/depth (1/metres) at a full-size texel, clamped to the image; 0 for the sky (infinitely far).
float inv_depth(ivec2 px, ivec2 full) {
    float d = texelFetch(u_depth, clamp(px, ivec2(0), full - 1), 0).r;
    return is_sky_depth(d) ? 0.0 : 1.0 / linear_depth(d);
}

// The one-sided difference of the smaller magnitude (the side that stays on the same surface).
float slope(float before, float centre, float after) {
    float back = centre - before;
    float fwd = after - centre;
    return abs(back) < abs(fwd) ? back : fwd;
}

void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    ivec2 full = textureSize(u_depth, 0);
    ivec2 low = textureSize(u_ao_raw, 0);
    float dc = texelFetch(u_depth, p, 0).r;
    if (is_sky_depth(dc)) {
        out_ao = 1.0;
        return;
    }
    float zc = linear_depth(dc);
    float ic = 1.0 / zc;
    vec2 grad = vec2(slope(inv_depth(p - ivec2(1, 0), full), ic, inv_depth(p + ivec2(1, 0), full)),
                     slope(inv_depth(p - ivec2(0, 1), full), ic, inv_depth(p + ivec2(0, 1), full)));

    // the u_ao_raw texel whose full-size representative (texel * u_step) is nearest below p
    ivec2 base = p / u_step;
    float sum = 0.0;
    float weight = 0.0;
    float best_err = 1e30;
    float best_ao = 1.0;
    for (int j = u_tap_lo; j <= u_tap_hi; ++j) {
        for (int i = u_tap_lo; i <= u_tap_hi; ++i) {
            ivec2 t = clamp(base + ivec2(i, j), ivec2(0), low - 1);
            ivec2 tp = min(t * u_step, full - 1);
            float it = inv_depth(tp, full);
            float predicted = ic + dot(grad, vec2(tp - p));
            // |1/z_t - 1/z_pred| * z_c: about the relative depth difference
            float err = abs(it - predicted) * zc;
            float ao = texelFetch(u_ao_raw, t, 0).r;
            float w = clamp(1.0 - err / u_tolerance, 0.0, 1.0);
            sum += w * ao;
            weight += w;
            if (err < best_err) {
                best_err = err;
                best_ao = ao;
            }
        }
    }
    // no tap on this surface (a one-pixel sliver at half size): take the closest in depth
    out_ao = weight > 1e-3 ? sum / weight : best_ao;
}

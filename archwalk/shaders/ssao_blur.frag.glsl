// Depth-aware (bilateral) blur of the raw SSAO over a 4x4 window — the noise tile, so that every
// output pixel averages all 16 kernel rotations — and, when the AO was computed at half size,
// depth-aware upsampling to full size in the same pass.
//
// Each tap carries its surface's 1/depth and screen-space gradient (ao_raw, see ssao.frag.glsl);
// 1/depth is affine in screen space on a plane, so the tap's plane predicts the 1/depth it would
// have at the output pixel.  The weight falls off with the difference from the pixel's own
// 1/depth, relative to depth: taps on another surface (a door frame vs. the wall behind it) get
// weight 0, taps on the same plane keep weight 1 even where a grazing floor changes depth by
// metres per pixel.
#include "inc_depth.glsl"

uniform sampler2D u_ao_raw;    // full or half size: (ao, 1/depth, gradient x, gradient y)
uniform sampler2D u_depth;     // full size
uniform int u_step;            // full-size texels per u_ao_raw texel: 1 or 2
// TAP_LO..TAP_HI: the tap window in u_ao_raw texels, -1..2 (4x4 blur) or 0..1 (2x2,
// upsampling only); compile-time constants so that the loops unroll.
uniform float u_tolerance;     // relative depth difference at which a tap's weight reaches 0

out float out_ao;

void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    ivec2 low = textureSize(u_ao_raw, 0);
    float dc = texelFetch(u_depth, p, 0).r;
    if (is_sky_depth(dc)) {
        out_ao = 1.0;
        return;
    }
    float zc = linear_depth(dc);
    float ic = 1.0 / zc;

    // the u_ao_raw texel whose full-size representative (texel * u_step) is nearest below p
    ivec2 base = p / u_step;
    float sum = 0.0;
    float weight = 0.0;
    float best_err = 1e30;
    float best_ao = 1.0;
    for (int j = TAP_LO; j <= TAP_HI; ++j) {
        for (int i = TAP_LO; i <= TAP_HI; ++i) {
            ivec2 t = clamp(base + ivec2(i, j), ivec2(0), low - 1);
            vec4 tap = texelFetch(u_ao_raw, t, 0);
            float predicted = tap.y + dot(tap.zw, vec2(p - t * u_step));
            // |1/z_pred - 1/z_c| * z_c: about the relative depth difference (sky taps: 1)
            float err = tap.y > 0.0 ? abs(predicted - ic) * zc : 1.0;
            float w = clamp(1.0 - err / u_tolerance, 0.0, 1.0);
            sum += w * tap.x;
            weight += w;
            if (err < best_err) {
                best_err = err;
                best_ao = tap.x;
            }
        }
    }
    // no tap on this surface (a one-pixel sliver at half size): take the closest in depth
    out_ao = weight > 1e-3 ? sum / weight : best_ao;
}

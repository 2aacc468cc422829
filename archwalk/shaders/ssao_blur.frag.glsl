// Depth-aware (bilateral) blur of the raw SSAO over a 4x4 window — the noise tile, so that every
// output pixel averages all 16 kernel rotations (the weights: inc_ao_gather.glsl).
//
// Variants (compile-time defines):
// * HALF_GRID: runs on the half-size grid of a half-size ao_raw and writes ao_half (RGBA16F):
//   the blurred AO plus the centre tap's own (1/depth, gradient), so the lighting pass can
//   upsample it depth-aware with four fetches.  A quarter of the pixels of a full-size blur.
// * otherwise: writes the full-size ``ao`` (R8) from ``u_src`` — a full-size ao_raw blurred
//   (u_step 1, taps -1..2), or a half-size ao_half / ao_raw upsampled (u_step 2, taps 0..1):
//   the AO AOV at half resolution, which the lighting pass does not need.
#include "inc_depth.glsl"

uniform sampler2D u_src;       // (ao, 1/depth, gradient x, gradient y) per tap
uniform int u_step;            // full-size pixels per u_src texel: 1 or 2
uniform float u_tolerance;     // relative depth difference at which a tap's weight reaches 0
#ifndef HALF_GRID
uniform sampler2D u_depth;     // full size
#endif

#define AO_TAP_LO TAP_LO
#define AO_TAP_HI TAP_HI
#include "inc_ao_gather.glsl"

#ifdef HALF_GRID
out vec4 out_ao_half;

void main() {
    ivec2 q = ivec2(gl_FragCoord.xy);
    vec4 centre = texelFetch(u_src, q, 0);
    if (centre.y <= 0.0) {
        out_ao_half = vec4(1.0, 0.0, 0.0, 0.0);      // sky
        return;
    }
    float ao = ao_gather(u_src, q, q * u_step, u_step, 1.0 / centre.y, centre.y, u_tolerance);
    out_ao_half = vec4(ao, centre.yzw);
}
#else
out float out_ao;

void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    float dc = texelFetch(u_depth, p, 0).r;
    if (is_sky_depth(dc)) {
        out_ao = 1.0;
        return;
    }
    float zc = linear_depth(dc);
    out_ao = ao_gather(u_src, p / u_step, p, u_step, zc, 1.0 / zc, u_tolerance);
}
#endif

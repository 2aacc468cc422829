// Automatic exposure, step 1: the HDR image's weighted log luminance on a GRID x GRID grid.
// Each texel covers one block of the frame and averages TAPS x TAPS texels of it, stratified
// over the block: out = (mean of w * log(L + eps), mean of w).  auto_exposure_adapt.frag.glsl
// averages the grid into the frame's means, whose ratio is the weighted log-average.  Weights: a Gaussian-like fall-off from the
// frame's centre, exp(-(x^2 + y^2)) with x, y in [-1, 1], times SKY_WEIGHT on the sky (see
// archwalk/render/passes/auto_exposure.py for why).
#include "inc_depth.glsl"

uniform sampler2D u_hdr;
uniform sampler2D u_depth;
uniform vec2 u_size;          // frame size, pixels
out vec4 out_color;

const float LUMINANCE_EPS = 1e-4;
const float SKY_WEIGHT = 1e-3;
const vec3 REC709 = vec3(0.2126, 0.7152, 0.0722);

void main() {
    vec2 block = u_size / float(GRID);
    vec2 corner = floor(gl_FragCoord.xy) * block;
    float sum_wl = 0.0;
    float sum_w = 0.0;
    for (int j = 0; j < TAPS; ++j) {
        for (int i = 0; i < TAPS; ++i) {
            vec2 p = corner + (vec2(i, j) + 0.5) * (block / float(TAPS));
            ivec2 px = min(ivec2(p), ivec2(u_size) - 1);
            vec2 centred = (vec2(px) + 0.5) / u_size * 2.0 - 1.0;
            float w = exp(-dot(centred, centred));
            if (is_sky_depth(texelFetch(u_depth, px, 0).r)) {
                w *= SKY_WEIGHT;
            }
            float lum = max(dot(texelFetch(u_hdr, px, 0).rgb, REC709), 0.0);
            sum_wl += w * log(lum + LUMINANCE_EPS);
            sum_w += w;
        }
    }
    float n = float(TAPS * TAPS);
    out_color = vec4(sum_wl / n, sum_w / n, 0.0, 1.0);
}

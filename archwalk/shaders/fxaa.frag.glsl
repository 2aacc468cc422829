// FXAA 3.11 on the tone-mapped LDR image (inc_fxaa.glsl).
#include "inc_fxaa.glsl"

out vec4 out_color;

void main() {
    out_color = fxaa_color(ivec2(gl_FragCoord.xy));
}

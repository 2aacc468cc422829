// Exposure, ACES tone mapping and sRGB encoding into the 8-bit display image.
// AUTO_EXPOSURE: the exposure is also multiplied by exp2 of the adapted EV the auto_exposure
// pass keeps in a 1x1 texture (its red channel), so the value never leaves the GPU.
#include "inc_color.glsl"

uniform sampler2D u_hdr;
uniform float u_exposure;
#ifdef AUTO_EXPOSURE
uniform sampler2D u_auto_exposure;
#endif
out vec4 out_color;

void main() {
    float exposure = u_exposure;
#ifdef AUTO_EXPOSURE
    exposure *= exp2(texelFetch(u_auto_exposure, ivec2(0), 0).r);
#endif
    vec3 hdr = texelFetch(u_hdr, ivec2(gl_FragCoord.xy), 0).rgb;
    out_color = vec4(linear_to_srgb(tonemap_aces(hdr * exposure)), 1.0);
}

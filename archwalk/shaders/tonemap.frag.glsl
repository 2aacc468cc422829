// Exposure, ACES tone mapping and sRGB encoding into the 8-bit display image.
#include "inc_color.glsl"

uniform sampler2D u_hdr;
uniform float u_exposure;
out vec4 out_color;

void main() {
    vec3 hdr = texelFetch(u_hdr, ivec2(gl_FragCoord.xy), 0).rgb;
    out_color = vec4(linear_to_srgb(tonemap_aces(hdr * u_exposure)), 1.0);
}

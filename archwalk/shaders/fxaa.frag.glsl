// FXAA 3.11 on the tone-mapped LDR image (inc_fxaa.glsl), as two draws (fxaa.py):
// EDGE_MASK copies every pixel and marks in the depth target where FXAA would change it (depth
// 1); the full FXAA then runs depth-tested against that mark, so it shades only blocks with an
// edge pixel.  On llvmpipe a branch does not skip its texture fetches; a failed depth test does.
#include "inc_fxaa.glsl"

out vec4 out_color;

void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
#ifdef EDGE_MASK
    vec4 centre = texelFetch(u_source, px, 0);
    out_color = centre;
    gl_FragDepth = fxaa_edge(px, centre.rgb) ? 1.0 : 0.0;
#else
    out_color = fxaa_color(px);
#endif
}

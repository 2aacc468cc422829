// Debug view of the depth helpers (inc_depth.glsl): per pixel, the eye -> surface offset in world
// axes (xyz, metres) and the linear view-axis distance (w), or (0, 0, 0, -1) for the sky.
// Tests compare it with the geometry; SSAO and motion blur build on the same functions.
#include "inc_depth.glsl"

in vec2 v_uv;
uniform sampler2D u_depth;
out vec4 out_value;

void main() {
    float d = texelFetch(u_depth, ivec2(gl_FragCoord.xy), 0).r;
    if (is_sky_depth(d)) {
        out_value = vec4(0.0, 0.0, 0.0, -1.0);
        return;
    }
    out_value = vec4(world_offset(v_uv, d), linear_depth(d));
}

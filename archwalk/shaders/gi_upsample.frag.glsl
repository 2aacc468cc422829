// The half-size baked irradiance (gi_irradiance.frag.glsl) upsampled to full size, depth- and
// normal-aware (inc_gi_upsample.glsl); sky pixels get 0 (the lighting pass never reads them).
#include "inc_depth.glsl"
#include "inc_gi_upsample.glsl"

in vec2 v_uv;
uniform sampler2D u_depth;     // full size
uniform sampler2D u_normal;    // full size, world-space unit normal
out vec4 out_gi;

void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    float d = texelFetch(u_depth, px, 0).r;
    if (is_sky_depth(d)) {
        out_gi = vec4(0.0);
        return;
    }
    vec3 n = normalize(gbuffer_normal(u_normal, px));
    out_gi = vec4(gi_upsample(px, world_offset(v_uv, d), n, linear_depth(d)), 1.0);
}

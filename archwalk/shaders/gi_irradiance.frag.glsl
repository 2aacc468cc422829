// Baked bounce light at half resolution (gi_irradiance.py): texel q evaluates inc_gi.glsl's
// baked_irradiance at the surface of full-size pixel 2q, so a quarter of the pixels pay for the
// probe lookup; the lighting pass upsamples it (inc_gi_upsample.glsl).
// Output (gi_irradiance, RGBA16F): max(baked, night floor) in E / pi units, and the offset
// dot(p, n) of the pixel's surface plane (p camera-relative, metres; n its unit normal), which
// tells the upsample whether a texel lies on the full-size pixel's own surface.
#include "inc_sky.glsl"
#include "inc_depth.glsl"
#include "inc_gi.glsl"
// inc_gi_upsample.glsl: GI_NO_SURFACE, the sky texels' plane offset, which never matches
#include "inc_gi_upsample.glsl"

uniform sampler2D u_depth;     // full size
uniform sampler2D u_normal;    // full size, world-space unit normal
out vec4 out_gi;

// SKY_MASK: the pass's first draw writes every texel the sky's value and marks in the depth
// target which texels stand for a surface (1) or the sky (0); the second draw, depth-tested
// against the mark, runs the probe lookup only on blocks with a surface texel.
void main() {
    ivec2 full = textureSize(u_depth, 0);
    ivec2 px = min(ivec2(gl_FragCoord.xy) * 2, full - 1);
    float d = texelFetch(u_depth, px, 0).r;
#ifdef SKY_MASK
    out_gi = vec4(0.0, 0.0, 0.0, GI_NO_SURFACE);
    gl_FragDepth = is_sky_depth(d) ? 0.0 : 1.0;
#else
    vec3 n = normalize(gbuffer_normal(u_normal, px));
    vec3 p = world_offset((vec2(px) + 0.5) / vec2(full), d);
    // the night floor is not part of the bake: kept as the least light, as the ambient keeps it
    vec3 baked = max(baked_irradiance(gi_scene_point(p), n), u_ambient_floor);
    out_gi = vec4(baked, dot(p, n));
#endif
}

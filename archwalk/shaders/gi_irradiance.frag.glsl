// Baked bounce light at half resolution (gi_irradiance.py): texel q evaluates inc_gi.glsl's
// baked_irradiance at the surface of full-size pixel 2q, so a quarter of the pixels pay for the
// probe lookup; the lighting pass upsamples it (inc_gi_upsample.glsl).
// Outputs (the pass's half-size pair, one of two kept in turn): gi (RGBA16F) max(baked, night
// floor) in E / pi units and the offset dot(p, n) of the pixel's surface plane (p
// camera-relative, metres; n its unit normal), which tells the upsample whether a texel lies on
// the full-size pixel's own surface; normal (RGBA8) the G-buffer's normal texel of pixel 2q,
// bit for bit, which tells the next frame's reprojection which surface the texel stood for.
#include "inc_sky.glsl"
#include "inc_depth.glsl"
#include "inc_gi.glsl"
// inc_gi_upsample.glsl: GI_NO_SURFACE, the sky texels' plane offset, which never matches
#include "inc_gi_upsample.glsl"
#ifdef REPROJECT
#include "inc_gi_reproject.glsl"
#endif

uniform sampler2D u_depth;     // full size
uniform sampler2D u_normal;    // full size, world-space unit normal
layout(location = 0) out vec4 out_gi;
layout(location = 1) out vec4 out_gi_normal;

// SKY_MASK: the pass's first draw writes every texel the sky's value and marks in the depth
// target which texels stand for a surface (1) or the sky (0); the second draw, depth-tested
// against the mark, runs the probe lookup only on blocks with a surface texel.
// REPROJECT (instead of SKY_MASK when the previous frame's pair is valid): the first draw also
// gives surface texels whose point the previous frame saw on the same surface its value, and
// marks 1 only the others (inc_gi_reproject.glsl), so the lookup runs on those alone.
void main() {
    ivec2 full = textureSize(u_depth, 0);
    ivec2 q = ivec2(gl_FragCoord.xy);
    ivec2 px = min(q * 2, full - 1);
    float d = texelFetch(u_depth, px, 0).r;
    vec4 stored_normal = texelFetch(u_normal, px, 0);
    out_gi_normal = stored_normal;
#if defined(SKY_MASK) || defined(REPROJECT)
    out_gi = vec4(0.0, 0.0, 0.0, GI_NO_SURFACE);
    gl_FragDepth = is_sky_depth(d) ? 0.0 : 1.0;
#ifdef REPROJECT
    if (!is_sky_depth(d)) {
        vec3 n = normalize(stored_normal.xyz * (255.0 / 127.0) - 128.0 / 127.0);
        vec3 p = world_offset((vec2(px) + 0.5) / vec2(full), d);
        vec3 previous;
        if (gi_reprojected(q, full, p, n, linear_depth(d), previous)) {
            out_gi = vec4(previous, dot(p, n));
            gl_FragDepth = 0.0;
        }
    }
#endif
#else
    vec3 n = normalize(stored_normal.xyz * (255.0 / 127.0) - 128.0 / 127.0);
    vec3 p = world_offset((vec2(px) + 0.5) / vec2(full), d);
    // the night floor is not part of the bake: kept as the least light, as the ambient keeps it
    vec3 baked = max(baked_irradiance(gi_scene_point(p), n), u_ambient_floor);
    out_gi = vec4(baked, dot(p, n));
#endif
}

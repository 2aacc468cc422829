// Baked bounce light at half or quarter resolution (gi_irradiance.py): texel q evaluates
// inc_gi.glsl's baked_irradiance at the surface of full-size pixel GI_SCALE q (2, or 4 with
// GI_QUARTER), so a quarter or a sixteenth of the pixels pay for the probe lookup; the lighting
// pass upsamples it (inc_gi_upsample.glsl).
// Outputs (the pass's low-resolution pair, one of two kept in turn: R32UI each, inc_gi_pack.glsl):
// the surface key — the offset dot(p, n) of the pixel's surface plane (p camera-relative,
// metres; n the G-buffer's unit normal) and n, which tell the upsample whether a texel lies on
// the full-size pixel's own surface and the next frame's reprojection which surface the texel
// stood for — and max(baked, night floor) in E / pi units.
#include "inc_sky.glsl"
#include "inc_depth.glsl"
#include "inc_gi.glsl"
// inc_gi_upsample.glsl: GI_SCALE, and GI_NO_SURFACE, the sky texels' plane offset, which never
// matches
#include "inc_gi_upsample.glsl"
#include "inc_gi_pack.glsl"
#ifdef REPROJECT
#include "inc_gi_reproject.glsl"
#endif

uniform sampler2D u_depth;     // full size
uniform sampler2D u_normal;    // full size, world-space unit normal
layout(location = 0) out uint out_key;
layout(location = 1) out uint out_irradiance;

void write_texel(float offset, vec3 n, vec3 irradiance) {
    out_key = gi_pack_key(offset, n);
    out_irradiance = gi_pack_rgb9e5(irradiance);
}

// SKY_MASK: the pass's first draw writes every texel the sky's value and marks in the depth
// target which texels stand for a surface (1) or the sky (0); the second draw, depth-tested
// against the mark, runs the probe lookup only on blocks with a surface texel.
// REPROJECT (instead of SKY_MASK when the previous frame's pair is valid): the first draw also
// gives surface texels whose point the previous frame saw on the same surface its value, and
// marks 1 only the others (inc_gi_reproject.glsl), so the lookup runs on those alone.
void main() {
    ivec2 full = textureSize(u_depth, 0);
    ivec2 q = ivec2(gl_FragCoord.xy);
    ivec2 px = min(q * GI_SCALE, full - 1);
    float d = texelFetch(u_depth, px, 0).r;
    vec3 n = normalize(gbuffer_normal(u_normal, px));
#if defined(SKY_MASK) || defined(REPROJECT)
    write_texel(GI_NO_SURFACE, vec3(0.0, 0.0, 1.0), vec3(0.0));
    gl_FragDepth = is_sky_depth(d) ? 0.0 : 1.0;
#ifdef REPROJECT
    if (!is_sky_depth(d)) {
        vec3 p = world_offset((vec2(px) + 0.5) / vec2(full), d);
        vec3 previous;
        if (gi_reprojected(q, full, p, n, linear_depth(d), previous)) {
            write_texel(dot(p, n), n, previous);
            gl_FragDepth = 0.0;
        }
    }
#endif
#else
    vec3 p = world_offset((vec2(px) + 0.5) / vec2(full), d);
    // the night floor is not part of the bake: kept as the least light, as the ambient keeps it
    vec3 baked = max(baked_irradiance(gi_scene_point(p), n), u_ambient_floor);
    write_texel(dot(p, n), n, baked);
#endif
}

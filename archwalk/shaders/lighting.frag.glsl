// Deferred sun + sky lighting into a linear HDR target; the sky where nothing was drawn.
// With HAS_SHADOWS the sun term is scaled by the shadow map's visibility (inc_shadow.glsl).
// With HAS_GI the baked bounce light (the gi_irradiance pass's full-size image: E / pi, night
// floor included; with GI_HALF its half- or quarter-size pair, upsampled here: a frame whose
// view moved, gi_irradiance.py) replaces the hemisphere ambient; SSAO then multiplies the baked term
// (short-range occlusion), never the hemisphere ambient as well.
#include "inc_color.glsl"
#include "inc_sky.glsl"
#include "inc_depth.glsl"
#include "inc_shadow.glsl"

in vec2 v_uv;
uniform sampler2D u_albedo;
uniform sampler2D u_normal;
uniform sampler2D u_depth;
uniform vec3 u_sun_dir;      // unit, towards the sun, world axes
uniform sampler2D u_ao;      // ambient occlusion (1 = open), bound when u_has_ao == 1
uniform int u_has_ao;
// With AO_HALF u_ao is half size, (ao, 1/depth, gradient) per texel, upsampled here depth-aware
// over its 2x2 nearest texels (inc_ao_gather.glsl) instead of in a full-size pass of its own.
#ifdef AO_HALF
uniform float u_ao_tolerance;
#define AO_TAP_LO 0
#define AO_TAP_HI 1
#include "inc_ao_gather.glsl"
#endif
// With GLASS: the glass layers in front of this pixel, composited (glass.py): premultiplied HDR
// colour / GLASS_RANGE (decoded from sRGB on fetch) and their opacity, so the pixel is
// glass.rgb * GLASS_RANGE + (1 - glass.a) * behind.
#ifdef GLASS
uniform sampler2D u_glass_over;
#endif
// With HAS_EMISSION: the G-buffer's emitted radiance (linear HDR, 0 where nothing glows), added
// to the reflected light untouched by shadow, AO or the sun.
#ifdef HAS_EMISSION
uniform sampler2D u_emissive;
#endif
#ifdef HAS_GI
#ifdef GI_HALF
// u_gi_half_key, u_gi_half_irradiance: the gi_irradiance pass's low-resolution pair
#include "inc_gi_upsample.glsl"
#else
uniform sampler2D u_gi_irradiance;   // full size, from the gi_irradiance pass
#endif
#endif
out vec4 out_hdr;

vec3 behind_glass(vec3 radiance) {
#ifdef GLASS
    vec4 glass = texelFetch(u_glass_over, ivec2(gl_FragCoord.xy), 0);
    return glass.rgb * GLASS_RANGE + (1.0 - glass.a) * radiance;
#else
    return radiance;
#endif
}

// With TONEMAP (fold_tonemap, the default) the tone map is folded in: exposure, ACES
// and sRGB encoding as tonemap.frag.glsl, written to an RGBA8 target — one pass boundary less.
#ifdef TONEMAP
uniform float u_exposure;
vec4 finish(vec3 radiance) {
    return vec4(linear_to_srgb(tonemap_aces(behind_glass(radiance) * u_exposure)), 1.0);
}
#else
vec4 finish(vec3 radiance) {
    return vec4(behind_glass(radiance), 1.0);
}
#endif

// SKY_ONLY / SURFACES_ONLY: the pass draws sky and surfaces as two triangles, each
// depth-tested against the G-buffer's depth so that it shades only its own pixels (lighting.py).
void main() {
#ifdef SKY_ONLY
    out_hdr = finish(sky_radiance(world_ray(v_uv), u_sun_dir));
#else
    ivec2 px = ivec2(gl_FragCoord.xy);
    float d = texelFetch(u_depth, px, 0).r;
#ifndef SURFACES_ONLY
    if (is_sky_depth(d)) {
        out_hdr = finish(sky_radiance(world_ray(v_uv), u_sun_dir));
        return;
    }
#endif
    vec3 albedo = gbuffer_albedo(u_albedo, px);
    vec3 n = gbuffer_normal(u_normal, px);
    float ao = 1.0;
    if (u_has_ao == 1) {
#ifdef AO_HALF
        float z = linear_depth(d);
        ao = ao_gather(u_ao, px / 2, px, 2, z, 1.0 / z, u_ao_tolerance);
#else
        ao = texelFetch(u_ao, px, 0).r;
#endif
    }
    float sun_vis = 1.0;
#ifdef HAS_SHADOWS
    sun_vis = sun_visibility(world_offset(v_uv, d), n, u_sun_dir);
#endif
    vec3 emitted = vec3(0.0);
#ifdef HAS_EMISSION
    emitted = texelFetch(u_emissive, px, 0).rgb;
#endif
#ifdef HAS_GI
#ifdef GI_HALF
    // the upsample of gi_upsample.frag.glsl, done here while the view moves: as a pass of its
    // own it fetched depth and normal again and wrote an image this pass read back
    vec3 baked = gi_upsample(px, world_offset(v_uv, d), normalize(n), linear_depth(d));
#else
    vec3 baked = texelFetch(u_gi_irradiance, px, 0).rgb;
#endif
    out_hdr = finish(albedo * (u_sun_radiance * max(dot(n, u_sun_dir), 0.0) * sun_vis
                               + baked * ao) + emitted);
#else
    out_hdr = finish(shade_surface_occluded(albedo, n, u_sun_dir, sun_vis, ao) + emitted);
#endif
#endif
}

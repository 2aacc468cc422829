// The sun and sky model, shared by the lighting and glass passes.  Every colour that depends
// only on the sun's elevation comes from the CPU once per frame (archwalk/render/sky.py, which
// holds the model's constants); what is left here is per pixel: the sky's gradient along the
// view ray, the sun's glow and disc, and the ambient's blend by the surface normal.
// Mirrored in numpy by tests/imgcheck.py (reference model): change both together.

// glass_over stores the glass layers' premultiplied radiance divided by this (8-bit sRGB-encoded
// target, glass.py): a sunlit white surface reaches 2.3 (sun 1.8 + sky 0.5), so 4 leaves room.
const float GLASS_RANGE = 4.0;

uniform vec3 u_sky_zenith;       // sky radiance straight up
uniform vec3 u_sky_horizon;      // ... at the horizon
uniform vec3 u_sun_radiance;     // arriving from the sun (0 once it has set)
uniform vec3 u_ambient_sky;      // hemisphere ambient: irradiance from above ...
uniform vec3 u_ambient_ground;   // ... and from the ground's bounce below
uniform vec3 u_ambient_floor;    // the least ambient (night is dim, never black)

// Hemisphere ambient: sky colour from above, the ground's bounce of sun and sky from below.
vec3 ambient_irradiance(vec3 n) {
    vec3 amb = mix(u_ambient_ground, u_ambient_sky, 0.5 + 0.5 * clamp(n.y, -1.0, 1.0));
    return max(amb, u_ambient_floor);
}

// Lambertian surface under sun + sky (no shadows).
vec3 shade_surface(vec3 albedo, vec3 n, vec3 sun_dir) {
    return albedo * (u_sun_radiance * max(dot(n, sun_dir), 0.0) + ambient_irradiance(n));
}

// The same with the sun's term scaled by sun_vis (shadowing, 1 = lit) and the sky's by ao
// (ambient occlusion, 1 = open): the lighting pass.
vec3 shade_surface_occluded(vec3 albedo, vec3 n, vec3 sun_dir, float sun_vis, float ao) {
    return albedo * (u_sun_radiance * max(dot(n, sun_dir), 0.0) * sun_vis
                     + ambient_irradiance(n) * ao);
}

// Background seen along unit direction d: zenith..horizon gradient (brighter toward the
// horizon), a darker haze below it, a glow around the sun and the sun's disc.
vec3 sky_radiance(vec3 d, vec3 sun_dir) {
    vec3 col;
    if (d.y >= 0.0) {
        col = mix(u_sky_horizon, u_sky_zenith, sqrt(d.y));
    } else {
        col = u_sky_horizon * mix(1.0, 0.35, smoothstep(0.0, 0.25, -d.y));
    }
    float c = max(dot(d, sun_dir), 0.0);
    float c2 = c * c;
    float c4 = c2 * c2;
    float c8 = c4 * c4;
    col += u_sun_radiance * (0.15 * c8 * c8);     // glow: 0.15 cos^16, squared out (no pow)
    // disc of ~0.5 degrees (angular radius 0.27 deg), softened over a few hundredths of a degree
    col += u_sun_radiance * 30.0 * smoothstep(0.999985, 0.999990, c);
    return col;
}

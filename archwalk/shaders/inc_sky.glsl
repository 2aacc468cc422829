// The sun and sky model, shared by the lighting and glass passes (one source of truth).
// Every function takes s = sin(sun elevation), so the sky's colours follow the sun: blue by
// day, warm near the horizon at sunset, dark blue at night with a minimum ambient so that night
// is dim but never black.  All values are linear-RGB radiance in the renderer's own units
// (exposure 1 + ACES maps ~1.6 to mid-grey-ish).
// Mirrored in numpy by tests/imgcheck.py (reference model): change both together.

const vec3 SUN_WHITE = vec3(1.00, 0.96, 0.90);
const vec3 SUN_WARM = vec3(1.00, 0.50, 0.22);
const float SUN_INTENSITY = 1.8;

const vec3 ZENITH_DAY = vec3(0.12, 0.28, 0.72);
const vec3 HORIZON_DAY = vec3(0.62, 0.76, 0.95);
const vec3 ZENITH_DUSK = vec3(0.10, 0.12, 0.30);
const vec3 HORIZON_DUSK = vec3(0.95, 0.50, 0.28);
const vec3 ZENITH_NIGHT = vec3(0.006, 0.009, 0.025);
const vec3 HORIZON_NIGHT = vec3(0.015, 0.020, 0.040);
const vec3 AMBIENT_FLOOR = vec3(0.020, 0.025, 0.040);
// Light sent back up by the ground (and floors): a neutral warm grey lit by sun and sky.  A
// blue bounce (a share of the sky colour) made every ceiling navy, which no room looks like.
const vec3 GROUND_ALBEDO = vec3(0.30, 0.28, 0.24);
const float GROUND_BOUNCE = 0.5;
const float SKY_AMBIENT = 0.6;     // sky irradiance relative to the mean sky radiance (keeps
                                   // the blue sky from washing out sunlit colours)

float day_weight(float s) { return smoothstep(0.0, 0.3, s); }
float night_weight(float s) { return 1.0 - smoothstep(-0.25, 0.0, s); }

vec3 sky_zenith(float s) {
    return mix(mix(ZENITH_DUSK, ZENITH_DAY, day_weight(s)), ZENITH_NIGHT, night_weight(s));
}

vec3 sky_horizon(float s) {
    return mix(mix(HORIZON_DUSK, HORIZON_DAY, day_weight(s)), HORIZON_NIGHT, night_weight(s));
}

// Radiance arriving from the sun (before the cosine term); 0 once the disc has set.
vec3 sun_radiance(float s) {
    vec3 tint = mix(SUN_WARM, SUN_WHITE, smoothstep(0.0, 0.4, s));
    return tint * SUN_INTENSITY * smoothstep(-0.02, 0.05, s);
}

// Hemisphere ambient: sky colour from above, the ground's bounce of sun and sky from below.
vec3 ambient_irradiance(vec3 n, float s) {
    vec3 sky = SKY_AMBIENT * 0.5 * (sky_zenith(s) + sky_horizon(s));
    vec3 ground = GROUND_BOUNCE * GROUND_ALBEDO * (sky + sun_radiance(s) * max(s, 0.0));
    vec3 amb = mix(ground, sky, 0.5 + 0.5 * clamp(n.y, -1.0, 1.0));
    return max(amb, AMBIENT_FLOOR);
}

// Lambertian surface under sun + sky (no shadows yet).
vec3 shade_surface(vec3 albedo, vec3 n, vec3 sun_dir) {
    float s = sun_dir.y;
    return albedo * (sun_radiance(s) * max(dot(n, sun_dir), 0.0) + ambient_irradiance(n, s));
}

// The same with the sun's term scaled by sun_vis (shadowing, 1 = lit) and the sky's by ao
// (ambient occlusion, 1 = open): the lighting pass.
vec3 shade_surface_occluded(vec3 albedo, vec3 n, vec3 sun_dir, float sun_vis, float ao) {
    float s = sun_dir.y;
    return albedo * (sun_radiance(s) * max(dot(n, sun_dir), 0.0) * sun_vis
                     + ambient_irradiance(n, s) * ao);
}

// Background seen along unit direction d: zenith..horizon gradient (brighter toward the
// horizon), a darker haze below it, a glow around the sun and the sun's disc.
vec3 sky_radiance(vec3 d, vec3 sun_dir) {
    float s = sun_dir.y;
    vec3 col;
    if (d.y >= 0.0) {
        col = mix(sky_horizon(s), sky_zenith(s), sqrt(d.y));
    } else {
        col = sky_horizon(s) * mix(1.0, 0.35, smoothstep(0.0, 0.25, -d.y));
    }
    float c = max(dot(d, sun_dir), 0.0);
    float c2 = c * c;
    float c4 = c2 * c2;
    float c8 = c4 * c4;
    col += sun_radiance(s) * (0.15 * c8 * c8);     // glow: 0.15 cos^16, squared out (no pow)
    // disc of ~0.5 degrees (angular radius 0.27 deg), softened over a few hundredths of a degree
    col += sun_radiance(s) * 30.0 * smoothstep(0.999985, 0.999990, c);
    return col;
}

// Sun shadow lookup (shadow_map pass) for the lighting pass; compiled in with HAS_SHADOWS.
// Acne and peter-panning are handled here, not by culling (the map is drawn double-sided):
// * normal offset: the lookup point moves off the surface along its normal by one texel, so a
//   surface never compares against its own texels at grazing sun angles;
// * slope-scaled bias: a texel covers texel * tan(angle) of depth on a receiver tilted against
//   the sun, and the PCF footprint spans 1.5 texels, so the bias grows with tan (clamped).
// Both scale with the texel size, i.e. at most a few centimetres at 2048^2 on a house.
// PCF: 4 hardware-compared bilinear taps at +-0.5 texel = a 3x3-texel tent filter.
#ifdef HAS_SHADOWS
uniform sampler2DShadow u_shadow_map;
uniform mat4 u_shadow_matrix;   // camera-relative world offset -> (u, v, depth) in [0, 1]
uniform vec3 u_shadow_params;   // (texel_m, 1 / depth_range_m, 1 / size_px)
#ifdef HAS_NEAR_SHADOWS
// A wide site: a second map of the same size around the visitor (shadow_map pass), used where
// a point falls inside it.
uniform sampler2DShadow u_shadow_near_map;
uniform mat4 u_shadow_near_matrix;
uniform vec3 u_shadow_near_params;
#endif

// Visibility in one map (1 = fully sunlit, 0 = in shadow), or -1 when the offset point falls
// outside that map's box.
float map_visibility(sampler2DShadow map, mat4 to_map, vec3 params, vec3 p, vec3 n,
                     float cos_t, float sin_t, float tan_t) {
    float texel_m = params.x;
    vec3 q = p + n * texel_m * (0.5 + sin_t);
    vec4 s = to_map * vec4(q, 1.0);
    if (any(lessThan(s.xyz, vec3(0.0))) || any(greaterThan(s.xyz, vec3(1.0)))) {
        return -1.0;
    }
    float ref = s.z - texel_m * (1.0 + 1.5 * tan_t) * params.y;
    float h = 0.5 * params.z;
    float v = texture(map, vec3(s.xy + vec2(-h, -h), ref))
            + texture(map, vec3(s.xy + vec2(h, -h), ref))
            + texture(map, vec3(s.xy + vec2(-h, h), ref))
            + texture(map, vec3(s.xy + vec2(h, h), ref));
    return 0.25 * v;
}

// 1 = fully sunlit, 0 = in shadow, for the surface at camera-relative offset p with unit
// normal n (facing the viewer) and unit sun direction l.
float sun_visibility(vec3 p, vec3 n, vec3 l) {
    float cos_t = dot(n, l);
    if (cos_t <= 0.0) {
        return 0.0;       // facing away: no sun to shadow, skip the four taps
    }
    float sin_t = sqrt(1.0 - cos_t * cos_t);
    float tan_t = min(sin_t / max(cos_t, 1e-3), 8.0);
#ifdef HAS_NEAR_SHADOWS
    float near = map_visibility(u_shadow_near_map, u_shadow_near_matrix, u_shadow_near_params,
                                p, n, cos_t, sin_t, tan_t);
    if (near >= 0.0) {
        return near;
    }
#endif
    float v = map_visibility(u_shadow_map, u_shadow_matrix, u_shadow_params, p, n, cos_t,
                             sin_t, tan_t);
    return v < 0.0 ? 1.0 : v;   // outside the building's box: nothing casts there
}
#endif

// Colour encodings and tone mapping shared by the passes.
// Mirrored in numpy by tests/imgcheck.py (reference model): change both together.

vec3 srgb_to_linear(vec3 c) {
    // The exact piecewise sRGB EOTF (IEC 61966-2-1).
    vec3 lo = c / 12.92;
    vec3 hi = pow((c + 0.055) / 1.055, vec3(2.4));
    return mix(hi, lo, vec3(lessThanEqual(c, vec3(0.04045))));
}

vec3 linear_to_srgb(vec3 c) {
    c = clamp(c, 0.0, 1.0);
    vec3 lo = c * 12.92;
    vec3 hi = 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055;
    return mix(hi, lo, vec3(lessThanEqual(c, vec3(0.0031308))));
}

// ACES filmic curve, Krzysztof Narkowicz's fit, with his 0.6 pre-scale folded in so that
// exposure 1 maps a white surface in full sun to just below display white.
vec3 tonemap_aces(vec3 x) {
    x *= 0.6;
    const float a = 2.51;
    const float b = 0.03;
    const float c = 2.43;
    const float d = 0.59;
    const float e = 0.14;
    return clamp((x * (a * x + b)) / (x * (c * x + d) + e), 0.0, 1.0);
}

// Colour encodings and tone mapping shared by the passes.
// Mirrored in numpy by tests/imgcheck.py (reference model; it keeps the exact sRGB curve that
// linear_to_srgb fits): change both together.

vec3 srgb_to_linear(vec3 c) {
    // The exact piecewise sRGB EOTF (IEC 61966-2-1).
    vec3 lo = c / 12.92;
    vec3 hi = pow((c + 0.055) / 1.055, vec3(2.4));
    return mix(hi, lo, vec3(lessThanEqual(c, vec3(0.04045))));
}

// The curve above the linear toe, 1.055 c^(1/2.4) - 0.055, as a weighted sum of c^(1/2),
// c^(1/4) and c^(1/8) (three square roots) fitted minimax over [0.0031308, 1]: within 0.008 of
// an 8-bit level of the exact curve, so after rounding to 8 bits it differs on 0.5 % of values
// by one level.  On llvmpipe pow() is a log/exp polynomial several times the cost.
vec3 linear_to_srgb(vec3 c) {
    c = clamp(c, 0.0, 1.0);
    vec3 lo = c * 12.92;
    vec3 s1 = sqrt(c);
    vec3 s2 = sqrt(s1);
    vec3 s3 = sqrt(s2);
    vec3 hi = 0.65401492 * s1 + 0.68864225 * s2 - 0.31841409 * s3 - 0.02019311 * c - 0.00408144;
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

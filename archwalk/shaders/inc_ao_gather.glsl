// Depth-aware gather of SSAO taps, shared by the AO blur (ssao_blur.frag.glsl) and by the
// lighting pass, which upsamples the half-size blurred AO itself (no full-size AO target).
//
// Each tap of an ao_raw-style texture carries (ao, 1/depth, d(1/depth)/dx, d(1/depth)/dy) of
// the surface it stands for, the gradient per full-size pixel; 1/depth is affine in screen
// space on a plane, so a tap's plane predicts the 1/depth it would have at the output pixel.
// A tap's weight falls off with the difference from the pixel's own 1/depth, relative to
// depth: taps on another surface (a door frame vs the wall behind it) get weight 0, taps on the
// same plane keep weight 1 even where a grazing floor changes depth by metres per pixel.
//
// The includer defines AO_TAP_LO and AO_TAP_HI (the window in tap-grid texels, constants so
// the loops unroll on llvmpipe) before including this file.

// Weighted AO over taps base + [AO_TAP_LO, AO_TAP_HI]^2 of src, for the surface at full-size
// pixel p_full with 1/depth ic (view depth zc = 1 / ic); step = full-size pixels per tap
// texel; tolerance = relative depth difference at which a weight reaches 0.  With no tap on
// the pixel's surface (a one-pixel sliver) the tap closest in depth is taken.
float ao_gather(sampler2D src, ivec2 base, ivec2 p_full, int step, float zc, float ic,
                float tolerance) {
    ivec2 low = textureSize(src, 0);
    float sum = 0.0;
    float weight = 0.0;
    float best_err = 1e30;
    float best_ao = 1.0;
    for (int j = AO_TAP_LO; j <= AO_TAP_HI; ++j) {
        for (int i = AO_TAP_LO; i <= AO_TAP_HI; ++i) {
            ivec2 t = clamp(base + ivec2(i, j), ivec2(0), low - 1);
            vec4 tap = texelFetch(src, t, 0);
            float predicted = tap.y + dot(tap.zw, vec2(p_full - t * step));
            // |1/z_pred - 1/z_c| * z_c: about the relative depth difference (sky taps: 1)
            float err = tap.y > 0.0 ? abs(predicted - ic) * zc : 1.0;
            float w = clamp(1.0 - err / tolerance, 0.0, 1.0);
            sum += w * tap.x;
            weight += w;
            if (err < best_err) {
                best_err = err;
                best_ao = tap.x;
            }
        }
    }
    return weight > 1e-3 ? sum / weight : best_ao;
}

// FXAA 3.11 (Timothy Lottes), "quality" variant, preset 12-equivalent, written from the
// algorithm's description: on the tone-mapped sRGB image, luma computed per fetch.
// 1. Local contrast from the 4 neighbours; below the thresholds the pixel is returned as is
//    (flat regions stay exactly unchanged).
// 2. Sub-pixel aliasing: how far the pixel's luma is from its 3x3 low-pass, as a blend amount.
// 3. Edge orientation from 3x3 second differences; the side of the edge with the steeper
//    gradient; then a walk along the edge in both directions (5 steps: 1, 1.5, 2, 4, 12 px)
//    until the luma leaves the edge's average, which gives the edge's ends.
// 4. The pixel is re-sampled (bilinear) shifted across the edge by the larger of the
//    edge-position offset and the sub-pixel blend.
// Used by fxaa.frag.glsl, and by motion_blur.frag.glsl for the pixels that do not move.
uniform sampler2D u_source;   // LDR, sRGB-encoded; LINEAR-filtered during this pass
uniform vec2 u_texel;         // 1 / (width, height)

const float SUBPIX = 0.75;              // amount of sub-pixel aliasing removal
const float EDGE_THRESHOLD = 0.166;     // minimum local contrast, relative to the local max
const float EDGE_THRESHOLD_MIN = 0.0833;// ... and absolute (skips dark regions)
const int SEARCH_STEPS = 5;
const float STEP_PX[5] = float[5](1.0, 1.5, 2.0, 4.0, 12.0);

float luma(vec3 c) {
    return dot(c, vec3(0.299, 0.587, 0.114));
}

float luma_px(ivec2 p, ivec2 last) {
    return luma(texelFetch(u_source, clamp(p, ivec2(0), last), 0).rgb);
}

float luma_uv(vec2 uv) {
    return luma(textureLod(u_source, uv, 0.0).rgb);
}

// Step 1's test: whether the local contrast of the centre's luma m and its 4 neighbours' is
// below the thresholds (then FXAA returns the pixel unchanged).
bool fxaa_flat(float m, float n, float s, float e, float w) {
    float lo = min(m, min(min(n, s), min(e, w)));
    float hi = max(m, max(max(n, s), max(e, w)));
    return hi - lo < max(EDGE_THRESHOLD_MIN, hi * EDGE_THRESHOLD);
}

// Whether FXAA changes pixel px (whose colour is `centre`) at all: step 1 alone.
bool fxaa_edge(ivec2 px, vec3 centre) {
    ivec2 last = textureSize(u_source, 0) - 1;
    return !fxaa_flat(luma(centre), luma_px(px + ivec2(0, 1), last),
                      luma_px(px + ivec2(0, -1), last), luma_px(px + ivec2(1, 0), last),
                      luma_px(px + ivec2(-1, 0), last));
}

// The anti-aliased colour of pixel px.
vec4 fxaa_color(ivec2 px) {
    ivec2 last = textureSize(u_source, 0) - 1;
    vec4 centre = texelFetch(u_source, px, 0);
    float m = luma(centre.rgb);
    float n = luma_px(px + ivec2(0, 1), last);
    float s = luma_px(px + ivec2(0, -1), last);
    float e = luma_px(px + ivec2(1, 0), last);
    float w = luma_px(px + ivec2(-1, 0), last);
    if (fxaa_flat(m, n, s, e, w)) {
        return centre;
    }
    float range = max(m, max(max(n, s), max(e, w))) - min(m, min(min(n, s), min(e, w)));
    float nw = luma_px(px + ivec2(-1, 1), last);
    float ne = luma_px(px + ivec2(1, 1), last);
    float sw = luma_px(px + ivec2(-1, -1), last);
    float se = luma_px(px + ivec2(1, -1), last);

    // sub-pixel blend: distance of the centre from the 3x3 tent low-pass, smoothstepped
    float low_pass = (2.0 * (n + s + e + w) + (nw + ne + sw + se)) / 12.0;
    float sub = clamp(abs(low_pass - m) / range, 0.0, 1.0);
    sub = (-2.0 * sub + 3.0) * sub * sub;
    float sub_offset = sub * sub * SUBPIX;

    // orientation: second differences across rows (horizontal edge) vs across columns
    float across_rows = abs(nw + sw - 2.0 * w) + 2.0 * abs(n + s - 2.0 * m) + abs(ne + se - 2.0 * e);
    float across_cols = abs(nw + ne - 2.0 * n) + 2.0 * abs(w + e - 2.0 * m) + abs(sw + se - 2.0 * s);
    // NB: "across_rows" measures the vertical second difference in each column: large for a
    // horizontal edge.
    bool horizontal = across_rows >= across_cols;

    float luma_neg = horizontal ? s : w;     // the neighbour on the negative side
    float luma_pos = horizontal ? n : e;
    float grad_neg = abs(luma_neg - m);
    float grad_pos = abs(luma_pos - m);
    float step_across = horizontal ? u_texel.y : u_texel.x;
    float edge_luma;
    float grad;
    if (grad_neg >= grad_pos) {
        step_across = -step_across;
        edge_luma = 0.5 * (luma_neg + m);
        grad = grad_neg;
    } else {
        edge_luma = 0.5 * (luma_pos + m);
        grad = grad_pos;
    }
    float grad_scaled = 0.25 * grad;

    // walk along the edge, half a pixel across it (between the two rows/columns)
    vec2 uv = (vec2(px) + 0.5) * u_texel;
    vec2 on_edge = uv;
    vec2 along;
    if (horizontal) {
        on_edge.y += 0.5 * step_across;
        along = vec2(u_texel.x, 0.0);
    } else {
        on_edge.x += 0.5 * step_across;
        along = vec2(0.0, u_texel.y);
    }
    vec2 uv_a = on_edge - along * STEP_PX[0];
    vec2 uv_b = on_edge + along * STEP_PX[0];
    float end_a = luma_uv(uv_a) - edge_luma;
    float end_b = luma_uv(uv_b) - edge_luma;
    bool done_a = abs(end_a) >= grad_scaled;
    bool done_b = abs(end_b) >= grad_scaled;
    // Branch-free steps (a finished side stands still): llvmpipe shades pixels in SIMD
    // groups, where per-side branches and an early loop exit cost more than the fetches.
    for (int i = 1; i < SEARCH_STEPS; ++i) {
        float move_a = done_a ? 0.0 : STEP_PX[i];
        float move_b = done_b ? 0.0 : STEP_PX[i];
        uv_a -= along * move_a;
        uv_b += along * move_b;
        end_a = done_a ? end_a : luma_uv(uv_a) - edge_luma;
        end_b = done_b ? end_b : luma_uv(uv_b) - edge_luma;
        done_a = done_a || abs(end_a) >= grad_scaled;
        done_b = done_b || abs(end_b) >= grad_scaled;
    }
    float dist_a = horizontal ? (uv.x - uv_a.x) : (uv.y - uv_a.y);
    float dist_b = horizontal ? (uv_b.x - uv.x) : (uv_b.y - uv.y);
    bool nearer_a = dist_a < dist_b;
    float dist = min(dist_a, dist_b);
    float edge_offset = 0.5 - dist / (dist_a + dist_b);
    // only shift when the nearer end's luma varies the same way as the centre's: otherwise
    // this pixel is on the far side of the edge's midpoint and keeps its colour
    bool centre_below = (m - edge_luma) < 0.0;
    bool good = ((nearer_a ? end_a : end_b) < 0.0) != centre_below;
    float offset = max(good ? edge_offset : 0.0, sub_offset);

    vec2 final_uv = uv;
    if (horizontal) {
        final_uv.y += offset * step_across;
    } else {
        final_uv.x += offset * step_across;
    }
    return vec4(textureLod(u_source, final_uv, 0.0).rgb, centre.a);
}

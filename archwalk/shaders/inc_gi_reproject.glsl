// Temporal reprojection of the half-size baked irradiance (gi_irradiance.frag.glsl, REPROJECT;
// archwalk/render/passes/gi_irradiance.py).  Irradiance is diffuse, the same from any view, so a
// texel whose surface point the previous frame's pair saw on the same surface takes that value
// instead of the probe lookup: the point is projected with the previous frame's camera and
// the previous texels around it that stood for the same surface (the same G-buffer normal,
// within GI_REPROJECT_COS, and the point on their plane, within GI_REPROJECT_TOLERANCE x depth)
// are blended bilinearly; with less than half the weight on it, the texel is looked up
// afresh.  Rejected too: points the previous frame did not see (disocclusions, beyond its
// edges) and the texels of this frame's refresh tiles (gi_refresh_tile), which bound the age
// of every value.
uniform sampler2D u_gi_previous;         // previous half size: (E / pi, plane offset there)
uniform sampler2D u_gi_previous_normal;  // previous half size: the G-buffer normal texel
uniform mat4 u_gi_previous_clip;    // offset from this frame's eye (world axes, m) -> previous clip
uniform vec3 u_gi_eye_delta;        // this frame's eye - the previous frame's eye (world, m)
uniform int u_gi_refresh_index;     // frame number % 16: the Bayer cell refreshed this frame
const float GI_REPROJECT_TOLERANCE = 0.005;   // metres per metre of depth, off the plane
const float GI_REPROJECT_COS = 0.97;          // ~14 deg between the stored normals
const int GI_REFRESH_TILE = 4;                // texels per side of a refresh tile
// the 4 x 4 Bayer matrix, rows first (gi_irradiance.py's REFRESH_BAYER, which the tests use)
const int GI_BAYER[16] = int[16](0, 8, 2, 10, 12, 4, 14, 6, 3, 11, 1, 9, 15, 7, 13, 5);

// True when texel q is in this frame's refresh tiles: tiles of GI_REFRESH_TILE^2 texels take
// turns by a 4 x 4 Bayer matrix, so every texel is looked up afresh once in 16 frames.  Whole
// tiles, not scattered texels: llvmpipe shades blocks of 4 x 4 pixels and skips the lookup only
// in a block with no marked texel.
bool gi_refresh_tile(ivec2 q) {
    ivec2 c = (q / GI_REFRESH_TILE) & 3;
    return GI_BAYER[c.y * 4 + c.x] == u_gi_refresh_index;
}

// The previous frame's irradiance for texel q (surface at camera-relative point p, metres,
// unit normal n, view depth z metres; full = the full size),
// or false when it must be looked up afresh.
bool gi_reprojected(ivec2 q, ivec2 full, vec3 p, vec3 n, float z, out vec3 previous) {
    previous = vec3(0.0);
    if (gi_refresh_tile(q)) {
        return false;
    }
    vec4 clip = u_gi_previous_clip * vec4(p, 1.0);
    if (clip.w <= 0.0) {
        return false;
    }
    // previous full-size pixel coordinates (pixel k's centre at k + 0.5); texel t stands for
    // pixel 2t, so in texel units the point is at s / 2 - 0.25
    vec2 s = (clip.xy / clip.w * 0.5 + 0.5) * vec2(full);
    if (any(lessThan(s, vec2(0.0))) || any(greaterThan(s, vec2(full)))) {
        return false;
    }
    ivec2 low = textureSize(u_gi_previous, 0);
    vec2 f = s * 0.5 - 0.25;
    ivec2 base = ivec2(floor(f));
    vec2 a = f - vec2(base);
    // the previous texel's plane offset was taken from the previous eye: p + eye_delta is this
    // point's offset from there
    float offset = dot(p + u_gi_eye_delta, n);
    float tolerance = GI_REPROJECT_TOLERANCE * z;
    // bilinear between the four previous texels around the point that stood for its surface:
    // a nearest texel alone is up to half a texel off, and the irradiance's slope times that
    // (up to 15 % at 192 x 144 beside a window) would be the error of every reused value
    vec3 sum = vec3(0.0);
    float weight = 0.0;
    for (int j = 0; j <= 1; ++j) {
        for (int i = 0; i <= 1; ++i) {
            ivec2 t = base + ivec2(i, j);
            if (any(lessThan(t, ivec2(0))) || any(greaterThanEqual(t, low))) {
                continue;
            }
            vec4 tap = texelFetch(u_gi_previous, t, 0);
            vec3 nt = texelFetch(u_gi_previous_normal, t, 0).xyz * (255.0 / 127.0)
                    - 128.0 / 127.0;
            if (dot(n, nt) < GI_REPROJECT_COS || abs(offset - tap.w) > tolerance) {
                continue;
            }
            float w = (i == 0 ? 1.0 - a.x : a.x) * (j == 0 ? 1.0 - a.y : a.y) + 1e-4;
            sum += w * tap.rgb;
            weight += w;
        }
    }
    if (weight < 0.5) {     // mostly another surface: a silhouette or a corner
        return false;
    }
    previous = sum / weight;
    return true;
}

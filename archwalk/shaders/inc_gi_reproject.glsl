// Temporal reprojection of the low-resolution baked irradiance (gi_irradiance.frag.glsl,
// REPROJECT; archwalk/render/passes/gi_irradiance.py).  Irradiance is diffuse, the same from
// any view, so a texel whose surface point the previous frame's pair saw on the same surface takes that value
// instead of the probe lookup: the point is projected with the previous frame's camera and
// the previous texels around it that stood for the same surface (the same normal, within
// GI_REPROJECT_COS, and the point on their plane, within GI_REPROJECT_TOLERANCE x depth)
// are blended bilinearly; with less than half the weight on it, the texel is looked up
// afresh.  Rejected too: points the previous frame did not see (disocclusions, beyond its
// edges) and the texels of this frame's refresh tiles (gi_refresh_tile), which bound the age
// of every value.
// (inc_gi_pack.glsl's key and RGB9E5 irradiance; the plane offset taken from the previous eye)
uniform usampler2D u_gi_previous_key;         // previous low-resolution pair: surface keys
uniform usampler2D u_gi_previous_irradiance;  // previous low-resolution pair: E / pi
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
    // pixel GI_SCALE t, so in texel units the point is at (s - 0.5) / GI_SCALE
    vec2 s = (clip.xy / clip.w * 0.5 + 0.5) * vec2(full);
    if (any(lessThan(s, vec2(0.0))) || any(greaterThan(s, vec2(full)))) {
        return false;
    }
    ivec2 low = textureSize(u_gi_previous_key, 0);
    vec2 f = (s - 0.5) * (1.0 / float(GI_SCALE));
    ivec2 base = ivec2(floor(f));
    vec2 a = f - vec2(base);
    // the previous texel's plane offset was taken from the previous eye: p + eye_delta is this
    // point's offset from there
    float offset = dot(p + u_gi_eye_delta, n);
    float tolerance = GI_REPROJECT_TOLERANCE * z;
    // bilinear between the four previous texels around the point that stood for its surface:
    // a nearest texel alone is up to half a texel off, and the irradiance's slope times that
    // (up to 15 % at 192 x 144 beside a window) would be the error of every reused value
    uvec4 keys = gi_gather(u_gi_previous_key, base);
    uvec4 light = gi_gather(u_gi_previous_irradiance, base);
    // texels beyond the previous image's edges (clamped by the gather) take no part
    bvec2 low_in = greaterThanEqual(base, ivec2(0));
    bvec2 high_in = lessThan(base + 1, low);
    vec4 inside = vec4(all(low_in), high_in.x && low_in.y, low_in.x && high_in.y,
                       all(high_in));
    vec4 bilinear = vec4((1.0 - a.x) * (1.0 - a.y), a.x * (1.0 - a.y), (1.0 - a.x) * a.y,
                         a.x * a.y) + 1e-4;
    vec3 sum = vec3(0.0);
    float weight = 0.0;
    for (int k = 0; k < 4; ++k) {
        bool same = gi_key_normal_distance2(keys[k], n) <= 2.0 * (1.0 - GI_REPROJECT_COS)
                    && abs(offset - gi_key_offset(keys[k])) <= tolerance;
        float w = same ? bilinear[k] * inside[k] : 0.0;
        sum += (w * gi_rgb9e5_step(light[k])) * gi_rgb9e5_mantissas(light[k]);
        weight += w;
    }
    if (weight < 0.5) {     // mostly another surface: a silhouette or a corner
        return false;
    }
    previous = sum / weight;
    return true;
}

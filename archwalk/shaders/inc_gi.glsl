// Baked bounce light (issue 19): the probe grid of archwalk/gi/probes.py as textures
// (archwalk/render/irradiance.py), compiled in with HAS_GI.  baked_irradiance is
// archwalk.gi.probes.sample written again in GLSL, step for step (cage, then blend): the 8
// probes of the grid cell around x + n * bias, weighted trilinear x ((dir.n + 1) / 2)^2 + 0.2
// x Chebyshev^3 (distance moments), weights under 0.2 crushed, switched-off probes 0, then
// times the probe's visibility in the bake's visibility field (archwalk/gi/visfield.py: per
// grid cell a brick of 5^3 nodes, trilinear; a cell without a brick sees all 8), each probe's
// SH clamped at 0.  Outside the grid's box it is the hemisphere ambient (inc_sky.glsl's
// u_ambient_sky / u_ambient_ground, without the night floor the caller applies), mixed in over
// the spacing just outside the grid box (gi_inside_weight).  E / pi units, linear RGB, scene
// frame (metres).
// tests/test_render_gi.py checks it against the numpy `sample`: change both together.
#ifdef HAS_GI
uniform sampler2D u_gi_probes;    // per probe: position (scene frame), active 1 / 0
uniform sampler2D u_gi_sh;        // per probe: 9 texels of RGB SH coefficients
uniform sampler2D u_gi_moments;   // per probe: an M x M tile of (mean, mean^2) distance
uniform vec3 u_gi_origin;         // probe (0, 0, 0) before relocation, scene frame
uniform ivec3 u_gi_counts;        // probes per axis
uniform float u_gi_spacing;       // metres between probes
uniform float u_gi_bias;          // metres the lookup point moves along the normal
uniform int u_gi_moment_res;      // M
uniform isampler2D u_gi_vis_cells; // per grid cell (block layout): its brick, -1 = none
uniform sampler3D u_gi_vis_lo;    // brick atlas: visibility of cage corners 0-3 per node
uniform sampler3D u_gi_vis_hi;    // ... and 4-7
uniform ivec2 u_gi_vis_atlas;     // bricks per atlas row, per atlas layer (y)
uniform vec3 u_eye_offset;        // scene origin - eye (Frame.common_uniforms)
const int GI_PROBES_PER_ROW = 128;   // irradiance.PROBES_PER_ROW
const int GI_VIS_STEPS = 4;          // visfield.NODE_STEPS (a brick is 5^3 nodes)

// The scene-frame position of the surface at camera-relative world offset p.
vec3 gi_scene_point(vec3 p) {
    return p - u_eye_offset;
}

ivec2 gi_block(int p) {
    return ivec2(p % GI_PROBES_PER_ROW, p / GI_PROBES_PER_ROW);
}

vec3 gi_sh_irradiance(int p, vec3 n) {
    ivec2 b = gi_block(p);
    ivec2 t = ivec2(b.x * 9, b.y);
    vec3 c0 = texelFetch(u_gi_sh, t, 0).rgb;
    vec3 c1 = texelFetch(u_gi_sh, t + ivec2(1, 0), 0).rgb;
    vec3 c2 = texelFetch(u_gi_sh, t + ivec2(2, 0), 0).rgb;
    vec3 c3 = texelFetch(u_gi_sh, t + ivec2(3, 0), 0).rgb;
    vec3 c4 = texelFetch(u_gi_sh, t + ivec2(4, 0), 0).rgb;
    vec3 c5 = texelFetch(u_gi_sh, t + ivec2(5, 0), 0).rgb;
    vec3 c6 = texelFetch(u_gi_sh, t + ivec2(6, 0), 0).rgb;
    vec3 c7 = texelFetch(u_gi_sh, t + ivec2(7, 0), 0).rgb;
    vec3 c8 = texelFetch(u_gi_sh, t + ivec2(8, 0), 0).rgb;
    return c0 * 0.282095 + 0.488603 * (c1 * n.y + c2 * n.z + c3 * n.x)
         + 1.092548 * (c4 * n.x * n.y + c5 * n.y * n.z + c7 * n.x * n.z)
         + c6 * 0.315392 * (3.0 * n.z * n.z - 1.0) + c8 * 0.546274 * (n.x * n.x - n.y * n.y);
}

// Bilinear (mean, mean^2) of probe p towards unit d, clamped at the map's edge.
vec2 gi_moments(int p, vec3 d) {
    int m = u_gi_moment_res;
    float fm = float(m);
    float s = abs(d.x) + abs(d.y) + abs(d.z);
    vec2 uv = d.xy / s;
    if (d.z < 0.0) {
        uv = vec2((1.0 - abs(uv.y)) * (uv.x >= 0.0 ? 1.0 : -1.0),
                  (1.0 - abs(uv.x)) * (uv.y >= 0.0 ? 1.0 : -1.0));
    }
    vec2 f = clamp((uv + 1.0) * 0.5 * fm - 0.5, 0.0, fm - 1.0);
    ivec2 i = min(ivec2(f), ivec2(m - 2));
    vec2 a = f - vec2(i);
    ivec2 t = gi_block(p) * m + i;
    vec2 m00 = texelFetch(u_gi_moments, t, 0).rg;
    vec2 m10 = texelFetch(u_gi_moments, t + ivec2(1, 0), 0).rg;
    vec2 m01 = texelFetch(u_gi_moments, t + ivec2(0, 1), 0).rg;
    vec2 m11 = texelFetch(u_gi_moments, t + ivec2(1, 1), 0).rg;
    return (m00 * (1.0 - a.x) + m10 * a.x) * (1.0 - a.y) + (m01 * (1.0 - a.x) + m11 * a.x) * a.y;
}

// The baked light's share at grid coordinates g (spacings from probe (0, 0, 0)): 1 up to half a
// spacing beyond the outermost probes (the grid box), 0 from 1.5 spacings, smoothstep between.
float gi_inside_weight(vec3 g) {
    vec3 t = clamp(min(g, vec3(u_gi_counts - 1) - g) + 1.5, 0.0, 1.0);
    vec3 f = t * t * (3.0 - 2.0 * t);
    return f.x * f.y * f.z;
}

// Visibility (0..1) of the 8 cage corners (corner c: lo[c] for c < 4, hi[c - 4]) at position
// alpha in [0, 1]^3 of grid cell base: visfield.cage_visibility, node for node.
void gi_cage_visibility(ivec3 base, vec3 alpha, out vec4 lo, out vec4 hi) {
    ivec3 cells = max(u_gi_counts - 1, ivec3(1));
    int b = texelFetch(u_gi_vis_cells,
                       gi_block(base.x + cells.x * (base.y + cells.y * base.z)), 0).r;
    lo = vec4(1.0);
    hi = vec4(1.0);
    if (b < 0) {
        return;
    }
    ivec3 brick = ivec3(b % u_gi_vis_atlas.x, (b / u_gi_vis_atlas.x) % u_gi_vis_atlas.y,
                        b / (u_gi_vis_atlas.x * u_gi_vis_atlas.y)) * (GI_VIS_STEPS + 1);
    vec3 f = alpha * float(GI_VIS_STEPS);
    ivec3 k = min(ivec3(f), ivec3(GI_VIS_STEPS - 1));
    vec3 t = f - vec3(k);
    lo = vec4(0.0);
    hi = vec4(0.0);
    for (int node = 0; node < 8; ++node) {
        ivec3 off = ivec3(node & 1, (node >> 1) & 1, (node >> 2) & 1);
        vec3 w3 = mix(1.0 - t, t, vec3(off));
        float w = w3.x * w3.y * w3.z;
        ivec3 texel = brick + k + off;
        lo += w * texelFetch(u_gi_vis_lo, texel, 0);
        hi += w * texelFetch(u_gi_vis_hi, texel, 0);
    }
}

// Baked irradiance (E / pi) at scene-frame point x with unit normal n.
vec3 baked_irradiance(vec3 x, vec3 n) {
    vec3 q = x + n * u_gi_bias;
    vec3 g = (q - u_gi_origin) / u_gi_spacing;
    vec3 ambient = mix(u_ambient_ground, u_ambient_sky, 0.5 + 0.5 * clamp(n.y, -1.0, 1.0));
    float inside = gi_inside_weight(g);
    if (inside <= 0.0) {
        return ambient;
    }
    ivec3 base = clamp(ivec3(floor(g)), ivec3(0), max(u_gi_counts - 2, ivec3(0)));
    vec3 alpha = clamp(g - vec3(base), 0.0, 1.0);
    vec4 seen_lo, seen_hi;
    gi_cage_visibility(base, alpha, seen_lo, seen_hi);
    float wsum = 0.0;
    vec3 acc = vec3(0.0);
    for (int corner = 0; corner < 8; ++corner) {
        ivec3 off = ivec3(corner & 1, (corner >> 1) & 1, (corner >> 2) & 1);
        ivec3 idx = min(base + off, u_gi_counts - 1);
        vec3 tri3 = mix(1.0 - alpha, alpha, vec3(off));
        int p = idx.x + u_gi_counts.x * (idx.y + u_gi_counts.y * idx.z);
        vec4 probe = texelFetch(u_gi_probes, gi_block(p), 0);
        if (probe.w < 0.5) {
            continue;
        }
        vec3 dir = probe.xyz - q;
        float dist = length(dir);
        if (dist > 1e-9) {
            dir /= dist;
        }
        float facing = (dot(dir, n) + 1.0) * 0.5;
        float w = facing * facing + 0.2;
        vec2 mom = gi_moments(p, -dir);
        if (dist > mom.x) {
            float variance = abs(mom.y - mom.x * mom.x);
            float e = dist - mom.x;
            float cheb = variance / (variance + e * e);
            w *= max(cheb * cheb * cheb, 0.0);
        }
        w = max(w, 1e-6);
        if (w < 0.2) {
            w *= w * w / 0.04;     // crush tiny weights: they are light through walls
        }
        w *= tri3.x * tri3.y * tri3.z * (corner < 4 ? seen_lo[corner] : seen_hi[corner - 4]);
        wsum += w;
        acc += w * max(gi_sh_irradiance(p, n), vec3(0.0));
    }
    vec3 baked = wsum > 0.0 ? acc / wsum : vec3(0.0);
    return mix(ambient, baked, inside);
}
#endif

// SSAO with a normal-oriented hemisphere (Chapman): the fraction of kernel points around the
// surface point that lie inside geometry, as seen by the depth buffer.  Runs at full size
// (u_step 1) or half size (u_step 2: each output pixel stands for the full-size texel 2 * q).
// Output (ao_raw, RGBA16F): visibility (1 = unoccluded) ^ intensity, and for the blur the
// surface's 1/depth and its screen-space gradient per full-size pixel (1/depth is affine in
// screen space on a plane), so the blur's taps need one fetch each.
#include "inc_depth.glsl"

uniform sampler2D u_depth;     // full size
uniform sampler2D u_normal;    // full size, world-space unit normal (facing the viewer)
uniform sampler2D u_noise;     // 4x4 (cos, sin) of the rotation about the normal
uniform vec3 u_kernel[64];     // tangent frame, z along the normal, unit radius
uniform int u_samples;
uniform float u_radius;        // metres
uniform float u_bias;          // metres
uniform float u_intensity;     // exponent on the visibility
uniform int u_step;            // full-size texels per output pixel: 1 or 2

layout(location = 0) out vec4 out_raw;       // (ao, 1/depth, d(1/depth)/dx, d(1/depth)/dy)
layout(location = 1) out float out_ao;        // bound only when the blur is off

// Orthonormal basis around unit n without branches on its direction (Duff et al. 2017).
void basis(vec3 n, out vec3 b1, out vec3 b2) {
    float sgn = n.z >= 0.0 ? 1.0 : -1.0;
    float a = -1.0 / (sgn + n.z);
    float b = n.x * n.y * a;
    b1 = vec3(1.0 + sgn * n.x * n.x * a, sgn * b, -sgn * n.x);
    b2 = vec3(b, sgn + n.y * n.y * a, -n.y);
}

// 1/depth (1/metres) at a full-size texel, clamped to the image; 0 for the sky.
float inv_depth_at(ivec2 px, ivec2 full) {
    float d = texelFetch(u_depth, clamp(px, ivec2(0), full - 1), 0).r;
    return is_sky_depth(d) ? 0.0 : 1.0 / linear_depth(d);
}

// The one-sided difference of the smaller magnitude (the side that stays on the same surface).
float slope(float before, float centre, float after) {
    float back = centre - before;
    float fwd = after - centre;
    return abs(back) < abs(fwd) ? back : fwd;
}

// SKY_MASK: the pass's first draw (ssao.py) writes every pixel the sky's value and marks in
// the depth target which pixels are surfaces (1) or sky (0); the SSAO draw is then depth-tested
// against the mark and runs only on blocks with a surface pixel.
void main() {
    ivec2 q = ivec2(gl_FragCoord.xy);
    ivec2 px = q * u_step;
    ivec2 full = textureSize(u_depth, 0);
    px = min(px, full - 1);
    float d = texelFetch(u_depth, px, 0).r;
#ifdef SKY_MASK
    out_raw = vec4(1.0, 0.0, 0.0, 0.0);
    out_ao = 1.0;
    gl_FragDepth = is_sky_depth(d) ? 0.0 : 1.0;
#else
    if (is_sky_depth(d)) {
        out_raw = vec4(1.0, 0.0, 0.0, 0.0);
        out_ao = 1.0;
        return;
    }
    vec2 inv_full = 1.0 / vec2(full);
    vec3 p = view_position((vec2(px) + 0.5) * inv_full, d);
    float p_dist = -p.z;
    // world -> view is the transpose of the camera rotation
    vec3 n = gbuffer_normal(u_normal, px) * u_view_to_world;
    n = dot(n, n) > 1e-8 ? normalize(n) : vec3(0.0, 0.0, 1.0);

    vec3 b1, b2;
    basis(n, b1, b2);
    vec2 rot = texelFetch(u_noise, q & 3, 0).xy;
    vec3 t = rot.x * b1 + rot.y * b2;
    vec3 b = -rot.y * b1 + rot.x * b2;

    float occlusion = 0.0;
    float near_m = u_proj_params.z;
    vec3 t_r = t * u_radius;
    vec3 b_r = b * u_radius;
    vec3 n_r = n * u_radius;
    vec2 to_uv = 0.5 / u_proj_params.xy;      // view-space x/depth, y/depth -> uv - 0.5
    vec2 full_f = vec2(full);
    // The view ray through texel centre spx is (ray_scale * spx + ray_base, -1), so its dot
    // product with n is affine in spx: the tangent-plane test below costs two multiply-adds.
    vec2 ray_scale = 2.0 * inv_full * u_proj_params.xy;
    vec2 ray_base = (inv_full - 1.0) * u_proj_params.xy;
    vec2 ray_dot_n_slope = ray_scale * n.xy;
    float ray_dot_n_base = dot(ray_base, n.xy) - n.z;
    float p_dot_n = dot(p, n);
    float range_in_sq = u_radius * u_radius;               // the range check's fade, squared
    float range_out_sq = 2.25 * range_in_sq;               // (1.5 radii)^2
    float plane_in_sq = 0.81 * range_in_sq;                // the occluder-plane fade: (0.9 r)^2
    float plane_out_sq = 1.21 * range_in_sq;               // .. (1.1 r)^2
    for (int i = 0; i < u_samples; ++i) {
        vec3 k = u_kernel[i];
        vec3 s = p + t_r * k.x + b_r * k.y + n_r * k.z;
        float s_dist = -s.z;
        if (s_dist <= near_m) {
            continue;               // behind the near plane: nothing in the buffer can hide it
        }
        vec2 suv = s.xy * (to_uv / s_dist) + 0.5;
        if (any(lessThan(suv, vec2(0.0))) || any(greaterThanEqual(suv, vec2(1.0)))) {
            continue;               // off screen: unknown, counted as open
        }
        ivec2 spx = ivec2(suv * full_f);
        float sd = texelFetch(u_depth, spx, 0).r;
        if (is_sky_depth(sd)) {
            continue;
        }
        float scene_dist = linear_depth(sd);
        // The surface seen at the sample's pixel (its texel centre), scene_p.  Requiring it to
        // be above the tangent plane, (scene_p - p) . n > bias, as well as in front of the
        // sample keeps a flat floor at grazing angles unoccluded even though one texel there
        // spans metres of depth.
        float above = scene_dist * (dot(vec2(spx), ray_dot_n_slope) + ray_dot_n_base) - p_dot_n;
        bool hidden = scene_dist <= s_dist - u_bias && above > u_bias;
        // Range check on the distance from p to that surface point: a ray from p that is
        // blocked within the radius is blocked by something within the radius of p, so a
        // surface farther away (a door jamb in front of the floor seen past its silhouette, a
        // wall far behind) fades out between 1 and 1.5 radii (smoothstep of the squared
        // distance: no square root per sample).  Every sample that projects onto a near surface
        // passes the depth test, so a looser check (the depth difference alone, up to 2 radii)
        // darkened a band of the far surface along every silhouette, which the blur then spread.
        vec3 to_scene = vec3((ray_scale * vec2(spx) + ray_base) * scene_dist, -scene_dist) - p;
        float scene_dist_sq = dot(to_scene, to_scene);
        float range = 1.0 - smoothstep(range_in_sq, range_out_sq, scene_dist_sq);
        // Depth discontinuity: the point seen may lie up to 1.5 radii away when the surface
        // that holds it passes close to p (the wall of a crease seen at an angle), but a
        // surface whose own tangent plane (the G-buffer normal at the sample's pixel) stays
        // more than a radius from p is the front face of something across a depth edge (a
        // slab or pillar in front of the wall p lies on, its face 1-1.5 radii away), which
        // blocks no ray of length r from p unless it is thick and its hidden sides reach
        // back towards p, which the depth buffer cannot tell.  Without this, the far side of
        // every such silhouette took false occlusion from all the samples behind the face.
        // The plane is no farther than the point, so only a hidden sample whose point lies
        // beyond the fade's start needs the normal (a GPU skips the fetch for the others;
        // llvmpipe runs the branch's body for every pixel anyway).
        if (hidden && scene_dist_sq > plane_in_sq) {
            vec3 scene_n = gbuffer_normal(u_normal, spx) * u_view_to_world;
            float plane_dist = dot(to_scene, scene_n);
            range *= 1.0 - smoothstep(plane_in_sq, plane_out_sq, plane_dist * plane_dist);
        }
        occlusion += hidden ? range : 0.0;
    }
    float visibility = clamp(1.0 - occlusion / float(u_samples), 0.0, 1.0);
    float ao = pow(visibility, u_intensity);
    float ic = 1.0 / p_dist;
    vec2 grad = vec2(
        slope(inv_depth_at(px - ivec2(1, 0), full), ic, inv_depth_at(px + ivec2(1, 0), full)),
        slope(inv_depth_at(px - ivec2(0, 1), full), ic, inv_depth_at(px + ivec2(0, 1), full)));
    out_raw = vec4(ao, ic, grad);
    out_ao = ao;
#endif
}

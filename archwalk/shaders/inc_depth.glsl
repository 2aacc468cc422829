// Depth-buffer helpers and the G-buffer's decoders (albedo, normal) shared by full-screen passes.
// The renderer sets these uniforms on every program that uses them (Pass.frame_uniforms):
uniform vec4 u_proj_params;   // (1 / P[0][0], 1 / P[1][1], near_m, far_m)
uniform int u_reversed_z;     // 1: depth 1 at near, 0 at far (clip z in [0, 1]); 0: GL default
uniform mat3 u_view_to_world; // camera rotation: view-space direction -> world (file) axes

// Distance along the view axis in metres for a depth-buffer value d (window depth in [0, 1]).
float linear_depth(float d) {
    float n = u_proj_params.z;
    float f = u_proj_params.w;
    if (u_reversed_z == 1) {
        return n * f / (n + d * (f - n));
    }
    float z_ndc = 2.0 * d - 1.0;
    return 2.0 * n * f / ((f + n) - z_ndc * (f - n));
}

// The G-buffer's linear albedo at px (stored as its square root in 8 bits: gbuffer.py).
vec3 gbuffer_albedo(sampler2D albedo, ivec2 px) {
    vec3 a = texelFetch(albedo, px, 0).rgb;
    return a * a;
}

// The G-buffer's world-space normal at px (stored as 128 + 127 n levels of 8 bits: gbuffer.py).
vec3 gbuffer_normal(sampler2D normals, ivec2 px) {
    return texelFetch(normals, px, 0).xyz * (255.0 / 127.0) - 128.0 / 127.0;
}

// True where nothing was drawn (the cleared value): the sky.
bool is_sky_depth(float d) {
    return (u_reversed_z == 1) ? (d <= 0.0) : (d >= 1.0);
}

// View-space direction through texture coordinate uv (0..1, origin bottom-left), z = -1.
vec3 view_ray(vec2 uv) {
    vec2 ndc = uv * 2.0 - 1.0;
    return vec3(ndc.x * u_proj_params.x, ndc.y * u_proj_params.y, -1.0);
}

// View-space position (metres, camera at the origin looking down -Z) of the surface at uv.
vec3 view_position(vec2 uv, float d) {
    return view_ray(uv) * linear_depth(d);
}

// World-space offset from the eye to the surface at uv (camera-relative, so precise far away
// from the file origin); add the eye position in float64 on the CPU if absolute is needed.
vec3 world_offset(vec2 uv, float d) {
    return u_view_to_world * view_position(uv, d);
}

// Unit world-space direction of the view ray through uv.
vec3 world_ray(vec2 uv) {
    return normalize(u_view_to_world * view_ray(uv));
}

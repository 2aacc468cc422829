// G-buffer: albedo (the square root of the linear value, gbuffer.py), world-space normal,
// object id (index + 1, 0 = sky).  Untextured materials compile without HAS_TEXTURE and never
// touch a sampler; alpha MASK (compiled with ALPHA_MASK) discards below the cutoff.
in vec3 v_normal;
in vec3 v_offset;
#ifdef HAS_TEXTURE
in vec2 v_uv;
uniform sampler2D u_base_texture;   // sRGB internal format: samples are linear
#endif
uniform vec4 u_base_color;          // linear RGBA
uniform float u_alpha_cutoff;
layout(location = 0) out vec4 out_albedo;
layout(location = 1) out vec4 out_normal;
#ifndef NO_ID     // NO_ID: a frame that does not read object ids has no id target
flat in uint v_object_id;   // object index + 1 (mesh.vert.glsl: per draw or per instance)
layout(location = 2) out uint out_id;
#endif
// HAS_EMISSION: the scene gives off light somewhere, so the frame has an emissive target (the
// attachment after albedo, normal and, if there, id: EMISSION_LOCATION); every material writes
// its emission there (black for most), linear HDR radiance, the lighting pass adds it.
#ifdef HAS_EMISSION
uniform vec3 u_emissive;            // linear RGB radiance (Material.emissive_rgb)
layout(location = EMISSION_LOCATION) out vec4 out_emission;
#ifdef HAS_EMISSIVE_TEXTURE
uniform sampler2D u_emissive_texture;   // sRGB internal format: samples are linear
#endif
#endif

void main() {
    vec4 color = u_base_color;
#ifdef HAS_TEXTURE
    color *= texture(u_base_texture, v_uv);
#endif
#ifdef ALPHA_MASK
    // Only MASK materials compile the discard: a shader that may discard makes llvmpipe test and
    // write depth after shading, so every hidden fragment of the opaque bulk would be shaded.
    if (color.a < u_alpha_cutoff) {
        discard;
    }
#endif
    vec3 n = v_normal;
    n = dot(n, n) > 1e-12 ? normalize(n) : vec3(0.0, 1.0, 0.0);
    // Back faces reach here only for double-sided materials: light their visible side.
    if (!gl_FrontFacing) {
        n = -n;
    }
    // 8-bit target holding sqrt(albedo) (gbuffer_albedo decodes): as fine as sRGB near black
    // and cheaper on llvmpipe than an sRGB target's encode per fragment
    out_albedo = vec4(sqrt(clamp(color.rgb, 0.0, 1.0)), 1.0);
    // 8-bit unsigned target: 128 + 127 n in levels, so 0 and +-1 are exact (gbuffer_normal)
    out_normal = vec4((n * 127.0 + 128.0) / 255.0, 1.0);
#ifndef NO_ID
    out_id = v_object_id;
#endif
#ifdef HAS_EMISSION
    vec3 emission = u_emissive;
#ifdef HAS_EMISSIVE_TEXTURE
    emission *= texture(u_emissive_texture, v_uv).rgb;
#endif
    out_emission = vec4(emission, 1.0);
#endif
}

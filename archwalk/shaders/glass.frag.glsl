// Forward pass for alpha-BLEND materials (glass), back to front, with the same sun + sky model,
// composited over nothing into glass_over (glass.py): colour c a + C (1 - a) (scaled by
// 1 / GLASS_RANGE) and the opacity a + A (1 - a) in alpha; lighting adds what it lit behind,
// times the transmittance 1 - A.
#include "inc_color.glsl"
#include "inc_sky.glsl"

in vec3 v_normal;
in vec3 v_offset;
#ifdef HAS_TEXTURE
in vec2 v_uv;
uniform sampler2D u_base_texture;
#endif
uniform vec4 u_base_color;
uniform vec3 u_emissive;            // linear emitted radiance (Material.emissive_rgb)
#ifdef HAS_EMISSIVE_TEXTURE
uniform sampler2D u_emissive_texture;
#endif
uniform vec3 u_sun_dir;
out vec4 out_color;

void main() {
    vec4 color = u_base_color;
#ifdef HAS_TEXTURE
    color *= texture(u_base_texture, v_uv);
#endif
    vec3 n = v_normal;
    n = dot(n, n) > 1e-12 ? normalize(n) : vec3(0.0, 1.0, 0.0);
    if (!gl_FrontFacing) {
        n = -n;
    }
    // emission joins the layer's colour, so the blend weighs it by the opacity as the rest
    vec3 emission = u_emissive;
#ifdef HAS_EMISSIVE_TEXTURE
    emission *= texture(u_emissive_texture, v_uv).rgb;
#endif
    out_color = vec4((shade_surface(color.rgb, n, u_sun_dir) + emission) / GLASS_RANGE,
                     clamp(color.a, 0.0, 1.0));
}

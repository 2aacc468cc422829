// Deferred sun + sky lighting into a linear HDR target; the sky where nothing was drawn.
#include "inc_color.glsl"
#include "inc_sky.glsl"
#include "inc_depth.glsl"

in vec2 v_uv;
uniform sampler2D u_albedo;
uniform sampler2D u_normal;
uniform sampler2D u_depth;
uniform vec3 u_sun_dir;      // unit, towards the sun, world axes
out vec4 out_hdr;

void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    float d = texelFetch(u_depth, px, 0).r;
    if (is_sky_depth(d)) {
        out_hdr = vec4(sky_radiance(world_ray(v_uv), u_sun_dir), 1.0);
        return;
    }
    vec3 albedo = texelFetch(u_albedo, px, 0).rgb;   // sRGB texture: decoded on fetch
    vec3 n = texelFetch(u_normal, px, 0).xyz;
    out_hdr = vec4(shade_surface(albedo, n, u_sun_dir), 1.0);
}

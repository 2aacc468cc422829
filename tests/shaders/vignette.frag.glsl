// Vignette (the worked example of docs/architecture.md, "How to add a render pass"): the LDR
// image darkened towards the corners by 1 - strength * r^2, r = distance from the centre with
// the corners at 1.
uniform sampler2D u_source;
uniform float u_strength;
uniform vec2 u_size;
out vec4 out_color;

void main() {
    vec2 p = gl_FragCoord.xy / u_size * 2.0 - 1.0;
    float r2 = 0.5 * dot(p, p);
    vec3 c = texelFetch(u_source, ivec2(gl_FragCoord.xy), 0).rgb;
    out_color = vec4(c * (1.0 - u_strength * r2), 1.0);
}

// Dear ImGui's fragments: vertex colour times the font-atlas (or image) texel.  The window's
// framebuffer is not sRGB, and ImGui's colours are authored for exactly that: no conversion.
uniform sampler2D u_texture;
in vec2 v_uv;
in vec4 v_color;
out vec4 out_color;

void main() {
    out_color = v_color * texture(u_texture, v_uv);
}

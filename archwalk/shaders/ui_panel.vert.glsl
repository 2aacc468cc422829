// Dear ImGui's vertices (the panel): window pixels (origin top-left) -> clip space.
uniform vec2 u_display_size;   // window size in ImGui's units (screen coordinates)
in vec2 in_pos;
in vec2 in_uv;
in vec4 in_color;              // 8-bit RGBA, normalised by the vertex format
out vec2 v_uv;
out vec4 v_color;

void main() {
    v_uv = in_uv;
    v_color = in_color;
    vec2 ndc = in_pos / u_display_size * 2.0 - 1.0;
    gl_Position = vec4(ndc.x, -ndc.y, 0.0, 1.0);
}

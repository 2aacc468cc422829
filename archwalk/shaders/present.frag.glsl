// Copies the finished frame onto a window or offscreen framebuffer (any viewport size).
in vec2 v_uv;
uniform sampler2D u_image;
out vec4 out_color;

void main() {
    out_color = vec4(texture(u_image, v_uv).rgb, 1.0);
}

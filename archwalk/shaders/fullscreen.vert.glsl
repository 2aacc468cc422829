// One oversized triangle covering the viewport: no vertex buffer, vertices from gl_VertexID.
// (0,0)-(2,0)-(0,2) in uv, i.e. (-1,-1)-(3,-1)-(-1,3) in clip space.
// Clip z of the far plane (0 with reversed-Z, 1 with the GL default): a pass that depth-tests
// the triangle against the G-buffer's depth sets it so that the test splits sky from surfaces.
uniform float u_far_clip_z;
out vec2 v_uv;

void main() {
    vec2 uv = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
    v_uv = uv;
    gl_Position = vec4(uv * 2.0 - 1.0, u_far_clip_z, 1.0);
}

// One oversized triangle covering the viewport: no vertex buffer, vertices from gl_VertexID.
// (0,0)-(2,0)-(0,2) in uv, i.e. (-1,-1)-(3,-1)-(-1,3) in clip space.
out vec2 v_uv;

void main() {
    vec2 uv = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
    v_uv = uv;
    gl_Position = vec4(uv * 2.0 - 1.0, 0.0, 1.0);
}

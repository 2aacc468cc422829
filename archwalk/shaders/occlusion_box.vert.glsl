// An object's bounding box for the occlusion test (render/occlusion.py): 36 vertices from
// gl_VertexID, no vertex buffer.  Camera-relative like mesh.vert.glsl: the corners arrive
// already relative to the eye (computed in float64 on the CPU).
uniform vec3 u_box_lo;          // eye-relative box corners, world axes, metres
uniform vec3 u_box_hi;
uniform mat4 u_view_proj_rot;   // projection * camera rotation (no translation)

// The 12 triangles of the unit cube as corner indices (bit 0: x, bit 1: y, bit 2: z).
const int CORNERS[36] = int[36](
    0, 2, 1, 1, 2, 3,   4, 5, 6, 5, 7, 6,   0, 1, 4, 1, 5, 4,
    2, 6, 3, 3, 6, 7,   0, 4, 2, 2, 4, 6,   1, 3, 5, 3, 7, 5);

void main() {
    int c = CORNERS[gl_VertexID];
    vec3 t = vec3(float(c & 1), float((c >> 1) & 1), float((c >> 2) & 1));
    gl_Position = u_view_proj_rot * vec4(mix(u_box_lo, u_box_hi, t), 1.0);
}

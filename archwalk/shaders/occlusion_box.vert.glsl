// Bounding boxes for the occlusion test (render/occlusion.py): 36 vertices from gl_VertexID,
// no vertex buffer for the shape.  Camera-relative like mesh.vert.glsl: the corners arrive
// already relative to the eye (computed in float64 on the CPU).  With INSTANCED every box of
// the frame is one instance (corners from a per-instance buffer, its number passed on to the
// fragment shader); without, one box per draw from uniforms.
#ifdef INSTANCED
in vec3 in_lo;                  // eye-relative box corners, world axes, metres
in vec3 in_hi;
flat out int v_slot;
#else
uniform vec3 u_box_lo;
uniform vec3 u_box_hi;
#endif
uniform mat4 u_view_proj_rot;   // projection * camera rotation (no translation)

// The 12 triangles of the unit cube as corner indices (bit 0: x, bit 1: y, bit 2: z).
const int CORNERS[36] = int[36](
    0, 2, 1, 1, 2, 3,   4, 5, 6, 5, 7, 6,   0, 1, 4, 1, 5, 4,
    2, 6, 3, 3, 6, 7,   0, 4, 2, 2, 4, 6,   1, 3, 5, 3, 7, 5);

void main() {
    int c = CORNERS[gl_VertexID];
    vec3 t = vec3(float(c & 1), float((c >> 1) & 1), float((c >> 2) & 1));
#ifdef INSTANCED
    v_slot = gl_InstanceID;
    vec3 p = mix(in_lo, in_hi, t);
#else
    vec3 p = mix(u_box_lo, u_box_hi, t);
#endif
    gl_Position = u_view_proj_rot * vec4(p, 1.0);
}

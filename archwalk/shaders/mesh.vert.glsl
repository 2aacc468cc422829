// Scene geometry for the G-buffer and glass passes.  Positions arrive in the scene frame and are
// moved to be relative to the eye before any projection (camera-relative rendering): both
// in_position and u_eye_offset are small numbers even for a model placed at 1e6 m.
in vec3 in_position;      // scene frame, metres
in vec2 in_normal;        // unit, world axes, octahedral code as int16 (archwalk.render.vertex_format)
#ifdef HAS_TEXTURE
in vec2 in_uv;            // glTF convention: (0, 0) = the image's top-left
out vec2 v_uv;
#endif
uniform vec3 u_eye_offset;      // scene origin - eye, metres (computed in float64)
uniform mat4 u_view_proj_rot;   // projection * camera rotation (no translation)
// Instanced draws (archwalk.render.instancing): in_model moves the source primitive's vertices
// to the instance (scene frame, a rotation times a uniform scale) and in_object is its object
// id; other draws give the id as u_object_id and keep their exact arithmetic.
uniform int u_instanced;
uniform uint u_object_id;
in mat4 in_model;
in uint in_object;
out vec3 v_normal;
out vec3 v_offset;              // eye -> vertex, world axes, metres
flat out uint v_object_id;      // object index + 1, for the id target

// The octahedral code's inverse (vertex_format.octahedral_decode does the same in numpy).
vec3 oct_decode(vec2 code) {
    vec2 f = code / 32767.0;
    vec3 n = vec3(f, 1.0 - abs(f.x) - abs(f.y));
    float t = max(-n.z, 0.0);
    n.xy += vec2(n.x >= 0.0 ? -t : t, n.y >= 0.0 ? -t : t);
    return normalize(n);
}

void main() {
    vec3 position = in_position;
    vec3 normal = oct_decode(in_normal);
    v_object_id = u_object_id;
    if (u_instanced != 0) {
        position = (in_model * vec4(in_position, 1.0)).xyz;
        normal = normalize(mat3(in_model) * normal);
        v_object_id = in_object;
    }
    vec3 rel = position + u_eye_offset;
    v_offset = rel;
    v_normal = normal;
#ifdef HAS_TEXTURE
    v_uv = in_uv;
#endif
    gl_Position = u_view_proj_rot * vec4(rel, 1.0);
}

// Sun shadow map: scene-frame positions (small numbers: the scene frame is centred on the
// model) through the light's orthographic box.  u_light_mvp is built in float64 on the CPU.
in vec3 in_position;      // scene frame, metres
#ifdef ALPHA_MASK
in vec2 in_uv;
out vec2 v_uv;
#endif
uniform mat4 u_light_mvp;
// Instanced casters (archwalk.render.instancing): in_model places the source's vertices.
uniform int u_instanced;
in mat4 in_model;

void main() {
#ifdef ALPHA_MASK
    v_uv = in_uv;
#endif
    vec3 position = u_instanced != 0 ? (in_model * vec4(in_position, 1.0)).xyz : in_position;
    gl_Position = u_light_mvp * vec4(position, 1.0);
}

// Sun shadow map: scene-frame positions (small numbers: the scene frame is centred on the
// model) through the light's orthographic box.  u_light_mvp is built in float64 on the CPU.
in vec3 in_position;      // scene frame, metres
#ifdef ALPHA_MASK
in vec2 in_uv;
out vec2 v_uv;
#endif
uniform mat4 u_light_mvp;

void main() {
#ifdef ALPHA_MASK
    v_uv = in_uv;
#endif
    gl_Position = u_light_mvp * vec4(in_position, 1.0);
}

// Object-ID probe: positions in the scene frame (metres), one object id per vertex
// (Scene object index + 1; 0 is cleared "nothing").  u_mvp is built in float64 on the CPU
// relative to the probe's own position, so the float32 product stays precise.
in vec3 in_position;
in uint in_object;
uniform mat4 u_mvp;
flat out uint v_object;

void main() {
    gl_Position = u_mvp * vec4(in_position, 1.0);
    v_object = in_object;
}

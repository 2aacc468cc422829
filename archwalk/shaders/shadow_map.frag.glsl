// Sun shadow map: depth only.  Alpha-MASK materials (leaves, fences) cut their holes in the
// shadow too; everything else writes depth without a colour target.
#ifdef ALPHA_MASK
in vec2 v_uv;
uniform sampler2D u_base_texture;
uniform float u_base_alpha;
uniform float u_alpha_cutoff;
#endif

void main() {
#ifdef ALPHA_MASK
    if (u_base_alpha * texture(u_base_texture, v_uv).a < u_alpha_cutoff) {
        discard;
    }
#endif
}

// Occlusion test with every box in one instanced draw (render/occlusion.py): a fragment of box
// v_slot that passes the depth test sets its flag.  The depth test must run before the shader
// (early_fragment_tests): a shader with a side effect would otherwise run for fragments that
// then fail it.
#extension GL_ARB_shader_storage_buffer_object : require
#extension GL_ARB_shader_image_load_store : require
layout(early_fragment_tests) in;
layout(std430) buffer VisibleFlags {
    uint flags[];
};
flat in int v_slot;

void main() {
    flags[v_slot] = 1u;
}

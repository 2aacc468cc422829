// Camera motion blur by depth reprojection (GPU Gems 3, ch. 27): the surface seen at this
// pixel is rebuilt from depth (camera-relative), projected with the previous frame's
// view-projection, and the image is averaged along the screen-space path between the two
// positions.  Both steps are one matrix on (ndc, 1, 1 / depth), so sky pixels (1 / depth = 0)
// reproject as directions and a turn blurs the sky as well.
// The previous matrix is expressed relative to the *current* eye on the CPU in float64, so a
// model at 1e6 m reprojects as well as one at the origin.
// With WITH_FXAA the pixels that move less than half a pixel get FXAA instead, so FXAA and
// motion blur share one pass: a blurred pixel needs no anti-aliasing.  This shader then marks
// (gl_FragDepth 1) the still pixels FXAA would change (inc_fxaa.glsl's step 1), and the pass's
// second draw runs FXAA depth-tested against the mark: on llvmpipe a branch does not skip its
// texture fetches, a failed depth test skips the block.  The pass leaves FXAA out entirely on
// frames where the CPU finds that every pixel moves (motion_blur.py, still_pixels_possible).
// With VELOCITY_OUT the pass writes the velocity (pixels, x right / y up) instead (tests).
#include "inc_depth.glsl"
#ifdef WITH_FXAA
#include "inc_fxaa.glsl"
#else
uniform sampler2D u_source;       // LDR image
#endif

in vec2 v_uv;
uniform sampler2D u_depth;
// (ndc.x, ndc.y, 1, 1 / view depth) -> the previous frame's clip space, up to the positive
// scale view depth (motion_blur.py, reprojection_from_ndc); the sky has 1 / depth = 0
uniform mat4 u_reproject;
uniform vec2 u_inv_depth;         // 1 / view depth (1/m) = x + y * depth-buffer value
uniform vec2 u_size;              // frame size, pixels
uniform float u_shutter;          // fraction of the frame interval the shutter is open
uniform float u_max_blur_px;      // clamp on the blur length, pixels
// SAMPLES (taps along the path, >= 2) is a compile-time constant: llvmpipe unrolls a
// constant loop, which a uniform bound would prevent (several times slower there).
out vec4 out_color;

// Over the exposure the image at time t shows at x what the final image shows at
// x + (1 - t) * velocity: average the final image along [x, x + velocity], SAMPLES nearest
// texels (texelFetch, clamped to the frame) evenly spaced, the first the pixel's own
// (`centre`).  On llvmpipe nearest taps are twice as fast as bilinear ones, and with taps
// about a pixel apart the average is the same to a few 1/255.
vec3 path_average(ivec2 px, vec3 centre, vec2 vel_px) {
    vec2 step_px = vel_px / float(SAMPLES - 1);
    vec2 pos = vec2(px) + 0.5;
    ivec2 last = ivec2(u_size) - 1;
    vec3 sum = centre;
    for (int i = 1; i < SAMPLES; ++i) {
        ivec2 q = clamp(ivec2(floor(pos + step_px * float(i))), ivec2(0), last);
        sum += texelFetch(u_source, q, 0).rgb;
    }
    return sum / float(SAMPLES);
}

void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    float d = texelFetch(u_depth, px, 0).r;
    float inv_z = is_sky_depth(d) ? 0.0 : u_inv_depth.x + u_inv_depth.y * d;
    vec4 prev = u_reproject * vec4(v_uv * 2.0 - 1.0, 1.0, inv_z);
    vec2 vel_px;
    if (prev.w <= 1e-7) {
        vel_px = vec2(0.0);      // behind the previous camera: no meaningful path
    } else {
        vec2 prev_uv = prev.xy / prev.w * 0.5 + 0.5;
        // (current - previous) position: the point came from prev_uv, so the trail lies in the
        // direction (current - previous) ahead of the sample point (see the gather below)
        vel_px = (v_uv - prev_uv) * u_size * u_shutter;
    }
    float len = length(vel_px);
    if (len > u_max_blur_px) {
        vel_px *= u_max_blur_px / len;
        len = u_max_blur_px;
    }
#ifdef VELOCITY_OUT
    out_color = vec4(vel_px, len, 1.0);
#else
    vec4 centre = texelFetch(u_source, px, 0);
    if (len < 0.5) {
        // under half a pixel: the pixel exactly as the chain without motion blur makes it
        out_color = centre;
    } else {
        out_color = vec4(path_average(px, centre.rgb, vel_px), centre.a);
    }
#ifdef WITH_FXAA
    // the pixels FXAA would change among those that keep their value: the pass's FXAA draw
    // (depth-tested against this mark) overwrites them
    gl_FragDepth = (len < 0.5 && fxaa_edge(px, centre.rgb)) ? 1.0 : 0.0;
#endif
#endif
}

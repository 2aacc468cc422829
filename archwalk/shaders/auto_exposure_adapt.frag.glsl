// Automatic exposure, step 2 (one texel): the target exposure from the frame's log-average
// luminance, and the adapted exposure, which approaches it exponentially in EV (log2 of the
// multiplier) with the time constant of its direction.  Out: (adapted EV, target EV, 0, 1);
// the tone map multiplies by exp2(adapted EV).
uniform sampler2D u_log_luminance;    // auto_exposure_measure.frag.glsl's GRID x GRID grid
uniform sampler2D u_previous;         // the last frame's output (1x1)
uniform float u_key;                  // luminance exposed to (0.18: mid grey)
uniform vec2 u_ev_range;              // (min EV, max EV)
uniform float u_dt_s;                 // seconds since the last frame
uniform vec2 u_time_constants_s;      // (brightening, darkening)
uniform float u_snap_ev;              // this close to the target: the target
uniform int u_has_history;            // 0: no previous frame (a still): the target at once
out vec4 out_color;

// The grid's means, summed here row by row (4 096 fetches in one fragment) rather than by
// mipmaps: on llvmpipe building them waited for the whole frame queued before (0.8 s on the
// first frame of a 20 M triangle model) and, once, for its blit shaders to compile.
vec2 grid_means() {
    vec2 total = vec2(0.0);
    for (int y = 0; y < GRID; ++y) {
        vec2 row = vec2(0.0);
        for (int x = 0; x < GRID; ++x) {
            row += texelFetch(u_log_luminance, ivec2(x, y), 0).rg;
        }
        total += row;
    }
    return total / float(GRID * GRID);
}

void main() {
    vec2 means = grid_means();
    // nothing weighted (cannot happen with positive weights): exposure 1
    float log_average = means.g > 0.0 ? means.r / means.g : log(u_key);
    float target_ev = clamp(log2(u_key) - log_average / log(2.0), u_ev_range.x, u_ev_range.y);
    float ev = target_ev;
    if (u_has_history == 1) {
        float previous = texelFetch(u_previous, ivec2(0), 0).r;
        float tau = target_ev > previous ? u_time_constants_s.x : u_time_constants_s.y;
        float keep = tau > 0.0 ? exp(-u_dt_s / tau) : 0.0;
        ev = target_ev + (previous - target_ev) * keep;
        if (abs(ev - target_ev) <= u_snap_ev) {
            ev = target_ev;
        }
    }
    out_color = vec4(ev, target_ev, 0.0, 1.0);
}

"""Automatic exposure (eye adaptation): ``hdr`` + ``depth`` -> the imported 1x1 resource
``auto_exposure``, which the tone map samples (GLSL: auto_exposure_measure.frag.glsl,
auto_exposure_adapt.frag.glsl; the tone map's AUTO_EXPOSURE variant).

Measuring: one draw into a GRID x GRID RGBA32F grid, each texel TAPS x TAPS texels of its
block of the HDR image (4 096 x 16 fetches whatever the frame size); the adapting draw (one
texel) averages the grid into the frame's weighted mean of log(L + 1e-4), L the Rec. 709
luminance before exposure.  Not by the grid's mipmaps: on llvmpipe building them waits for all
the GL work queued before (the whole frame: 0.8 s on a 20 M triangle model's first frame) and
the first build compiles its blit shaders.  Nothing is read back to the CPU for the image: the adapted value
stays on the GPU and the tone map reads it there.

Weights, and why:

* **centre-weighted**, exp(-(x^2 + y^2)) over the frame's [-1, 1] coordinates (corners 0.14):
  what the visitor looks at counts most, and a bright window or a dark doorway entering at the
  frame's edge moves the exposure gradually instead of at once (less pumping while walking).
* **the sky counts 1/1000**: its brightness does not depend on where the visitor stands, so
  counted fully it would darken a room seen with a window in view, or the garden when the
  view tilts up; the building and what lights it (sunlit ground, walls, the room) decide.
  Through a window the garden still counts, the sky not.  A frame of sky alone is exposed for
  the sky (then only the sky has weight).

Exposure: target EV = log2(key / log-average), clamped to [min EV, max EV]; the tone map
multiplies by ``exposure`` x 2^EV (so the Exposure slider stays a compensation).

Adapting: in a live view (`Frame.elapsed_s` not None, the viewer) the adapted EV approaches the
target as ``target + (previous - target) exp(-dt / tau)``, tau the brightening time constant
when the target is above (walking into a darker room) and the darkening one below, dt the real
(or replayed) frame time; within SNAP_EV of the target it is the target, and the viewer stops
rendering (`wants_another_frame`).  A still, the first frame, a new scene or a frame after the
pass did not run take the target at once — so ``archwalk render --auto-exposure on`` gives
the converged value of its one image, the same every time.

The adapted value is the pass's history: two 1x1 textures used in turn (read last frame's,
write this frame's).  A frame rendered again (`CameraHistory.rewind`, an AOV read back later)
has the same ``frame.history.frame_number`` and reads the same previous value again, so it
gets the same exposure.  ``wants_another_frame`` reads one texel back (a pixel-pack buffer
filled after the frame, mapped only when asked).
"""

from __future__ import annotations

import math

import numpy as np

from archwalk.render.passes.base import FullscreenProgram, RenderPass

RESOURCE = "auto_exposure"
GRID = 64                 # side of the log-luminance grid
TAPS = 4                  # per block and axis
SNAP_EV = 0.02            # closer than this (1.4 %, about one 8-bit level) is converged


def auto_exposure_active(options, live: bool) -> bool:
    """Whether a frame with ``options`` uses automatic exposure: mode ``on``, or ``window`` in
    a live view (``live``: the renderer is given frame times, `Renderer.advance_time`)."""
    mode = options.auto_exposure
    return mode == "on" or (mode == "window" and live)


def ev_range(options) -> tuple[float, float]:
    """(min EV, max EV) of ``options``; a maximum below the minimum is the minimum."""
    lo = float(options.auto_exposure_min_ev)
    return lo, max(lo, float(options.auto_exposure_max_ev))


class AutoExposurePass(RenderPass):
    name = "auto_exposure"

    def __init__(self, ctx):
        super().__init__(ctx)
        self._measure = FullscreenProgram(ctx, "auto_exposure_measure.frag.glsl",
                                          {"GRID": GRID, "TAPS": TAPS})
        self._adapt = FullscreenProgram(ctx, "auto_exposure_adapt.frag.glsl", {"GRID": GRID})
        self._grid = ctx.texture((GRID, GRID), 4, dtype="f4")
        self._grid.filter = (ctx.NEAREST, ctx.NEAREST)    # one level, read by texelFetch
        self._grid_fbo = ctx.framebuffer(color_attachments=[self._grid])
        self._states = [ctx.texture((1, 1), 4, dtype="f4") for _ in range(2)]
        for tex in self._states:
            tex.filter = (ctx.NEAREST, ctx.NEAREST)
        self._state_fbos = [ctx.framebuffer(color_attachments=[t]) for t in self._states]
        self._readback = ctx.buffer(reserve=16)
        self._latest: int | None = None     # index of the state written last; None: no history
        self._latest_scene = None           # the gpu_scene it was measured on
        self._last_run = None     # (frame_number, read index, write index, used the history)
        self._pending = False               # the read-back buffer holds an unread state
        self._adapting = False

    def setup(self, frame, builder) -> None:
        builder.read("hdr")
        builder.read("depth")
        # a fresh key each frame: never "cached", the value changes over time
        builder.write_imported(RESOURCE, self, key=object(), cached_reason="")
        mode = frame.options.auto_exposure
        if mode == "off":
            builder.skip("disabled")
        elif not auto_exposure_active(frame.options, frame.elapsed_s is not None):
            builder.skip("fixed exposure for a still")

    @property
    def texture(self):
        """The 1x1 RGBA32F texture of the last frame: (adapted EV, target EV, 0, 1)."""
        return self._states[self._latest if self._latest is not None else 0]

    def execute(self, frame, graph) -> None:
        o = frame.options
        w, h = frame.size
        number = frame.history.frame_number
        live = frame.elapsed_s is not None
        if self._last_run is not None and self._last_run[0] == number:
            _, source, target, has_history = self._last_run   # the same frame again
        else:
            source = self._latest
            target = 0 if source is None else 1 - source
            # the history holds the frame just before this one, of the same scene
            has_history = (live and source is not None and self._latest_scene is frame.gpu_scene
                           and self._last_run[0] == number - 1)
        values = frame.common_uniforms()
        values["u_size"] = (float(w), float(h))
        self._measure.draw(self._grid_fbo, {"u_hdr": graph.texture("hdr"),
                                            "u_depth": graph.texture("depth")},
                           values, viewport=(0, 0, GRID, GRID))
        lo, hi = ev_range(o)
        dt = float(frame.elapsed_s) if live else 0.0
        # (the other state texture: last frame's when there is a history, read only then)
        textures = {"u_log_luminance": self._grid, "u_previous": self._states[1 - target]}
        self._adapt.draw(self._state_fbos[target], textures, {
            "u_key": float(o.auto_exposure_key), "u_ev_range": (lo, hi),
            "u_dt_s": dt if math.isfinite(dt) and dt > 0.0 else 0.0,
            "u_time_constants_s": (float(o.auto_exposure_brighten_s),
                                   float(o.auto_exposure_darken_s)),
            "u_snap_ev": SNAP_EV, "u_has_history": 1 if has_history else 0,
        }, viewport=(0, 0, 1, 1))
        self._states[target].read_into(self._readback)
        self._pending = True
        self._latest, self._latest_scene = target, frame.gpu_scene
        self._last_run = (number, source, target, has_history)

    def state_ev(self) -> tuple[float, float]:
        """(adapted EV, target EV) of the last frame (reads one texel back; waits for it)."""
        data = np.frombuffer(self._readback.read(), np.float32)
        return float(data[0]), float(data[1])

    def wants_another_frame(self) -> bool:
        """True while the adapted exposure of the last frame it ran in has not reached its
        target (a live view keeps rendering the unchanged view until it has; the renderer asks
        only the passes that ran in the last frame)."""
        if self._pending:
            adapted, target = self.state_ev()
            self._adapting = adapted != target
            self._pending = False
        return self._adapting

    def release(self) -> None:
        for obj in (*self._state_fbos, *self._states, self._grid_fbo, self._grid,
                    self._readback):
            obj.release()
        self._state_fbos = self._states = []
        self._measure.release()
        self._adapt.release()

"""How per-pass times are measured: GL timer queries where they work, else ctx.finish() bracketing.

On a real GPU, ``GL_TIME_ELAPSED`` queries (moderngl ``ctx.query(time=True)``) time each pass
without stalling the pipeline between passes.  On Mesa llvmpipe they run but read ~0 ns against
tens of milliseconds of real work (/work/shared/FACTS.md), so they cannot be trusted blindly: the
`gpu_timer_queries` capability probe times one known workload both ways and accepts the queries
only when they return a non-zero value that is plausible against the wall clock.  Otherwise the
profiler brackets each pass with ``ctx.finish()`` and ``time.perf_counter()``.
"""

from __future__ import annotations

import time

METHOD_TIMER_QUERY = "gpu_timer_queries (GL_TIME_ELAPSED per pass)"
METHOD_FINISH = "ctx.finish() before and after each pass + time.perf_counter()"
METHOD_NONE = "not measured (profile=False)"

# The probe's workload: full-screen copies of a 1024^2 RGBA8 texture, as many (x4 steps, up to
# _PROBE_MAX_DRAWS) as it takes for the wall clock to read >= _PROBE_MIN_WALL_MS, so driver
# overhead is small next to the work on a fast GPU too.  Then _PROBE_READINGS timings.
_PROBE_SIZE = 1024
_PROBE_MIN_WALL_MS = 5.0
_PROBE_MAX_DRAWS = 1024
_PROBE_READINGS = 3
# Every reading must lie in [LOW * wall, HIGH * wall + SLACK]: a real GPU's elapsed time is
# most of the finish-bracketed wall time around so much work.  Measured on llvmpipe (Mesa
# 22.3): readings of 0.05..0.5 x the wall time, and once 2^32 ns — rejected.
_PLAUSIBLE_LOW = 0.5
_PLAUSIBLE_HIGH = 1.2
_PLAUSIBLE_SLACK_MS = 0.5
_PROBED: dict[int, tuple] = {}      # id(ctx) -> (ctx, result): one probe per context


def probe_timer_queries(ctx) -> tuple[bool, str]:
    """The `gpu_timer_queries` capability probe: (whether GL timer queries measure on ``ctx``,
    a one-line reason with the numbers).  Run once per context (cached)."""
    cached = _PROBED.get(id(ctx))
    if cached is not None and cached[0] is ctx:
        return cached[1]
    result = _probe(ctx)
    _PROBED[id(ctx)] = (ctx, result)
    return result


def _probe(ctx) -> tuple[bool, str]:
    try:
        query = ctx.query(time=True)
    except Exception as exc:        # no GL_ARB_timer_query / GL 3.3 core without it
        return False, f"ctx.query(time=True) unavailable: {exc}"
    from archwalk.render.gldebug import default_framebuffer, release_framebuffer
    from archwalk.render.gldebug import unbind_released_framebuffer
    from archwalk.render.passes.base import FullscreenProgram

    default = default_framebuffer(ctx)
    unbind_released_framebuffer(ctx, default)
    program = FullscreenProgram(ctx, "present.frag.glsl")
    src = ctx.texture((_PROBE_SIZE, _PROBE_SIZE), 4)
    dst = ctx.texture((_PROBE_SIZE, _PROBE_SIZE), 4)
    fbo = ctx.framebuffer([dst])
    viewport = ctx.viewport

    def measure(draws: int) -> tuple[float, float]:
        ctx.finish()
        t0 = time.perf_counter()
        with query:
            for _ in range(draws):
                program.draw(fbo, {"u_image": src}, viewport=(0, 0, _PROBE_SIZE, _PROBE_SIZE))
        ctx.finish()
        return (time.perf_counter() - t0) * 1000.0, float(query.elapsed) / 1e6

    try:
        measure(1)                     # shader JIT and first-use allocation
        draws = 1
        wall, _ = measure(draws)
        while wall < _PROBE_MIN_WALL_MS and draws < _PROBE_MAX_DRAWS:
            draws *= 4
            wall, _ = measure(draws)
        readings = [measure(draws) for _ in range(_PROBE_READINGS)]
    except Exception as exc:
        return False, f"timer query failed: {exc}"
    finally:
        ctx.viewport = viewport
        release_framebuffer(ctx, fbo, default)     # never leave a deleted framebuffer bound
        src.release()
        dst.release()
        program.release()
        _release_query(query)
    ok = all(_PLAUSIBLE_LOW * w <= g <= _PLAUSIBLE_HIGH * w + _PLAUSIBLE_SLACK_MS
             for w, g in readings)
    pairs = ", ".join(f"{g:.2f}/{w:.2f}" for w, g in readings)
    return ok, (f"probe: query/wall ms {pairs} for {draws} full-screen copies of "
                f"{_PROBE_SIZE}^2: {'plausible' if ok else 'implausible'}")


class PassTimer:
    """Times a sequence of passes with the method the probe chose for the context.

    Use ``begin(name)`` / ``end(name)`` around each pass and ``results()`` after the last one
    (with timer queries the read-back waits for the GPU once, at the end)."""

    def __init__(self, ctx, use_queries: bool):
        self.ctx = ctx
        self.use_queries = use_queries
        self._queries: dict[str, object] = {}       # reused across frames
        self._open: list[tuple[str, object]] = []
        self._ms: dict[str, float] = {}
        self._t0 = 0.0

    @property
    def method(self) -> str:
        return METHOD_TIMER_QUERY if self.use_queries else METHOD_FINISH

    def start_frame(self) -> None:
        self._open = []
        self._ms = {}

    def begin(self, name: str) -> None:
        if self.use_queries:
            q = self._queries.get(name)
            if q is None:
                q = self._queries[name] = self.ctx.query(time=True)
            q.__enter__()
            self._open.append((name, q))
        else:
            self.ctx.finish()
            self._t0 = time.perf_counter()

    def end(self, name: str) -> None:
        if self.use_queries:
            self._open[-1][1].__exit__(None, None, None)
        else:
            self.ctx.finish()
            self._ms[name] = (time.perf_counter() - self._t0) * 1000.0

    def results(self) -> dict[str, float]:
        """Milliseconds per pass, in the order they ran."""
        if self.use_queries:
            self._ms = {name: float(q.elapsed) / 1e6 for name, q in self._open}
            self._open = []
        return dict(self._ms)

    def release(self) -> None:
        for q in self._queries.values():
            _release_query(q)
        self._queries = {}


def _release_query(query) -> None:
    # moderngl 5.x's Query has no release(): its GL names go with the last reference
    release = getattr(query, "release", None)
    if release is not None:
        release()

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

# The probe's workload must take long enough on any device that a working query reads clearly
# above zero: full-screen clears of a 1024^2 RGBA8 target.
_PROBE_SIZE = 1024
_PROBE_CLEARS = 16
# Accept the query if it reads at least this fraction of the finish-bracketed wall time (a GPU
# is never slower than the wall clock around it, but the wall clock includes driver overhead)
# and at most this multiple of it.
_PLAUSIBLE_LOW = 0.02
_PLAUSIBLE_HIGH = 1.5


def probe_timer_queries(ctx) -> tuple[bool, str]:
    """(whether GL timer queries measure on ``ctx``, a one-line reason with the numbers)."""
    try:
        query = ctx.query(time=True)
    except Exception as exc:        # no GL_ARB_timer_query / GL 3.3 core without it
        return False, f"ctx.query(time=True) unavailable: {exc}"
    from archwalk.render.gldebug import default_framebuffer, release_framebuffer
    from archwalk.render.gldebug import unbind_released_framebuffer

    default = default_framebuffer(ctx)
    unbind_released_framebuffer(ctx, default)
    tex = ctx.texture((_PROBE_SIZE, _PROBE_SIZE), 4)
    fbo = ctx.framebuffer([tex])
    try:
        fbo.use()
        fbo.clear(0.0, 0.0, 0.0, 1.0)       # first-use allocation outside the measurement
        ctx.finish()
        t0 = time.perf_counter()
        with query:
            for i in range(_PROBE_CLEARS):
                fbo.clear(i / _PROBE_CLEARS, 0.5, 0.25, 1.0)
        ctx.finish()
        wall_ns = (time.perf_counter() - t0) * 1e9
        gpu_ns = float(query.elapsed)
    except Exception as exc:
        return False, f"timer query failed: {exc}"
    finally:
        release_framebuffer(ctx, fbo, default)     # never leave a deleted framebuffer bound
        tex.release()
        _release_query(query)
    ok = gpu_ns > 0 and _PLAUSIBLE_LOW * wall_ns <= gpu_ns <= _PLAUSIBLE_HIGH * wall_ns
    verdict = "plausible" if ok else "implausible"
    return ok, (f"probe: query {gpu_ns / 1e6:.3f} ms vs wall {wall_ns / 1e6:.3f} ms "
                f"for {_PROBE_CLEARS} clears of {_PROBE_SIZE}^2: {verdict}")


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

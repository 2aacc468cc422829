"""Per-pass timing: the `gpu_timer_queries` capability probe, the timer-query path, and the
ctx.finish() bracketing used where queries do not measure (llvmpipe)."""

from __future__ import annotations

import numpy as np
import pytest

from imgcheck import quad, scene_of
from archwalk.camera import Camera
from archwalk.render.gpu_timing import METHOD_FINISH, METHOD_NONE, METHOD_TIMER_QUERY, PassTimer
from archwalk.render.gpu_timing import probe_timer_queries
from archwalk.render.options import RenderOptions
from archwalk.render.renderer import Renderer
from archwalk.scene import Material

W, H = 96, 64



def room():
    return scene_of([("floor", [quad((0, 0, -4), (4, 0, 0), (0, 0, -4), 0, uv=False)]),
                     ("wall", [quad((0, 2, -6), (4, 0, 0), (0, 2, 0), 0, uv=False)])],
                    [Material("grey", (0.6, 0.6, 0.6, 1))])


def test_probe_is_cached_and_rejects_llvmpipe(ctx):
    ok, why = probe_timer_queries(ctx)
    assert probe_timer_queries(ctx) == (ok, why)       # once per context
    assert "query/wall ms" in why or "unavailable" in why
    if "llvmpipe" in ctx.info["GL_RENDERER"].lower():
        # GL_TIME_ELAPSED reads 0.05..0.5 x the real work here (and once 2^32 ns)
        assert not ok, why


@pytest.mark.parametrize("queries", [False, True])
def test_profiled_frame_times_every_pass_that_ran(ctx, queries):
    r = Renderer(ctx, RenderOptions())
    try:
        r.set_scene(room())
        r._timer = PassTimer(ctx, use_queries=queries)     # both paths, whatever the probe says
        stats = r.render(Camera(position_m=[0, 1.7, 0]), (W, H), profile=True)
        graph_passes = [p for p in stats.passes_run if p != "shadow_map"]
        assert [k for k in stats.pass_ms if k != "shadow_map"] == graph_passes
        assert all(np.isfinite(v) and v >= 0.0 for v in stats.pass_ms.values())
        assert stats.timing_method == (METHOD_TIMER_QUERY if queries else METHOD_FINISH)
        if not queries:                                     # wall clock: real work is > 0
            assert all(v > 0.0 for v in stats.pass_ms.values())
        plain = r.render(Camera(position_m=[0, 1.7, 0]), (W, H))
        assert plain.timing_method == METHOD_NONE and plain.pass_ms == {}
        assert stats.to_dict()["timer_query_probe"] == stats.timer_query_probe
    finally:
        r.release()

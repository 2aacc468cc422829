"""`archwalk bench`: run time against error for every approximation the viewer makes.

Each section measures an approximation against the exact method it replaces, in the same run:

========  ====================================  =========================================
section   approximation                          reference
========  ====================================  =========================================
ssao      SSAO 4..64 samples, blur, half res     ray-traced AO with the project's BVH
ssao-     SSAO intensity x radius, blur on/off   ray-traced AO at each radius
calibr.   (the calibration the defaults use)
aa        no AA, FXAA, 2x2 SSAA                  8x8 supersampled frame
motion    reprojection blur 4..32 samples        mean of 32 sub-frames (accumulation)
idbuffer  ID probe 16²..128²                     exact BVH rays on a 512² grid
raycast   BVH, trimesh, Embree                   brute-force Möller–Trumbore; leak test
frame     quality presets, idle frame            (timing only; depth-only draw baseline)
scale     loading 1..5 M-triangle estates        F3D on the same files; numpy normals
gi        probe grid: spacing, rays, bounces     path-traced irradiance; a sealed room
                                                 (leaks); lighting pass without a grid
========  ====================================  =========================================

`run_bench` returns plain dicts (see `archwalk.bench.measure.row`); `archwalk.bench.report`
writes them as markdown, `archwalk.bench.plot` as PNG plots.
"""

from __future__ import annotations

import time
from pathlib import Path

from archwalk.bench.measure import load_average, machine

SECTIONS = ("ssao", "ssao-calibration", "aa", "motion", "idbuffer", "raycast", "frame", "scale",
            "gi")
_GL_SECTIONS = {"ssao", "ssao-calibration", "aa", "motion", "idbuffer", "frame", "gi"}


def _asset_dir() -> Path:
    """The folder of the bundled sample house (house.glb and its house.json room list)."""
    from archwalk.app.assets import sample_house_path

    return sample_house_path().parent


def run_bench(sections=SECTIONS, quick: bool = False, log=print) -> dict:
    """Run ``sections`` (names from `SECTIONS`) and return
    ``{"machine": {...}, "quick": bool, "sections": {name: {"rows", "notes", "seconds",
    "load_average_after"}}}``.  ``quick`` shrinks sizes and repeats to a few minutes in all."""
    from archwalk.loaders import load_scene
    from archwalk.loaders.options import LoadOptions

    assets = _asset_dir()
    house = load_scene(str(assets / "house.glb"), LoadOptions(use_cache=False))
    ctx = None
    if _GL_SECTIONS & set(sections):
        from archwalk.render.context import create_offscreen_context

        ctx = create_offscreen_context()
        # Bound between sections: a section may end with a released framebuffer still bound,
        # and moderngl re-binds the bound one when the next creates a framebuffer (a stale
        # name: GL_INVALID_OPERATION, which ARCHWALK_DEBUG=1 reports on the next pass).
        scratch = ctx.simple_framebuffer((1, 1))
    results = {"machine": machine(ctx), "quick": bool(quick), "sections": {},
               "house_triangles": house.triangle_count}
    try:
        for name in SECTIONS:
            if name not in sections:
                continue
            log(f"[{name}]")
            if ctx is not None:
                scratch.use()
            t0 = time.perf_counter()
            if name == "ssao":
                from archwalk.bench import ssao
                rows, notes = ssao.run(ctx, house, quick, log)
            elif name == "ssao-calibration":
                from archwalk.bench import ssao_calibration
                rows, notes = ssao_calibration.run(ctx, house, quick, log)
            elif name == "aa":
                from archwalk.bench import aa
                rows, notes = aa.run_aa(ctx, house, quick, log)
            elif name == "motion":
                from archwalk.bench import aa
                rows, notes = aa.run_motion(ctx, house, quick, log)
            elif name == "idbuffer":
                from archwalk.bench import idbuffer
                rows, notes = idbuffer.run(ctx, house, assets / "house.json", quick, log)
            elif name == "raycast":
                from archwalk.bench import raycast_arch
                rows, notes = raycast_arch.run(quick, log)
            elif name == "gi":
                from archwalk.bench import gi
                rows, notes = gi.run(ctx, house, assets / "house.json", quick, log)
            elif name == "scale":
                from archwalk.bench import scale
                rows, notes = scale.run(quick, log)
            else:
                from archwalk.bench import frame
                rows, notes = frame.run(ctx, house, quick, log)
            if ctx is not None:
                # read (and so clear) a GL error flag left by the code under test, so that it
                # is reported here and not pinned on the next section's first pass
                error = ctx.error
                if error != "GL_NO_ERROR":
                    notes = list(notes) + [f"the GL error flag was set after this section: {error}"]
                    log(f"  warning: {error} left set after section {name}")
            results["sections"][name] = {"rows": rows, "notes": notes,
                                         "seconds": time.perf_counter() - t0,
                                         "load_average_after": load_average()}
    finally:
        if ctx is not None:
            ctx.release()
    return results

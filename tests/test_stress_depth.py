"""Stress: the depth AOV (depth reconstruction from the depth buffer) across the depth range.

tests/test_render_aovs.py checks one wall 2 km away and the GLSL reconstruction helpers at a few
points; here a head-on wall is swept over 0.3 m .. 5 km (log-spaced) at origins 0, 1e5 and 1e6 m,
and every wall pixel's view-axis distance must match the analytic one: with reversed-Z (float32
depth) to 1e-6 relative everywhere (measured: <= 1.3e-7); with the standard convention within
4x its precision limit, one step of a 24-bit depth buffer, d^2 / (near * 2^24) (measured: up to
1.1 steps, 16 m at 3 km with a 5 cm near plane — the reason reversed-Z is the default).
(Zero velocity for a static camera far from the origin is covered by
tests/test_pipeline_motion_blur.py.)
ARCHWALK_STRESS_SCALE (default 1) multiplies the number of distances.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from imgcheck import quad, scene_of
from archwalk.camera import Camera
from archwalk.render.options import RenderOptions
from archwalk.render.renderer import Renderer
from archwalk.scene import Material

SCALE = max(1, int(os.environ.get("ARCHWALK_STRESS_SCALE", "1")))
W, H = 96, 64
pytestmark = pytest.mark.stress



def _wall_depths(ctx, distance_m: float, origin, reversed_z: bool):
    """Depth AOV of a head-on wall ``distance_m`` ahead (it fills the view), eye at ``origin``;
    returns (depth image, id image, near plane used)."""
    half = 2.0 * distance_m                     # wider than the 60 degree view at that distance
    scene = scene_of([("wall", [quad((0.0, 0.0, -distance_m), (half, 0, 0), (0, half, 0), 0,
                                     uv=False)])],
                     [Material("grey", (0.5, 0.5, 0.5, 1))], origin=origin)
    r = Renderer(ctx, RenderOptions(ssao=False, shadows=False, fxaa=False, reversed_z=reversed_z))
    try:
        r.set_scene(scene)
        stats = r.render(Camera(position_m=np.asarray(origin, float)), (W, H), output="depth",
                         extra_outputs=("id",))
        return r.read_aov("depth"), r.read_aov("id"), stats.near_m
    finally:
        r.release()


DISTANCES = np.geomspace(0.3, 5000.0, 6 * SCALE)


@pytest.mark.parametrize("origin", [(0.0, 0.0, 0.0), (1e5, 50.0, -1e5), (1e6, 0.0, 1e6)])
def test_reversed_z_depth_across_the_range(ctx, origin):
    worst = []
    for d in DISTANCES:
        depth, ids, _ = _wall_depths(ctx, float(d), origin, True)
        assert np.all(ids > 0), f"wall at {d:.3g} m does not fill the view"
        rel = np.abs(depth.astype(np.float64) - d) / d
        worst.append(float(rel.max()))
    assert max(worst) < 1e-6, dict(zip(np.round(DISTANCES, 3).tolist(), worst))


@pytest.mark.parametrize("origin", [(0.0, 0.0, 0.0), (1e6, 0.0, 1e6)])
def test_standard_depth_across_the_range(ctx, origin):
    worst = {}
    for d in DISTANCES:
        depth, ids, near = _wall_depths(ctx, float(d), origin, False)
        assert np.all(ids > 0)
        step = d * d / (near * 2.0 ** 24)           # one 24-bit depth step at distance d
        worst[float(d)] = float(np.abs(depth.astype(np.float64) - d).max() / (step + 1e-6 * d))
    assert max(worst.values()) < 4.0, worst        # in steps

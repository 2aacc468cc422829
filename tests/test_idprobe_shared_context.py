"""The ID probe shares the viewer's GL context with the renderer: whatever state a frame leaves
behind (reversed-Z depth test, culling, blending), the probe must still see what is in front."""

from __future__ import annotations

import pytest

from archwalk.loaders import load_scene
from archwalk.probe.idprobe import IdProbe
from archwalk.render.options import RenderOptions
from archwalk.render.renderer import Renderer
from archwalk.views import default_exterior_camera



def test_probe_sees_the_same_object_before_and_after_a_rendered_frame(ctx, repo_root):
    scene = load_scene(str(repo_root / "assets" / "house.glb"))
    camera = default_exterior_camera(scene)
    probe = IdProbe(ctx, scene)
    renderer = Renderer(ctx, RenderOptions())
    try:
        before = probe.pick(camera)
        assert before is not None
        renderer.set_scene(scene)
        stats = renderer.render(camera, (160, 120))
        assert stats.reversed_z or not renderer.reversed_z_available
        after = probe.pick(camera)
        assert after is not None and after[0] == before[0]
        assert after[1] == pytest.approx(before[1], abs=1e-4)
    finally:
        renderer.release()
        probe.release()

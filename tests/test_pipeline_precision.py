"""Precision of the depth scheme: world positions reconstructed from the depth buffer (the
inc_depth.glsl helpers SSAO and motion blur use, via debug_reconstruct.frag.glsl) are within
1 mm of the geometry at 10 m and within 1 cm at 100 m — at the origin and 1e6 m from it — and
the CPU builds view and projection in float64, relative to the camera.

The surfaces: a head-on wall (every pixel at the same view depth) and a floor seen at a
grazing angle (depth changes along the image), each at 10 m and at 100 m."""

from __future__ import annotations

import numpy as np
import pytest

import imgcheck
from imgcheck import quad, scene_of
from archwalk.camera import Camera
from archwalk.render.frame import Frame
from archwalk.render.gldebug import default_framebuffer, release_framebuffer
from archwalk.render.options import RenderOptions
from archwalk.render.passes.base import FullscreenProgram
from archwalk.render.renderer import Renderer
from archwalk.scene import Material

W, H = 96, 64
TOLERANCE_M = {10.0: 1e-3, 100.0: 1e-2}



def reconstruct(ctx, scene, camera, reversed_z=True):
    """(scene-frame position per pixel (H, W, 3) float64, id image) from the depth buffer."""
    r = Renderer(ctx, RenderOptions(ssao=False, shadows=False, fxaa=False, reversed_z=reversed_z))
    default_framebuffer(ctx)          # made while a live framebuffer is bound
    program = FullscreenProgram(ctx, "debug_reconstruct.frag.glsl")
    target = ctx.texture((W, H), 4, dtype="f4")
    fbo = ctx.framebuffer([target])
    try:
        r.set_scene(scene)
        r.render(camera, (W, H), output="depth", extra_outputs=("id",))
        near, far = r.near_far(camera)
        frame = Frame.build((W, H), camera, r.gpu_scene, r.options, r.reversed_z_available
                            and reversed_z, near, far)
        assert frame.view_rel.dtype == np.float64 and frame.proj.dtype == np.float64
        program.draw(fbo, {"u_depth": r.graph.texture("depth")}, frame.common_uniforms())
        out = np.frombuffer(target.read(), np.float32).reshape(H, W, 4)[::-1]
        ids = r.read_aov("id")
        eye_scene = np.asarray(camera.position_m, np.float64) - np.asarray(scene.origin_m)
        return out[..., :3].astype(np.float64) + eye_scene, ids
    finally:
        # with the default framebuffer bound: a deleted binding is an error in ARCHWALK_DEBUG
        release_framebuffer(ctx, fbo, default_framebuffer(ctx))
        target.release()
        program.release()
        r.release()


@pytest.mark.parametrize("origin", [(0.0, 0.0, 0.0), (1.0e6, 30.0, -1.0e6)])
@pytest.mark.parametrize("distance_m", [10.0, 100.0])
def test_head_on_wall_positions_from_depth(ctx, origin, distance_m):
    origin = np.asarray(origin)
    half = 2.0 * distance_m                     # fills the 60 degree view
    scene = scene_of([("wall", [quad((0.0, 0.0, -distance_m), (half, 0, 0), (0, half, 0), 0,
                                     uv=False)])],
                     [Material("grey", (0.5, 0.5, 0.5, 1))], origin=origin)
    camera = Camera(position_m=origin + [0.0, 0.0, 0.0])
    point, ids = reconstruct(ctx, scene, camera)
    assert np.all(ids == 1)
    # x and y too: the whole position, not only the depth
    u = (np.arange(W) + 0.5) / W * 2 - 1
    v = 1 - (np.arange(H) + 0.5) / H * 2
    tan_y = np.tan(np.radians(camera.fov_y_deg / 2))
    expect = np.zeros((H, W, 3))
    expect[..., 0] = u[None, :] * tan_y * W / H * distance_m
    expect[..., 1] = v[:, None] * tan_y * distance_m
    expect[..., 2] = -distance_m
    err = np.linalg.norm(point - expect, axis=-1)
    imgcheck.assert_close(err, 0.0, TOLERANCE_M[distance_m],
                          f"precision_wall_{distance_m:g}m_{origin[0]:g}")


@pytest.mark.parametrize("origin", [(0.0, 0.0, 0.0), (1.0e6, 30.0, -1.0e6)])
@pytest.mark.parametrize("distance_m", [10.0, 100.0])
def test_grazing_floor_positions_from_depth(ctx, origin, distance_m):
    """A floor 1.7 m below the eye, looked at around ``distance_m`` ahead: the reconstructed
    points lie on the floor plane (height error) within the tolerance for their distance."""
    origin = np.asarray(origin)
    scene = scene_of([("floor", [quad((0.0, 0.0, -distance_m), (4.0 * distance_m, 0, 0),
                                      (0, 0, -4.0 * distance_m), 0, uv=False)])],
                     [Material("grey", (0.5, 0.5, 0.5, 1))], origin=origin)
    pitch = -np.degrees(np.arctan2(1.7, distance_m))     # the image centre hits the floor there
    camera = Camera(position_m=origin + [0.0, 1.7, 0.0], pitch_deg=float(pitch))
    point, ids = reconstruct(ctx, scene, camera)
    dist = np.linalg.norm(point - [0.0, 1.7, 0.0], axis=-1)
    near = (ids == 1) & (dist <= distance_m * 1.05)      # pixels up to about that distance
    assert near.sum() > W * H // 4
    imgcheck.assert_close(point[..., 1], 0.0, TOLERANCE_M[distance_m],
                          f"precision_floor_{distance_m:g}m_{origin[0]:g}", mask=near)

"""AOVs, picking, depth precision (reversed-Z and standard), large coordinates, culling."""

from __future__ import annotations

import math

import numpy as np
import pytest

import imgcheck
from imgcheck import quad, scene_of
from archwalk.camera import Camera
from archwalk.render.options import RenderOptions
from archwalk.render.renderer import Renderer
from archwalk.render.surface import OffscreenSurface
from archwalk.scene import Material

W, H = 160, 120
MATERIALS = [Material("ground", (0.3, 0.3, 0.3, 1)), Material("red", (0.8, 0.1, 0.1, 1)),
             Material("blue", (0.1, 0.1, 0.8, 1))]



def street(origin=(0.0, 0.0, 0.0)):
    """ground (id 1), a red wall 10 m north of the origin (id 2), a blue box-side behind the
    camera (id 3)."""
    return scene_of([
        ("ground", [quad((0, 0, 0), (300, 0, 0), (0, 0, -300), 0, uv=False)]),
        ("red wall", [quad((0, 2, -10), (3, 0, 0), (0, 2, 0), 1, uv=False)]),
        ("blue behind", [quad((0, 2, 10), (-3, 0, 0), (0, 2, 0), 2, uv=False)]),
    ], MATERIALS, origin=origin)


def renderer(ctx, scene, **opts):
    r = Renderer(ctx, RenderOptions(**opts))
    r.set_scene(scene)
    return r


@pytest.mark.parametrize("reversed_z", [True, False])
def test_depth_id_and_picking_on_a_head_on_wall(ctx, reversed_z):
    r = renderer(ctx, street(), reversed_z=reversed_z)
    try:
        if reversed_z:
            assert r.reversed_z_available, "llvmpipe has GL 4.5: glClipControl must be found"
        stats = r.render(Camera(position_m=[0, 2, 0]), (W, H))
        assert stats.reversed_z == reversed_z
        depth = r.read_aov("depth")
        ids = r.read_aov("id")
        assert depth.shape == (H, W) and depth.dtype == np.float32
        # the wall's centre is straight ahead: distance along the view axis = 10 m exactly
        centre = depth[H // 2 - 1: H // 2 + 1, W // 2 - 1: W // 2 + 1]
        imgcheck.assert_close(centre, 10.0, 1e-3, f"depth_centre_rz{reversed_z}")
        # the whole wall is a plane at view-axis distance 10 (not the ray length)
        imgcheck.assert_close(depth, 10.0, 2e-3, f"depth_wall_rz{reversed_z}", mask=ids == 2)
        assert ids[H // 2, W // 2] == 2 and ids.dtype == np.uint32
        assert ids[2, 2] == 0 and np.isinf(depth[2, 2])          # sky
        assert ids[H - 2, W // 2] == 1                           # ground
        # ground at row y: distance along the axis = eye height / tan(angle below the axis)
        y = H - 5
        ndc = 1.0 - 2.0 * (y + 0.5) / H
        expected = 2.0 / (-ndc * math.tan(math.radians(30)))
        assert abs(depth[y, 3] - expected) < 1e-3 * expected
        assert r.object_at(W // 2, H // 2) == 1
        assert r.object_at(2, 2) is None
        assert r.object_at(W // 2, H - 2) == 0
        assert r.object_at(W, 0) is None
    finally:
        r.release()


def test_reversed_z_keeps_far_depth_precise(ctx):
    # a wall 2 km away: reversed-Z float depth keeps the distance to ~1e-5 relative;
    # the standard 24-bit path cannot (error grows with distance squared) - documented.
    far_wall = scene_of([("far", [quad((0, 0, -2000), (3000, 0, 0), (0, 3000, 0), 1, uv=False)])],
                        MATERIALS)
    r = renderer(ctx, far_wall)
    try:
        r.render(Camera(position_m=[0, 0, 0]), (W, H))
        d = r.read_aov("depth")[H // 2, W // 2]
        assert abs(d - 2000.0) < 0.05, d
    finally:
        r.release()


def test_aov_formats_and_normals(ctx):
    r = renderer(ctx, street())
    try:
        r.render(Camera(position_m=[0, 2, 0], pitch_deg=-10), (W, H))
        beauty, albedo, normal = r.read_aov("beauty"), r.read_aov("albedo"), r.read_aov("normal")
        ids = r.read_aov("id")
        assert beauty.shape == (H, W, 3) and beauty.dtype == np.uint8
        assert albedo.shape == (H, W, 3) and albedo.dtype == np.uint8
        assert normal.shape == (H, W, 3) and normal.dtype == np.float32
        imgcheck.assert_close(normal, [0, 0, 1], 1e-3, "normal_wall", mask=ids == 2)
        imgcheck.assert_close(normal, [0, 1, 0], 1e-3, "normal_ground", mask=ids == 1)
        imgcheck.assert_close(normal, 0.0, 0.0, "normal_sky", mask=ids == 0)
        red = imgcheck.srgb_encode([0.8, 0.1, 0.1]) * 255
        imgcheck.assert_close(albedo, red, 1.0, "albedo_wall", mask=ids == 2)
        # rows top-first: sky at the top, ground at the bottom
        assert ids[0].max() == 0 and np.all(ids[-1] == 1)
    finally:
        r.release()


def test_far_from_the_origin_renders_the_same(ctx):
    offset = np.array([1.0e6, 35.0, -2.0e6])
    eye = np.array([0.3, 1.7, 2.0])
    images = []
    for origin in (np.zeros(3), offset):
        r = renderer(ctx, street(origin=origin))
        try:
            cam = Camera(position_m=origin + eye, yaw_deg=8.0, pitch_deg=-3.0)
            r.render(cam, (W, H))
            images.append((r.read_aov("beauty"), r.read_aov("depth"), r.read_aov("id")))
        finally:
            r.release()
    (b0, d0, i0), (b1, d1, i1) = images
    imgcheck.assert_close(b1, b0, 1, "offset_1e6_beauty")
    assert np.count_nonzero(i1 != i0) == 0
    finite = np.isfinite(d0)
    assert np.array_equal(finite, np.isfinite(d1))
    imgcheck.assert_close(d1[finite], d0[finite], 1e-3, "offset_1e6_depth")


def test_frustum_culling_drops_the_object_behind(ctx):
    cam = Camera(position_m=[0, 2, 0])
    r = renderer(ctx, street())
    try:
        stats = r.render(cam, (W, H))
        culled_img = r.read_aov("beauty")
        assert stats.objects_culled == 1         # "blue behind" is behind the camera
        assert stats.objects_visible == 2
        assert stats.draw_calls == 2 and stats.triangles == 4
    finally:
        r.release()
    r = renderer(ctx, street(), frustum_culling=False)
    try:
        stats = r.render(cam, (W, H))
        assert stats.objects_culled == 0 and stats.draw_calls == 3
        imgcheck.assert_close(r.read_aov("beauty"), culled_img, 0, "culling_same_image")
        # turning round, the blue one is seen and the red one is culled
    finally:
        r.release()
    r = renderer(ctx, street())
    try:
        stats = r.render(Camera(position_m=[0, 2, 0], yaw_deg=180), (W, H))
        assert stats.objects_culled == 1 and r.object_at(W // 2, H // 2) == 2
    finally:
        r.release()


def test_stats_present_and_outputs(ctx):
    r = renderer(ctx, street())
    surface = OffscreenSurface(ctx, W // 2, H // 2)
    try:
        stats = r.render(Camera(position_m=[0, 2, 0]), (W, H), profile=True)
        assert stats.passes_run == ["shadow_map", "gbuffer", "ssao", "ssao_blur", "lighting",
                                    "fxaa"]
        # no glass in the scene, motion blur off by default
        # the full-size AO exists only for the AO AOV (lighting upsamples the half-size AO);
        # the tone map is done by the lighting pass (so nothing reads "hdr"), and with no
        # glass in the scene the glass pass has nothing to draw; a still (no frame time)
        # keeps the fixed exposure under the default auto-exposure mode "window"; no baked
        # bounce light was set
        assert stats.passes_skipped == {"ao_upsample": "output not needed",
                                        "gi_irradiance": "no baked grid",
                                        "glass": "nothing to do this frame",
                                        "auto_exposure": "fixed exposure for a still",
                                        "tonemap": "folded into lighting",
                                        "motion_blur": "disabled"}
        assert set(stats.pass_ms) == set(stats.passes_run) and "ctx.finish()" in stats.timing_method
        beauty = r.read_aov("beauty")
        r.present(surface.framebuffer())
        shown = surface.read_rgb()
        # half size: each presented pixel is the average of a 2x2 block (linear filtering)
        blocks = beauty.reshape(H // 2, 2, W // 2, 2, 3).astype(float).mean(axis=(1, 3))
        imgcheck.assert_close(shown, blocks, 1.0, "present_half")
        # a depth-only frame runs just the G-buffer; asking for beauty afterwards re-renders
        stats = r.render(Camera(position_m=[0, 2, 0]), (W, H), output="depth")
        assert stats.passes_run == ["gbuffer"]
        assert set(stats.passes_skipped) == {"shadow_map", "ssao", "ssao_blur", "ao_upsample",
                                             "gi_irradiance", "lighting", "glass",
                                             "auto_exposure", "tonemap", "fxaa", "motion_blur"}
        assert set(stats.passes_skipped.values()) == {"output not needed"}
        imgcheck.assert_close(r.read_aov("beauty"), beauty, 0, "beauty_after_depth")
        with pytest.raises(ValueError):
            r.render(Camera(), (0, 10))
        with pytest.raises(ValueError):
            r.read_aov("shadow")
    finally:
        surface.release()
        r.release()


def test_resize_and_empty_scene(ctx):
    r = Renderer(ctx, RenderOptions())
    try:
        r.render(Camera(), (64, 48))                    # no scene: all sky
        assert np.all(r.read_aov("id") == 0)
        r.set_scene(street())
        for size in ((W, H), (90, 70), (W, H)):
            r.render(Camera(position_m=[0, 2, 0]), size)
            ids = r.read_aov("id")
            assert ids.shape == (size[1], size[0])
            assert ids[size[1] // 2, size[0] // 2] == 2
    finally:
        r.release()


@pytest.mark.parametrize("reversed_z", [True, False])
def test_glsl_depth_helpers_reconstruct_world_positions(ctx, reversed_z):
    """inc_depth.glsl's linear_depth / world_offset (what SSAO and motion blur will use) give the
    eye -> surface offset of the known geometry, in both depth conventions."""
    from archwalk.render.frame import Frame
    from archwalk.render.passes.base import FullscreenProgram

    origin = np.array([5.0e5, 0.0, -3.0e6])
    r = renderer(ctx, street(origin=origin), reversed_z=reversed_z)
    program = FullscreenProgram(ctx, "debug_reconstruct.frag.glsl")
    target = ctx.texture((W, H), 4, dtype="f4")
    fbo = ctx.framebuffer([target])
    try:
        eye = origin + np.array([0.5, 2.0, 1.0])
        cam = Camera(position_m=eye, yaw_deg=20.0, pitch_deg=-12.0)
        r.render(cam, (W, H), output="depth")
        near, far = r.near_far(cam)
        frame = Frame.build((W, H), cam, r.gpu_scene, r.options, reversed_z, near, far)
        program.draw(fbo, {"u_depth": r.graph.texture("depth")}, frame.common_uniforms())
        out = np.frombuffer(target.read(), np.float32).reshape(H, W, 4)[::-1]
        ids = r.read_aov("id")
        depth = r.read_aov("depth")
        point = out[..., :3] + (eye - origin)          # scene-frame position of each pixel
        # (24-bit standard depth loses ~mm per pixel beyond ~25 m: keep to the near ground)
        ground, wall = (ids == 1) & (depth < 25.0), ids == 2
        assert ground.sum() > 100 and wall.sum() > 100
        imgcheck.assert_close(point[..., 1], 0.0, 2e-3, f"reconstruct_ground_rz{reversed_z}", mask=ground)
        imgcheck.assert_close(point[..., 2], -10.0, 2e-3, f"reconstruct_wall_rz{reversed_z}", mask=wall)
        finite = np.isfinite(depth)
        # float32 in GLSL vs float64 on the CPU: the standard formula cancels at range
        relative = np.where(finite, out[..., 3] / np.where(finite, depth, 1.0), 1.0)
        imgcheck.assert_close(relative, 1.0, 2e-5 if reversed_z else 2e-3,
                              f"reconstruct_linear_rz{reversed_z}", mask=finite)
        assert np.all(out[~finite, 3] == -1.0)
    finally:
        from archwalk.render.gldebug import default_framebuffer, release_framebuffer

        release_framebuffer(ctx, fbo, default_framebuffer(ctx))   # it is the bound one
        target.release()
        program.release()
        r.release()


def test_switching_depth_convention_on_a_live_renderer(ctx):
    r = renderer(ctx, street())
    try:
        for reversed_z in (True, False, True):
            r.options.reversed_z = reversed_z
            stats = r.render(Camera(position_m=[0, 2, 0]), (W, H))
            assert stats.reversed_z == reversed_z
            assert abs(r.read_aov("depth")[H // 2, W // 2] - 10.0) < 1e-3
    finally:
        r.release()

"""Skipping work a frame does not need, as the statistics show it: no texture sampled when no
material has one, the tone map folded into lighting, glass or not (``fold_tonemap``),
FXAA folded into motion blur when both run, and the G-buffer's opaque draws ordered front to
back (early depth rejects hidden fragments).  And work skipped by a depth test inside a pass:
lighting shades sky and surfaces in two depth-tested draws, FXAA runs in full only where its
edge mark is set; both give exactly the image of one draw."""

from __future__ import annotations

import numpy as np
import pytest

import imgcheck
from imgcheck import quad, scene_of
from archwalk.camera import Camera
from archwalk.render.options import RenderOptions
from archwalk.render.renderer import Renderer
from archwalk.scene import AlphaMode, Material, Texture

W, H = 160, 120
GLASS = Material("glass", (0.6, 0.8, 0.9, 0.3), alpha_mode=AlphaMode.BLEND, double_sided=True)



def room(textured: bool = False, glass: bool = False):
    """A floor and two walls at 6 and 9 m (the far one half hidden), optionally a poster
    texture on the near wall and a glass pane in front."""
    rgba = np.zeros((8, 8, 4), np.uint8)
    rgba[..., 3] = 255
    rgba[::2, ::2, 0] = 255
    materials = [Material("grey", (0.6, 0.6, 0.6, 1)), Material("red", (0.8, 0.2, 0.2, 1)),
                 Material("poster", (1, 1, 1, 1), base_color_texture=Texture("t", rgba)
                          if textured else None), GLASS]
    objects = [("floor", [quad((0, 0, -6), (8, 0, 0), (0, 0, -8), 0, uv=False)]),
               ("far", [quad((0, 2, -9), (8, 0, 0), (0, 2, 0), 1, uv=False)]),
               ("near", [quad((-2, 2, -6), (2, 0, 0), (0, 2, 0), 2)])]
    if glass:
        objects.append(("pane", [quad((1, 1.5, -3), (1, 0, 0), (0, 1, 0), 3, uv=False)]))
    return scene_of(objects, materials)


def render(ctx, scene, **options):
    r = Renderer(ctx, RenderOptions(**options))
    try:
        r.set_scene(scene)
        stats = r.render(Camera(position_m=[0, 1.6, 0], pitch_deg=-10.0), (W, H))
        return stats, r.read_aov("beauty").astype(np.int32), list(r._last_order)
    finally:
        r.release()


@pytest.fixture(autouse=True)
def record_order(monkeypatch):
    """Keep the opaque draw order of each frame on the renderer (as object names' indices)."""
    original = Renderer._cull

    def cull(self, frame):
        out = original(self, frame)
        self._last_order = [d.object_index for d in frame.opaque_draws]
        return out

    monkeypatch.setattr(Renderer, "_cull", cull)


def test_no_texture_no_sampling_and_a_texture_is_counted(ctx):
    plain, _, _ = render(ctx, room(textured=False))
    assert plain.textured_draw_calls == 0 and plain.draw_calls == 3
    textured, _, _ = render(ctx, room(textured=True))
    assert textured.textured_draw_calls == 1 and textured.draw_calls == 3


def test_tone_map_folds_into_lighting(ctx):
    separate, img_separate, _ = render(ctx, room(), fold_tonemap=False)
    folded, img_folded, _ = render(ctx, room())       # fold_tonemap is the default
    assert "tonemap" in separate.passes_run and "tonemap" not in folded.passes_run
    assert folded.passes_skipped["tonemap"] == "folded into lighting"
    # the same image: the HDR target's half-float rounding is all that differs (before FXAA)
    no_aa, img_a, _ = render(ctx, room(), fold_tonemap=False, fxaa=False)
    _, img_b, _ = render(ctx, room(), fold_tonemap=True, fxaa=False)
    imgcheck.assert_close(img_b, img_a, 1, "fold_tonemap_no_fxaa")
    assert np.mean(np.abs(img_folded - img_separate)) < 0.05
    # glass is composited by the lighting pass itself (over its HDR value, before the tone
    # map), so with glass in view the tone map folds as well, to the same image
    glass, img_glass, _ = render(ctx, room(glass=True), fold_tonemap=True, fxaa=False)
    assert "glass" in glass.passes_run and "tonemap" not in glass.passes_run
    separate, img_glass_separate, _ = render(ctx, room(glass=True), fold_tonemap=False, fxaa=False)
    assert "tonemap" in separate.passes_run
    imgcheck.assert_close(img_glass, img_glass_separate, 1, "fold_tonemap_glass")


def _moving_frame(ctx, turn_deg=0.2, with_plan=False, **options):
    """A frame whose camera turned ``turn_deg`` since the last: motion blur has work."""
    r = Renderer(ctx, RenderOptions(motion_blur=True, **options))
    try:
        r.set_scene(room())
        blur = r.pass_named("motion_blur")
        blur.previous_camera = Camera(position_m=[0, 1.6, 0], pitch_deg=-10.0, yaw_deg=turn_deg)
        stats = r.render(Camera(position_m=[0, 1.6, 0], pitch_deg=-10.0), (W, H))
        out = stats, r.read_aov("beauty").astype(np.int32)
        return (*out, blur.fxaa_compiled_in) if with_plan else out
    finally:
        r.release()


def test_motion_blur_does_fxaa_on_the_pixels_that_do_not_move(ctx):
    stats, _ = _moving_frame(ctx)
    assert [p for p in stats.passes_run if p not in ("shadow_map", "gbuffer", "ssao",
                                                     "ssao_blur")] == ["lighting", "motion_blur"]
    assert stats.passes_skipped["fxaa"] == "folded into motion_blur"
    assert stats.passes_skipped["tonemap"] == "folded into lighting"
    # with the blur clamped under half a pixel no pixel moves: the image is FXAA's, exactly
    _, still = _moving_frame(ctx, motion_blur_max_px=0.4)
    _, fxaa_only, _ = render(ctx, room())
    imgcheck.assert_close(still, fxaa_only, 0, "motion_blur_fxaa_still")
    # and without FXAA the still pixels are the plain tone-mapped image
    _, still_plain = _moving_frame(ctx, motion_blur_max_px=0.4, fxaa=False)
    _, plain, _ = render(ctx, room(), fxaa=False)
    imgcheck.assert_close(still_plain, plain, 0, "motion_blur_plain_still")


def test_a_turn_that_moves_every_pixel_leaves_fxaa_out(ctx):
    # 0.2 degrees at 160 px: a third of a pixel, so the FXAA'd still pixels are compiled in
    assert _moving_frame(ctx, with_plan=True)[2]
    # 3 degrees: every pixel moves 2.7-4 px, none keeps FXAA, so FXAA's code is left out, and
    # the image is the motion blur of the un-anti-aliased image, exactly
    stats, img, with_fxaa = _moving_frame(ctx, turn_deg=3.0, with_plan=True)
    assert not with_fxaa and stats.passes_skipped["fxaa"] == "folded into motion_blur"
    _, plain_blur, _ = _moving_frame(ctx, turn_deg=3.0, with_plan=True, fxaa=False)
    imgcheck.assert_close(img, plain_blur, 0, "motion_blur_turn_no_fxaa")


def test_opaque_draws_go_front_to_back(ctx):
    _, _, order = render(ctx, room())
    # floor (nearest point under the eye), near wall (6 m), far wall (9 m)
    assert order == [0, 2, 1]


def _split_and_single(ctx, scene, camera, reversed_z, **options):
    images = []
    for split in (True, False):
        r = Renderer(ctx, RenderOptions(reversed_z=reversed_z, **options))
        try:
            r.set_scene(scene)
            r.pass_named("lighting").split_sky = split
            r.pass_named("fxaa").split_edges = split
            r.render(camera, (W, H))
            images.append(r.read_aov("beauty").astype(np.int32))
            if split:
                mark = np.frombuffer(r.graph.texture("fxaa_edges").read(), np.float32)
                mark = mark.reshape(H, W)[::-1]
                sky = np.isinf(r.read_aov("depth"))
        finally:
            r.release()
    return images[0], images[1], mark, sky


@pytest.mark.parametrize("reversed_z", [True, False])
def test_depth_tested_draws_give_the_one_draw_image(ctx, reversed_z):
    # looking a little up: sky above the walls' tops, surfaces below, edges between
    camera = Camera(position_m=[4, 1.6, 1], pitch_deg=8.0, yaw_deg=10.0)
    split, single, mark, sky = _split_and_single(ctx, room(textured=True), camera, reversed_z)
    assert 0.1 < sky.mean() < 0.9, sky.mean()
    imgcheck.assert_close(split, single, 0, f"split_draws_rz{int(reversed_z)}")
    assert set(np.unique(mark)) == {0.0, 1.0}
    # the mark is FXAA's own step 1: every pixel that FXAA changed is marked, and only a
    # minority of the frame is
    _, no_aa, _, _ = _split_and_single(ctx, room(textured=True), camera, reversed_z, fxaa=False)
    changed = np.any(single != no_aa, axis=-1)
    assert changed.any() and np.all(mark[changed] == 1.0)
    assert 0.0 < mark.mean() < 0.3, mark.mean()


@pytest.mark.parametrize("half_res", [True, False])
def test_ssao_sky_mask_marks_the_surfaces_ssao_sees(ctx, half_res):
    """SSAO and its blur run depth-tested against a mark of the pixels that see a surface;
    the mark matches the depth buffer at SSAO's own resolution, and the sky's AO is 1."""
    camera = Camera(position_m=[4, 1.6, 1], pitch_deg=8.0, yaw_deg=10.0)
    r = Renderer(ctx, RenderOptions(ssao_half_res=half_res))
    try:
        r.set_scene(room())
        r.render(camera, (W, H))
        step = 2 if half_res else 1
        mark = r.graph.texture("ao_sky_mask")
        mw, mh = mark.size
        mark = np.frombuffer(mark.read(), np.float32).reshape(mh, mw)[::-1]
        sky = np.isinf(r.read_aov("depth"))
        ao = r.read_aov("ao")
    finally:
        r.release()
    # SSAO's pixel q stands for the full-size texel step * q (rows counted from the bottom)
    seen = sky[::-1][::step, ::step][:mh, :mw][::-1]
    assert 0.1 < seen.mean() < 0.9
    np.testing.assert_array_equal(mark == 0.0, seen)
    assert np.all(ao[sky] == 1.0)

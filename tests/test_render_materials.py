"""Textures (orientation, sRGB), alpha MASK cut-outs, BLEND glass, single/double-sided faces."""

from __future__ import annotations

import numpy as np
import pytest

import imgcheck
from imgcheck import quad, scene_of
from archwalk.camera import Camera
from archwalk.render.frame import sun_direction
from archwalk.render.options import RenderOptions
from archwalk.render.renderer import Renderer
from archwalk.scene import AlphaMode, Material, Texture

W, H = 160, 120
# 4x4 cells, each a distinct colour: cell (row, col) -> (40 + 50 col, 40 + 50 row, 200 or 160);
# each cell is 4x4 identical texels so that bilinear filtering is exact inside it.
CHECKER = np.zeros((4, 4, 4), np.uint8)
for _row in range(4):
    for _col in range(4):
        CHECKER[_row, _col] = (40 + 50 * _col, 40 + 50 * _row, 200 - 40 * ((_row + _col) % 2), 255)



def render(ctx, scene, camera, aovs=("beauty", "albedo", "id", "normal"), **opts):
    r = Renderer(ctx, RenderOptions(**opts))
    try:
        r.set_scene(scene)
        stats = r.render(camera, (W, H))
        return {name: r.read_aov(name) for name in aovs}, stats
    finally:
        r.release()


def test_textured_quad_shows_the_texture_the_right_way_up(ctx):
    tex = Texture("checker", np.repeat(np.repeat(CHECKER, 4, axis=0), 4, axis=1))
    # a 4 m x 4 m quad 5 m ahead fills the middle of the view
    scene = scene_of([("poster", [quad((0, 0, -5), (2, 0, 0), (0, 2, 0), 0)])],
                     [Material("poster", (1, 1, 1, 1), base_color_texture=tex)])
    out, _ = render(ctx, scene, Camera(position_m=[0, 0, 0]))
    ids, albedo = out["id"], out["albedo"]
    rows, cols = np.nonzero(ids == 1)
    top, bottom, left, right = rows.min(), rows.max() + 1, cols.min(), cols.max() + 1
    # the quad spans +-2 m at 5 m: +-0.4 of the distance; the view's half height is tan 30 = 0.577
    expected_half = 0.4 / np.tan(np.radians(30)) * H / 2
    assert abs((bottom - top) - 2 * expected_half) <= 2
    for r_ in range(4):
        for c_ in range(4):
            y = int(top + (r_ + 0.5) * (bottom - top) / 4)
            x = int(left + (c_ + 0.5) * (right - left) / 4)
            # albedo = sRGB-encoded texel (texture decoded by the sampler, re-encoded): exact
            imgcheck.assert_close(albedo[y, x].astype(int), CHECKER[r_, c_, :3].astype(int), 1,
                                  f"texel_{r_}_{c_}")
    # and the lit image is the lit texel colour
    sun = sun_direction(135, 40)
    texel = imgcheck.srgb_decode(CHECKER[0, 0, :3] / 255.0)
    expected = imgcheck.to_display(imgcheck.shade(imgcheck.gbuffer_albedo(texel), [0, 0, 1.0], sun))
    y, x = int(top + 0.5 * (bottom - top) / 4), int(left + 0.5 * (right - left) / 4)
    imgcheck.assert_close(out["beauty"][y, x], expected, 2.0, "texel_lit")


def test_untextured_material_on_a_primitive_with_uvs_ignores_them(ctx):
    scene = scene_of([("plain", [quad((0, 0, -5), (20, 0, 0), (0, 20, 0), 0)])],
                     [Material("plain", (0.5, 0.25, 0.1, 1))])
    out, _ = render(ctx, scene, Camera(position_m=[0, 0, 0]))
    # 1 level: the GPU's sRGB encoder may round differently (llvmpipe stores 187.52 as 187)
    imgcheck.assert_close(out["albedo"], imgcheck.srgb_encode([0.5, 0.25, 0.1]) * 255, 1.0,
                          "untextured")


def test_alpha_mask_cut_out_is_see_through(ctx):
    # a texture whose left half is transparent, in front of a blue backdrop
    rgba = np.full((8, 8, 4), 255, np.uint8)
    rgba[:, :4, 3] = 0
    rgba[..., :3] = (200, 180, 60)
    leaf = Material("leaf", (1, 1, 1, 1), base_color_texture=Texture("cut", rgba),
                    alpha_mode=AlphaMode.MASK, alpha_cutoff=0.5)
    scene = scene_of([
        ("cutout", [quad((0, 0, -5), (2, 0, 0), (0, 2, 0), 0)]),
        ("backdrop", [quad((0, 0, -8), (20, 0, 0), (0, 20, 0), 1, uv=False)]),
    ], [leaf, Material("blue", (0.1, 0.1, 0.8, 1))])
    out, _ = render(ctx, scene, Camera(position_m=[0, 0, 0]))
    ids = out["id"]
    rows, cols = np.nonzero(ids == 1)
    assert len(rows), "the opaque half is missing"
    # the quad spans x in +-2 m at 5 m; its left half (x < 0) must show the backdrop
    half = 0.4 / np.tan(np.radians(30)) * H / 2
    y = H // 2
    left_x = int(W / 2 - half * 0.5)
    right_x = int(W / 2 + half * 0.5)
    assert ids[y, left_x] == 2, "the transparent half is not see-through"
    assert ids[y, right_x] == 1
    assert cols.min() >= W // 2 - 1                # nothing of the cut-out left of the middle
    # the same material as OPAQUE covers both halves (alpha ignored)
    leaf.alpha_mode = AlphaMode.OPAQUE
    out, _ = render(ctx, scene, Camera(position_m=[0, 0, 0]))
    assert out["id"][y, left_x] == 1


def test_blend_glass_in_front_of_a_red_wall_mixes(ctx):
    red = np.array([0.8, 0.05, 0.05])
    glass_rgb, alpha = np.array([0.1, 0.3, 0.6]), 0.4
    scene = scene_of([
        ("wall", [quad((0, 0, -10), (30, 0, 0), (0, 30, 0), 0, uv=False)]),
        ("pane", [quad((0, 0, -5), (1, 0, 0), (0, 1, 0), 1, uv=False)]),
    ], [Material("red", (*red, 1)),
        Material("glass", (*glass_rgb, alpha), alpha_mode=AlphaMode.BLEND, double_sided=True)])
    cam = Camera(position_m=[0, 0, 0])
    out, stats = render(ctx, scene, cam, sun_azimuth_deg=180, sun_elevation_deg=30)
    assert "glass" in stats.passes_run
    sun = sun_direction(180, 30)
    n = np.array([0, 0, 1.0])
    wall_hdr = imgcheck.shade(imgcheck.gbuffer_albedo(red), n, sun)
    glass_hdr = imgcheck.shade(glass_rgb, n, sun)
    mixed = alpha * glass_hdr + (1 - alpha) * wall_hdr
    c = out["beauty"][H // 2, W // 2]
    imgcheck.assert_close(c, imgcheck.to_display(mixed), 2.0, "glass_mix")
    imgcheck.assert_close(out["beauty"][5, 5], imgcheck.to_display(wall_hdr), 1.5, "wall_beside_glass")
    # glass writes neither depth nor id: the wall is what the AOVs see through it
    assert out["id"][H // 2, W // 2] == 1
    # a glass pane *behind* the wall is hidden by the depth test
    scene.objects[1].primitives[0].positions[:, 2] = -12.0
    out, stats = render(ctx, scene, cam, sun_azimuth_deg=180, sun_elevation_deg=30)
    imgcheck.assert_close(out["beauty"][H // 2, W // 2], imgcheck.to_display(wall_hdr), 1.5,
                          "glass_hidden")


def test_glass_panes_blend_back_to_front(ctx):
    # two panes, near one green, far one blue; the right order gives
    # a_near * green + (1 - a_near) * (a_far * blue + (1 - a_far) * wall)
    wall_rgb = np.array([0.5, 0.5, 0.5])
    near_rgb, far_rgb, a = np.array([0.1, 0.8, 0.1]), np.array([0.1, 0.1, 0.8]), 0.5
    scene = scene_of([
        ("near pane", [quad((0, 0, -4), (1, 0, 0), (0, 1, 0), 1, uv=False)]),
        ("wall", [quad((0, 0, -10), (30, 0, 0), (0, 30, 0), 0, uv=False)]),
        ("far pane", [quad((0, 0, -6), (1.5, 0, 0), (0, 1.5, 0), 2, uv=False)]),
    ], [Material("grey", (*wall_rgb, 1)),
        Material("g", (*near_rgb, a), alpha_mode=AlphaMode.BLEND),
        Material("b", (*far_rgb, a), alpha_mode=AlphaMode.BLEND)])
    out, _ = render(ctx, scene, Camera(position_m=[0, 0, 0]), sun_azimuth_deg=180,
                    sun_elevation_deg=30)
    sun, n = sun_direction(180, 30), np.array([0, 0, 1.0])
    wall = imgcheck.shade(imgcheck.gbuffer_albedo(wall_rgb), n, sun)
    expected = a * imgcheck.shade(near_rgb, n, sun) + (1 - a) * (a * imgcheck.shade(far_rgb, n, sun) + (1 - a) * wall)
    imgcheck.assert_close(out["beauty"][H // 2, W // 2], imgcheck.to_display(expected), 2.0, "glass_order")


def test_glass_in_front_of_the_sky(ctx):
    # the sky's pixels get the glass in front of them too: an opaque-alpha BLEND pane shows
    # its own colour (transmittance 0), a clear one the sky unchanged
    glass_rgb = np.array([0.1, 0.3, 0.6])
    images = {}
    for alpha, z in ((1.0, -5), (0.0, -5), ("behind the camera", 5)):
        scene = scene_of([("pane", [quad((0, 0, z), (1, 0, 0), (0, 1, 0), 0, uv=False)])],
                         [Material("glass", (*glass_rgb, 0.0 if z > 0 else alpha),
                                   alpha_mode=AlphaMode.BLEND, double_sided=True)])
        images[alpha], stats = render(ctx, scene, Camera(position_m=[0, 0, 0]), fxaa=False,
                                      aovs=("beauty", "depth"), sun_azimuth_deg=180,
                                      sun_elevation_deg=30)
        assert ("glass" in stats.passes_run) == (z < 0)
    sun, n = sun_direction(180, 30), np.array([0, 0, 1.0])
    centre = (H // 2, W // 2)
    assert np.isinf(images[1.0]["depth"][centre])           # nothing opaque behind the pane
    imgcheck.assert_close(images[1.0]["beauty"][centre],
                          imgcheck.to_display(imgcheck.shade(glass_rgb, n, sun)), 2.0, "glass_sky")
    imgcheck.assert_close(images[0.0]["beauty"], images["behind the camera"]["beauty"], 1.0,
                          "clear_glass_sky")


@pytest.mark.parametrize("double_sided", [False, True])
def test_back_faces_single_vs_double_sided(ctx, double_sided):
    # the quad's front faces away from the camera (+Z normal flipped to -Z)
    scene = scene_of([("sheet", [quad((0, 0, -5), (2, 0, 0), (0, 2, 0), 0, uv=False, flip=True)])],
                     [Material("sheet", (0.7, 0.7, 0.2, 1), double_sided=double_sided)])
    out, _ = render(ctx, scene, Camera(position_m=[0, 0, 0]))
    centre = out["id"][H // 2, W // 2]
    if double_sided:
        assert centre == 1, "double-sided back face was culled"
        # lit on the side that faces the viewer: the normal is flipped towards the camera
        imgcheck.assert_close(out["normal"][H // 2, W // 2], [0, 0, 1], 1e-3, "flipped_normal")
    else:
        assert centre == 0, "single-sided back face was drawn"


def test_textured_material_on_a_primitive_without_uvs_uses_its_base_colour(ctx):
    tex = Texture("checker", np.repeat(np.repeat(CHECKER, 4, axis=0), 4, axis=1))
    scene = scene_of([("a", [quad((-1, 0, -5), (1, 0, 0), (0, 1, 0), 0, uv=False)]),
                      ("b", [quad((1, 0, -5), (1, 0, 0), (0, 1, 0), 0, uv=False)])],
                     [Material("m", (0.5, 0.25, 0.1, 1), base_color_texture=tex)])
    out, stats = render(ctx, scene, Camera(position_m=[0, 0, 0]))
    imgcheck.assert_close(out["albedo"], imgcheck.srgb_encode([0.5, 0.25, 0.1]) * 255, 1.0,
                          "no_uv_base_colour", mask=out["id"] > 0)
    assert stats.draw_calls == 2

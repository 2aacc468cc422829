"""Sky, ground and a sunlit wall against the lighting model's equations (numpy reference)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import imgcheck
from imgcheck import quad, scene_of
from archwalk.camera import Camera
from archwalk.render.frame import sun_direction
from archwalk.render.options import RenderOptions
from archwalk.render.renderer import Renderer
from archwalk.scene import Material

W, H = 160, 120



def render(ctx, scene, camera, **opts):
    r = Renderer(ctx, RenderOptions(**opts))
    try:
        r.set_scene(scene)
        r.render(camera, (W, H))
        return {name: r.read_aov(name) for name in ("beauty", "albedo", "normal", "depth", "id")}
    finally:
        r.release()


def ground_scene():
    return scene_of([("ground", [quad((0, 0, 0), (2000, 0, 0), (0, 0, -2000), 0, uv=False)])],
                    [Material("grass", (0.2, 0.3, 0.1, 1.0))])


def test_sky_above_horizon_and_ground_below(ctx):
    cam = Camera(position_m=[0, 1.7, 0], fov_y_deg=60)   # level: the horizon is the middle row
    out = render(ctx, ground_scene(), cam, sun_azimuth_deg=135, sun_elevation_deg=40)
    img = out["beauty"].astype(int)
    sky = img[: H // 2 - 4]
    imgcheck.assert_true(bool(np.all(out["id"][: H // 2 - 4] == 0)), "rows above the horizon hit geometry",
                         "sky_ids", out["beauty"])
    imgcheck.assert_true(bool(np.all(sky[..., 2] > sky[..., 0] + 20)), "sky is not blueish",
                         "sky_blue", out["beauty"])
    column = sky[:, W // 4].sum(axis=1)      # away from the sun's glow
    imgcheck.assert_true(bool(np.all(np.diff(column) >= -1)) and column[-1] > column[0] + 60,
                         "sky does not get brighter toward the horizon", "sky_gradient", out["beauty"])
    below = out["id"][H // 2 + 4:]
    imgcheck.assert_true(bool(np.all(below == 1)), "rows below the horizon are not ground",
                         "ground_ids", out["beauty"])
    # the ground is lit grass: green dominates, unlike the sky
    ground = img[H // 2 + 4:]
    assert np.all(ground[..., 1] > ground[..., 2])
    # the sky pixel colour follows the model: zenith..horizon gradient along the view ray
    s = sun_direction(135, 40)
    zen, hor = imgcheck.sky_colours(s[1])
    row = 5
    ndc_y = 1.0 - 2.0 * (row + 0.5) / H
    ndc_x = 2.0 * (W // 4 + 0.5) / W - 1.0
    t = math.tan(math.radians(30))
    ray = np.array([ndc_x * t * W / H, ndc_y * t, -1.0])
    ray /= np.linalg.norm(ray)
    expected = hor + (zen - hor) * ray[1] ** 0.5
    expected = expected + imgcheck.sun_radiance(s[1]) * 0.15 * max(ray @ s, 0.0) ** 16
    imgcheck.assert_close(img[row, W // 4], imgcheck.to_display(expected), 2.5, "sky_pixel")


@pytest.mark.parametrize("elevation", [30.0, 5.0])
def test_head_on_wall_matches_analytic_colour(ctx, elevation):
    albedo = np.array([0.6, 0.3, 0.15])
    wall = quad((0, 1.7, -10), (50, 0, 0), (0, 50, 0), 0, uv=False)   # fills the view, normal +Z
    scene = scene_of([("wall", [wall])], [Material("paint", (*albedo, 1.0))])
    cam = Camera(position_m=[0, 1.7, 0])
    # the sun shines from the south (+Z), i.e. from behind the camera
    out = render(ctx, scene, cam, sun_azimuth_deg=180, sun_elevation_deg=elevation)
    sun = sun_direction(180, elevation)
    hdr = imgcheck.shade(imgcheck.gbuffer_albedo(albedo), np.array([0, 0, 1.0]), sun)
    expected = imgcheck.to_display(hdr)
    imgcheck.assert_close(out["beauty"], expected, 1.5, f"wall_colour_el{elevation:g}")
    imgcheck.assert_close(out["albedo"], imgcheck.srgb_encode(albedo) * 255, 1.0, "wall_albedo")
    imgcheck.assert_close(out["normal"], np.array([0, 0, 1.0]), 1e-3, "wall_normal")


def test_exposure_scales_before_tone_mapping(ctx):
    albedo = np.array([0.5, 0.5, 0.5])
    wall = quad((0, 1.7, -10), (50, 0, 0), (0, 50, 0), 0, uv=False)
    scene = scene_of([("wall", [wall])], [Material("grey", (*albedo, 1.0))])
    cam = Camera(position_m=[0, 1.7, 0])
    out = render(ctx, scene, cam, sun_azimuth_deg=180, sun_elevation_deg=30, exposure=0.25)
    hdr = imgcheck.shade(imgcheck.gbuffer_albedo(albedo), np.array([0, 0, 1.0]), sun_direction(180, 30))
    imgcheck.assert_close(out["beauty"], imgcheck.to_display(hdr, 0.25), 1.5, "wall_exposure")


def test_sky_follows_the_sun(ctx):
    cam = Camera(position_m=[0, 1.7, 0], pitch_deg=20)
    looks = {}
    for name, elevation in (("day", 50), ("sunset", 2), ("night", -30)):
        # look away from the sun (sun in the south-east, camera looks north)
        img = render(ctx, ground_scene(), cam, sun_azimuth_deg=135,
                     sun_elevation_deg=elevation)["beauty"].astype(float)
        looks[name] = img[H // 3]          # a row of sky just above the horizon
    day, sunset, night = (looks[k].mean(axis=0) for k in ("day", "sunset", "night"))
    assert day[2] > day[0]                                 # blue by day
    assert sunset[0] - sunset[2] > day[0] - day[2] + 40    # much warmer near sunset
    assert night.sum() < 0.5 * sunset.sum()                # darker at night ...
    assert night[2] >= night[0] and night[2] > 8           # ... dark blue, not black


def test_night_ground_is_dim_but_not_black(ctx):
    cam = Camera(position_m=[0, 1.7, 0], pitch_deg=-30)
    out = render(ctx, ground_scene(), cam, sun_elevation_deg=-40)
    ground = out["beauty"][out["id"] == 1].astype(float)
    n = np.array([0, 1.0, 0])
    expected = imgcheck.to_display(imgcheck.shade(imgcheck.gbuffer_albedo([0.2, 0.3, 0.1]), n,
                                                  sun_direction(135, -40)))
    assert ground.max() > 0
    imgcheck.assert_close(ground, expected, 1.5, "night_ground")

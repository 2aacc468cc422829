"""FXAA: closer to an 8x8 supersampled reference on edges than no anti-aliasing, and flat
regions left exactly as they were."""

from __future__ import annotations

import numpy as np
import pytest

import imgcheck
from imgcheck import quad, scene_of
from archwalk.camera import Camera
from archwalk.render.options import RenderOptions
from archwalk.render.renderer import Renderer
from archwalk.scene import Material

W, H = 160, 120
SS = 8



def panel_scene(angle_deg):
    """A bright square tilted by ``angle_deg`` in front of a dark wall: straight edges at
    angle_deg and angle_deg + 90 degrees from horizontal."""
    wall = quad((0, 1.7, -10), (50, 0, 0), (0, 50, 0), 0, uv=False)
    a = np.radians(angle_deg)
    c, s = np.cos(a), np.sin(a)
    panel = quad((0, 1.7, -9), (2 * c, 2 * s, 0), (-2 * s, 2 * c, 0), 1, uv=False)
    return scene_of([("wall", [wall]), ("panel", [panel])],
                    [Material("dark", (0.05, 0.05, 0.05, 1)), Material("white", (0.9, 0.9, 0.9, 1))])


def render(ctx, scene, size, fxaa):
    r = Renderer(ctx, RenderOptions(fxaa=fxaa, sun_azimuth_deg=180, sun_elevation_deg=30))
    try:
        r.set_scene(scene)
        stats = r.render(Camera(position_m=[0, 1.7, 0]), size)
        return r.read_aov("beauty").astype(np.float64), stats
    finally:
        r.release()


@pytest.mark.parametrize("angle", [10.0, 30.0])
def test_fxaa_moves_edges_towards_the_supersampled_reference(ctx, angle):
    scene = panel_scene(angle)
    plain, plain_stats = render(ctx, scene, (W, H), fxaa=False)
    smooth, stats = render(ctx, scene, (W, H), fxaa=True)
    assert "fxaa" in stats.passes_run and plain_stats.passes_skipped.get("fxaa") == "disabled"
    big, _ = render(ctx, scene, (W * SS, H * SS), fxaa=False)
    reference = big.reshape(H, SS, W, SS, 3).mean(axis=(1, 3))     # box filter of the display image
    edge = np.abs(plain - reference).max(axis=-1) > 4.0
    assert edge.sum() > 100, "the scene should have aliased edge pixels"
    err_plain = np.abs(plain - reference)[edge].mean()
    err_fxaa = np.abs(smooth - reference)[edge].mean()
    # measured: 37 -> 15 (30 deg) and 44 -> 11 (10 deg) grey levels
    assert err_fxaa < 0.6 * err_plain, (err_plain, err_fxaa)


def test_fxaa_leaves_flat_regions_unchanged(ctx):
    scene = panel_scene(30.0)
    plain, _ = render(ctx, scene, (W, H), fxaa=False)
    smooth, _ = render(ctx, scene, (W, H), fxaa=True)
    # flat interior: every pixel of the 5x5 neighbourhood equals the centre in the plain image
    flat = np.ones((H, W), bool)
    for dy in range(-2, 3):
        for dx in range(-2, 3):
            flat &= np.all(np.roll(plain, (dy, dx), axis=(0, 1)) == plain, axis=-1)
    flat[:2] = flat[-2:] = False
    flat[:, :2] = flat[:, -2:] = False
    assert flat.sum() > 0.8 * W * H
    imgcheck.assert_close(smooth, plain, 0.0, "fxaa_flat", mask=flat)
    # and it did change something at the edges
    assert np.abs(smooth - plain)[~flat].max() > 20

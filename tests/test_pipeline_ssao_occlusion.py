"""SSAO: no self-occlusion on planes, dark room corners, and the range check at silhouettes.

Scenes are built in code; pixel positions of known 3-D points come from the camera's own
projection (numpy), so every expectation is tied to the geometry, not to a stored image.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import imgcheck
from imgcheck import quad, scene_of
from archwalk.camera import Camera
from archwalk.render.options import RenderOptions
from archwalk.render.passes.ssao import MAX_SAMPLES, NOISE_TILE, noise_angles, ssao_kernel
from archwalk.render.renderer import Renderer
from archwalk.scene import Material

W, H = 160, 120
GREY = [Material("grey", (0.7, 0.7, 0.7, 1.0))]



def render_ao(ctx, scene, camera, **opts):
    """(blurred ao, raw ao, id, stats) for one frame (H, W) float32, 1 = unoccluded."""
    r = Renderer(ctx, RenderOptions(**opts))
    try:
        r.set_scene(scene)
        stats = r.render(camera, (W, H), output="ao", extra_outputs=("ao_raw", "id"))
        return r.read_aov("ao"), r.read_aov("ao_raw"), r.read_aov("id"), stats
    finally:
        r.release()


def pixel_of(camera, point) -> tuple[int, int]:
    """(column, row from the top) of a file-frame point, by the camera's pinhole model."""
    rel = camera.rotation_matrix()[:3, :3] @ (np.asarray(point, np.float64) - camera.position_m)
    t = math.tan(math.radians(camera.fov_y_deg) / 2.0)
    ndc_x = rel[0] / (-rel[2] * t * W / H)
    ndc_y = rel[1] / (-rel[2] * t)
    return int((ndc_x + 1.0) * 0.5 * W), int((1.0 - ndc_y) * 0.5 * H)


# -- the kernel and the noise tile -----------------------------------------------------------
@pytest.mark.parametrize("n", [4, 16, 64])
def test_kernel_is_a_hemisphere_denser_near_the_point(n):
    k = ssao_kernel(n).astype(np.float64)
    assert k.shape == (n, 3)
    assert np.all(k[:, 2] >= 0.0)                      # the normal's side only
    lengths = np.linalg.norm(k, axis=1)
    expected = 0.1 + 0.9 * (np.arange(n) / n) ** 2      # lerp(0.1, 1, (i / N)^2)
    np.testing.assert_allclose(lengths, expected, rtol=1e-5)
    np.testing.assert_array_equal(k, ssao_kernel(n))   # fixed seed
    with pytest.raises(ValueError):
        ssao_kernel(MAX_SAMPLES + 1)


def test_noise_tile_holds_16_evenly_spaced_rotations():
    a = noise_angles()
    assert a.shape == (NOISE_TILE, NOISE_TILE)
    np.testing.assert_allclose(np.sort(a.ravel()), (np.arange(16) + 0.5) * math.pi / 8, rtol=1e-6)
    assert not np.allclose(a.ravel(), np.sort(a.ravel()))   # shuffled, not a ramp


# -- planes do not occlude themselves --------------------------------------------------------
@pytest.mark.parametrize("half_res", [False, True])
@pytest.mark.parametrize("pitch_deg", [-3.0, -15.0, -50.0, -89.0])
def test_flat_floor_is_unoccluded_at_grazing_and_steep_angles(ctx, pitch_deg, half_res):
    floor = scene_of([("floor", [quad((0, 0, 0), (400, 0, 0), (0, 0, -400), 0, uv=False)])], GREY)
    cam = Camera(position_m=[0.3, 1.7, 0.2], yaw_deg=20.0, pitch_deg=pitch_deg)
    ao, raw, ids, _ = render_ao(ctx, floor, cam, ssao_samples=32, ssao_half_res=half_res)
    covered = ids == 1
    assert covered.mean() > 0.3, "the floor should fill a good part of the view"
    for name, img in (("ao", ao), ("ao_raw", raw)):
        imgcheck.assert_true(bool(img.min() >= 0.97),
                             f"{name} min {img.min():.3f} < 0.97 on a flat floor (pitch {pitch_deg})",
                             f"ssao_floor_{name}_{pitch_deg}_{half_res}", img)


# -- a room corner is dark, the room's middle is not ------------------------------------------
def corner_room():
    # floor y=0, back wall z=-3 (facing +z), left wall x=-3 (facing +x); 6 x 6 m, 3 m high
    return scene_of([("room", [
        quad((0, 0, 0), (3, 0, 0), (0, 0, -3), 0, uv=False),
        quad((0, 1.5, -3), (3, 0, 0), (0, 1.5, 0), 0, uv=False),
        quad((-3, 1.5, 0), (0, 0, -3), (0, 1.5, 0), 0, uv=False),
    ])], GREY)


@pytest.mark.parametrize("half_res", [False, True])
def test_room_corner_is_darker_than_the_room_middle(ctx, half_res):
    cam = Camera.look_at([-0.8, 2.2, -0.8], [-2.6, 0.2, -2.6])    # looking down into the corner
    ao, raw, ids, _ = render_ao(ctx, corner_room(), cam, ssao_half_res=half_res)
    # on the floor 5 cm from both walls: a third of the kernel or more is inside a wall
    cx, cy = pixel_of(cam, (-2.95, 0.0, -2.95))
    near_corner = ao[cy - 1:cy + 2, cx - 1:cx + 2]
    # on the floor 1.5 m (three radii) from both walls
    mx, my = pixel_of(cam, (-1.5, 0.0, -1.5))
    middle = ao[my - 2:my + 3, mx - 2:mx + 3]
    assert ids[cy, cx] == 1 and ids[my, mx] == 1
    imgcheck.assert_true(bool(near_corner.mean() < 0.8),
                         f"AO near the corner {near_corner.mean():.3f} is not < 0.8",
                         f"ssao_corner_{half_res}", ao)
    imgcheck.assert_true(bool(middle.min() > 0.95),
                         f"AO in the room's middle {middle.min():.3f} is not > 0.95",
                         f"ssao_middle_{half_res}", ao)
    # along the floor diagonal AO darkens towards the corner
    profile = [float(ao[y - 1:y + 2, x - 1:x + 2].mean()) for x, y in
               (pixel_of(cam, (-d, 0.0, -d)) for d in (1.5, 2.5, 2.8, 2.95))]
    assert profile[0] > 0.97 and profile[-1] < profile[0] - 0.15, profile
    assert profile[2] < profile[0] - 0.05, profile


# -- range check: a wall 3 m behind an edge is not darkened by it -----------------------------
def box_in_front_of_wall():
    # a far wall at z=-6 facing the camera; a box (front face z=-3, 0.3 m deep) covering the
    # left of the view with its right edge at x=-0.2
    front = quad((-2.2, 1.5, -3.0), (2.0, 0, 0), (0, 1.5, 0), 0, uv=False)
    side = quad((-0.2, 1.5, -3.15), (0, 0, -0.15), (0, 1.5, 0), 0, uv=False)    # faces +x
    wall = quad((0, 1.5, -6.0), (20, 0, 0), (0, 8, 0), 0, uv=False)
    return scene_of([("box", [front, side]), ("wall", [wall])], GREY)


@pytest.mark.parametrize("half_res", [False, True])
def test_no_ao_bleeds_onto_a_wall_behind_an_edge(ctx, half_res):
    cam = Camera(position_m=[0.0, 1.5, 0.0])
    ao, raw, ids, _ = render_ao(ctx, box_in_front_of_wall(), cam, ssao_half_res=half_res)
    rows = slice(20, H - 20)
    wall_cols = np.flatnonzero(np.all(ids[rows] == 2, axis=0))
    box_cols = np.flatnonzero(np.all(ids[rows] == 1, axis=0))
    assert box_cols.size > 20 and wall_cols.size > 20
    edge = int(wall_cols.min())                 # first wall column right of the silhouette
    assert edge == box_cols.max() + 1 or ids[H // 2, edge - 1] == 1
    strip = ao[rows, edge:edge + 6]
    imgcheck.assert_true(bool(strip.min() >= 0.95),
                         f"AO on the far wall next to the silhouette {strip.min():.3f} < 0.95",
                         f"ssao_range_{half_res}", ao)
    raw_strip = raw[rows, edge:edge + 6] if not half_res else raw[10:H // 2 - 10, edge // 2:edge // 2 + 3]
    assert raw_strip.min() >= 0.95

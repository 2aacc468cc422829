"""Motion blur by depth reprojection: a static camera leaves the image exactly as it was (also
at a 1e6 m origin and after 10 000 tiny back-and-forth moves), a known yaw turn smears a
vertical edge over f * tan(dtheta) pixels and a sideways step over f * dx / z, and the CPU's
test for pixels that barely move (which keep FXAA) never misses one."""

from __future__ import annotations

import math

import numpy as np
import pytest

import imgcheck
from imgcheck import quad, scene_of
from archwalk.camera import Camera
from archwalk.render.options import RenderOptions
from archwalk.render.passes.motion_blur import still_pixels_possible, velocity_px
from archwalk.render.projection import projection_matrix
from archwalk.render.renderer import Renderer
from archwalk.scene import Material

W, H = 320, 240
FOV = 60.0
F_PX = (H / 2) / math.tan(math.radians(FOV / 2))      # focal length in pixels



def edge_scene(origin=(0.0, 0.0, 0.0)):
    """A wall 10 m ahead (-Z): bright for x < 0, dark for x > 0 (file frame = scene + origin)."""
    o = np.asarray(origin, float)
    bright = quad((-25, 1.7, -10), (25, 0, 0), (0, 30, 0), 0, uv=False)
    dark = quad((25, 1.7, -10), (25, 0, 0), (0, 30, 0), 1, uv=False)
    return scene_of([("bright", [bright]), ("dark", [dark])],
                    [Material("white", (0.9, 0.9, 0.9, 1)), Material("black", (0.02, 0.02, 0.02, 1))],
                    origin=o)


def make_renderer(ctx, scene, **opts):
    base = dict(fxaa=False, shadows=False, motion_blur=True, motion_blur_samples=32,
                motion_blur_shutter=1.0, motion_blur_max_px=32.0, sun_azimuth_deg=180,
                sun_elevation_deg=30)
    base.update(opts)
    r = Renderer(ctx, RenderOptions(**base))
    r.set_scene(scene)
    return r


def frame(r, camera, previous):
    r.pass_named("motion_blur").previous_camera = previous
    stats = r.render(camera, (W, H))
    return r.read_aov("beauty").astype(np.float64), stats


def smear_length_px(img, row_band=slice(H // 2 - 10, H // 2 + 10)):
    """Length of the ramp the blur made of the sharp edge: 2 x the integral of the dark
    fraction left of the edge (a linear ramp of length L integrates to L / 2), mean over rows."""
    g = img[row_band, :, 1]
    bright, dark = g[:, :10].mean(), g[:, -10:].mean()
    frac = (bright - g) / (bright - dark)
    left = frac[:, : W // 2]
    return 2.0 * left.sum(axis=1).mean(), frac


@pytest.mark.parametrize("origin", [(0.0, 0.0, 0.0), (1.0e6, 20.0, -1.0e6)])
def test_static_camera_gives_the_unblurred_image_exactly(ctx, origin):
    scene = edge_scene(origin)
    cam = Camera(position_m=np.asarray(origin) + [0.3, 1.7, 0.0], yaw_deg=3.0, fov_y_deg=FOV)
    r = make_renderer(ctx, scene)
    try:
        blurred, stats = frame(r, cam, Camera(position_m=cam.position_m.copy(), yaw_deg=3.0,
                                              fov_y_deg=FOV))
        assert stats.passes_skipped.get("motion_blur") == "nothing to do this frame", stats.passes_skipped
        again = r.render(cam, (W, H))         # the renderer's own previous camera: the same pose
        assert "motion_blur" in again.passes_skipped
    finally:
        r.release()
    r = make_renderer(ctx, scene, motion_blur=False)
    try:
        r.render(cam, (W, H))
        plain = r.read_aov("beauty").astype(np.float64)
    finally:
        r.release()
    imgcheck.assert_close(blurred, plain, 0.0, "motion_static")


@pytest.mark.parametrize("origin", [(0.0, 0.0, 0.0), (1.0e6, 20.0, -1.0e6)])
@pytest.mark.parametrize("turn_deg", [2.0, 4.0])
def test_yaw_turn_blurs_over_the_analytic_length(ctx, origin, turn_deg):
    scene = edge_scene(origin)
    eye = np.asarray(origin) + [0.0, 1.7, 0.0]
    cam = Camera(position_m=eye, yaw_deg=0.0, fov_y_deg=FOV)
    # the previous frame looked turn_deg to the right: the image moved right since, so the
    # bright side's edge trails to the left
    prev = Camera(position_m=eye.copy(), yaw_deg=turn_deg, fov_y_deg=FOV)
    r = make_renderer(ctx, scene)
    try:
        img, stats = frame(r, cam, prev)
    finally:
        r.release()
    assert "motion_blur" in stats.passes_run
    expected = F_PX * math.tan(math.radians(turn_deg))
    length, frac = smear_length_px(img)
    assert abs(length - expected) < 1.0, (length, expected)
    # the ramp lies on the bright side only: right of the edge it stays dark (fraction 1)
    assert np.abs(frac[:, W // 2 + 1:] - 1.0).max() < 0.02
    ramp_start = W // 2 - int(expected) - 2
    assert np.abs(frac[:, :ramp_start]).max() < 0.02


def test_a_sideways_step_blurs_over_the_parallax_length(ctx):
    """An eye that moved: the wall 10 m ahead trails over f * dx / z pixels."""
    cam = Camera(position_m=[0.0, 1.7, 0.0], yaw_deg=0.0, fov_y_deg=FOV)
    prev = Camera(position_m=[0.5, 1.7, 0.0], yaw_deg=0.0, fov_y_deg=FOV)   # 0.5 m to the right
    r = make_renderer(ctx, edge_scene())
    try:
        img, stats = frame(r, cam, prev)
    finally:
        r.release()
    assert "motion_blur" in stats.passes_run
    length, _ = smear_length_px(img)
    assert abs(length - F_PX * 0.5 / 10.0) < 1.0, length


def test_blur_length_is_clamped(ctx):
    cam = Camera(position_m=[0.0, 1.7, 0.0], yaw_deg=0.0, fov_y_deg=FOV)
    prev = Camera(position_m=[0.0, 1.7, 0.0], yaw_deg=15.0, fov_y_deg=FOV)   # 55 px unclamped
    r = make_renderer(ctx, edge_scene(), motion_blur_max_px=12.0)
    try:
        img, _ = frame(r, cam, prev)
    finally:
        r.release()
    length, _ = smear_length_px(img)
    assert abs(length - 12.0) < 1.0, length


def test_back_and_forth_moves_return_to_zero_velocity(ctx):
    origin = np.array([1.0e6, 20.0, -1.0e6])
    start = Camera(position_m=origin + [0.3, 1.7, 0.2], yaw_deg=10.0, pitch_deg=-5.0, fov_y_deg=FOV)
    cam = Camera(position_m=start.position_m.copy(), yaw_deg=start.yaw_deg, pitch_deg=start.pitch_deg,
                 fov_y_deg=FOV)
    rng = np.random.default_rng(12345)
    for _ in range(10_000):
        step = rng.uniform(-1e-3, 1e-3, 3)
        turn = rng.uniform(-0.01, 0.01, 2)
        cam.position_m = cam.position_m + step
        cam.set_angles(cam.yaw_deg + turn[0], cam.pitch_deg + turn[1])
        cam.position_m = cam.position_m - step
        cam.set_angles(cam.yaw_deg - turn[0], cam.pitch_deg - turn[1])
    # the float64 CPU model of the shader: velocity of points on a grid of the image
    uv = np.stack(np.meshgrid(np.linspace(0.01, 0.99, 17), np.linspace(0.01, 0.99, 13)), -1).reshape(-1, 2)
    tan_y = math.tan(math.radians(FOV / 2))
    rays = np.stack([(uv[:, 0] * 2 - 1) * tan_y * W / H, (uv[:, 1] * 2 - 1) * tan_y,
                     -np.ones(len(uv))], -1)
    offsets = (cam.rotation_matrix()[:3, :3].T @ (rays * 7.0).T).T      # 7 m deep, world axes
    v = velocity_px(cam, start, (W, H), offsets, uv)
    assert np.abs(v).max() < 1e-3, np.abs(v).max()
    # and on the GPU: the blur leaves the image exactly as it was
    r = make_renderer(ctx, edge_scene(origin))
    try:
        r.render(cam, (W, H))
        plain = r.read_aov("beauty").astype(np.float64)
        blurred, _ = frame(r, cam, start)
    finally:
        r.release()
    imgcheck.assert_close(blurred, plain, 0.0, "motion_back_and_forth")



class _Frame:
    """What `gather_plan` reads of a frame."""

    def __init__(self, camera, size=(W, H)):
        self.camera, self.size = camera, size
        self.near_m, self.far_m, self.reversed_z = 0.1, 1000.0, True
        self.proj = projection_matrix(camera.fov_y_deg, size[0] / size[1], 0.1, 1000.0, True)


def _pixel_velocities(cam, prev, shutter, max_px):
    """Velocity (px) at every pixel centre for an eye that did not move (so depth-free), from
    the numpy model of the shader, clamped to max_px; rows bottom-up, (H * W, 2)."""
    u, v = np.meshgrid((np.arange(W) + 0.5) / W, (np.arange(H) + 0.5) / H)
    uv = np.stack([u.ravel(), v.ravel()], -1)
    tan_y = math.tan(math.radians(cam.fov_y_deg / 2))
    rays = np.stack([(uv[:, 0] * 2 - 1) * tan_y * W / H, (uv[:, 1] * 2 - 1) * tan_y,
                     -np.ones(len(uv))], -1)
    dirs = (cam.rotation_matrix()[:3, :3].T @ rays.T).T
    vel = velocity_px(cam, prev, (W, H), np.concatenate([dirs, np.zeros((len(uv), 1))], 1), uv,
                      shutter)
    length = np.linalg.norm(vel, axis=1, keepdims=True)
    return vel * np.minimum(1.0, max_px / np.maximum(length, 1e-12))


@pytest.mark.parametrize("yaw, pitch", [(0.05, 0.0), (0.1, 0.15), (0.2, 0.0), (0.3, 0.1),
                                        (1.0, -0.5), (4.0, 2.0), (20.0, 0)])
def test_still_pixels_are_found_whenever_one_exists(yaw, pitch):
    cam = Camera(position_m=[3.0, 1.7, -2.0], yaw_deg=30.0, pitch_deg=-10.0, fov_y_deg=FOV)
    prev = Camera(position_m=cam.position_m.copy(), yaw_deg=30.0 + yaw, pitch_deg=-10.0 + pitch,
                  fov_y_deg=FOV)
    shortest = np.linalg.norm(_pixel_velocities(cam, prev, 0.5, 32.0), axis=1).min()
    found = still_pixels_possible(_Frame(cam), prev, 0.5, 32.0)
    if shortest < 0.5:
        assert found, shortest          # that pixel keeps its FXAA'd value: FXAA must run
    elif shortest > 1.0:
        assert not found, shortest      # every pixel is blurred: FXAA's code is left out


def test_an_eye_that_moved_may_leave_still_pixels():
    cam = Camera(position_m=[3.0, 1.7, -2.0], yaw_deg=30.0, fov_y_deg=FOV)
    prev = Camera(position_m=[3.0, 1.7, -2.01], yaw_deg=33.0, fov_y_deg=FOV)
    assert still_pixels_possible(_Frame(cam), prev, 0.5, 32.0)

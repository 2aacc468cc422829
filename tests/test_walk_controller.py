"""The capsule controller on synthetic scenes with analytic answers: walls, corners, gaps,
stairs, slopes, obstacles at every height, tunnelling, frame-rate independence, bad input.

The collider is the BVH `RayCaster` (set ARCHWALK_TEST_CASTER=soup to run on the brute-force
reference `SoupCaster` instead; `test_soup_and_bvh_agree` compares the two)."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from archwalk.walk.controller import Controller
from archwalk.walk.input import FrameInput
from archwalk.walk.options import WalkOptions
from archwalk.walk.shapes import SceneBuilder
from archwalk.walk.soup import SoupCaster

R = 0.25  # WalkOptions.body_radius_m default


def caster_for(scene):
    if os.environ.get("ARCHWALK_TEST_CASTER") == "soup":
        return SoupCaster.from_scene(scene)
    from archwalk.walk.raycast import RayCaster

    return RayCaster.from_scene(scene)


def room(*extra, floor_y=0.0):
    """A 20 x 30 m floor at y = floor_y plus ``extra`` (name, lo, hi) boxes."""
    sb = SceneBuilder()
    sb.floor("floor", -10, 10, -20, 10, y=floor_y)
    for name, lo, hi in extra:
        sb.box(name, lo, hi)
    return sb


def walk(sb_or_scene, eye=(0.0, 1.7, 0.0), yaw=0.0, seconds=4.0, fps=60.0, forward=1.0,
         right=0.0, run=False, options=None):
    scene = sb_or_scene.build() if isinstance(sb_or_scene, SceneBuilder) else sb_or_scene
    c = Controller(options or WalkOptions(), caster_for(scene), eye_m=eye, yaw_deg=yaw)
    for _ in range(int(round(seconds * fps))):
        c.update(FrameInput(frame_s=1.0 / fps, forward=forward, right=right, run=run))
    return c


def test_wall_stops_within_skin():
    c = walk(room(("wall", (-10, 0, -5.2), (10, 3, -5.0))), seconds=5)
    gap = (c.eye_m[2] - (-5.0)) - R  # capsule surface to wall face
    assert 0.0 <= gap <= 0.02
    assert c.stats["blocked_by"] == 1
    assert c.eye_m[1] == pytest.approx(1.7, abs=1e-6)


def test_corner_diagonal_slides_and_stops_without_penetrating():
    sb = room(("north", (-10, 0, -5.2), (10, 3, -5.0)), ("west", (-3.2, 0, -10), (-3.0, 3, 10)))
    c = walk(sb, yaw=-30.0, seconds=8)  # mostly north, a bit west: hits north, slides west
    assert -3.0 + R <= c.eye_m[0] <= -3.0 + R + 0.02
    assert -5.0 + R <= c.eye_m[2] <= -5.0 + R + 0.02


def test_grazing_wall_keeps_sliding():
    # Walking 5 degrees into a wall along x: the body must keep most of its speed.
    c = walk(room(("wall", (-10, 0, -0.5), (10, 3, -0.3))), eye=(-8, 1.7, 0.0), yaw=85.0,
             seconds=5)
    travelled = c.eye_m[0] + 8.0
    assert travelled > 0.95 * 1.4 * 5 * math.cos(math.radians(5))
    assert c.eye_m[2] >= -0.3 + R - 1e-9


@pytest.mark.parametrize("gap_m, passes", [(0.5, False), (0.6, True)])
def test_gap_narrower_than_body_is_impassable(gap_m, passes):
    sb = room(("left", (-5, 0, -5.2), (-gap_m / 2, 3, -5.0)),
              ("right", (gap_m / 2, 0, -5.2), (5, 3, -5.0)))
    c = walk(sb, seconds=6)
    assert (c.eye_m[2] < -5.5) == passes


def test_stairs_climb_to_upper_floor():
    # 10 steps of 0.18 m x 0.28 m up to a landing floor at 1.8 m.
    sb = room()
    sb.stairs("stairs", -1, 1, -1.0, 0.28, 0.18, 10)
    sb.box("landing", (-1, 0, -8.0), (1, 1.8, -3.8))
    c = walk(sb, seconds=5)
    assert c.eye_m[2] < -4.5
    assert c.eye_m[1] == pytest.approx(1.8 + 1.7, abs=1e-5)
    assert c.stats["floor_y_m"] == pytest.approx(1.8, abs=1e-5)
    assert c.stats["grounded"]


def test_stairs_down_stick_to_steps():
    sb = room()
    sb.stairs("stairs", -1, 1, -1.0, 0.28, 0.18, 10)
    sb.box("landing", (-1, 0, -8.0), (1, 1.8, -3.8))
    c = Controller(WalkOptions(), caster_for(sb.build()), eye_m=(0, 3.5, -6.0), yaw_deg=180.0)
    airborne = 0
    for _ in range(300):
        c.update(FrameInput(frame_s=1 / 60, forward=1.0))
        airborne += not c.stats["grounded"]
    assert c.eye_m[2] > 0.5 and c.eye_m[1] == pytest.approx(1.7, abs=1e-6)
    assert airborne == 0  # floor snapping: never left the steps on the way down


@pytest.mark.parametrize("slope_deg, climbs", [(30.0, True), (40.0, True), (55.0, False)])
def test_max_walkable_slope(slope_deg, climbs):
    sb = room()
    sb.ramp("ramp", -2, 2, -1.0, 6.0, slope_deg)
    c = walk(sb, seconds=4)  # 5.6 m: ends on the ramp, 4.6 m up its run
    assert (c.eye_m[1] > 1.7 + 1.0) == climbs


@pytest.mark.parametrize("name, lo, hi", [
    ("railing 1.0 m", (-5, 0.0, -3.05), (5, 1.0, -2.95)),
    ("fence 1.1 m", (-5, 0.0, -3.05), (5, 1.1, -2.95)),
    ("table top", (-1, 0.72, -4.0), (1, 0.76, -3.0)),
    ("low wall 0.45 m", (-5, 0.0, -3.1), (5, 0.45, -2.9)),
    ("beam at head height", (-5, 1.6, -3.1), (5, 1.9, -2.9)),
])
def test_obstacles_at_body_height_block(name, lo, hi):
    c = walk(room((name, lo, hi)), seconds=4)
    front = max(lo[2], hi[2])  # the face towards the visitor (walking -z)
    assert c.eye_m[2] > front  # stopped in front
    assert c.eye_m[2] - front < R + 0.02
    assert c.stats["blocked_by"] == 1


def test_low_obstacle_is_stepped_over():
    c = walk(room(("threshold 0.3 m", (-5, 0.0, -3.1), (5, 0.3, -2.9))), seconds=4)
    assert c.eye_m[2] < -4.0 and c.eye_m[1] == pytest.approx(1.7, abs=1e-6)


def test_no_tunnelling_thin_wall_fast_long_frames():
    opts = WalkOptions(walk_speed_m_s=30.0, run_factor=1.0)
    c = walk(room(("thin", (-5, 0, -5.05), (5, 3, -5.0))), seconds=4, fps=5.0, options=opts)
    assert c.eye_m[2] > -5.0 + R - 1e-9
    # Fly mode too: the full capsule stops at the wall.
    opts = WalkOptions(walk_speed_m_s=30.0, run_factor=1.0, mode="fly")
    c = walk(room(("thin", (-5, 0, -5.05), (5, 3, -5.0))), seconds=4, fps=5.0, options=opts)
    assert c.eye_m[2] > -5.0 + R - 1e-9


def test_frame_rate_independent_path():
    """The same 20 m walk (straight, along a wall, a mouse turn) at 15 and 144 fps."""
    sb = room(("wall", (2.0, 0, -30), (2.2, 3, 10)))
    scene = sb.build()
    ends = []
    for fps in (15.0, 144.0):
        c = Controller(WalkOptions(), caster_for(scene), eye_m=(0.0, 1.7, 8.0), yaw_deg=10.0)
        frames = int(round(15.0 * fps))  # 15 s at 1.4 m/s = 21 m
        for k in range(frames):
            t = k / fps
            # A 60 degree left turn spread over seconds 6..9 (the same mouse speed at both rates).
            dx = -60.0 / 0.12 / (3.0 * fps) if 6.0 <= t < 9.0 else 0.0
            c.update(FrameInput(frame_s=1.0 / fps, forward=1.0, look_dx_px=dx))
        ends.append(c.eye_m)
    assert np.linalg.norm(ends[0] - ends[1]) < 0.01


def test_hitch_is_capped():
    c = walk(room(), seconds=0)
    c.update(FrameInput(frame_s=2.0, forward=1.0))
    moved = np.linalg.norm(c.eye_m - np.array([0, 1.7, 0]))
    assert moved == pytest.approx(1.4 * WalkOptions().max_frame_s, rel=0.05)


def test_gravity_and_landing():
    c = Controller(WalkOptions(), caster_for(room().build()), eye_m=(0.0, 5.7, 0.0))
    for _ in range(120):
        c.update(FrameInput(frame_s=1 / 60))
    assert c.eye_m[1] == pytest.approx(1.7, abs=1e-6) and c.stats["grounded"]


def test_jump_rises_and_lands():
    c = Controller(WalkOptions(), caster_for(room().build()), eye_m=(0.0, 1.7, 0.0))
    c.update(FrameInput(frame_s=1 / 60, jump=True))
    peak = 0.0
    for _ in range(120):
        c.update(FrameInput(frame_s=1 / 60))
        peak = max(peak, c.eye_m[1] - 1.7)
    v = WalkOptions().jump_speed_m_s
    assert peak == pytest.approx(v * v / (2 * 9.81), abs=0.05)
    assert c.eye_m[1] == pytest.approx(1.7, abs=1e-6)


def test_modes_toggle_and_noclip_passes_walls():
    scene = room(("wall", (-10, 0, -5.2), (10, 3, -5.0))).build()
    c = Controller(WalkOptions(), caster_for(scene), eye_m=(0, 1.7, 0))
    c.update(FrameInput(events=["toggle_noclip"]))
    assert c.mode == "noclip"
    for _ in range(400):
        c.update(FrameInput(frame_s=1 / 60, forward=1.0))
    assert c.eye_m[2] < -6.0
    c.update(FrameInput(events=["toggle_noclip"]))
    assert c.mode == "walk"
    c.update(FrameInput(events=["toggle_fly"]))
    assert c.mode == "fly"
    y = c.eye_m[1]
    for _ in range(60):
        c.update(FrameInput(frame_s=1 / 60, up=1.0))
    assert c.eye_m[1] == pytest.approx(y + 1.4, abs=0.03)
    c.update(FrameInput(events=["teleport_spawn"]))
    assert np.allclose(c.eye_m, [0, 1.7, 0])


def test_fly_mode_ceiling_blocks():
    scene = room(("ceiling", (-10, 3.0, -10), (10, 3.2, 10))).build()
    c = Controller(WalkOptions(mode="fly"), caster_for(scene), eye_m=(0, 1.7, 0))
    for _ in range(240):
        c.update(FrameInput(frame_s=1 / 60, up=1.0))
    head = c.eye_m[1] - 1.7 + 1.8
    assert 3.0 - 0.02 <= head <= 3.0


def test_random_input_stays_finite():
    rng = np.random.default_rng(7)
    specials = np.array([np.nan, np.inf, -np.inf, 1e308, -1e308, 0.0])
    c = Controller(WalkOptions(), None, eye_m=(0, 1.7, 0), look_deg_per_px=0.12)
    for k in range(100_000):
        dx, dy = rng.normal(0, 200, 2)
        if k % 7 == 0:
            dx = specials[k % len(specials)]
        if k % 11 == 0:
            dy = specials[(k // 11) % len(specials)]
        fwd = specials[k % 6] if k % 13 == 0 else rng.uniform(-1, 1)
        c.update(FrameInput(frame_s=0.0 if k % 3 else specials[k % 6], forward=fwd,
                            look_dx_px=dx, look_dy_px=dy))
        if k % 1000 == 0:
            assert np.all(np.isfinite(c.eye_m))
    assert np.all(np.isfinite(c.eye_m))
    assert -89.0 <= c.pitch_deg <= 89.0 and -180.0 <= c.yaw_deg < 180.0
    cam = c.camera(60.0)
    assert np.all(np.isfinite(cam.rotation_matrix()))


def test_random_input_with_collider_stays_finite_and_outside():
    rng = np.random.default_rng(3)
    scene = room(("wall", (-10, 0, -3.2), (10, 3, -3.0))).build()
    c = Controller(WalkOptions(), caster_for(scene), eye_m=(0, 1.7, 0))
    for k in range(600):
        bad = [np.nan, np.inf, -np.inf][k % 3] if k % 5 == 0 else 0.0
        c.update(FrameInput(frame_s=float(rng.uniform(0, 0.3)) + bad,
                            forward=float(rng.uniform(-1, 1)), right=float(rng.uniform(-1, 1)),
                            look_dx_px=float(rng.normal(0, 30)) + bad, jump=bool(k % 17 == 0),
                            run=bool(k % 2)))
        assert np.all(np.isfinite(c.eye_m))
        assert c.eye_m[2] > -3.0 + R - 1e-6  # never through the wall


def test_yaw_wraps_without_drift():
    c = Controller(WalkOptions(), None)
    for _ in range(3000):
        c.update(FrameInput(frame_s=0.0, look_dx_px=360.0 / 0.12 / 8))  # 45 deg per frame
    assert c.yaw_deg == pytest.approx(0.0, abs=1e-9)


def test_soup_and_bvh_agree():
    from archwalk.walk.raycast import RayCaster

    sb = room(("north", (-10, 0, -5.2), (10, 3, -5.0)), ("post", (0.5, 0, -2.2), (0.7, 2.0, -2.0)))
    sb.stairs("stairs", 3, 4, 0.0, 0.28, 0.18, 5)
    scene = sb.build()
    ends = []
    for caster in (RayCaster.from_scene(scene), SoupCaster.from_scene(scene)):
        c = Controller(WalkOptions(), caster, eye_m=(0.4, 1.7, 0.0), yaw_deg=20.0)
        for _ in range(240):
            c.update(FrameInput(frame_s=1 / 60, forward=1.0, right=0.3))
        ends.append(c.eye_m)
    assert np.linalg.norm(ends[0] - ends[1]) < 1e-6

"""Stress: the capsule controller under frame-time hitches and long runs of mouse input.

tests/test_walk_controller.py already checks one capped 2 s hitch in the open, 100 000 random
inputs with NaN/inf mixed in, and exact yaw wrap-around.  Here: hitches of 2 s alternating with
near-zero frames while walking, running, jumping and turning in a closed room (never through a
wall or the floor, always finite); and 10^5 x ARCHWALK_STRESS_SCALE random mouse deltas
(10^6 with scale 10): no NaN, pitch never past its clamp, and no drift — the same deltas
played backwards bring the yaw back to where it started.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from archwalk.camera import PITCH_LIMIT_DEG
from archwalk.walk.controller import Controller
from archwalk.walk.input import FrameInput
from archwalk.walk.options import WalkOptions
from archwalk.walk.raycast import RayCaster
from archwalk.walk.shapes import SceneBuilder

SCALE = max(1, int(os.environ.get("ARCHWALK_STRESS_SCALE", "1")))
R = WalkOptions().body_radius_m
pytestmark = pytest.mark.stress


def _corner_room():
    """A 10 x 10 m floor; a closed 6 x 6 m room of walls 0.1 m thick on it (x, z in -3..3)."""
    sb = SceneBuilder()
    sb.floor("floor", -5, 5, -5, 5)
    sb.box("east wall", (3.0, 0.0, -3.1), (3.1, 3.0, 3.1))
    sb.box("west wall", (-3.1, 0.0, -3.1), (-3.0, 3.0, 3.1))
    sb.box("north wall", (-3.1, 0.0, -3.1), (3.1, 3.0, -3.0))
    sb.box("south wall", (-3.1, 0.0, 3.0), (3.1, 3.0, 3.1))
    return sb.build()


def test_two_second_hitches_while_walking_into_a_corner():
    scene = _corner_room()
    c = Controller(WalkOptions(), RayCaster.from_scene(scene), eye_m=(0.0, 1.7, 0.0),
                   yaw_deg=45.0)       # heading north-east, into the corner
    rng = np.random.default_rng(5)
    for k in range(300 * SCALE):
        frame_s = 2.0 if k % 3 == 0 else float(rng.choice([1e-6, 1 / 60, 0.3]))
        c.update(FrameInput(frame_s=frame_s, forward=1.0, right=float(rng.uniform(-1, 1)),
                            run=bool(k % 2), look_dx_px=float(rng.normal(0, 40)),
                            jump=(k % 29 == 0)))
        eye = c.eye_m
        assert np.all(np.isfinite(eye))
        assert np.all(np.abs(eye[[0, 2]]) < 3.0 - R + 1e-6), (k, eye)   # inside the walls
        assert eye[1] >= 1.7 - 1e-6           # never sinks through the floor
    # a 2 s hitch simulates at most max_frame_s of motion
    c2 = Controller(WalkOptions(), RayCaster.from_scene(scene), eye_m=(0.0, 1.7, 0.0))
    start = c2.eye_m
    c2.update(FrameInput(frame_s=2.0, forward=1.0, run=True))
    o = WalkOptions()
    assert np.linalg.norm(c2.eye_m - start) <= o.walk_speed_m_s * o.run_factor * o.max_frame_s \
        * 1.05


def test_million_mouse_deltas_no_nan_no_drift_pitch_clamped():
    n = 100_000 * SCALE
    rng = np.random.default_rng(11)
    dx = rng.normal(0.0, 300.0, n) * rng.choice([1e-3, 1.0, 30.0], n)   # slow to flick
    c = Controller(WalkOptions(), None, eye_m=(0.0, 1.7, 0.0), yaw_deg=12.5)
    for k in range(n):
        c.update(FrameInput(frame_s=0.0, look_dx_px=float(dx[k])))
    assert np.isfinite(c.yaw_deg) and -180.0 <= c.yaw_deg < 180.0
    for k in range(n - 1, -1, -1):
        c.update(FrameInput(frame_s=0.0, look_dx_px=float(-dx[k])))
    # wrap-around rounds each step at most by ulp(180) ~ 3e-14 deg
    assert abs(c.yaw_deg - 12.5) < 1e-7, c.yaw_deg
    dy = rng.normal(0.0, 200.0, n)
    for k in range(n):
        c.update(FrameInput(frame_s=0.0, look_dx_px=float(dx[k]), look_dy_px=float(dy[k])))
        if k % 997 == 0:
            assert -PITCH_LIMIT_DEG <= c.pitch_deg <= PITCH_LIMIT_DEG
            assert -180.0 <= c.yaw_deg < 180.0
    c.update(FrameInput(frame_s=0.0, look_dy_px=-1e12))        # flick far up: exactly the clamp
    assert c.pitch_deg == PITCH_LIMIT_DEG
    c.update(FrameInput(frame_s=0.0, look_dy_px=1e12))
    assert c.pitch_deg == -PITCH_LIMIT_DEG
    assert np.all(np.isfinite(c.camera(60.0).rotation_matrix()))

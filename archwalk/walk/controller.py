"""The first-person controller: turns `FrameInput`s into a camera pose through the body physics.

* **Fixed steps.**  Each frame's time (capped at ``WalkOptions.max_frame_s``, so a 2 s hitch
  simulates 0.25 s) goes into an accumulator that is drained in fixed steps of
  ``1 / physics_hz``.  No interpolation: the pose is the state after the last whole step, so
  the path depends only on the input, not on the frame rate.
* **Look spread over the frame.**  A frame's mouse motion is applied to the camera at once,
  but the movement of the steps inside the frame uses yaw/pitch ramped linearly across them,
  so a turn at 15 fps and at 144 fps walks the same curve (within ~1 cm over 20 m).
* **Robust input.**  Non-finite numbers in a `FrameInput` are ignored (treated as 0), axes
  are clamped to [-1, 1], pitch stays within +-`PITCH_LIMIT_DEG`, yaw is wrapped into
  [-180, 180) without drift (`archwalk.camera.wrap_yaw_deg`).
* **Modes**: "walk" (gravity + collisions), "fly" (collisions, no gravity, ``FrameInput.up``
  moves vertically), "noclip" (passes through everything).  Events: "toggle_fly" (walk <->
  fly), "toggle_noclip" (noclip <-> the previous mode), "teleport_spawn", "use_door" (E: open
  or close the door in front, `archwalk.walk.door_motion`).  Without a collider
  there is nothing to collide with or stand on: walk keeps its height, fly and noclip are free.

* **Asynchronous colliders** get ``begin_frame(body, wish, frame_s, speed, mode)`` before the
  frame's steps, to probe ahead (the ID-buffer collider that never waits for the GPU).

Frames: ``eye_m`` and everything public is in the **file frame** (metres, +Y up); the body
works in the scene frame (file frame minus ``origin_m``), float64.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from archwalk.camera import PITCH_LIMIT_DEG, Camera, wrap_yaw_deg
from archwalk.walk.body import Body
from archwalk.walk.collide import as_collider
from archwalk.walk.input import FrameInput
from archwalk.walk.options import WalkOptions

MODES = ("walk", "fly", "noclip")
# The accumulator keeps a step that is due "up to rounding": summing 1/144 s frames must give
# the same number of 1/120 s steps as summing 1/15 s frames over the same time.
_STEP_EPS = 1e-9


def _finite(x, default: float = 0.0) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return default
    return v if math.isfinite(v) else default


def _axis(x) -> float:
    return min(1.0, max(-1.0, _finite(x)))


@dataclass
class FixedLook:
    """Mouse settings that do not change (walks outside the viewer, replays of a recording)."""

    mouse_sensitivity_deg_px: float
    invert_y: bool


class Controller:
    """Moves a capsule body through a scene from per-frame input.

    options:  `WalkOptions` (body size, speeds, physics rate, mode, ...); ``options.mode`` is
              the starting mode.
    collider: None (nothing collides), a raw caster with ``capsule_contacts``/``cast_batch``
              (wrapped in `RayCollider`), or a collider from `archwalk.walk.collide` /
              `archwalk.probe`.
    eye_m:    starting eye position, file frame, metres.  yaw_deg/pitch_deg: see `Camera`.
    look:     where the mouse settings are read each frame: any object with
              ``mouse_sensitivity_deg_px`` (degrees of turn per pixel) and ``invert_y`` (mouse
              up looks down) — the viewer passes its `ViewerOptions`, so a changed setting
              applies at once.  Without it, ``look_deg_per_px`` and ``invert_y`` fix them.
    origin_m: the scene frame's origin in the file frame (``Scene.origin_m``).
    """

    def __init__(self, options: WalkOptions, collider=None, *, eye_m=(0.0, 1.7, 0.0),
                 yaw_deg: float = 0.0, pitch_deg: float = 0.0, look_deg_per_px: float = 0.12,
                 invert_y: bool = False, origin_m=(0.0, 0.0, 0.0), look=None):
        self.options = options
        self.collider = as_collider(collider, options)
        self.origin_m = np.asarray(origin_m, dtype=np.float64).reshape(3).copy()
        self.look = look if look is not None else FixedLook(_finite(look_deg_per_px, 0.12),
                                                            bool(invert_y))
        self.body = Body(options, self.collider)
        # Swinging door leaves (`archwalk.walk.door_motion.DoorSet`) when the collider has any.
        self.doors = getattr(self.collider, "doors", None)
        self.mode = options.mode if options.mode in MODES else "walk"
        self._mode_before_noclip = "walk" if self.mode == "noclip" else self.mode
        self.yaw_deg = 0.0
        self.pitch_deg = 0.0
        self._accum_s = 0.0
        self._jump_pending = False
        self.steps = 0
        self.frames = 0
        self.spawn_eye_m = np.asarray(eye_m, dtype=np.float64).reshape(3).copy()
        self.spawn_yaw_deg = _finite(yaw_deg)
        self.spawn_pitch_deg = _finite(pitch_deg)
        # The `archwalk.walk.spawn.Spawn` the start came from (why, the doors found), when the
        # caller searched for one; the spawn pose itself is spawn_eye_m / spawn_yaw_deg.
        self.spawn = None
        self.teleport(self.spawn_eye_m, yaw_deg, pitch_deg)

    @property
    def look_deg_per_px(self) -> float:
        """Degrees of turn per pixel of mouse motion, as ``look`` says now."""
        return _finite(float(self.look.mouse_sensitivity_deg_px), 0.12)

    @property
    def invert_y(self) -> bool:
        return bool(self.look.invert_y)

    # -- pose -------------------------------------------------------------------------------
    @property
    def eye_m(self) -> np.ndarray:
        """Eye position, file frame, metres (a fresh array)."""
        return self.body.feet + self.origin_m + np.array([0.0, self.options.eye_height_m, 0.0])

    @property
    def feet_m(self) -> np.ndarray:
        """Feet position (bottom of the capsule), file frame, metres."""
        return self.body.feet + self.origin_m

    def camera(self, fov_y_deg: float = 60.0) -> Camera:
        return Camera(position_m=self.eye_m, yaw_deg=self.yaw_deg, pitch_deg=self.pitch_deg,
                      fov_y_deg=fov_y_deg)

    def _set_angles(self, yaw: float, pitch: float) -> None:
        if math.isfinite(yaw):
            self.yaw_deg = wrap_yaw_deg(yaw)
        if math.isfinite(pitch):
            self.pitch_deg = float(min(PITCH_LIMIT_DEG, max(-PITCH_LIMIT_DEG, pitch)))

    def teleport(self, eye_m, yaw_deg: float | None = None, pitch_deg: float | None = None) -> None:
        """Put the eye at ``eye_m`` (file frame); keep an angle given as None.  In walk mode
        the body then settles onto a floor within step height below its feet, if any."""
        eye = np.asarray(eye_m, dtype=np.float64).reshape(3)
        if np.all(np.isfinite(eye)):
            self.body.feet = eye - self.origin_m - np.array([0.0, self.options.eye_height_m, 0.0])
        self._set_angles(self.yaw_deg if yaw_deg is None else _finite(yaw_deg, self.yaw_deg),
                         self.pitch_deg if pitch_deg is None else _finite(pitch_deg, self.pitch_deg))
        self._accum_s = 0.0
        self.body.vy = 0.0
        if self.mode == "walk":
            self.body.settle()
        else:
            self.body.grounded = False

    def set_spawn(self, eye_m, yaw_deg: float, pitch_deg: float = 0.0) -> None:
        """Where "teleport_spawn" goes (file frame)."""
        self.spawn_eye_m = np.asarray(eye_m, dtype=np.float64).reshape(3).copy()
        self.spawn_yaw_deg = _finite(yaw_deg)
        self.spawn_pitch_deg = _finite(pitch_deg)

    def set_mode(self, mode: str) -> None:
        if mode not in MODES:
            raise ValueError(f"unknown mode {mode!r}; expected one of {', '.join(MODES)}")
        if mode == "noclip" and self.mode != "noclip":
            self._mode_before_noclip = self.mode
        self.mode = mode
        if mode == "walk":
            self.body.vy = 0.0
            self.body.grounded = False
            if self.collider is not None:
                self.body.settle()
        else:
            self.body.grounded = False
            self.body.vy = 0.0

    # -- per frame ----------------------------------------------------------------------------
    def update(self, frame: FrameInput) -> None:
        """Consume one frame of input: events, look, then the fixed steps this frame owes."""
        self.frames += 1
        for event in list(getattr(frame, "events", None) or []):
            self._event(event)
        o = self.options
        frame_s = _finite(frame.frame_s)
        frame_s = min(max(frame_s, 0.0), min(max(_finite(o.max_frame_s, 0.25), 0.0), 1.0))
        sens = self.look_deg_per_px
        dyaw = _finite(_finite(frame.look_dx_px) * sens)
        dpitch = _finite(_finite(frame.look_dy_px) * sens) * (1.0 if self.invert_y else -1.0)
        yaw0, pitch0 = self.yaw_deg, self.pitch_deg
        pitch1 = min(PITCH_LIMIT_DEG, max(-PITCH_LIMIT_DEG, pitch0 + dpitch))
        # Yaw is ramped unwrapped (yaw0 + t * dyaw) and wrapped per step; a huge dyaw is
        # reduced first so the ramp stays numerically meaningful.
        if abs(dyaw) > 360.0:
            dyaw = math.fmod(dyaw, 360.0)
        if frame.jump:
            self._jump_pending = True
        # A hand-edited settings file must not stop the physics: sane rates only.
        hz = _finite(o.physics_hz, 120.0)
        dt = 1.0 / (hz if 10.0 <= hz <= 10_000.0 else 120.0)
        self._accum_s += frame_s
        due = int(math.floor(self._accum_s / dt + _STEP_EPS))
        forward, right, up = _axis(frame.forward), _axis(frame.right), _axis(frame.up)
        speed = float(o.walk_speed_m_s) * (float(o.run_factor) if frame.run else 1.0)
        begin = getattr(self.collider, "begin_frame", None)
        if begin is not None and self.mode != "noclip":
            # Asynchronous colliders probe ahead now for the steps of frames to come.
            y = math.radians(yaw0 + dyaw)
            wish = np.array([math.sin(y) * forward + math.cos(y) * right, 0.0,
                             -math.cos(y) * forward + math.sin(y) * right])
            begin(self.body, wish, frame_s, speed, self.mode)
        for i in range(due):
            t = (i + 1) / due
            self._step(wrap_yaw_deg(yaw0 + t * dyaw), pitch0 + t * (pitch1 - pitch0),
                       forward, right, up, speed, dt)
        self._accum_s = max(0.0, self._accum_s - due * dt)
        self._set_angles(yaw0 + dyaw, pitch1)

    def _event(self, event: str) -> None:
        if event == "toggle_fly":
            self.set_mode("fly" if self.mode == "walk" else "walk")
        elif event == "toggle_noclip":
            self.set_mode(self._mode_before_noclip if self.mode == "noclip" else "noclip")
        elif event == "teleport_spawn":
            self.teleport(self.spawn_eye_m, self.spawn_yaw_deg, self.spawn_pitch_deg)
        elif event == "use_door" and self.doors is not None:
            y = math.radians(self.yaw_deg)
            self.doors.use(self.body.feet, np.array([math.sin(y), 0.0, -math.cos(y)]))

    def _step(self, yaw: float, pitch: float, forward: float, right: float, up: float,
              speed: float, dt: float) -> None:
        self.steps += 1
        # The same directions as Camera.forward / forward_flat / right, without the object.
        sy, cy = math.sin(math.radians(yaw)), math.cos(math.radians(yaw))
        if self.mode == "walk":
            wx, wy, wz = sy * forward + cy * right, 0.0, -cy * forward + sy * right
        else:
            sp, cp = math.sin(math.radians(pitch)), math.cos(math.radians(pitch))
            wx = sy * cp * forward + cy * right
            wy = sp * forward + up
            wz = -cy * cp * forward + sy * right
        n = math.sqrt(wx * wx + wy * wy + wz * wz)
        scale = speed * dt / n if n > 1.0 else speed * dt  # diagonal input is not faster
        move = np.array([wx * scale, wy * scale, wz * scale])
        if self.doors is not None:
            self.doors.step(self.body, move, dt, walking=self.mode != "noclip")
        if self.mode == "noclip":
            self.body.step_noclip(move)
        elif self.mode == "fly":
            self.body.step_fly(move)
        else:
            jump = self._jump_pending
            self._jump_pending = False
            self.body.step_walk(move, jump, dt)
        if not np.all(np.isfinite(self.body.feet)):
            # Defence in depth: a collider returning NaN must not poison the pose.
            self.body.feet = np.nan_to_num(self.body.feet, nan=0.0, posinf=0.0, neginf=0.0)
            self.body.vy = 0.0

    # -- exact state (recordings) -------------------------------------------------------------
    def snapshot(self) -> dict:
        """Everything the motion depends on, as JSON-able numbers (float repr round-trips
        exactly), so a replay started from it reproduces the path bit for bit."""
        b = self.body
        return {
            "feet_scene_m": [float(v) for v in b.feet], "vy_m_s": float(b.vy),
            "grounded": bool(b.grounded), "yaw_deg": float(self.yaw_deg),
            "pitch_deg": float(self.pitch_deg), "mode": self.mode,
            "mode_before_noclip": self._mode_before_noclip, "accum_s": float(self._accum_s),
            "jump_pending": bool(self._jump_pending),
            "spawn_eye_m": [float(v) for v in self.spawn_eye_m],
            "spawn_yaw_deg": float(self.spawn_yaw_deg), "spawn_pitch_deg": float(self.spawn_pitch_deg),
            "origin_m": [float(v) for v in self.origin_m],
            "doors": None if self.doors is None else self.doors.snapshot(),
        }

    def restore(self, state: dict) -> None:
        """Set the state saved by `snapshot` (the scene's origin is kept from the constructor)."""
        b = self.body
        b.feet = np.asarray(state["feet_scene_m"], dtype=np.float64).reshape(3).copy()
        b.vy = float(state["vy_m_s"])
        b.grounded = bool(state["grounded"])
        self.yaw_deg = float(state["yaw_deg"])
        self.pitch_deg = float(state["pitch_deg"])
        self.mode = state["mode"] if state["mode"] in MODES else "walk"
        self._mode_before_noclip = state.get("mode_before_noclip", "walk")
        self._accum_s = float(state["accum_s"])
        self._jump_pending = bool(state["jump_pending"])
        self.spawn_eye_m = np.asarray(state["spawn_eye_m"], dtype=np.float64).reshape(3).copy()
        self.spawn_yaw_deg = float(state["spawn_yaw_deg"])
        self.spawn_pitch_deg = float(state["spawn_pitch_deg"])
        if self.doors is not None and state.get("doors"):
            self.doors.restore(state["doors"])

    @property
    def door_moves(self) -> int:
        """Grows whenever a door leaf moved (0 without doors): the viewer redraws on a change."""
        return 0 if self.doors is None else self.doors.moves

    # -- diagnostics --------------------------------------------------------------------------
    @property
    def stats(self) -> dict:
        """steps, frames, mode, grounded, floor_y_m (file frame y or None), blocked_by (object
        index or None), blocked_at_m (file frame feet or None), substeps, min_clearance_m,
        and the collider's own counters (``disagreements`` etc. for collision "both")."""
        b = self.body
        out = {
            "steps": self.steps,
            "frames": self.frames,
            "substeps": b.substeps,
            "mode": self.mode,
            "grounded": b.grounded,
            "floor_y_m": None if b.floor_y is None else float(b.floor_y + self.origin_m[1]),
            "ground_object": b.ground_object,
            "blocked_by": b.blocked_by,
            "blocked_at_m": None if b.blocked_at is None else (b.blocked_at + self.origin_m).tolist(),
            "min_clearance_m": b.min_clearance_m,
            "disagreements": 0,
            "doors_opened": [] if self.doors is None else list(self.doors.opened),
        }
        extra = getattr(self.collider, "stats", None)
        if isinstance(extra, dict):
            out.update(extra)
        return out

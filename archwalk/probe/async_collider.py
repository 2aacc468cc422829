"""`AsyncIdProbeCollider`: collision from the object-ID probe without ever waiting for the GPU.

The viewer's collider for ``collision = "idbuffer"`` (`archwalk.probe.factory.make_collider`).
See `archwalk.probe.idprobe` for the probe itself and `archwalk.probe.cache` for how late
answers are made safe (a query no read-back probe covers makes the body hold still).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from archwalk.probe.cache import HOLD, ProbeCache
from archwalk.probe.idprobe import DEFAULT_RESOLUTION, IdProbe
from archwalk.walk.body import SKIN_M, UP
from archwalk.walk.collide import GroundHit, SweepBox, SweepHit


PROBES_PER_FRAME = 5  # at most: along the wish, the last motion and the last slide; down; up


class AsyncIdProbeCollider:
    """An ID-buffer collider that never waits for the GPU: probes are submitted each frame
    (`begin_frame`, called by the `Controller`) ahead of the body — along the wanted and the
    last actual direction of motion and along the last slide (so a body stopped against a wall
    learns what lies along it), down under the feet and, when rising, up — wide and deep
    enough for the motion until they are read back ``latency_frames`` frames later (default
    2), into a `ProbeCache` the physics steps query.  Where no read-back probe covers a
    query the body holds still (``stats["holds"]`` counts them), so it never moves into space
    no probe has seen.  Owns an `IdProbe` of its own: call `release()`."""

    exact = False
    name = "idbuffer-async"

    def __init__(self, ctx, scene, *, resolution: int = DEFAULT_RESOLUTION,
                 latency_frames: int = 2, max_slope_deg: float = 45.0,
                 lateral_margin_m: float = 0.15):
        self.latency_frames = max(1, int(latency_frames))
        self.probe = IdProbe(ctx, scene, resolution=resolution,
                             ring=PROBES_PER_FRAME * (self.latency_frames + 1))
        self.cache = ProbeCache(size=2 * (self.latency_frames + 1))
        self.min_normal_y = math.cos(math.radians(max_slope_deg)) - 1e-9
        self.margin = float(lateral_margin_m)
        self.frame = 0
        self._pending = deque()
        # measured_latency_frames: frames between a probe's submission and its read-back, at
        # the last read-back (None until one came back).
        self.stats = {"holds": 0, "probes": 0, "measured_latency_frames": None}
        # Swinging door leaves (`archwalk.walk.door_motion.DoorSet`, set by the factory): the
        # controller moves them, the probes draw them where they are.
        self.doors = None

    @property
    def label(self) -> str:
        return f"idbuffer (async, {self.latency_frames}-frame latency)"

    def begin_frame(self, body, wish, frame_s: float, speed: float, mode: str) -> None:
        """Submit this frame's probes around ``body`` and take in those now old enough."""
        self.frame += 1
        o = body.o
        R = body.radius + SKIN_M
        step_h, top = float(o.step_height_m), float(o.body_height_m)
        frames = self.latency_frames + 1
        look = max(speed, 0.1) * max(frame_s, 1.0 / 120.0) * frames + 0.1
        fall = abs(body.vy) * max(frame_s, 1.0 / 120.0) * frames + 0.5
        dirs = []
        for v in (wish, getattr(body, "last_motion", None), getattr(body, "slide_hint", None)):
            if v is None:
                continue
            h = np.array([v[0], 0.0, v[2]], dtype=float)
            n = float(np.linalg.norm(h))
            if n > 1e-9 and all(float(h @ d) / n < math.cos(math.radians(5.0)) for d in dirs):
                dirs.append(h / n)
        back = 0.1  # start behind the axis: a body pushed back stays inside the box
        for d in dirs:
            centre = body.feet + UP * (0.5 * (step_h + top)) - d * back
            # Taller than the body by a stair flight's worth of the look-ahead each way, so
            # the body climbing or descending stays inside it.
            box = SweepBox(centre, d, UP.copy(), R + self.margin, 0.5 * (top - step_h) + 0.3,
                           back + R + look)
            self._submit(("sweep",), box)
        # The floor box is at most ~1 m wider than the body each way: its pixels must stay
        # much smaller than the footprint (a faster body holds until it is covered again).
        half = max(0.7 * body.radius, R) + min(look, 1.0) + self.margin
        rise = 0.5
        down_box = SweepBox(body.feet + UP * (step_h + rise), -UP, np.array([0.0, 0.0, -1.0]),
                            half, half, step_h + rise + step_h + fall)
        self._submit(("ground", "sweep"), down_box)
        if mode == "fly" or body.vy > 0:
            up_box = SweepBox(body.feet + UP * (top - 0.3), UP.copy(), np.array([0.0, 0.0, -1.0]),
                              R + self.margin, R + self.margin, 0.3 + look + fall)
            self._submit(("sweep",), up_box)
        while self._pending and self._pending[0][0] <= self.frame - self.latency_frames:
            submitted, slot, kinds, box = self._pending.popleft()
            image = self.probe.read(slot)
            self.stats["measured_latency_frames"] = self.frame - submitted
            if image is not None:
                for kind in kinds:
                    self.cache.add(kind, box, image.distance_m, image.ids)

    def _submit(self, kinds, box) -> None:
        self.probe.follow_doors(self.doors)
        slot = self.probe.submit_sweep(box, tag="async")
        self._pending.append((self.frame, slot, kinds, box))
        self.stats["probes"] += 1

    def sweep(self, box: SweepBox) -> SweepHit | None:
        hit = self.cache.sweep(box)
        if hit is HOLD:
            self.stats["holds"] += 1
            return SweepHit(box.half_width_m, -1, -np.asarray(box.forward, float), 0.0)
        return hit

    def ground(self, feet, radius_m, up_m, down_m) -> GroundHit | None:
        hit = self.cache.ground(feet, 0.7 * float(radius_m), up_m, down_m, self.min_normal_y)
        if hit is HOLD:
            self.stats["holds"] += 1
            return GroundHit(float(feet[1]), np.array([0.0, 1.0, 0.0]), -1, True)
        return hit

    def observe(self, feet, direction, box) -> None:
        """Nothing to compare."""

    def release(self) -> None:
        self.probe.release()


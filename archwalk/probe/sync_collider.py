"""`IdProbeCollider`: collision from the object-ID probe, read back at once (a stall per query).

Exact per-step answers from the GPU, the price being a wait for the GPU at every physics step;
``archwalk walk --collision idbuffer`` uses it (an offscreen walk has no frame to hide the wait
in).  The viewer uses `archwalk.probe.async_collider.AsyncIdProbeCollider` instead.  Through its
``submit`` / ``collect`` / ``drain`` methods it also serves `archwalk.walk.collide.BothCollider`,
which compares it with the rays through the probe's ring without stalling.
"""

from __future__ import annotations

import math

import numpy as np

from archwalk.probe.idprobe import IdProbe, nearest_in
from archwalk.walk.collide import GroundHit, SweepBox, SweepHit

class IdProbeCollider:
    """A collider answering from the ID buffer alone (`archwalk.walk.collide` interface):
    ``sweep`` for horizontal motion, a down-looking box for ``ground``; no exact contacts,
    so the body limits its motion by the sweep (``exact = False``)."""

    exact = False
    name = "idbuffer"
    label = "idbuffer (sync, reads back every step)"
    latency_frames = 0  # every answer belongs to the step that asked for it

    def __init__(self, probe: IdProbe, *, max_slope_deg: float = 45.0, doors=None):
        self.probe = probe
        self.min_normal_y = math.cos(math.radians(max_slope_deg)) - 1e-9
        # Swinging door leaves (`archwalk.walk.door_motion.DoorSet`): the controller moves
        # them, the probe draws them where they are.
        self.doors = doors

    def sweep(self, box: SweepBox) -> SweepHit | None:
        self.probe.follow_doors(self.doors)
        return self.probe.sweep(box)

    def ground(self, feet, radius_m, up_m, down_m) -> GroundHit | None:
        half = 0.7 * float(radius_m)
        centre = np.asarray(feet, float) + np.array([0.0, up_m, 0.0])
        box = SweepBox(centre, np.array([0.0, -1.0, 0.0]), np.array([0.0, 0.0, -1.0]),
                       half, half, float(up_m + down_m))
        self.probe.follow_doors(self.doors)
        hit = self.probe.sweep(box)
        if hit is None:
            return None
        n = np.asarray(hit.normal, float)  # faces back up the down-looking sweep
        n = -n if n[1] < 0 else n
        return GroundHit(float(centre[1] - hit.distance_m), n, hit.object_index,
                         bool(n[1] >= self.min_normal_y))

    def observe(self, feet, direction, box) -> None:
        """Nothing to compare."""

    # -- asynchronous use (BothCollider compares without stalling) ------------------------
    def submit(self, box: SweepBox, tag) -> None:
        """Start a sweep probe of ``box``; its answer comes back from `collect` with ``tag``
        `IdProbe.latency_frames` submissions later."""
        self.probe.follow_doors(self.doors)
        self.probe.submit_sweep(box, tag=("collider", tag))

    def _answers(self, images) -> list:
        return [(nearest_in(img), img.tag[1]) for img in images
                if img is not None and img.kind == "sweep" and isinstance(img.tag, tuple)
                and len(img.tag) == 2 and img.tag[0] == "collider"]

    def collect(self) -> list:
        """[(SweepHit or None, tag)] of the submission read back now (none or one)."""
        return self._answers([self.probe.poll()])

    def drain(self) -> list:
        """[(SweepHit or None, tag)] of every submission still in flight."""
        return self._answers(self.probe.drain())

    def release(self) -> None:
        self.probe.release()


"""Swinging doors: each leaf's rigid pose about its hinge and the state machine that moves it.

Pure CPU, scene frame, metres, +Y up.  A leaf (`archwalk.walk.doors.DoorLeaf`) turns about a
vertical axis through ``leaf.hinge_point(side)`` by ``theta = hinge_end * side * angle`` degrees
(right-handed about +Y), where ``angle`` >= 0 is how far it is open and ``side`` (+1 / -1) the
face of the leaf it swings towards (+t / -t): with ``w = up x t`` the free edge, at ``-hinge_end
* w`` from the hinge, moves along ``up x (-hinge_end w) = hinge_end t`` for positive theta.

States: closed -> opening -> open -> closing -> closed.  A leaf starts opening when the visitor
walks towards it from within ``WalkOptions.door_trigger_m`` (mode "auto") or presses E (the
"use_door" event: the nearest leaf in front within reach, modes "auto" and "key"), always
swinging away from the visitor (a leaf swinging the other way first closes, then turns round).
An open leaf closes once the visitor is ``door_trigger_m`` + body radius from its closed
footprint and outside the circle it sweeps.  How far it opens: up to `MAX_OPEN_DEG`, less where
a static surface is in the way (`clear_angle`).  ``door_opening`` is read at every step: switched
to "off" the open leaves close and E does nothing (a scene loaded with "off" has no `DoorSet`:
its doors are walls until it is loaded again).

Never trapping the body: before each move the leaf's new pose is tested against the visitor's
capsule; a move that would bring it within ``radius + SKIN_M / 2`` of the capsule's axis, and
nearer than it is, is not made (the leaf waits), so a leaf pushes nothing and the body can
always walk away.  The body itself collides with the leaf at its current pose through
`archwalk.walk.door_caster.DoorCaster`.
"""

from __future__ import annotations

import math

import numpy as np

from archwalk.walk.body import SKIN_M
from archwalk.walk.doors import ATTACHMENT_REACH_M, DoorLeaf
from archwalk.walk.raycast import RayCaster

STATES = ("closed", "opening", "open", "closing")
MAX_OPEN_DEG = 90.0
CLEAR_STEP_DEG = 3.0
CLEAR_MARGIN_M = 0.005
CLEAR_FRACTIONS = (0.4, 0.7, 1.0)  # sample lines across the leaf from the hinge
USE_REACH_M = 0.5                  # E reaches this much beyond the trigger distance
SWEEP_MARGIN_M = 0.1


def rotation_y(theta_deg: float) -> np.ndarray:
    """(3, 3) right-handed rotation about +Y by ``theta_deg``."""
    c, s = math.cos(math.radians(theta_deg)), math.sin(math.radians(theta_deg))
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


class LeafPose:
    """A rigid turn about a vertical axis: ``pivot`` (3,) and ``rotation`` (3, 3)."""

    def __init__(self, pivot: np.ndarray, theta_deg: float):
        self.pivot = np.asarray(pivot, np.float64)
        self.theta_deg = float(theta_deg)
        self.rotation = rotation_y(theta_deg)

    def to_world(self, points: np.ndarray) -> np.ndarray:
        """Closed-leaf points (..., 3) to where they are in this pose."""
        return (points - self.pivot) @ self.rotation.T + self.pivot

    def to_local(self, points: np.ndarray) -> np.ndarray:
        """World points (..., 3) into the closed leaf's frame."""
        return (points - self.pivot) @ self.rotation + self.pivot

    def matrix(self) -> np.ndarray:
        """(4, 4) float64 model matrix (column vectors): closed leaf -> this pose."""
        m = np.eye(4)
        m[:3, :3] = self.rotation
        m[:3, 3] = self.pivot - self.rotation @ self.pivot
        return m


def clear_angle(leaf: DoorLeaf, side: int, static_caster) -> float:
    """How far (degrees, a multiple of `CLEAR_STEP_DEG`, at most `MAX_OPEN_DEG`) ``leaf`` can
    swing towards ``side`` before lines across it (at 40 and 70 % of its width from the hinge
    and half its thickness in from the free edge, from 10 cm above its bottom to 10 cm below its
    top) come within half its thickness + `CLEAR_MARGIN_M` of static geometry, and nearer than
    they are closed (a leaf modelled touching its frame still opens)."""
    pivot = leaf.hinge_point(side)
    radius = 0.5 * leaf.thickness_m + CLEAR_MARGIN_M
    lines = []
    for f in CLEAR_FRACTIONS:
        from_hinge = min(f * leaf.width_m, leaf.width_m - 0.5 * leaf.thickness_m)
        p = leaf.centre + leaf.hinge_end * (0.5 * leaf.width_m - from_hinge) * leaf.width_axis
        lo = np.array([p[0], leaf.bottom_y_m + 0.1, p[2]])
        hi = np.array([p[0], leaf.bottom_y_m + leaf.height_m - 0.1, p[2]])
        lines.append((lo, hi, _nearest(static_caster, lo, hi, radius)))
    reached = 0.0
    for k in range(1, int(MAX_OPEN_DEG / CLEAR_STEP_DEG) + 1):
        angle = k * CLEAR_STEP_DEG
        pose = LeafPose(pivot, leaf.hinge_end * side * angle)
        for lo, hi, closed in lines:
            near = _nearest(static_caster, pose.to_world(lo), pose.to_world(hi), radius)
            if near < closed - 1e-3:
                return reached
        reached = angle
    return reached


def _nearest(caster, a, b, radius: float) -> float:
    """Distance from segment ab to the nearest triangle within ``radius``, else inf."""
    dist = caster.capsule_contacts(a, b, radius)[3]
    return float(np.min(dist)) if len(dist) else math.inf


class DoorSet:
    """The swinging leaves of a scene and their state.

    leaves: `DoorLeaf` list (their ``max_open_deg`` is filled in here from ``static_caster``,
    the caster over everything that does not move).  options: `WalkOptions` (``door_opening``,
    ``door_trigger_m``, ``door_speed_deg_s``, ``body_radius_m``, ``body_height_m``).

    ``caster(k)``: a BVH over leaf k's triangles in its closed pose (its local frame), built
    the first time a query comes near the leaf (a BVH build costs milliseconds, a house has
    many doors);
    ``angle_deg[k]`` how far it is open, ``side[k]`` which way it swings, ``state[k]``;
    ``opened``: the names of the leaves' objects in the order they first opened;
    ``moves``: grows by one whenever a leaf moves (the viewer redraws when it changed)."""

    def __init__(self, leaves: list[DoorLeaf], options, static_caster):
        self.leaves = leaves
        self.options = options
        self._casters: list[RayCaster | None] = [None] * len(leaves)
        n = len(leaves)
        self.angle_deg = np.zeros(n)
        self.side = np.ones(n, dtype=np.int64)
        self.state = ["closed"] * n
        self._turn_to = [0] * n  # a side to open towards once closed (0: none)
        self.opened: list[str] = []
        self.moves = 0
        for leaf in leaves:
            leaf.max_open_deg = {s: clear_angle(leaf, s, static_caster) for s in (1, -1)}
        self._centres = np.array([leaf.centre for leaf in leaves]).reshape(-1, 3)
        self._widths = np.array([leaf.width_axis for leaf in leaves]).reshape(-1, 3)
        self._half_widths = np.array([0.5 * leaf.width_m for leaf in leaves])
        # Bounding spheres of every pose (centre at the hinge's middle, both faces, handles).
        self.sphere_centre = np.array([leaf.hinge_point(1) + [0.0, 0.5 * leaf.height_m, 0.0]
                                       for leaf in leaves]).reshape(-1, 3)
        self.sphere_radius = np.array([math.hypot(leaf.width_m + 2.0 * leaf.thickness_m
                                                  + ATTACHMENT_REACH_M, 0.5 * leaf.height_m
                                                  + ATTACHMENT_REACH_M) for leaf in leaves])

    def __len__(self) -> int:
        return len(self.leaves)

    def caster(self, k: int) -> RayCaster:
        """The BVH of leaf ``k`` in its closed pose (object ids: the leaf's object)."""
        if self._casters[k] is None:
            leaf = self.leaves[k]
            ids = np.full(len(leaf.triangles), leaf.object_index, np.int32)
            self._casters[k] = RayCaster(leaf.triangles, ids)
        return self._casters[k]

    # -- exact state (recordings) ---------------------------------------------------------
    def snapshot(self) -> dict:
        """Every leaf's angle, side, state and pending turn, and the names opened, as JSON-able
        values (a replay started from it moves the leaves bit for bit as recorded)."""
        return {"angle_deg": [float(a) for a in self.angle_deg],
                "side": [int(s) for s in self.side], "state": list(self.state),
                "turn_to": [int(t) for t in self._turn_to], "opened": list(self.opened)}

    def restore(self, state: dict) -> None:
        """Set what `snapshot` saved; a snapshot of another door count is ignored (another
        model, or other door settings)."""
        if len(state.get("angle_deg", ())) != len(self):
            return
        self.angle_deg = np.asarray(state["angle_deg"], np.float64).copy()
        self.side = np.asarray(state["side"], np.int64).copy()
        self.state = [s if s in STATES else "closed" for s in state["state"]]
        self._turn_to = [int(t) for t in state["turn_to"]]
        self.opened = [str(n) for n in state["opened"]]
        self.moves += 1

    # -- poses ----------------------------------------------------------------------------
    def pose(self, k: int, angle_deg: float | None = None) -> LeafPose:
        leaf = self.leaves[k]
        angle = self.angle_deg[k] if angle_deg is None else angle_deg
        side = int(self.side[k])
        return LeafPose(leaf.hinge_point(side), leaf.hinge_end * side * float(angle))

    def model_matrices(self) -> dict[int, np.ndarray]:
        """{leaf index: (4, 4) model matrix} of the leaves that are not closed."""
        return {k: self.pose(k).matrix() for k in range(len(self)) if self.angle_deg[k] > 0.0}

    # -- commands -------------------------------------------------------------------------
    def open(self, k: int, side: int) -> None:
        """Start swinging leaf ``k`` open towards ``side`` (+1: +t, -1: -t)."""
        if self.angle_deg[k] <= 0.0 or self.side[k] == side:
            self.side[k] = side
            self.state[k] = "opening"
            self._turn_to[k] = 0
        else:
            self.state[k] = "closing"
            self._turn_to[k] = side
        name = self.leaves[k].name
        if name not in self.opened:
            self.opened.append(name)

    def close(self, k: int) -> None:
        self.state[k] = "closing"
        self._turn_to[k] = 0

    def use(self, feet: np.ndarray, facing: np.ndarray) -> int | None:
        """E pressed by a visitor at ``feet`` facing ``facing`` (horizontal unit): toggle the
        nearest leaf in front within reach; its index, or None."""
        if self.options.door_opening == "off":
            return None
        best, best_d = None, self.options.door_trigger_m + USE_REACH_M
        for k in range(len(self)):
            d, closest, _ = self._near(k, feet)
            ahead = float(np.dot(facing[[0, 2]], (closest - feet)[[0, 2]])) > 0.0
            if (d < best_d and self._beside(self.leaves[k], feet)
                    and (ahead or d < self.options.body_radius_m + SWEEP_MARGIN_M)):
                best, best_d = k, d
        if best is None:
            return None
        if self.state[best] in ("closed", "closing"):
            self.open(best, -self._near(best, feet)[2])
        else:
            self.close(best)
        return best

    # -- per fixed step -------------------------------------------------------------------
    def step(self, body, move: np.ndarray, dt: float, walking: bool) -> bool:
        """Advance every leaf by one fixed step ``dt`` (seconds) for a body about to move by
        ``move`` (the step's wished displacement, metres); ``walking``: whether the body
        collides (walk or fly mode; noclip opens nothing).  True when a leaf moved.  Without a
        body (None) the leaves only carry on swinging as commanded (`open`, `close`)."""
        o = self.options
        if body is None:
            return any([self._swing(k, None, dt) for k in range(len(self))])
        feet = body.feet
        moved = False
        # Only leaves within reach or not closed need a look (a house has many doors).
        reach = o.door_trigger_m + o.body_radius_m + USE_REACH_M
        busy = np.flatnonzero((self._distances(feet) < reach)
                              | np.array([s != "closed" for s in self.state]))
        for k in busy:
            leaf = self.leaves[k]
            d, closest, body_side = self._near(k, feet)
            state = self.state[k]
            if walking and o.door_opening == "auto" and state in ("closed", "closing"):
                toward = float(np.dot(move[[0, 2]], (closest - feet)[[0, 2]])) > 0.0
                if d < o.door_trigger_m and toward and self._beside(leaf, feet):
                    self.open(k, -body_side)
            elif state in ("opening", "open") and (o.door_opening == "off"
                                                   or self._left(k, feet, d)):
                self.close(k)   # behind the visitor, or door opening was switched off
            moved |= self._swing(k, body, dt)
        return moved

    def _distances(self, feet: np.ndarray) -> np.ndarray:
        """(L,) horizontal distance from ``feet`` to each closed leaf's footprint, metres."""
        rel = feet - self._centres
        along = np.clip(np.einsum("lk,lk->l", rel, self._widths), -self._half_widths,
                        self._half_widths)
        off = rel - along[:, None] * self._widths
        return np.hypot(off[:, 0], off[:, 2])

    def _near(self, k: int, feet: np.ndarray):
        """(horizontal distance from ``feet`` to the closed leaf's footprint, its closest
        point, the side of the leaf the feet are on: +1 / -1)."""
        leaf = self.leaves[k]
        rel = feet - leaf.centre
        along = float(np.clip(rel @ leaf.width_axis, -0.5 * leaf.width_m, 0.5 * leaf.width_m))
        closest = leaf.centre + along * leaf.width_axis
        off = feet - closest
        d = math.hypot(float(off[0]), float(off[2]))
        return d, closest, (1 if float(rel @ leaf.thin_axis) >= 0.0 else -1)

    def _beside(self, leaf: DoorLeaf, feet: np.ndarray) -> bool:
        """Whether a body at ``feet`` overlaps the leaf's height (doors of other floors stay)."""
        return (feet[1] < leaf.bottom_y_m + leaf.height_m
                and feet[1] + self.options.body_height_m > leaf.bottom_y_m)

    def _left(self, k: int, feet: np.ndarray, d: float) -> bool:
        """Whether the visitor is far enough away for leaf ``k`` to close behind them."""
        o, leaf = self.options, self.leaves[k]
        if d <= o.door_trigger_m + o.body_radius_m:
            return False
        hinge = leaf.hinge_point(int(self.side[k]))
        to_hinge = math.hypot(float(feet[0] - hinge[0]), float(feet[2] - hinge[2]))
        return to_hinge > leaf.width_m + 2.0 * leaf.thickness_m + o.body_radius_m + SWEEP_MARGIN_M

    def _swing(self, k: int, body, dt: float) -> bool:
        leaf = self.leaves[k]
        opening = self.state[k] in ("opening", "open")
        target = leaf.max_open_deg[int(self.side[k])] if opening else 0.0
        angle = float(self.angle_deg[k])
        if angle == target:
            if self.state[k] == "closing" and self._turn_to[k]:
                self.side[k], self._turn_to[k] = self._turn_to[k], 0
                self.state[k] = "opening"
            elif self.state[k] in ("opening", "closing"):
                self.state[k] = "open" if opening else "closed"
            return False
        delta = float(self.options.door_speed_deg_s) * dt
        new = min(target, angle + delta) if target > angle else max(target, angle - delta)
        if self._blocked_by_body(k, body, angle, new):
            return False
        self.angle_deg[k] = new
        self.moves += 1
        return True

    def body_distance(self, k: int, body, angle_deg: float | None = None,
                      reach_m: float = 1.0) -> float:
        """Distance (metres) from the body's capsule axis, feet to head, to leaf ``k`` at
        ``angle_deg`` (default: its current angle); inf beyond ``reach_m``.  The capsule and the
        leaf overlap where this is below ``body.radius``."""
        a, b, _ = body._segment(lifted=False)
        pose = self.pose(k, angle_deg)
        dist = self.caster(k).capsule_contacts(pose.to_local(a), pose.to_local(b), reach_m)[3]
        return float(dist.min()) if len(dist) else math.inf

    def _blocked_by_body(self, k: int, body, angle: float, new: float) -> bool:
        if body is None or getattr(body, "collider", None) is None:
            return False
        keep = body.radius + 0.5 * SKIN_M
        after = self.body_distance(k, body, new, keep)
        if after >= keep:
            return False
        return after <= self.body_distance(k, body, angle, keep)

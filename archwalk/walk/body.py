"""The visitor's body: a vertical capsule moved one fixed physics step at a time.

Design (and why)
----------------
* **State** is the feet point (bottom of the capsule) in the scene frame, float64, and a
  vertical speed.  Everything is deterministic float64 numpy: the same steps give the same
  bits, which is what makes recordings replay exactly.
* **Sub-steps no longer than radius / 2.**  Each fixed step's displacement is cut into pieces
  of at most ``radius / 2`` (0.125 m).  After a piece the capsule's axis has moved less than
  its radius, so it can never jump across a surface: the closest point of any wall it now
  touches is still on the side it came from, and the push-out goes back that way.  That is the
  anti-tunnelling guarantee at any speed and frame rate (a 5 cm wall at 30 m/s stops it).
* **Walking uses a lifted capsule** for horizontal collision: the capsule spans from
  ``step_height`` above the feet to the top of the head.  Whatever is lower than the step
  height never blocks; the ground probe then lifts the feet onto it if its top is walkable
  (stairs, thresholds, kerbs).  Everything from the step height up to the head blocks
  (railings, fences, tables, low walls, a beam at head height).  This avoids the classic
  "step-up attempt" (lift, move, drop) and its failure cases: a step is simply a floor within
  reach of the ground probe.
* **Horizontal push-out** (walking): every triangle closer than radius + skin to the lifted
  segment gives a constraint "move at least ``depth`` along ``n``", where ``n`` is the
  horizontal direction from the contact point to the axis and ``depth`` is what it takes for
  that point to be ``radius + skin`` away (``sqrt(R^2 - dy^2) - |horizontal offset|``, exact
  for the rounded ends too).  The constraints are solved together by a few Gauss-Seidel
  passes (corners: two walls at once; duplicates from one wall's many triangles are already
  satisfied) and re-checked against fresh contacts.  A gap narrower than 2 (radius + skin)
  has no solution on the far side, so the body is pushed back out: 0.5 m is impassable.
* **Slide**: after each piece the rest of the step's displacement loses its component into
  the touching surfaces (and only that), so the body glides along walls and into corners and
  never stops dead on a grazing contact.
* **Ground**: nine rays down (centre and a ring at 0.7 radius) from ``step_height`` above the
  feet; the highest walkable hit within ``step_height`` above or below the feet is the floor.
  Within reach the feet snap to it (walking down stairs and slopes sticks to the floor);
  otherwise the body falls under gravity.  Walkable = normal within ``max_slope_deg`` of up.
* **Airborne and fly mode** use the full capsule (feet to head) with 3-D push-out: landing,
  head bumps and sliding off edges come out of the same solver.
* Where the collider has no exact contacts (the object-ID buffer), horizontal motion is
  limited by a swept box along the motion (the probe's view) instead, with the slide taken
  from the probe's normal estimate.

All lengths are metres, positions are scene frame (file frame minus ``Scene.origin_m``).
"""

from __future__ import annotations

import math

import numpy as np

from archwalk.walk.collide import SweepBox

UP = np.array([0.0, 1.0, 0.0])
SKIN_M = 0.01          # contact offset: the body rests 1 cm off a surface
MARGIN_M = 0.005       # contacts this much beyond the skin still clip the velocity (no jitter)
MAX_FALL_M_S = 60.0    # terminal speed, keeps a fall through an open model bounded
SOLVER_PASSES = 6
OUTER_ITERATIONS = 3


class Body:
    """A capsule body.  ``feet`` (3,) scene frame; ``vy`` vertical speed m/s (+up)."""

    def __init__(self, options, collider=None):
        self.o = options
        self.collider = collider
        self.feet = np.zeros(3)
        self.vy = 0.0
        self.grounded = False
        self.ground_object = -1
        self.floor_y: float | None = None
        self.blocked_by: int | None = None       # object index of the last blocking contact
        self.blocked_at: np.ndarray | None = None  # feet where it was blocked, scene frame
        self.min_clearance_m = math.inf           # nearest surface to the capsule seen, metres
        self.substeps = 0
        self._flying = False
        self._dt = 1.0 / 120.0  # the current fixed step, seconds (set by step_walk)
        self.last_motion = np.zeros(3)  # displacement of the last fixed step, metres
        self.slide_hint = np.zeros(3)   # unit direction of the last slide along a surface

    # -- geometry -------------------------------------------------------------------------
    @property
    def radius(self) -> float:
        return float(self.o.body_radius_m)

    def _segment(self, lifted: bool):
        """Capsule axis (a, b) for the current feet, with radius R = radius + skin."""
        R = self.radius + SKIN_M
        bottom = float(self.o.step_height_m) if lifted else 0.0
        top = float(self.o.body_height_m)
        ya = bottom + R
        yb = max(ya, top - R)
        return self.feet + UP * ya, self.feet + UP * yb, R

    # -- public steps ---------------------------------------------------------------------
    def step_noclip(self, move) -> None:
        self.feet = self.feet + move
        self.grounded = False
        self.vy = 0.0

    def step_fly(self, move) -> None:
        self._flying = True
        self.grounded = False
        self.vy = 0.0
        before = self.feet.copy()
        if self.collider is None:
            self.feet = self.feet + move
        else:
            self._move(move, airborne=True)
        self.last_motion = self.feet - before

    def step_walk(self, move_h, jump: bool, dt: float) -> None:
        """One fixed step of walking: ``move_h`` (3,) the horizontal displacement wanted."""
        if self.collider is None:
            self.feet = self.feet + np.array([move_h[0], 0.0, move_h[2]])
            return
        o = self.o
        self._flying = False
        self._dt = float(dt)
        if jump and self.grounded:
            self.vy = float(o.jump_speed_m_s)
            self.grounded = False
        if not self.grounded:
            self.vy = max(-MAX_FALL_M_S, self.vy - float(o.gravity_m_s2) * dt)
        dy = 0.0 if self.grounded else self.vy * dt
        move = np.array([move_h[0], dy, move_h[2]], dtype=np.float64)
        if np.linalg.norm(move_h) > 0:
            self._observe(move_h)
        before = self.feet.copy()
        self._move(move, airborne=not self.grounded)
        self.last_motion = self.feet - before

    def settle(self) -> None:
        """Find the floor under a freshly placed body (teleport, spawn) without moving it
        sideways: snap onto a floor within step height, else start falling."""
        self.vy = 0.0
        self.grounded = True
        if self.collider is not None:
            self._snap_ground(was_grounded=True)

    # -- the solver -----------------------------------------------------------------------
    def _move(self, move, airborne: bool) -> None:
        length = float(np.linalg.norm(move))
        max_piece = self.radius / 2.0
        n = max(1, int(math.ceil(length / max_piece))) if length > 0 else 1
        piece = move / n
        exact = getattr(self.collider, "exact", True)
        for _ in range(n):
            self.substeps += 1
            if airborne:
                normals = self._piece_air(piece, exact)
            else:
                normals = self._piece_walk(piece, exact)
            # Slide: take the component into touching surfaces out of what is left.
            for _pass in range(2):
                for nrm in normals:
                    into = float(piece @ nrm)
                    if into < 0:
                        piece = piece - into * nrm
            if airborne and self.grounded:
                # Landed during this step: the rest of the step is walking, without the fall.
                piece = np.array([piece[0], 0.0, piece[2]])
                airborne = False

    def _piece_walk(self, piece, exact: bool):
        horiz = np.array([piece[0], 0.0, piece[2]])
        if exact:
            self.feet = self.feet + horiz
            normals = self._resolve(lifted=True, motion=horiz)
        else:
            normals = self._sweep_move(horiz)
        y_before = self.feet[1]
        self._snap_ground(was_grounded=True)
        if exact and abs(self.feet[1] - y_before) > 1e-6 and self.grounded:
            normals += self._resolve(lifted=True, motion=horiz)
        return normals

    def _piece_air(self, piece, exact: bool):
        mode_fly = self._flying
        if exact:
            self.feet = self.feet + piece
            normals = self._resolve(lifted=False, motion=piece)
        else:
            normals = self._sweep_move(np.array([piece[0], 0.0, piece[2]]))
            normals += self._sweep_vertical(float(piece[1]))
        for nrm in normals:
            if nrm[1] < -0.5 and self.vy > 0:
                self.vy = 0.0  # head bump
        if not mode_fly and self.vy <= 0:
            self._snap_ground(was_grounded=False)
        return normals

    def _resolve(self, lifted: bool, motion) -> list:
        """Push the capsule out of everything it overlaps; return the contact normals."""
        normals: list = []
        for _ in range(OUTER_ITERATIONS):
            a, b, R = self._segment(lifted)
            obj, q, s, dist = self.collider.contacts(a, b, R + MARGIN_M)
            cons = self._constraints(q, s, R, lifted, motion)
            if not cons or max(c[1] for c in cons) <= 1e-9:
                # Resolved: what is left within reach is the clearance of the settled body.
                if len(dist):
                    self.min_clearance_m = min(self.min_clearance_m,
                                               float(dist.min()) - self.radius)
            if not cons:
                break
            delta = np.zeros(3)
            worst = 0.0
            for _pass in range(SOLVER_PASSES):
                moved = False
                for nrm, depth, _k in cons:
                    viol = depth - float(nrm @ delta)
                    if viol > 1e-9:
                        delta = delta + viol * nrm
                        moved = True
                if not moved:
                    break
            for nrm, depth, k in cons:
                if depth > 0 or float(nrm @ motion) < 0:
                    normals.append(nrm)
                if depth > worst:
                    worst = depth
                    if float(nrm @ motion) < -1e-12:
                        self.blocked_by = int(obj[k])
                        self.blocked_at = self.feet.copy()
            if worst <= 1e-9:
                break
            self.feet = self.feet + delta
        return normals

    def _constraints(self, q, s, R, lifted: bool, motion):
        cons = []
        for k in range(len(q)):
            u = s[k] - q[k]
            if lifted:
                dy = float(u[1])
                if abs(dy) >= R:
                    continue
                uh = np.array([u[0], 0.0, u[2]])
                lh = float(np.linalg.norm(uh))
                need = math.sqrt(R * R - dy * dy)
                if lh > 1e-9:
                    nrm = uh / lh
                else:
                    nrm = self._fallback_normal(motion, horizontal=True)
                    if nrm is None:
                        continue
                cons.append((nrm, need - lh, k))
            else:
                lu = float(np.linalg.norm(u))
                if lu > 1e-9:
                    nrm = u / lu
                else:
                    nrm = self._fallback_normal(motion, horizontal=False)
                    if nrm is None:
                        continue
                cons.append((nrm, R - lu, k))
        return cons

    @staticmethod
    def _fallback_normal(motion, horizontal: bool):
        """A contact exactly on the axis has no direction: push back against the motion."""
        m = np.array([motion[0], 0.0 if horizontal else motion[1], motion[2]])
        lm = float(np.linalg.norm(m))
        return None if lm < 1e-12 else -m / lm

    def _snap_ground(self, was_grounded: bool) -> None:
        o = self.o
        step = float(o.step_height_m)
        down = step if was_grounded else max(SKIN_M, -self.vy * self._dt) + SKIN_M
        hit = self.collider.ground(self.feet, self.radius, step, down)
        if hit is not None and hit.walkable and hit.height_m >= self.feet[1] - down - 1e-9:
            self.feet = np.array([self.feet[0], hit.height_m, self.feet[2]])
            self.grounded = True
            self.vy = 0.0
            self.floor_y = hit.height_m
            self.ground_object = hit.object_index
        else:
            if self.grounded:
                self.vy = 0.0  # walked off an edge: start falling from rest
            self.grounded = False
            self.ground_object = -1

    # -- sweep-based motion (colliders without exact contacts) ----------------------------
    def motion_box(self, direction, distance_m: float) -> SweepBox:
        """The box the lifted capsule sweeps moving ``distance_m`` along unit ``direction``
        (horizontal): near face through the axis, far face ``radius + skin`` beyond."""
        o = self.o
        bottom = float(o.step_height_m)
        top = float(o.body_height_m)
        R = self.radius + SKIN_M
        centre = self.feet + UP * (0.5 * (bottom + top))
        return SweepBox(centre, direction, UP.copy(), R, 0.5 * (top - bottom), distance_m + R)

    def _observe(self, move_h) -> None:
        obs = getattr(self.collider, "observe", None)
        if obs is None:
            return
        length = float(np.linalg.norm(move_h))
        direction = move_h / length
        obs(self.feet, direction, self.motion_box(direction, length + self.radius))

    def _sweep_vertical(self, dy: float) -> list:
        """Move the feet by ``dy`` limited by a box swept up from the head or down from the
        feet (the body's square footprint, 2 (radius + skin) wide)."""
        if dy == 0.0:
            return []
        R = self.radius + SKIN_M
        up = dy > 0
        start = self.feet + UP * (float(self.o.body_height_m) if up else 0.0)
        box = SweepBox(start, UP.copy() if up else -UP, np.array([0.0, 0.0, -1.0]), R, R,
                       abs(dy) + SKIN_M)
        hit = self.collider.sweep(box)
        if hit is None or hit.distance_m >= abs(dy) + SKIN_M:
            self.feet = self.feet + UP * dy
            return []
        allowed = max(0.0, hit.distance_m - SKIN_M)
        self.feet = self.feet + UP * (allowed if up else -allowed)
        self.blocked_by = hit.object_index
        self.blocked_at = self.feet.copy()
        return [-UP if up else UP.copy()]

    def _sweep_move(self, horiz) -> list:
        """Move by ``horiz`` limited by swept-box hits, sliding up to twice."""
        normals = []
        rest = horiz.copy()
        R = self.radius + SKIN_M
        for _ in range(3):
            length = float(np.linalg.norm(rest))
            if length < 1e-9:
                break
            direction = rest / length
            hit = self.collider.sweep(self.motion_box(direction, length))
            travel = hit.travel_m if hit is not None and np.isfinite(hit.travel_m) else (
                math.inf if hit is None else hit.distance_m - R)
            if travel >= length:
                self.feet = self.feet + rest
                break
            allowed = max(0.0, travel)
            self.feet = self.feet + direction * allowed
            self.min_clearance_m = min(self.min_clearance_m, travel - allowed + SKIN_M)
            if hit.object_index >= 0:  # -1: an ID-buffer "hold", not an object
                self.blocked_by = hit.object_index
                self.blocked_at = self.feet.copy()
            nrm = np.array([hit.normal[0], 0.0, hit.normal[2]])
            ln = float(np.linalg.norm(nrm))
            nrm = -direction if ln < 1e-9 else nrm / ln
            normals.append(nrm)
            rest = direction * (length - allowed)
            into = float(rest @ nrm)
            if into < 0:
                rest = rest - into * nrm
                ln_rest = float(np.linalg.norm(rest))
                if ln_rest > 1e-12:
                    self.slide_hint = rest / ln_rest  # where an asynchronous probe should look
        return normals

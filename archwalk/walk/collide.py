"""Colliders: the small query interface the body (`archwalk.walk.body`) moves against.

A collider answers, in the scene frame (metres, float64):

* ``contacts(a, b, radius) -> (object (K,), point_on_triangle (K,3), point_on_segment (K,3),
  distance (K,))`` — every triangle closer than ``radius`` to the segment a-b (exact colliders
  only; ``exact = True``).  The body resolves penetration from these.
* ``ground(feet, radius, up_m, down_m) -> GroundHit | None`` — the highest surface under the
  body's footprint between ``feet.y + up_m`` and ``feet.y - down_m``.
* ``sweep(box) -> SweepHit | None`` — the nearest surface inside an oriented box swept along
  its forward axis (what an orthographic object-ID probe sees).  The body uses it where there
  are no exact contacts (the ID-buffer collider); `BothCollider` uses it to compare the two.
* ``observe(feet, direction, box)`` — called once per fixed step with the intended horizontal
  motion; `BothCollider` compares the ray and ID-buffer answers here.
* optional ``begin_frame(body, wish, frame_s, speed, mode)`` — called by the `Controller` once
  per frame before its steps; asynchronous colliders
  (`archwalk.probe.async_collider.AsyncIdProbeCollider`) submit their probes ahead of the body here.
* ``label`` and ``latency_frames`` — what the viewer's stats show: which collider runs and how
  many frames late its answers are (`archwalk.probe.factory.describe`).

`RayCollider` wraps the BVH `RayCaster` (or the brute-force `SoupCaster`); the ID-buffer
colliders live in `archwalk.probe` (`IdProbeCollider`, synchronous, and
`AsyncIdProbeCollider`, read back frames late) because they own GL objects, and this package
stays free of GL imports.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass
class GroundHit:
    """A floor under the body: ``height_m`` (scene-frame y), unit ``normal`` (facing up),
    ``object_index`` (-1 unknown), ``walkable`` (slope within the limit)."""

    height_m: float
    normal: np.ndarray
    object_index: int
    walkable: bool


@dataclass
class SweepBox:
    """An oriented box swept along ``forward`` from its near face.

    centre:  (3,) centre of the near face, scene frame.  forward, up: unit (3,) orthogonal.
    half_width_m, half_height_m: the box's cross-section.  far_m: how far ahead it reaches."""

    centre: np.ndarray
    forward: np.ndarray
    up: np.ndarray
    half_width_m: float
    half_height_m: float
    far_m: float

    def right(self) -> np.ndarray:
        return np.cross(self.forward, self.up)


@dataclass
class SweepHit:
    """The nearest surface in a `SweepBox`: distance from the near face along ``forward``
    (metres), the object index, and a unit normal estimate facing back along the sweep."""

    distance_m: float
    object_index: int
    normal: np.ndarray
    travel_m: float = math.inf  # how far a round body (see `round_travel`) can move


def round_travel(distance_m: np.ndarray, box: SweepBox) -> np.ndarray:
    """Per pixel/ray of an n x n sweep grid (row 0 at the bottom): how far a vertical
    cylinder of radius ``box.half_width_m`` on the box's axis can move along ``forward``
    before touching that sample.  A sample at lateral offset x is reached by the cylinder's
    front after ``d - sqrt(R^2 - x^2)``: the box alone would stop a body that meets a wall at
    an angle early, at the box's corner instead of the round body's front."""
    n = distance_m.shape[0]
    x = ((np.arange(n) + 0.5) / n * 2.0 - 1.0) * box.half_width_m
    reach = np.sqrt(np.maximum(box.half_width_m ** 2 - x * x, 0.0))
    return distance_m - reach[None, :]


def ring_offsets(radius_m: float, count: int = 8) -> np.ndarray:
    """Horizontal offsets (count+1, 3): the centre and a ring at 0.7 x radius.

    0.7 keeps the probe points inside the body's footprint (walls stay >= radius away from the
    axis), so a ground ray never starts beyond a wall."""
    ang = np.arange(count) * (2.0 * math.pi / count)
    ring = np.stack([np.cos(ang), np.zeros(count), np.sin(ang)], axis=1) * (0.7 * radius_m)
    return np.vstack([np.zeros((1, 3)), ring])


def box_ray_grid(box: SweepBox, n: int) -> np.ndarray:
    """Origins (n*n, 3) of rays through the pixel centres of an n x n orthographic probe of
    ``box``, row 0 at the bottom (OpenGL's row order)."""
    c = (np.arange(n) + 0.5) / n * 2.0 - 1.0
    right = box.right()
    ys, xs = np.meshgrid(c, c, indexing="ij")
    return (box.centre[None, :]
            + xs.reshape(-1, 1) * box.half_width_m * right[None, :]
            + ys.reshape(-1, 1) * box.half_height_m * box.up[None, :])


class RayCollider:
    """Exact collision by CPU queries on a `RayCaster`-like object (``capsule_contacts``,
    ``cast_batch`` and ``objects_of`` or ``object_ids``)."""

    exact = True
    name = "ray"
    label = "ray"
    latency_frames = 0

    def __init__(self, caster, *, sweep_resolution: int = 32, max_slope_deg: float = 45.0):
        self.caster = caster
        # Swinging door leaves (`archwalk.walk.door_caster.DoorCaster`), for the controller.
        self.doors = getattr(caster, "doors", None)
        # The caster answers the objects of the few triangles a query finds (`objects_of`,
        # from its object runs): no per-triangle array is held here or there.  A caster
        # without runs (the brute-force `SoupCaster`) has its (T,) ``object_ids``.
        self._objects_of = getattr(caster, "objects_of", None)
        self._object_ids = (None if self._objects_of is not None
                            else getattr(caster, "object_ids", None))
        self.sweep_resolution = int(sweep_resolution)
        self.min_normal_y = math.cos(math.radians(max_slope_deg)) - 1e-9

    def _objects(self, tri) -> np.ndarray:
        tri = np.asarray(tri, dtype=np.int64)
        if self._objects_of is not None:
            return self._objects_of(tri).reshape(tri.shape)
        if self._object_ids is None:
            return np.full(tri.shape, -1, dtype=np.int64)
        found = np.asarray(self._object_ids)[np.clip(tri, 0, None)].astype(np.int64)
        return np.where(tri >= 0, found, -1)

    def contacts(self, a, b, radius):
        tri, q, s, dist = self.caster.capsule_contacts(np.asarray(a, float), np.asarray(b, float),
                                                       float(radius))
        return (self._objects(tri), np.asarray(q, float).reshape(-1, 3),
                np.asarray(s, float).reshape(-1, 3), np.asarray(dist, float).reshape(-1))

    def ground(self, feet, radius_m, up_m, down_m) -> GroundHit | None:
        origins = np.asarray(feet, float)[None, :] + ring_offsets(radius_m)
        origins[:, 1] += up_m
        dirs = np.tile(np.array([0.0, -1.0, 0.0]), (len(origins), 1))
        dist, tri, normal = self.caster.cast_batch(origins, dirs, up_m + down_m)
        dist = np.asarray(dist, float)
        hit = np.isfinite(dist) & (np.asarray(tri) >= 0)
        if not hit.any():
            return None
        normal = np.asarray(normal, float).reshape(-1, 3)
        ln = np.linalg.norm(normal, axis=1)
        ny = np.abs(normal[:, 1]) / np.where(ln > 0, ln, 1.0)
        walkable = hit & (ny >= self.min_normal_y)
        heights = origins[:, 1] - dist
        pick = walkable if walkable.any() else hit
        k = int(np.argmax(np.where(pick, heights, -np.inf)))
        n = normal[k] / (ln[k] if ln[k] > 0 else 1.0)
        if n[1] < 0:
            n = -n
        obj = int(self._objects(np.asarray(tri)[k:k + 1])[0])
        return GroundHit(float(heights[k]), n, obj, bool(walkable.any()))

    def sweep(self, box: SweepBox) -> SweepHit | None:
        """The exact counterpart of an n x n orthographic ID probe: one ray per pixel centre."""
        origins = box_ray_grid(box, self.sweep_resolution)
        dirs = np.tile(box.forward, (len(origins), 1))
        dist, tri, normal = self.caster.cast_batch(origins, dirs, box.far_m)
        dist = np.asarray(dist, float)
        if not np.isfinite(dist).any():
            return None
        n_side = self.sweep_resolution
        travel = round_travel(dist.reshape(n_side, n_side), box).reshape(-1)
        k = int(np.argmin(dist))
        j = int(np.argmin(travel))  # the sample the round body meets first
        n = np.asarray(normal, float).reshape(-1, 3)[j]
        if float(n @ box.forward) > 0:
            n = -n
        obj = int(self._objects(np.asarray(tri)[k:k + 1])[0])
        return SweepHit(float(dist[k]), obj, n / max(np.linalg.norm(n), 1e-12), float(travel[j]))

    def observe(self, feet, direction, box: SweepBox) -> None:
        """Nothing to compare for a single collider."""


class BothCollider:
    """Moves with the exact ray collider and checks the ID-buffer probe against it every step.

    A disagreement is a step where one sees an obstacle in the motion box and the other does
    not, or where both see one but their distances differ by more than ``tolerance_m``;
    different objects at equal distance (coincident faces) are counted apart as
    ``object_mismatches``.  Counts are in ``stats``.

    Where the ID-buffer collider can work asynchronously (``submit`` / ``collect`` /
    ``drain``, as `archwalk.probe.sync_collider.IdProbeCollider`), the comparison does not stall:
    each step's probe is submitted with the ray answer attached and compared when it is read
    back, the probe's latency later; `finish` compares the ones still in flight."""

    exact = True
    name = "both"
    latency_frames = 0  # the body moves with the rays: no late answers

    def __init__(self, ray: RayCollider, idbuffer, *, tolerance_m: float = 0.05):
        self.ray = ray
        self.idbuffer = idbuffer
        self.doors = getattr(ray, "doors", None)
        self.tolerance_m = float(tolerance_m)
        self.stats = {"compared": 0, "disagreements": 0, "max_distance_error_m": 0.0,
                      "object_mismatches": 0}

    @property
    def label(self) -> str:
        probe = getattr(self.idbuffer, "probe", None)
        late = getattr(probe, "latency_frames", None)
        when = "every step" if late is None else f"{late} steps late"
        return f"both (rays move; ID buffer compared {when})"

    def contacts(self, a, b, radius):
        return self.ray.contacts(a, b, radius)

    def ground(self, feet, radius_m, up_m, down_m):
        return self.ray.ground(feet, radius_m, up_m, down_m)

    def sweep(self, box):
        return self.ray.sweep(box)

    def observe(self, feet, direction, box: SweepBox) -> None:
        exact = self.ray.sweep(box)
        if hasattr(self.idbuffer, "submit"):
            self.idbuffer.submit(box, (exact, box.far_m))
            for probe, (ray_hit, far) in self.idbuffer.collect():
                self._compare(ray_hit, probe, far)
        else:
            self._compare(exact, self.idbuffer.sweep(box), box.far_m)

    def finish(self) -> None:
        """Compare the probes still in flight (reads them back: call at the end of a walk)."""
        if hasattr(self.idbuffer, "drain"):
            for probe, (ray_hit, far) in self.idbuffer.drain():
                self._compare(ray_hit, probe, far)

    def _compare(self, exact, probe, far_m: float) -> None:
        self.stats["compared"] += 1
        disagree = False
        if (exact is None) != (probe is None):
            # A grazing hit right at the box's far edge is seen by one and not the other.
            near = (exact or probe).distance_m
            disagree = near < far_m - self.tolerance_m
        elif exact is not None:
            err = abs(exact.distance_m - probe.distance_m)
            self.stats["max_distance_error_m"] = max(self.stats["max_distance_error_m"], err)
            if err > self.tolerance_m:
                disagree = True
            elif exact.object_index != probe.object_index:
                self.stats["object_mismatches"] += 1
        if disagree:
            self.stats["disagreements"] += 1


def as_collider(collider, options=None):
    """Wrap a raw caster (anything with ``capsule_contacts``) in a `RayCollider`; pass colliders
    (anything with ``ground``) and None through."""
    if collider is None or hasattr(collider, "ground"):
        return collider
    if hasattr(collider, "capsule_contacts"):
        slope = 45.0 if options is None else float(options.max_slope_deg)
        return RayCollider(collider, max_slope_deg=slope)
    raise TypeError(f"not a collider: {type(collider).__name__}")

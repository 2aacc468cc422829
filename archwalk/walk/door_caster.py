"""A ray caster whose door leaves move: a static BVH plus one small BVH per leaf.

Two levels, as a ray tracer's instancing: the static BVH holds every triangle that does not move;
each leaf has its own BVH in its closed pose (`archwalk.walk.door_motion.DoorSet.caster`), and a
query reaches it transformed by the inverse of the leaf's current rigid turn about its hinge (the
answers are turned back).  A turn is rigid, so distances are unchanged; nothing is rebuilt or
refitted while a door moves.  A leaf whose bounding sphere the query cannot reach is skipped.

`DoorCaster` answers every query of `archwalk.walk.raycast.RayCaster` that the body, the
colliders, the spawn search and picking use (``cast``, ``cast_batch``, ``occluded_batch``,
``capsule_contacts``, ``sphere_contacts``, ``object_ids``), in the scene frame, metres.  Triangle
numbers: the static triangles first (in their order), then each leaf's (``leaf_offsets``).
``doors`` is the `DoorSet`; `archwalk.walk.collide.RayCollider` hands it to the controller.

`walk_caster` builds the caster walking uses: this one when door opening is on and the scene
has leaves, else a plain `RayCaster` over everything (closed doors are then walls).
"""

from __future__ import annotations

import numpy as np

from archwalk.walk.door_motion import DoorSet
from archwalk.walk.doors import find_leaves, leaf_rows, settle_hinges
from archwalk.walk.raycast import Hit, ObjectIds, RayCaster


def walk_caster(scene, options):
    """The caster for walking through ``scene`` with `WalkOptions` ``options``: a `DoorCaster`
    when ``options.door_opening`` is not "off" and some door leaf is found, else
    ``RayCaster.from_scene(scene)``."""
    if options.door_opening == "off":
        return RayCaster.from_scene(scene)
    # find_leaves makes the float64 soup rows of the candidate objects only (never the whole
    # scene's); leaf rows are rows of `scene_triangles`, the casters' numbering.
    leaves = find_leaves(scene, options.door_words)
    if not leaves:
        return RayCaster.from_scene(scene)
    # every triangle but the leaves', numbered in soup order, built from the primitives'
    # indexed vertices: no soup of the scene (36 bytes a triangle, twice while it was masked)
    static = RayCaster.from_scene(scene, leave_out=leaf_rows(leaves))
    settle_hinges(leaves, static)
    return DoorCaster(static, DoorSet(leaves, options, static))


def without_doors(caster):
    """The part of ``caster`` that never moves: a `DoorCaster`'s static BVH, else ``caster``
    itself.  The spawn search looks through closed leaves with it (a closed front door is still
    an entrance)."""
    return caster.static if isinstance(caster, DoorCaster) else caster


class DoorCaster(ObjectIds):
    """``static`` (a `RayCaster` without the leaves) and ``doors`` (a `DoorSet`)."""

    def __init__(self, static: RayCaster, doors: DoorSet):
        self.static = static
        self.doors = doors
        counts = [len(leaf.triangles) for leaf in doors.leaves]
        self.leaf_offsets = static.triangle_count + np.concatenate(
            [[0], np.cumsum(counts)[:-1]]).astype(np.int64)
        self._count = static.triangle_count + int(sum(counts))
        # the static caster's object runs, then one run per leaf: no per-triangle ids
        leaf_runs = [(int(start), leaf.object_index)
                     for start, leaf, n in zip(self.leaf_offsets, doors.leaves, counts) if n]
        self._set_runs(np.concatenate([static._run_starts, [r[0] for r in leaf_runs]]),
                       np.concatenate([static._run_objects, [r[1] for r in leaf_runs]]))
        self.skipped_nonfinite = static.skipped_nonfinite
        self.skipped_degenerate = static.skipped_degenerate

    # -- bookkeeping ------------------------------------------------------------------------
    @property
    def triangle_count(self) -> int:
        return self._count

    @property
    def hittable_count(self) -> int:
        return self.static.hittable_count + sum(self.doors.caster(k).hittable_count
                                                for k in range(len(self.doors)))

    # -- which leaves a query reaches -------------------------------------------------------
    def _leaves_near_segment(self, a, b, radius: float):
        d = self.doors
        if not len(d):
            return []
        ab = b - a
        length2 = float(ab @ ab)
        t = np.clip(((d.sphere_centre - a) @ ab) / length2, 0.0, 1.0) if length2 > 0 else 0.0
        closest = a + np.multiply.outer(t, ab) if length2 > 0 else a[None, :]
        dist = np.linalg.norm(d.sphere_centre - closest, axis=1)
        return np.flatnonzero(dist <= d.sphere_radius + radius)

    def _leaves_near_rays(self, o, u, t_max):
        """Leaves whose sphere some ray o + t u (u unit, 0 <= t <= t_max) reaches."""
        d = self.doors
        if not len(d):
            return []
        rel = d.sphere_centre[None, :, :] - o[:, None, :]          # (N, L, 3)
        t = np.clip(np.einsum("nlk,nk->nl", rel, u), 0.0, np.asarray(t_max).reshape(-1, 1))
        miss = rel - t[:, :, None] * u[:, None, :]
        reach = np.einsum("nlk,nlk->nl", miss, miss) <= d.sphere_radius[None, :] ** 2
        return np.flatnonzero(reach.any(axis=0))

    # -- rays ---------------------------------------------------------------------------------
    def cast_batch(self, origins, directions, t_max=np.inf):
        """As `RayCaster.cast_batch`, with the leaves at their current poses."""
        o = np.ascontiguousarray(np.asarray(origins, np.float64).reshape(-1, 3))
        d = np.ascontiguousarray(np.asarray(directions, np.float64).reshape(-1, 3))
        dist, tri, normal = self.static.cast_batch(o, d, t_max)
        norm = np.linalg.norm(d, axis=1, keepdims=True)
        u = np.divide(d, norm, out=np.zeros_like(d), where=norm > 0)
        limit = np.broadcast_to(np.asarray(t_max, np.float64).reshape(-1), (len(o),))
        limit = np.minimum(limit, np.where(np.isfinite(dist), dist, np.inf))
        for k in self._leaves_near_rays(o, u, np.where(np.isfinite(limit), limit, 1e30)):
            pose = self.doors.pose(k)
            lo = np.ascontiguousarray(pose.to_local(o))
            ld = np.ascontiguousarray(d @ pose.rotation)
            kd, kt, kn = self.doors.caster(k).cast_batch(lo, ld, t_max)
            better = kd < dist
            if better.any():
                dist = np.where(better, kd, dist)
                tri = np.where(better, kt + self.leaf_offsets[k], tri)
                normal = np.where(better[:, None], kn @ pose.rotation.T, normal)
        return dist, tri, normal

    def cast(self, origin, direction, t_max: float = np.inf) -> Hit | None:
        """As `RayCaster.cast`."""
        o = np.asarray(origin, np.float64).reshape(1, 3)
        d = np.asarray(direction, np.float64).reshape(1, 3)
        if not (np.all(np.isfinite(o)) and np.all(np.isfinite(d)) and np.linalg.norm(d) > 0):
            return None
        dist, tri, normal = self.cast_batch(o, d, float(t_max))
        if not np.isfinite(dist[0]):
            return None
        point = o[0] + d[0] / np.linalg.norm(d[0]) * dist[0]
        return Hit(float(dist[0]), point, int(tri[0]), self.object_index(int(tri[0])), normal[0])

    def occluded_batch(self, origins, directions, t_max=np.inf) -> np.ndarray:
        """As `RayCaster.occluded_batch`."""
        o = np.ascontiguousarray(np.asarray(origins, np.float64).reshape(-1, 3))
        d = np.ascontiguousarray(np.asarray(directions, np.float64).reshape(-1, 3))
        out = self.static.occluded_batch(o, d, t_max)
        norm = np.linalg.norm(d, axis=1, keepdims=True)
        u = np.divide(d, norm, out=np.zeros_like(d), where=norm > 0)
        limit = np.broadcast_to(np.asarray(t_max, np.float64).reshape(-1), (len(o),))
        for k in self._leaves_near_rays(o, u, np.where(np.isfinite(limit), limit, 1e30)):
            pose = self.doors.pose(k)
            out |= self.doors.caster(k).occluded_batch(
                np.ascontiguousarray(pose.to_local(o)), np.ascontiguousarray(d @ pose.rotation),
                t_max)
        return out

    # -- contacts -----------------------------------------------------------------------------
    def capsule_contacts(self, a, b, radius: float):
        """As `RayCaster.capsule_contacts` (triangles in increasing order)."""
        a = np.asarray(a, np.float64).reshape(3)
        b = np.asarray(b, np.float64).reshape(3)
        found = self.static.capsule_contacts(a, b, radius)
        near = self._leaves_near_segment(a, b, float(radius))
        if len(near) == 0:
            return found
        parts = [tuple(np.array(x) for x in found)]
        for k in near:
            pose = self.doors.pose(k)
            tri, q, s, dist = self.doors.caster(k).capsule_contacts(
                pose.to_local(a), pose.to_local(b), radius)
            if len(tri):
                parts.append((np.asarray(tri) + self.leaf_offsets[k], pose.to_world(q),
                              pose.to_world(s), np.array(dist)))
        return tuple(np.concatenate([p[i] for p in parts]) for i in range(4))

    def sphere_contacts(self, centre, radius: float):
        c = np.asarray(centre, np.float64)
        return self.capsule_contacts(c, c, radius)

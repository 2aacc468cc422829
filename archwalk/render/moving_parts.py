"""Rigid parts of a `GpuScene` that move (door leaves): their vertices rewritten in place.

A part is a set of rows of ``Scene.triangle_soup()`` (for a door leaf,
`archwalk.walk.doors.DoorLeaf.rows`) and its pose a 4x4 model matrix (scene frame, metres,
column vectors) from where the scene has it.  `MovingParts.set_poses` transforms the parts'
vertices (positions by the matrix, normals by its rotation) from the scene's own arrays and
writes the primitives that hold them back into the scene's vertex buffer
(`GpuScene.rewrite_vertices`, in its compact format; uvs do not change), so every pass that
draws the scene — G-buffer and its depth and id outputs, shadow map, glass, occlusion boxes —
sees the part where it is, with no per-draw matrix and nothing changed for static geometry.
The draws' and objects' bounds follow (culling), and ``GpuScene.pose_version`` grows, which is
in the shadow map's cache key.  Writing a door's primitive costs a few kB per pose change.

A part's vertices are the ones its triangles index; they must not be shared with triangles that
stay (a leaf found by `archwalk.walk.doors` is a connected piece of its own, so they are not).
"""

from __future__ import annotations

import numpy as np


class MovingParts:
    """``parts``: a list of (R,) soup-row arrays of ``gpu_scene.scene``."""

    def __init__(self, gpu_scene, parts):
        self.gpu_scene = gpu_scene
        scene = gpu_scene.scene
        # Walk the primitives in upload order: the soup's rows, the vertex buffer's vertices and
        # the draw list all follow scene.primitives(), skipping primitives without triangles.
        self._prims = []  # (draw index, object index, primitive)
        starts = []
        row = 0
        for obj_index, prim in scene.primitives():
            if prim.triangle_count == 0 or len(prim.positions) == 0:
                continue
            self._prims.append((len(self._prims), obj_index, prim))
            starts.append(row)
            row += prim.triangle_count
        self._starts = np.asarray(starts, np.int64)
        touched_draws = set()
        # {primitive: [(part, its vertices in that primitive)]}
        self._touched: dict[int, list[tuple[int, np.ndarray]]] = {}
        for k, rows in enumerate(parts):
            rows = np.asarray(rows, np.int64)
            which = np.searchsorted(self._starts, rows, side="right") - 1
            for p in np.unique(which):
                prim = self._prims[p][2]
                local = rows[which == p] - self._starts[p]
                verts = np.unique(prim.indices[local].reshape(-1))
                self._touched.setdefault(int(p), []).append((k, verts))
                touched_draws.add(int(p))
        # a moved primitive needs vertices of its own: its instance group is expanded
        gpu_scene.expand_instances(sorted(touched_draws))

    def set_poses(self, matrices: dict) -> None:
        """Draw part ``k`` moved by ``matrices[k]`` ((4, 4), scene frame); a part not in
        ``matrices`` where the scene has it."""
        gs = self.gpu_scene
        if gs.vbo is None:
            return
        for p, members in self._touched.items():
            draw_index, obj_index, prim = self._prims[p]
            first = gs.draws[draw_index].base_vertex
            pos = prim.positions.astype(np.float64)
            nrm = prim.normals.astype(np.float64)
            for k, verts in members:
                m = matrices.get(k)
                if m is not None:
                    pos[verts] = pos[verts] @ m[:3, :3].T + m[:3, 3]
                    nrm[verts] = nrm[verts] @ m[:3, :3].T
            gs.rewrite_vertices(prim, first, pos, nrm)
            draw = gs.draws[draw_index]
            draw.lo, draw.hi = pos.min(axis=0), pos.max(axis=0)
        self._refresh_bounds()
        gs.pose_version += 1

    def _refresh_bounds(self) -> None:
        gs = self.gpu_scene
        objects = {self._prims[p][1] for p in self._touched}
        for obj in objects:
            items = [d for d in gs.draws if d.object_index == obj]
            gs.object_lo[obj] = np.min([d.lo for d in items], axis=0)
            gs.object_hi[obj] = np.max([d.hi for d in items], axis=0)
        has = gs.object_has_geometry
        if has.any():
            gs.bounds_scene = (gs.object_lo[has].min(axis=0), gs.object_hi[has].max(axis=0))

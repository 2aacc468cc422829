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

Once a scene is in its buffers, nothing but the moving parts reads its vertex normals (12 bytes
a vertex): `release_uploaded_normals` drops them from the primitives that cannot move, keeping
a copy for those that can (the door candidates the viewer names).  A part found later in a
primitive without normals takes them from the vertex buffer (its octahedral code decoded).
"""

from __future__ import annotations

import numpy as np

from archwalk.render.vertex_format import BYTES_PER_VERTEX, VERTEX_DTYPE, octahedral_decode


def release_uploaded_normals(gpu_scene, keep_objects) -> int:
    """Set ``normals`` to None on every primitive of ``gpu_scene.scene`` outside the objects
    ``keep_objects`` (indices), whose primitives get a copy of their own normals (so that an
    array the primitives share, a cached scene's, is freed whole).  Only once the buffers are
    filled (the upload finished), and not for a scene with instance groups (their expansion
    writes every member's vertices); returns the bytes no longer held (0 when nothing was
    dropped)."""
    scene = gpu_scene.scene
    if gpu_scene.uploading or gpu_scene.vbo is None or scene.instance_groups:
        return 0
    gpu_scene.finish_upload()       # done: only hands the filled buffers back to GL
    keep = set(int(k) for k in keep_objects)
    released = 0
    for index, obj in enumerate(scene.objects):
        for prim in obj.primitives:
            if prim.normals is None:
                continue
            if index in keep:
                prim.normals = np.array(prim.normals, np.float32)
            else:
                released += prim.normals.nbytes
                prim.normals = None
    return released


def _uploaded_normals(gpu_scene, first_vertex: int, count: int) -> np.ndarray:
    """(count, 3) float32 unit normals of vertices ``first_vertex`` .. of the vertex buffer,
    decoded from their octahedral code (what the G-buffer draws with)."""
    raw = gpu_scene.vbo.read(size=count * BYTES_PER_VERTEX,
                             offset=first_vertex * BYTES_PER_VERTEX)
    return octahedral_decode(np.frombuffer(raw, VERTEX_DTYPE)["normal"])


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
        # {primitive: its normals where the scene has it}: the scene's own, or, where they were
        # dropped after the upload, the buffer's, read before any pose rewrites them
        self._normals = {}
        for p in self._touched:
            prim = self._prims[p][2]
            if prim.normals is None:
                first = gpu_scene.draws[self._prims[p][0]].base_vertex
                self._normals[p] = _uploaded_normals(gpu_scene, first, len(prim.positions))
            else:
                self._normals[p] = prim.normals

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
            nrm = self._normals[p].astype(np.float64)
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

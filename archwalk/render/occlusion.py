"""Occlusion culling for the G-buffer pass: objects hidden behind others are not drawn.

Two phases per frame, so nothing ever appears a frame late (no "pop-in"):

1. the objects that were visible last frame are drawn (all of them on the first frame);
2. every object in the view frustum has its bounding box drawn against that depth, without
   writing depth or colour; the objects whose box shows at least one sample and were not drawn
   in phase 1 are drawn now.  With GL 4.3 all boxes are one instanced draw whose fragment
   shader, after an early depth test, sets the box's flag in a shader storage buffer (one
   read-back); on GL 3.3 each box is a draw inside its own occlusion query (on llvmpipe about
   20 us a query: 3.4 ms more for the 158 boxes of the sample house).

An object is visible next frame if its box showed a sample.  Objects drawn in phase 1 are
re-tested in turns, a quarter of them per frame (the others keep their place in the visible
set): they are the big, near ones whose boxes cost the most to rasterise, and keeping a hidden
one drawn for a few more frames costs only its triangles, never a wrong pixel.

The test is conservative: the depth it runs against holds a subset of this frame's surfaces,
so it can only find *more* objects visible; an object's own surfaces lie inside its box, so a
box is hidden only where something else is in front of all of it.  Boxes are grown by a margin
(1 cm plus 1e-4 of the distance, plus 4 depth steps with a 24-bit standard depth buffer) so a
box face lying in a wall's plane never loses the depth test to rounding, and an object whose grown box comes within twice the near plane's corner
distance of the eye counts as visible without a query (the near plane would clip its box).

Only frames with at least ``MIN_TRIANGLES`` triangles in view run it.

Why: llvmpipe's G-buffer pass is bound by geometry (about 80 ns per triangle whatever the
resolution), and in a house most triangles belong to rooms and furniture hidden behind the
walls: from the sample house's default exterior view, 59 % of the 500k-triangle benchmark
model's triangles are in objects that show no pixel.  The cost is the box draw(s) and one wait
for the result in the middle of the pass (docs/algorithms.md, "Occlusion culling").

With levels of detail attached (`render.lod`), the units tested are the LOD clusters (16 m
cells of a big primitive, each with its own box) and the objects that have draws without
clusters: a site flattened to one mesh per material is one object whose box spans every house,
which the per-object test can never hide, while its clusters behind the nearer houses are.
A cluster's levels use only the cluster's own vertices, so its box holds every level's
triangles and the test stays conservative whichever level is drawn.
"""

from __future__ import annotations

import numpy as np

from archwalk.render.lod import NOT_DRAWN
from archwalk.render.shaders import ShaderError, build_program

_MARGIN_M = 0.01          # box growth, metres ...
_MARGIN_REL = 1e-4        # ... plus this fraction of the eye-box distance
_RETEST_TURNS = 4         # an object drawn in phase 1 is re-tested every this many frames
# Frames with fewer triangles in view skip the test: there the geometry it could save costs
# less than the box draws and the wait (the 5.6k-triangle sample house: 3-8 ms slower at
# 640x360 with it, the 500k-triangle benchmark model 12-15 ms faster).
MIN_TRIANGLES = 100_000
_ONE_DRAW_EXTENSIONS = {"GL_ARB_shader_storage_buffer_object", "GL_ARB_shader_image_load_store"}


def draw_visible(culler: "OcclusionCuller", frame, items, levels, draw, depth_fbo,
                 resume) -> None:
    """Draw the visible part of ``items`` (DrawItems) in two phases: last frame's visible
    units, then the box test against their depth (``depth_fbo``), then ``resume()`` (rebind
    the target) and the units it found that phase 1 did not draw.  ``draw(items, levels)``
    draws; ``levels``: (clusters,) LOD level per cluster or None (full detail).  With levels
    and ``culler.per_cluster`` the clusters are the units of the items that have them (a
    cluster outside the frustum, `NOT_DRAWN`, is not tested); the other items go by object."""
    scene = frame.gpu_scene
    lod = scene.lod
    by_cluster = culler.per_cluster and levels is not None and lod is not None
    clustered = [by_cluster and lod.has(d) for d in items]
    n_objects = scene.object_lo.shape[0]
    objects = np.unique(np.fromiter((d.object_index for d, c in zip(items, clustered) if not c),
                                    np.int64))
    clusters = None
    if by_cluster:
        clusters = np.concatenate([lod.clusters_of[id(d)] for d, c in zip(items, clustered)
                                   if c] + [np.zeros(0, np.int64)]).astype(np.int64)
        clusters = clusters[levels[clusters] != NOT_DRAWN]

    def selected(units: np.ndarray):
        """(items, levels) drawing the ``units`` ((units,) bool) among ``items``."""
        if not by_cluster:
            return [d for d in items if units[d.object_index]], levels
        chosen = np.where(units[n_objects:], levels, NOT_DRAWN)
        return [d for d, c in zip(items, clustered)
                if (np.any(chosen[lod.clusters_of[id(d)]] != NOT_DRAWN) if c
                    else units[d.object_index])], chosen

    before = culler.first_phase(frame, len(levels) if by_cluster else 0)
    draw(*((items, levels) if before is None else selected(before)))
    visible = culler.test(frame, depth_fbo, objects, clusters)
    frame.objects_occluded = int(objects.size - np.count_nonzero(visible[objects]))
    if clusters is not None:
        frame.clusters_occluded = int(clusters.size
                                      - np.count_nonzero(visible[n_objects + clusters]))
    if before is not None:
        rest, rest_levels = selected(visible & ~before)
        if rest:
            resume()
            draw(rest, rest_levels)


class OcclusionCuller:
    """GL objects of the box test (a program and its vertex array; box and flag buffers, or a
    pool of queries) and the visible set carried from frame to frame.  Owned by the G-buffer
    pass."""

    # Test LOD clusters one by one where a frame draws them (benchmarks switch it off to compare)
    per_cluster = True

    def __init__(self, ctx, one_draw: bool | None = None):
        """``one_draw``: test every box in one instanced draw that sets a flag per box in a
        shader storage buffer (GL 4.3; default: where the context has it), instead of one
        draw and occlusion query per box (GL 3.3), which costs ~20 us a query on llvmpipe."""
        self.ctx = ctx
        if one_draw is None:
            one_draw = ctx.version_code >= 430 and _ONE_DRAW_EXTENSIONS <= set(ctx.extensions)
        self.one_draw = bool(one_draw)
        self.program = None
        if self.one_draw:
            try:
                self.program = build_program(ctx, "occlusion_box.vert.glsl",
                                             "occlusion_mark.frag.glsl", {"INSTANCED": 1})
                self.program["VisibleFlags"].binding = 0
            except ShaderError:      # a driver that lists the extensions but fails them
                self.one_draw = False
        if not self.one_draw:
            self.program = build_program(ctx, "occlusion_box.vert.glsl", "depth_only.frag.glsl")
        self.vao = None if self.one_draw else ctx.vertex_array(self.program, [])
        self._boxes = self._flags = None          # one_draw: per-box buffers, grown as needed
        self._queries: list = []
        self._scene_key = None
        self.visible: np.ndarray | None = None     # (units,) bool, last frame's answer
        # the last answer of each other layout of the same scene: a picking frame (objects
        # only, full detail) between two frames with levels leaves the levels' set in place
        self._other_layouts: dict[tuple, np.ndarray] = {}
        self._turn = 0

    def reset(self) -> None:
        """Forget the visible set (a new scene, or culling switched off)."""
        self._scene_key = None
        self.visible = None
        self._other_layouts = {}

    def first_phase(self, frame, clusters: int = 0) -> np.ndarray | None:
        """(units,) bool: the units to draw before the test, or None for all of them.  Units
        are the scene's objects, then (``clusters`` > 0) the LOD clusters; a frame with
        another layout (levels attached or switched off, a picking frame) takes the set that
        layout last had in this scene, or none."""
        scene = frame.gpu_scene
        layout = (id(scene), scene.object_lo.shape[0], clusters)
        if self._scene_key != layout:
            kept = {k: v for k, v in self._other_layouts.items() if k[0] == layout[0]}
            if self._scene_key is not None and self._scene_key[0] == layout[0] \
                    and self.visible is not None:
                kept[self._scene_key] = self.visible
            # an older set only costs draws: phase 2 still finds every unit that shows
            self.visible = kept.pop(layout, None)
            self._other_layouts = kept
            self._scene_key = layout
        return self.visible

    def test(self, frame, fbo, objects: np.ndarray, clusters: np.ndarray | None = None
             ) -> np.ndarray:
        """(units,) bool (the scene's objects, then with ``clusters`` the LOD clusters of
        ``frame.gpu_scene.lod``): True for those of ``objects`` and ``clusters`` (indices, in
        the frustum) whose grown box shows a sample against the depth bound to ``fbo`` (a
        depth-only framebuffer; nothing is written).  Also becomes next frame's visible set."""
        ctx = self.ctx
        scene = frame.gpu_scene
        n_objects = scene.object_lo.shape[0]
        lo, hi = scene.object_lo[objects], scene.object_hi[objects]
        units = np.asarray(objects, np.int64)
        n_units = n_objects
        if clusters is not None:
            cluster_lo, cluster_hi = scene.lod.boxes()
            n_units += cluster_lo.shape[0]
            lo = np.vstack([lo, cluster_lo[clusters]])
            hi = np.vstack([hi, cluster_hi[clusters]])
            units = np.concatenate([units, n_objects + np.asarray(clusters, np.int64)])
        visible = np.zeros(n_units, bool)
        if units.size == 0:
            self.visible = visible
            return visible
        eye = np.asarray(frame.camera.position_m, np.float64) - scene.origin_m   # scene frame
        lo = lo - eye
        hi = hi - eye                                                             # eye-relative
        dist = np.linalg.norm(np.clip(0.0, lo, hi), axis=1)
        grow = _MARGIN_M + _MARGIN_REL * dist
        if not frame.reversed_z:
            # a 24-bit standard depth buffer resolves z^2 / (near * 2^24) at distance z
            far = np.linalg.norm(np.maximum(np.abs(lo), np.abs(hi)), axis=1)
            grow = grow + 4.0 * far ** 2 / (frame.near_m * 2.0 ** 24)
        grow = grow[:, None]
        lo -= grow
        hi += grow
        # the near plane's corners are this far from the eye; a box reaching closer is clipped
        w, h = frame.size
        tan_y = np.tan(np.radians(frame.camera.fov_y_deg) / 2.0)
        near_reach = frame.near_m * np.sqrt(1.0 + tan_y ** 2 * (1.0 + (w / h) ** 2))
        close = np.linalg.norm(np.clip(0.0, lo, hi), axis=1) <= 2.0 * near_reach
        skip = close.copy()
        if self.visible is not None and self.visible.shape[0] == visible.shape[0]:
            # Units visible last frame (drawn in phase 1) are re-tested in turns, a quarter
            # per frame: they are the big, near ones whose boxes cost the most to rasterise,
            # and keeping a hidden one a few frames longer only costs its triangles.
            self._turn = (self._turn + 1) % _RETEST_TURNS
            skip |= self.visible[units] & (units % _RETEST_TURNS != self._turn)
        self.program["u_view_proj_rot"].write(frame.common_uniforms()["u_view_proj_rot"])
        fbo.depth_mask = False
        fbo.use()
        ctx.enable(ctx.DEPTH_TEST)
        ctx.disable(ctx.CULL_FACE)
        ctx.depth_func = frame.depth_func
        tested = np.flatnonzero(~skip)
        shown = np.zeros(0, bool)
        try:
            if tested.size:
                shown = self._draw_one(lo[tested], hi[tested]) if self.one_draw \
                    else self._draw_each(lo[tested], hi[tested])
        finally:
            fbo.depth_mask = True
        visible[units[skip]] = True
        visible[units[tested[shown]]] = True
        self.visible = visible
        return visible

    def _draw_one(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """(m,) bool for m eye-relative boxes: one instanced draw, one flag read-back."""
        ctx = self.ctx
        m = lo.shape[0]
        if self._boxes is None or self._boxes.size < m * 24:
            for b in (self._boxes, self._flags, self.vao):
                if b is not None:
                    b.release()
            cap = max(64, 2 * m)
            self._boxes = ctx.buffer(reserve=cap * 24)
            self._flags = ctx.buffer(reserve=cap * 4)
            self.vao = ctx.vertex_array(self.program,
                                        [(self._boxes, "3f 3f /i", "in_lo", "in_hi")])
        self._boxes.write(np.hstack([lo, hi]).astype(np.float32).tobytes())
        self._flags.write(bytes(4 * m))
        self._flags.bind_to_storage_buffer(0)
        self.vao.render(ctx.TRIANGLES, vertices=36, instances=m)
        ctx.memory_barrier()
        return np.frombuffer(self._flags.read(size=4 * m), np.uint32) != 0   # waits

    def _draw_each(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """(m,) bool for m eye-relative boxes: one draw inside one occlusion query each."""
        ctx = self.ctx
        m = lo.shape[0]
        # made once and reused: moderngl 5 cannot delete queries, so the pool only ever grows
        # to the largest number of boxes tested at once
        while len(self._queries) < m:
            self._queries.append(ctx.query(samples=True))
        u_lo = self.program["u_box_lo"]
        u_hi = self.program["u_box_hi"]
        for k in range(m):
            u_lo.value = tuple(lo[k])
            u_hi.value = tuple(hi[k])
            with self._queries[k]:
                self.vao.render(ctx.TRIANGLES, vertices=36)
        return np.array([self._queries[k].samples > 0 for k in range(m)], bool)   # waits

    def release(self) -> None:
        # moderngl 5 cannot delete a query object: the pool goes with the context
        self._queries = []
        for o in (self.vao, self._boxes, self._flags, self.program):
            if o is not None:
                o.release()
        self.vao = self._boxes = self._flags = None
        self.reset()


"""Occlusion culling for the G-buffer pass: objects hidden behind others are not drawn.

Two phases per frame, so nothing ever appears a frame late (no "pop-in"):

1. the objects that were visible last frame are drawn (all of them on the first frame);
2. every object in the view frustum has its bounding box drawn against that depth, without
   writing anything, inside an occlusion query; the objects whose box shows at least one
   sample and were not drawn in phase 1 are drawn now.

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
model's triangles are in objects that show no pixel.  The cost is one box draw and query per
object tested and one wait for the queries' results (docs/algorithms.md, "Occlusion culling").
"""

from __future__ import annotations

import numpy as np

from archwalk.render.shaders import build_program

_MARGIN_M = 0.01          # box growth, metres ...
_MARGIN_REL = 1e-4        # ... plus this fraction of the eye-box distance
_RETEST_TURNS = 4         # an object drawn in phase 1 is re-tested every this many frames
# Frames with fewer triangles in view skip the test: there the geometry it could save costs
# less than the box draws and the wait (the 5.6k-triangle sample house: 3-8 ms slower at
# 640x360 with it, the 500k-triangle benchmark model 12-15 ms faster).
MIN_TRIANGLES = 100_000


class OcclusionCuller:
    """GL objects of the box test (a program, an empty vertex array, a pool of queries) and
    the visible set carried from frame to frame.  Owned by the G-buffer pass."""

    def __init__(self, ctx):
        self.ctx = ctx
        self.program = build_program(ctx, "occlusion_box.vert.glsl", "depth_only.frag.glsl")
        self.vao = ctx.vertex_array(self.program, [])
        self._queries: list = []
        self._scene_key = None
        self.visible: np.ndarray | None = None     # (objects,) bool, last frame's answer
        self._turn = 0

    def reset(self) -> None:
        """Forget the visible set (a new scene, or culling switched off)."""
        self._scene_key = None
        self.visible = None

    def first_phase(self, frame) -> np.ndarray | None:
        """(objects,) bool: the objects to draw before the test, or None for all of them."""
        scene = frame.gpu_scene
        if self._scene_key != id(scene) or self.visible is None \
                or self.visible.shape[0] != scene.object_lo.shape[0]:
            self._scene_key = id(scene)
            self.visible = None
        return self.visible

    def test(self, frame, fbo, objects: np.ndarray) -> np.ndarray:
        """(objects,) bool over all scene objects: True for those of ``objects`` (indices, in
        the frustum) whose grown box shows a sample against the depth bound to ``fbo`` (a
        depth-only framebuffer; nothing is written).  Also becomes next frame's visible set."""
        ctx = self.ctx
        scene = frame.gpu_scene
        visible = np.zeros(scene.object_lo.shape[0], bool)
        if objects.size == 0:
            self.visible = visible
            return visible
        eye = np.asarray(frame.camera.position_m, np.float64) - scene.origin_m   # scene frame
        lo = scene.object_lo[objects] - eye
        hi = scene.object_hi[objects] - eye                                       # eye-relative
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
            # Objects visible last frame (drawn in phase 1) are re-tested in turns, a quarter
            # per frame: they are the big, near ones whose boxes cost the most to rasterise,
            # and keeping a hidden one a few frames longer only costs its triangles.
            self._turn = (self._turn + 1) % _RETEST_TURNS
            skip |= self.visible[objects] & (objects % _RETEST_TURNS != self._turn)
        # one query per scene object, made once: moderngl 5 cannot delete queries, so the pool
        # only ever grows to the largest scene's object count
        while len(self._queries) < scene.object_lo.shape[0]:
            self._queries.append(ctx.query(samples=True))
        self.program["u_view_proj_rot"].write(frame.common_uniforms()["u_view_proj_rot"])
        u_lo = self.program["u_box_lo"]
        u_hi = self.program["u_box_hi"]
        fbo.depth_mask = False
        fbo.use()
        ctx.enable(ctx.DEPTH_TEST)
        ctx.disable(ctx.CULL_FACE)
        ctx.depth_func = frame.depth_func
        tested = []
        try:
            for k in np.flatnonzero(~skip):
                u_lo.value = tuple(lo[k])
                u_hi.value = tuple(hi[k])
                query = self._queries[k]
                with query:
                    self.vao.render(ctx.TRIANGLES, vertices=36)
                tested.append(k)
        finally:
            fbo.depth_mask = True
        visible[objects[skip]] = True
        for k in tested:
            if self._queries[k].samples > 0:      # waits for the draws before it
                visible[objects[k]] = True
        self.visible = visible
        return visible

    def release(self) -> None:
        # moderngl 5 cannot delete a query object: the pool goes with the context
        self._queries = []
        for o in (self.vao, self.program):
            o.release()
        self.reset()


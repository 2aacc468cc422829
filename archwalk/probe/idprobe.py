"""The object-ID buffer probe: colour-picking collision and object identification on the GPU.

A small (``resolution`` squared, default 32 x 32) integer colour buffer plus a depth buffer is
rendered from the visitor's body:

* **sweep probes** (collision): an *orthographic* box looking along the direction of motion
  whose cross-section is the body's (2 x (radius + skin) wide, from step height to the top of
  the head) and whose far plane is the collision distance.  Every pixel is then exactly one
  ray of the swept box, so the probe answers "what would the body hit, how far ahead" and is
  directly comparable with CPU rays through the same pixel centres
  (`archwalk.walk.collide.RayCollider.sweep`).  Orthographic depth is linear:
  distance = depth x far.  A down-looking box under the feet finds the floor the same way.
* **pick probes** (the object under the crosshair): a narrow perspective view along the
  camera's axis; depth is linearised with the projection's near/far.

Geometry: one VBO holding every scene triangle (scene frame, float32) with a per-vertex object
id attribute (``Scene`` object index + 1, 0 = nothing), drawn in one call with a float64
model-view-projection matrix built relative to the probe position (camera-relative, as in
`archwalk.camera`).  No back-face culling: both faces of every triangle count, as for the ray
caster.

Read-back without stalling: each submission renders into the probe's framebuffer and starts
``fbo.read_into`` into the next slot of a ring of pixel-pack buffers (``ring`` slots, default
3).  `IdProbe.poll` maps the oldest slot, submitted ``ring - 1`` submissions earlier, by when
the GPU has long finished it: **the latency is ``ring - 1`` = 2 frames** when submitting once
per frame.  `IdProbe.sweep` / `IdProbe.pick` read back at once instead (a stall, the price of
an answer in the same physics step; ``archwalk walk`` and `IdProbeCollider` use them).

Colliders (`archwalk.probe.sync_collider.IdProbeCollider`, synchronous: exact per-step
answers, stalls; `archwalk.probe.async_collider.AsyncIdProbeCollider`, never stalls: probes
ahead of the body, read 2 frames late) and the one factory choosing between them
(`archwalk.probe.factory.make_collider`) live beside this module.
`archwalk.walk.collide.BothCollider` compares rays with the probe through the ring, no stall.

The probe owns GL objects: call `release()`.
"""

from __future__ import annotations

from dataclasses import dataclass

import moderngl
import numpy as np

from archwalk.camera import perspective
from archwalk.render.shaders import build_program
from archwalk.walk.collide import SweepBox, SweepHit, round_travel

DEFAULT_RESOLUTION = 32
DEFAULT_RING = 3
PICK_FOV_DEG = 2.0        # the pick probe's field of view: the crosshair and a little around
PICK_NEAR_M = 0.05


@dataclass
class ProbeImage:
    """A decoded probe: ``ids`` (n, n) uint32 (object index + 1, 0 none), ``distance_m`` (n, n)
    float64 along the probe axis (inf where nothing), row 0 at the bottom; ``kind`` "sweep" or
    "pick"; ``box`` the SweepBox of a sweep probe; ``tag`` what the caller attached."""

    ids: np.ndarray
    distance_m: np.ndarray
    kind: str
    box: SweepBox | None = None
    tag: object = None


def ortho_box_matrix(box: SweepBox) -> np.ndarray:
    """float64 4x4 MVP mapping scene-frame points in ``box`` to clip space (depth linear in
    the distance along ``box.forward``: 0 at the near face, 1 at ``far_m``)."""
    f = np.asarray(box.forward, float)
    u = np.asarray(box.up, float)
    r = np.cross(f, u)
    view = np.eye(4)
    view[0, :3], view[1, :3], view[2, :3] = r, u, -f
    t = np.eye(4)
    t[:3, 3] = -np.asarray(box.centre, float)
    proj = np.eye(4)
    proj[0, 0] = 1.0 / box.half_width_m
    proj[1, 1] = 1.0 / box.half_height_m
    proj[2, 2] = -2.0 / box.far_m
    proj[2, 3] = -1.0
    return proj @ view @ t


class IdProbe:
    """Renders and decodes object-ID probes of ``scene`` with the moderngl context ``ctx``.

    resolution: pixels per side (16 .. 1024).  ring: pixel-pack buffers in flight (>= 2)."""

    def __init__(self, ctx, scene, *, resolution: int = DEFAULT_RESOLUTION, ring: int = DEFAULT_RING):
        if not 1 <= int(resolution) <= 1024:
            raise ValueError(f"probe resolution must be 1..1024, got {resolution}")
        self.ctx = ctx
        self.scene = scene
        self.resolution = n = int(resolution)
        self.ring = max(2, int(ring))
        self.names = [o.name for o in scene.objects]
        tris, obj, _ = scene.triangle_soup()
        vert = np.zeros(len(tris) * 3, dtype=[("p", "f4", 3), ("o", "u4")])
        vert["p"] = tris.reshape(-1, 3).astype(np.float32)
        vert["o"] = np.repeat(obj.astype(np.uint32) + 1, 3)
        self.triangle_count = len(tris)
        self._objs = []
        self.program = build_program(ctx, "idprobe.vert.glsl", "idprobe.frag.glsl")
        self._objs.append(self.program)
        self.vbo = ctx.buffer(vert.tobytes() if len(vert) else b"\0" * 16)
        self._objs.append(self.vbo)
        self.vao = ctx.vertex_array(self.program, [(self.vbo, "3f4 u4", "in_position", "in_object")])
        self._door_moves = None   # DoorSet.moves when the leaves were last written (follow_doors)
        self._objs.append(self.vao)
        self.color = ctx.renderbuffer((n, n), components=1, dtype="u4")
        self.depth = ctx.depth_renderbuffer((n, n))
        self.fbo = ctx.framebuffer(color_attachments=[self.color], depth_attachment=self.depth)
        self._objs += [self.color, self.depth, self.fbo]
        self._slots = []
        for _ in range(self.ring):
            ids = ctx.buffer(reserve=n * n * 4)
            dep = ctx.buffer(reserve=n * n * 4)
            self._objs += [ids, dep]
            self._slots.append([ids, dep, None])  # third: (kind, box, far/near, tag) in flight
        self._next = 0
        self.submitted = 0
        self.released = False

    # -- rendering -----------------------------------------------------------------------
    def _render(self, mvp: np.ndarray) -> None:
        ctx = self.ctx
        self.fbo.use()
        ctx.viewport = (0, 0, self.resolution, self.resolution)
        self.fbo.clear(0, 0, 0, 0, depth=1.0)
        ctx.enable(ctx.DEPTH_TEST)
        # the renderer's reversed-Z frames leave '>' behind: the probe's standard depth needs '<'
        ctx.depth_func = "<"
        ctx.disable(ctx.CULL_FACE | ctx.BLEND)
        # Column-vector float64 matrix -> column-major float32 for GLSL.
        self.program["u_mvp"].write(np.asarray(mvp, dtype=np.float64).T.astype(np.float32).tobytes())
        if self.triangle_count:
            self.vao.render(vertices=self.triangle_count * 3)

    def _submit(self, mvp, meta) -> int:
        self._render(mvp)
        slot = self._slots[self._next]
        self.fbo.read_into(slot[0], components=1, attachment=0, dtype="u4")
        self.fbo.read_into(slot[1], components=1, attachment=-1, dtype="f4")
        slot[2] = meta
        index = self._next
        self._next = (self._next + 1) % self.ring
        self.submitted += 1
        return index

    def follow_doors(self, doors) -> None:
        """Draw the door leaves of ``doors`` (an `archwalk.walk.door_motion.DoorSet` of this
        probe's scene) where they are now: their triangles' vertices are rewritten in the
        vertex buffer (the soup's rows, three vertices each) when a leaf moved since the last
        call.  Probes already submitted keep what they drew."""
        if doors is None or doors.moves == self._door_moves:
            return
        self._door_moves = doors.moves
        for k, leaf in enumerate(doors.leaves):
            points = doors.pose(k).to_world(leaf.triangles).astype(np.float32)
            # A leaf's rows are runs of consecutive soup rows: one write per run.
            breaks = np.flatnonzero(np.diff(leaf.rows) != 1) + 1
            for run in np.split(np.arange(len(leaf.rows)), breaks):
                vert = np.zeros(len(run) * 3, dtype=[("p", "f4", 3), ("o", "u4")])
                vert["p"] = points[run].reshape(-1, 3)
                vert["o"] = leaf.object_index + 1
                self.vbo.write(vert.tobytes(), offset=int(leaf.rows[run[0]]) * 3 * vert.itemsize)

    def submit_sweep(self, box: SweepBox, tag=None) -> int:
        """Render a sweep probe into the next ring slot; returns the slot index."""
        return self._submit(ortho_box_matrix(box), ("sweep", box, None, tag))

    def pick_matrix(self, camera, far_m: float) -> np.ndarray:
        view = camera.view_matrix_relative(self.scene.origin_m)
        return perspective(PICK_FOV_DEG, 1.0, PICK_NEAR_M, far_m) @ view

    def submit_pick(self, camera, far_m: float = 200.0, tag=None) -> int:
        """Render a pick probe along ``camera``'s axis (Camera in the file frame)."""
        return self._submit(self.pick_matrix(camera, far_m), ("pick", None, far_m, tag))

    def _decode(self, index: int) -> ProbeImage | None:
        ids_buf, dep_buf, meta = self._slots[index]
        if meta is None:
            return None
        n = self.resolution
        ids = np.frombuffer(ids_buf.read(), dtype=np.uint32).reshape(n, n).copy()
        depth = np.frombuffer(dep_buf.read(), dtype=np.float32).reshape(n, n).astype(np.float64)
        kind, box, far, tag = meta
        hit = (ids > 0) & (depth < 1.0)
        if kind == "sweep":
            dist = depth * box.far_m
        else:
            z_ndc = 2.0 * depth - 1.0
            near = PICK_NEAR_M
            dist = 2.0 * near * far / (far + near - z_ndc * (far - near))
        dist = np.where(hit, dist, np.inf)
        return ProbeImage(np.where(hit, ids, 0).astype(np.uint32), dist, kind, box, tag)

    def read(self, index: int) -> ProbeImage | None:
        """Decode ring slot ``index`` (as returned by a submit) and mark it read; None if it
        was read already.  Stalls only if the GPU has not finished it yet."""
        image = self._decode(index)
        self._slots[index][2] = None
        return image

    def poll(self) -> ProbeImage | None:
        """The probe submitted ``ring - 1`` submissions ago (None until the ring has filled,
        or if it was already read); maps a buffer the GPU finished frames ago, so it does not
        stall.  Each submission is returned once."""
        if self.submitted < self.ring:
            return None
        # Slots are written in turn, so the next one to be written holds the oldest probe.
        image = self._decode(self._next)
        self._slots[self._next][2] = None
        return image

    def drain(self) -> list[ProbeImage]:
        """Every probe still unread, oldest first (reads back now: may stall)."""
        out = []
        for k in range(self.ring):
            index = (self._next + k) % self.ring
            image = self._decode(index)
            if image is not None:
                out.append(image)
                self._slots[index][2] = None
        return out

    @property
    def latency_frames(self) -> int:
        return self.ring - 1

    # -- synchronous queries ---------------------------------------------------------------
    def sweep_image(self, box: SweepBox) -> ProbeImage:
        return self._decode(self.submit_sweep(box))

    def sweep(self, box: SweepBox) -> SweepHit | None:
        """The nearest surface in ``box`` (reads back at once)."""
        return nearest_in(self.sweep_image(box))

    def pick(self, camera, far_m: float = 200.0) -> tuple[int, float] | None:
        """(object index, distance in metres) at the centre of ``camera``'s view, read back at
        once; None when nothing is within ``far_m``."""
        return _centre(self._decode(self.submit_pick(camera, far_m)))

    def object_under_crosshair(self, camera, far_m: float = 200.0) -> str | None:
        """The name of the object in the view centre, for a once-per-frame caller: submits a
        pick for this frame's ``camera`` and answers from the one submitted
        `latency_frames` frames ago (None until then, or where the centre is empty)."""
        self.submit_pick(camera, far_m, tag="crosshair")
        image = self.poll()
        if image is None or image.kind != "pick":
            return None
        found = _centre(image)
        return None if found is None else self.names[found[0]]

    def release(self) -> None:
        """Release every GL object this probe made (safe to call twice)."""
        if self.released:
            return
        from archwalk.render.gldebug import default_framebuffer, release_framebuffer

        default = default_framebuffer(self.ctx)
        for obj in reversed(self._objs):
            if isinstance(obj, moderngl.Framebuffer):
                # releasing the bound framebuffer would leave a deleted name bound
                release_framebuffer(self.ctx, obj, default)
            else:
                obj.release()
        self._objs = []
        self.released = True


def _centre(image: ProbeImage | None) -> tuple[int, float] | None:
    if image is None:
        return None
    n = image.ids.shape[0]
    lo, hi = (n - 1) // 2, n // 2 + 1
    ids = image.ids[lo:hi, lo:hi]
    dist = image.distance_m[lo:hi, lo:hi]
    if not np.any(ids > 0):
        return None
    k = np.unravel_index(int(np.argmin(dist)), dist.shape)
    return int(ids[k]) - 1, float(dist[k])


def nearest_in(image: ProbeImage) -> SweepHit | None:
    """The nearest pixel of a sweep image as a `SweepHit` (distance and object of the nearest
    pixel; ``travel_m`` for a round body, `round_travel`), with a normal fitted to the depth
    around the pixel the round body meets first (3 x 3, same object, depth within 3 pixel
    sizes, so the other side of a step edge is left out); -forward where no fit is possible."""
    if not np.isfinite(image.distance_m).any():
        return None
    box = image.box
    n = image.ids.shape[0]
    k = int(np.argmin(image.distance_m))
    nearest = float(image.distance_m.flat[k])
    obj = int(image.ids.flat[k]) - 1
    travel = round_travel(image.distance_m, box)
    j = int(np.argmin(travel))  # the normal is taken where the round body touches first
    row, col = divmod(j, n)
    d0 = float(image.distance_m[row, col])
    obj_j = int(image.ids[row, col]) - 1
    px = 2.0 * max(box.half_width_m, box.half_height_m) / n
    pts = []
    right = box.right()
    for r in range(max(0, row - 1), min(n, row + 2)):
        for c in range(max(0, col - 1), min(n, col + 2)):
            d = image.distance_m[r, c]
            if image.ids[r, c] == obj_j + 1 and abs(d - d0) <= 3.0 * px:
                x = ((c + 0.5) / n * 2.0 - 1.0) * box.half_width_m
                y = ((r + 0.5) / n * 2.0 - 1.0) * box.half_height_m
                pts.append(x * right + y * box.up + d * box.forward)
    normal = -np.asarray(box.forward, float)
    if len(pts) >= 3:
        p = np.asarray(pts)
        centred = p - p.mean(axis=0)
        _, s, vt = np.linalg.svd(centred)
        if s[1] > 1e-9:  # the points span a plane, not a line
            cand = vt[2]
            if float(cand @ box.forward) > 0:
                cand = -cand
            if float(-cand @ box.forward) > 0.05:
                normal = cand / np.linalg.norm(cand)
    return SweepHit(nearest, obj, normal, float(travel[row, col]))

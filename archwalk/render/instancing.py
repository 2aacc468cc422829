"""Instanced draws of a `GpuScene`: one `archwalk.scene.InstanceGroup` uploaded once.

The group's source primitive (member 0) has its vertices and indices in the scene's shared
buffers like any primitive; the other members have none.  A per-instance buffer holds, for each
member, its model matrix (`InstanceGroup.transforms[k]`, scene frame, metres, float32, column
major: member 0's positions -> member k's) and its object id (object index + 1, what the id
buffer stores).  mesh.vert.glsl and shadow_map.vert.glsl read them when ``u_instanced`` is 1
(``in_model``, ``in_object``); every other draw keeps its exact arithmetic.

Two instance buffers per group: ``all`` (every member: the whole shadow map, which also needs
casters outside the view) and ``visible`` (the members a draw picks: in the view frustum and not
occluded for the G-buffer, reaching the near shadow map's window for that map; rewritten only
when that set changes).  The G-buffer culls per instance: the frustum by each
instance's box, occlusion by its object (its member DrawItem goes through
`archwalk.render.occlusion.draw_visible`'s two phases like any other item).

Levels of detail (`archwalk.render.lod`): a group's source has one LOD cluster, the whole mesh
(`archwalk.lod.build`), so each of its levels is one index range.  On a G-buffer frame with
levels each instance takes the coarsest level whose error, times its scale, projects below
``render.lod_pixel_error`` pixels at its box's nearest distance
(`archwalk.render.lod.instance_levels_for_view`), and the group is drawn with one instanced
draw per level in use, each from an instance buffer of its own (``level <l>``: GL 3.3 has no
base instance, so the rows of one level cannot be picked out of a shared buffer); frames
writing object ids draw full detail.  Shadow maps take each instance's level by its error in
texels (`archwalk.render.lod.instance_levels_for_texels`).

Glass (BLEND) groups are not in ``frame.instanced_draws``: the renderer puts each of their
instances in the frustum among the other glass items and sorts them all back to front as it
sorts expanded copies; the glass pass (`archwalk.render.passes.glass.draw_in_order`) draws each run of consecutive members
of one group as one instanced draw with their rows in that order, which blends exactly as the
expanded copies one after the other.  A member that `archwalk.render.moving_parts` moves is
taken out of its group first (`GpuScene.expand_instances`).
"""

from __future__ import annotations

import numpy as np

from archwalk.render.lod import group_level_range

INSTANCE_DTYPE = np.dtype([("model", "<f4", 16), ("object", "<u4")])
INSTANCE_FORMAT = "16f u /i"     # moderngl: a mat4 and a uint per instance
INSTANCE_ATTRIBUTES = ("in_model", "in_object")


def instance_rows(transforms: np.ndarray, object_ids: np.ndarray) -> np.ndarray:
    """(K,) `INSTANCE_DTYPE` rows: (K, 4, 4) scene-frame matrices (column vectors) stored
    column major as GLSL reads a mat4, and object ids (object index + 1)."""
    rows = np.empty(len(transforms), INSTANCE_DTYPE)
    rows["model"] = np.asarray(transforms, np.float64).transpose(0, 2, 1).reshape(-1, 16)
    rows["object"] = np.asarray(object_ids, np.uint32)
    return rows


class GpuInstanceGroup:
    """The members' DrawItems (``items[0]`` the source whose index range every instance draws)
    and their instance buffers; freed by `release`."""

    def __init__(self, ctx, items: list, transforms: np.ndarray):
        self.ctx = ctx
        self.items = list(items)
        self.transforms = np.asarray(transforms, np.float64)
        self.object_indices = np.array([d.object_index for d in self.items], np.int64)
        self.rows = instance_rows(self.transforms, self.object_indices + 1)
        # (K,) each instance's uniform scale (its matrix is a rotation times it): LOD errors
        self.scales = np.cbrt(np.abs(np.linalg.det(self.transforms[:, :3, :3])))
        self.in_frustum = np.ones(self.count, bool)   # this frame's (`visible_groups`)
        self.all = self.ctx.buffer(self.rows.tobytes())
        self.visible = self.ctx.buffer(reserve=max(1, self.rows.nbytes))
        self.visible_count = 0
        self._visible_mask = None
        # {"level <l>": [buffer, mask, count]}: the instances drawn at LOD level l, made when
        # a frame first draws some at that level
        self._level_rows: dict[str, list] = {}
        self._vaos: dict = {}

    @property
    def source(self):
        return self.items[0]

    @property
    def count(self) -> int:
        return len(self.items)

    @property
    def buffer_bytes(self) -> int:
        return int(self.all.size + self.visible.size
                   + sum(entry[0].size for entry in self._level_rows.values()))

    def boxes(self) -> tuple[np.ndarray, np.ndarray]:
        """(K, 3) lo, hi: each member's box, scene frame, metres."""
        return (np.array([d.lo for d in self.items]).reshape(-1, 3),
                np.array([d.hi for d in self.items]).reshape(-1, 3))

    def set_visible(self, mask: np.ndarray) -> int:
        """Put the members where ``mask`` (K,) is True in the ``visible`` buffer; their count."""
        mask = np.asarray(mask, bool)
        if self._visible_mask is None or not np.array_equal(mask, self._visible_mask):
            chosen = self.rows[mask]
            if len(chosen):
                self.visible.write(chosen.tobytes())
            self._visible_mask = mask.copy()
            self.visible_count = int(len(chosen))
        return self.visible_count

    def set_order(self, members: np.ndarray) -> int:
        """Put the members ``members`` ((n,) indices into ``items``) in the ``visible`` buffer
        in that order (the order the instances are drawn, and blended, in); their count."""
        chosen = self.rows[np.asarray(members, np.int64)]
        if len(chosen):
            self.visible.write(chosen.tobytes())
        self._visible_mask = None         # no mask gives this content: `set_visible` rewrites
        self.visible_count = int(len(chosen))
        return self.visible_count

    def set_level(self, level: int, mask: np.ndarray) -> tuple[str, int]:
        """Put the members where ``mask`` (K,) is True in LOD level ``level``'s instance
        buffer; (its name for `vertex_array` and `render`, their count)."""
        which = f"level {level}"
        if which not in self._level_rows:
            self._level_rows[which] = [self.ctx.buffer(reserve=max(1, self.rows.nbytes)), None, 0]
        entry = self._level_rows[which]
        mask = np.asarray(mask, bool)
        if entry[1] is None or not np.array_equal(mask, entry[1]):
            chosen = self.rows[mask]
            if len(chosen):
                entry[0].write(chosen.tobytes())
            entry[1], entry[2] = mask.copy(), int(len(chosen))
        return which, entry[2]

    def _instance_buffer(self, which: str):
        return self._level_rows[which][0] if which.startswith("level ") else getattr(self, which)

    def vertex_array(self, gpu_scene, program, textured: bool, which: str):
        """The (cached) vertex array of the scene's vertex buffers plus instance buffer
        ``which`` ("all", "visible" or a `set_level` name) for ``program`` (no index buffer:
        `render` draws from the scene's or the levels' own)."""
        key = (id(program), textured, which)
        if key not in self._vaos:
            content = gpu_scene.vertex_content(textured)
            content.append((self._instance_buffer(which), INSTANCE_FORMAT) + INSTANCE_ATTRIBUTES)
            vao = self.ctx.vertex_array(program, content, skip_errors=True)
            self._vaos[key] = (vao, program)
        return self._vaos[key][0]

    def render(self, vao, indices, which: str = "visible", first: int | None = None,
               count: int | None = None) -> int:
        """Draw the instances of ``which`` with ``vao``, indices [first, first + count)
        (default: the source's) of ``indices`` (the `GpuScene` or its `GpuLod`, whose
        ``draw`` is used); the number of instances drawn."""
        if which == "all":
            n = self.count
        elif which == "visible":
            n = self.visible_count
        else:
            n = self._level_rows[which][2]
        if n:
            indices.draw(vao, self.source.first if first is None else first,
                         self.source.count if count is None else count, instances=n)
        return n

    def release_vertex_arrays(self) -> None:
        """Drop the cached vertex arrays (the scene's buffers were replaced)."""
        for vao, *_ in self._vaos.values():
            vao.release()
        self._vaos = {}

    def release(self) -> None:
        self.release_vertex_arrays()
        for buf in [self.all, self.visible] + [e[0] for e in self._level_rows.values()]:
            buf.release()
        self._level_rows = {}


def visible_groups(gpu_scene, clip_from_scene) -> list[GpuInstanceGroup]:
    """The groups with an instance in view, each with ``in_frustum`` (K,) set: per instance,
    its box against ``clip_from_scene`` ((4, 4) standard-depth projection x camera-relative
    view; None = no frustum culling)."""
    from archwalk.render.projection import boxes_outside_frustum

    out = []
    for group in gpu_scene.instance_groups:
        if clip_from_scene is None:
            group.in_frustum = np.ones(group.count, bool)
        else:
            group.in_frustum = ~boxes_outside_frustum(*group.boxes(), clip_from_scene)
        if group.in_frustum.any():
            out.append(group)
    return out


def instanced_items(groups) -> list:
    """The members' DrawItems of the instances in the frustum of ``groups``."""
    return [d for group in groups for d, shown in zip(group.items, group.in_frustum) if shown]


def draw_instanced(ctx, frame, programs, material_uniforms, program_key=None,
                   members=None, levels_of=None) -> None:
    """Draw ``frame.instanced_draws``, one instanced draw per group, of its instances in the
    frustum — and, with ``members`` (DrawItems), only those (the G-buffer's occlusion
    phases) — with the programs and per-material uniforms of
    `archwalk.render.passes.gbuffer`'s ``draw_scene_items``; ``u_instanced`` is 1 only during
    these draws.  ``levels_of(group)``: (K,) LOD level per instance, or None for full detail
    (then one instanced draw per level in use)."""
    from archwalk.render.frame import scene_ready_for_draws

    if not frame.instanced_draws or not scene_ready_for_draws(frame, programs):
        return
    scene = frame.gpu_scene
    chosen = None if members is None else {id(d) for d in members}
    if chosen is not None and not chosen:
        return
    for group in frame.instanced_draws:
        mask = group.in_frustum
        if chosen is not None:
            mask = mask & np.fromiter((id(d) in chosen for d in group.items), bool, group.count)
        levels = levels_of(group) if levels_of is not None else None
        if levels is None:
            if group.set_visible(mask):
                draw_group(ctx, frame, scene, group, programs, material_uniforms, program_key,
                            [("visible", None)])
            continue
        draws = []
        for level in np.unique(levels[mask]):
            which, n = group.set_level(int(level), mask & (levels == level))
            if n:
                draws.append((which, group_level_range(scene.lod, group, int(level))))
        draw_group(ctx, frame, scene, group, programs, material_uniforms, program_key, draws)
    ctx.disable(ctx.CULL_FACE)


def draw_group(ctx, frame, scene, group, programs, material_uniforms, program_key,
                draws) -> None:
    """Draw ``group``'s instances of each (instance buffer name, LOD range or None for the
    source's full range) of ``draws``."""
    from archwalk.render.frame import set_uniforms

    if not draws:
        return
    item = group.source
    material = scene.materials[item.material_index]
    program = programs[program_key(material) if program_key else material.textured]
    if material.double_sided:
        ctx.disable(ctx.CULL_FACE)
    else:
        ctx.enable(ctx.CULL_FACE)
        ctx.cull_face = "back"
    material.bind_textures(program)
    set_uniforms(program, material_uniforms(item, material))
    set_uniforms(program, {"u_instanced": 1})
    for which, lod_range in draws:
        if lod_range is None:
            vao = group.vertex_array(scene, program, material.textured, which)
            drawn = group.render(vao, scene, which)
            frame.triangles += item.triangles * drawn
        else:
            in_level_buffer, first, count = lod_range
            vao = group.vertex_array(scene, program, material.textured, which)
            drawn = group.render(vao, scene.lod if in_level_buffer else scene, which, first,
                                 count)
            frame.triangles += (count // 3) * drawn
        frame.draw_calls += 1
        frame.textured_draw_calls += 1 if material.textured else 0
    set_uniforms(program, {"u_instanced": 0})


def draw_instanced_casters(ctx, frame, gpu_scene, programs, mvp: bytes, window=None,
                           levels_of=None) -> None:
    """Draw the instances of the groups that cast shadows (OPAQUE, and MASK that keeps some
    fragments) into the bound shadow map: ``programs`` are the shadow pass's {textured MASK:
    program}, ``mvp`` its light matrix; ``window(lo, hi)`` -> (K,) bool picks the instances
    whose boxes reach the map (the near map), None = all of them; ``levels_of(group)``: (K,)
    LOD level per instance or None (full detail: one draw of the group)."""
    from archwalk.scene import AlphaMode

    for group in gpu_scene.instance_groups:
        m = gpu_scene.materials[group.source.material_index]
        masked = m.alpha_mode == AlphaMode.MASK and m.textured
        if m.alpha_mode == AlphaMode.BLEND or (m.alpha_mode == AlphaMode.MASK and not masked
                                               and m.base_color[3] < m.alpha_cutoff):
            continue
        program = programs[masked]
        program["u_light_mvp"].write(mvp)
        if masked:
            m.texture.use(location=0)
            program["u_base_texture"].value = 0
            program["u_base_alpha"].value = float(m.base_color[3])
            program["u_alpha_cutoff"].value = float(m.alpha_cutoff)
        levels = levels_of(group) if levels_of is not None else None
        program["u_instanced"].value = 1
        if levels is None:
            which = "all"
            if window is not None:
                which = "visible"
                if not group.set_visible(window(*group.boxes())):
                    program["u_instanced"].value = 0
                    continue
            drawn = group.render(group.vertex_array(gpu_scene, program, masked, which),
                                 gpu_scene, which)
            frame.shadow_draw_calls += 1
            frame.shadow_triangles += group.source.triangles * drawn
        else:
            shown = np.ones(group.count, bool) if window is None else window(*group.boxes())
            for level in np.unique(levels[shown]):
                which, n = group.set_level(int(level), shown & (levels == level))
                in_level_buffer, first, count = group_level_range(gpu_scene.lod, group,
                                                                  int(level))
                vao = group.vertex_array(gpu_scene, program, masked, which)
                drawn = group.render(vao, gpu_scene.lod if in_level_buffer else gpu_scene,
                                     which, first, count)
                frame.shadow_draw_calls += 1
                frame.shadow_triangles += (count // 3) * drawn
        program["u_instanced"].value = 0

"""A `Scene` uploaded to the GPU: one vertex and one index buffer for the whole scene, one draw
range per primitive, textures, and per-object / per-primitive bounds for culling.

Why merged buffers: a single vertex array per program means no rebinding between draws; the
object id travels as a per-draw uniform, so the id buffer still names every object.

Instancing (`archwalk.render.instancing`): of each `Scene.instance_groups` group, only the
source primitive's vertices and indices are uploaded; every member keeps its
DrawItem (``draws`` stays one item per drawn primitive, in scene order) with ``instanced`` set
to its `GpuInstanceGroup`, the source's index range and its own box.  Passes draw those items
through their group (``instance_groups``), never one by one.  `expand_instances` gives a group's
members geometry of their own again (appended to the buffers) for parts that move.

Indices (`archwalk.render.index_chunks`): 16-bit, each chunk relative to its smallest vertex and
drawn with it as base vertex (`draw`); ``first`` / ``count`` of a DrawItem count in the logical
(absolute) index sequence, 2 bytes each in ``ibo``.

Vertex layout (`archwalk.render.vertex_format`): 16 bytes interleaved, position 3f (scene
frame, m) and the normal in octahedral encoding 2 x int16; uvs 2f in a second buffer, made only
when some primitive has them (its rows for primitives without uvs are never read: their
materials never sample a texture).  Both are written primitive by primitive into buffers
reserved at their full size, so the upload holds no whole-scene temporary.  A live view's
upload (``background``) maps the buffers and has a worker thread pack into their memory while
the window's thread goes on; `finish_upload` (called by everything that draws or writes them)
waits for it.
A live view's fill also writes the index buffer in the levels of detail's cluster order when
they are read from the cache in time (``cluster_order``, `archwalk.render.lod.LodJob`): the
triangles are gathered straight into the mapped memory, so attaching the levels later rewrites
nothing (``cluster_ordered_lod``) — no whole-scene gather on the levels' thread, no 12 bytes a
triangle of temporaries, no index-buffer write on the window's thread before the first frame.
Emission (`Material.emissive_rgb`, its texture) rides along on each material; ``has_emission``
says whether any opaque or MASK draw gives off light, so frames of scenes without it pay nothing
for it (the G-buffer's ``emissive`` target is declared only then; glass emits in its own pass).  A material with an emissive texture
but no base colour texture gets a 1x1 white base texture, so its draws bind the uvs.
Colour textures use GL_SRGB8_ALPHA8, so the sampler returns linear colour; mipmaps, and
anisotropic filtering up to ``anisotropy`` where the driver offers it — except on llvmpipe,
whose anisotropic filter blurs magnified textures (texels bleed across the repeat seam) and
costs CPU time, so there it stays off.
"""

from __future__ import annotations

import threading
import weakref
from dataclasses import dataclass

import numpy as np

from archwalk.render.context import is_software_rasteriser
from archwalk.render.host_buffers import HostBuffers
from archwalk.render.index_chunks import BYTES_PER_INDEX, PackedIndices, pack_rows
from archwalk.render.instancing import GpuInstanceGroup
from archwalk.render.vertex_format import (BYTES_PER_UV, BYTES_PER_VERTEX, UV_FORMAT,
                                           VERTEX_DTYPE, VERTEX_FORMAT, octahedral_encode,
                                           pack_vertices)
from archwalk.scene import AlphaMode, Scene, Texture

GL_SRGB8_ALPHA8 = 0x8C43
_UPLOAD_ROWS = 1 << 16     # vertices / triangles written per buffer write (~1 MB temporaries)
# The background fill's rows per step (~6 MB temporaries): each numpy call hands the interpreter
# lock back and waits for it again, up to a switch interval (5 ms) behind a busy thread, so
# fewer, larger steps keep it from crawling beside a levels-of-detail build or numba's loader.
_FILL_ROWS = 1 << 18
# How long the background fill waits, once the vertices are written, for levels of detail being
# read from the cache (never for a build) before it writes the indices in file order: as long
# as the first frame waits for them (`archwalk.app.startup.FIRST_FRAME_LOD_WAIT_S`).
CLUSTER_ORDER_WAIT_S = 3.0


def _usable(tex) -> bool:
    return tex is not None and getattr(tex, "rgba", None) is not None and tex.rgba.size > 0


_WHITE_TEXEL = Texture("white", np.full((1, 1, 4), 255, np.uint8))


@dataclass
class GpuMaterial:
    base_color: tuple[float, float, float, float]   # linear RGBA
    texture: object | None                           # moderngl.Texture or None
    alpha_mode: AlphaMode
    alpha_cutoff: float
    double_sided: bool
    emissive: tuple[float, float, float] = (0.0, 0.0, 0.0)  # Material.emissive_rgb
    emissive_texture: object | None = None                 # moderngl.Texture or None

    @property
    def textured(self) -> bool:
        return self.texture is not None

    @property
    def emits(self) -> bool:
        return any(c > 0.0 for c in self.emissive)

    def bind_textures(self, program) -> None:
        """Bind its base colour texture to unit 0 and its emissive one to unit 1 (where it has
        them and ``program`` samples them)."""
        if self.texture is not None:
            self.texture.use(location=0)
            program["u_base_texture"].value = 0
        if self.emissive_texture is not None and "u_emissive_texture" in program:
            self.emissive_texture.use(location=1)
            program["u_emissive_texture"].value = 1


@dataclass
class DrawItem:
    """One primitive: indices [first, first + count) of the shared index buffer."""

    object_index: int
    material_index: int
    first: int
    count: int
    triangles: int
    lo: np.ndarray   # float64 (3,), scene frame
    hi: np.ndarray
    base_vertex: int = 0   # the primitive's first vertex in the shared vertex buffer
    # the group drawing this primitive as one of its instances (None: drawn by itself); then
    # first / count / base_vertex are the group source's
    instanced: GpuInstanceGroup | None = None


class GpuScene:
    """GPU copy of ``scene``; everything it creates is freed by `release`."""

    def __init__(self, ctx, scene: Scene, anisotropy: float = 8.0, background: bool = False,
                 cluster_order=None):
        """``background``: fill the geometry buffers on a worker thread (through mapped buffer
        memory, `_BackgroundFill`) while the caller goes on with other GL work; anything that
        draws or writes them first waits for it (`finish_upload`).  The bytes are the same
        either way.  ``cluster_order``: with ``background``, the `archwalk.render.lod.LodJob`
        of ``scene`` whose levels, when read from the cache in time, give the index buffer's
        triangle order (``cluster_ordered_lod``)."""
        self.ctx = ctx
        self._fill: _BackgroundFill | None = None
        self.anisotropy = 1.0 if is_software_rasteriser(ctx) else max(1.0, float(anisotropy))
        self.scene = scene
        self.origin_m = np.asarray(scene.origin_m, dtype=np.float64).copy()
        self._textures: list = []
        self._vaos: dict[int, tuple[object, object]] = {}
        self._untextured: dict[int, int] = {}
        self.vbo = self.uv_vbo = None
        self._host = None    # render.host_buffers.HostBuffers holding the buffers' memory
        self.indices: PackedIndices | None = None    # the index buffer(s) and their runs
        self.draws: list[DrawItem] = []
        self.instance_groups: list[GpuInstanceGroup] = []
        # Grows whenever parts move (door leaves, `archwalk.render.moving_parts`): the shadow
        # map's cache key holds it.
        self.pose_version = 0
        self.lod = None   # archwalk.render.lod.GpuLod once the levels of detail are attached
        # A weak reference to the `SceneLod` whose cluster order the index buffer holds
        # already (the background fill wrote it so; `GpuLod` then rewrites nothing), or None:
        # the file's order.  Weak: its ``order`` (4 bytes a triangle) is freed once attached.
        self.cluster_ordered_lod = None
        try:
            self.materials = self._upload_materials(scene)
            self._upload_geometry(scene, background, cluster_order)
        finally:
            if cluster_order is not None and self._fill is None:
                cluster_order.decline_fill()    # no fill writes the order: the job gathers
        n = len(scene.objects)
        self.object_lo = np.full((n, 3), np.inf)
        self.object_hi = np.full((n, 3), -np.inf)
        for d in self.draws:
            self.object_lo[d.object_index] = np.minimum(self.object_lo[d.object_index], d.lo)
            self.object_hi[d.object_index] = np.maximum(self.object_hi[d.object_index], d.hi)
        self.object_has_geometry = np.all(np.isfinite(self.object_lo), axis=1)
        # (min, max) of all geometry in the scene frame, or None for an empty scene
        self.bounds_scene = None
        if self.object_has_geometry.any():
            has = self.object_has_geometry
            self.bounds_scene = (self.object_lo[has].min(axis=0), self.object_hi[has].max(axis=0))
        self.has_blend = any(self.materials[d.material_index].alpha_mode == AlphaMode.BLEND
                             for d in self.draws)
        # (glass adds its own emission in the glass pass: only the G-buffer's draws count)
        self.has_emission = any(self.materials[d.material_index].emits
                                and self.materials[d.material_index].alpha_mode != AlphaMode.BLEND
                                for d in self.draws)

    # -- upload --------------------------------------------------------------------------
    def _texture(self, tex, cache: dict):
        key = id(tex)
        if key not in cache:
            rgba = np.ascontiguousarray(tex.rgba, dtype=np.uint8)
            h, w = rgba.shape[:2]
            # Row 0 of the image is its top and lands at t = 0, so glTF uvs ((0,0) = top-left)
            # sample it without flipping.
            gl_tex = self.ctx.texture((w, h), 4, rgba.tobytes(), internal_format=GL_SRGB8_ALPHA8)
            gl_tex.build_mipmaps()
            gl_tex.filter = (self.ctx.LINEAR_MIPMAP_LINEAR, self.ctx.LINEAR)
            if self.anisotropy > 1.0:
                try:
                    gl_tex.anisotropy = min(self.anisotropy, float(self.ctx.max_anisotropy))
                except Exception:  # noqa: BLE001 - anisotropy is an optional extension
                    pass
            self._textures.append(gl_tex)
            cache[key] = gl_tex
        return cache[key]

    def _upload_materials(self, scene: Scene) -> list[GpuMaterial]:
        cache: dict = {}
        out = []
        for m in scene.materials:
            tex = m.base_color_texture
            emissive = tuple(float(c) for c in m.emissive_rgb)
            glow = m.emissive_texture if any(c > 0.0 for c in emissive) else None
            glow_tex = self._texture(glow, cache) if _usable(glow) else None
            if glow_tex is not None and not _usable(tex):
                tex = _WHITE_TEXEL      # the emissive texture needs the uvs bound
            out.append(GpuMaterial(
                base_color=tuple(float(c) for c in m.base_color),
                texture=self._texture(tex, cache) if _usable(tex) else None,
                alpha_mode=AlphaMode(m.alpha_mode),
                alpha_cutoff=float(m.alpha_cutoff),
                double_sided=bool(m.double_sided),
                emissive=emissive,
                emissive_texture=glow_tex,
            ))
        if not out:
            out.append(GpuMaterial((0.8, 0.8, 0.8, 1.0), None, AlphaMode.OPAQUE, 0.5, False))
        return out

    def _instanced_members(self, scene: Scene) -> dict:
        """{(object, primitive index): (group number, member k)} of the groups drawn
        instanced: members alike in material, size and uvs (glass too: the glass pass keeps
        its back-to-front order, `archwalk.render.passes.glass.draw_in_order`)."""
        out = {}
        for g, group in enumerate(scene.instance_groups):
            try:
                prims = [scene.objects[o].primitives[p] for o, p in group.members]
            except IndexError:
                continue
            p0 = prims[0]
            if p0.triangle_count == 0:
                continue
            if any(p.material != p0.material or p.triangle_count != p0.triangle_count
                   or len(p.positions) == 0 or (p.uvs is None) != (p0.uvs is None)
                   for p in prims):
                continue
            for k, (o, p) in enumerate(group.members):
                out[(int(o), int(p))] = (g, k)
        return out

    def _upload_geometry(self, scene: Scene, background: bool, cluster_order=None) -> None:
        placed: list[_Placed] = []
        base = 0
        first = 0
        any_uv = False
        members = self._instanced_members(scene)
        grouped: dict[int, dict[int, DrawItem]] = {}
        boxed = []     # (item, primitive): the boxes are found while the worker fills
        for obj_index, prim_index, prim in _indexed_primitives(scene):
            n_vert = len(prim.positions)
            if prim.triangle_count == 0 or n_vert == 0:
                continue
            member = members.get((obj_index, prim_index))
            if member is not None and member[1] > 0:
                # drawn from the source's vertices: a box of its own, no buffer space
                item = DrawItem(obj_index, 0, 0, 0, prim.triangle_count, None, None)
                boxed.append((item, prim))
                self.draws.append(item)
                grouped.setdefault(member[0], {})[member[1]] = item
                continue
            has_uv = prim.uvs is not None and len(prim.uvs) == n_vert
            any_uv = any_uv or has_uv
            material = prim.material if 0 <= prim.material < len(self.materials) else 0
            if not has_uv and self.materials[material].textured:
                # A textured material on a primitive without uvs: sample one texel (uv 0,0)
                # would be arbitrary, so this primitive uses the base colour only.
                material = self._untextured_copy(material)
            count = 3 * prim.triangle_count
            self.draws.append(DrawItem(obj_index, material, first, count, prim.triangle_count,
                                       None, None, base))
            boxed.append((self.draws[-1], prim))
            placed.append(_Placed(prim.positions, _normals_of(prim), prim.uvs if has_uv else None,
                                  prim.indices, base, first, len(self.draws) - 1))
            if member is not None:
                grouped.setdefault(member[0], {})[0] = self.draws[-1]
            base += n_vert
            first += count
        if placed:
            self._reserve_and_write(placed, (base, first, any_uv), background, cluster_order)
        for item, prim in boxed:
            # kept by the scene: its bounds and the default view reuse them
            item.lo, item.hi = scene.primitive_bounds(prim)
        self._make_groups(scene, grouped)

    def _reserve_and_write(self, placed: list["_Placed"], sizes: tuple, background: bool,
                           cluster_order) -> None:
        """Make the buffers for ``sizes`` = (vertices, indices, whether any uvs) and write
        ``placed`` into them: here, or on a worker (``background``)."""
        base, first, any_uv = sizes
        # llvmpipe: buffers in our own memory, which it would otherwise clear on the window's
        # thread (1.1-1.5 s for a 20 M triangle model); their pages are touched by the fill
        self._host = HostBuffers.load(self.ctx)
        self.vbo = self._new_buffer(base * BYTES_PER_VERTEX)
        if background:
            # the vertices are packed while the other buffers are reserved (llvmpipe clears
            # each new buffer it allocates itself: 0.1-0.5 s for a 20 M triangle model's indices)
            self._fill = _BackgroundFill.start(self, placed, cluster_order, self._host)
        try:
            self.indices = PackedIndices(self.ctx, self._new_buffer(first * BYTES_PER_INDEX),
                                         self._release_buffer)
            self.uv_vbo = self._new_buffer(base * BYTES_PER_UV) if any_uv else None
        finally:
            if self._fill is not None:
                self._fill.map_the_rest(self)    # (none there: the fill ends after the vertices)
        if self._fill is None:
            self._write_placed(placed)

    def _new_buffer(self, size_bytes: int):
        """A buffer of ``size_bytes`` for the geometry: in host memory where `_host` makes
        one, else reserved by GL."""
        made = self._host.buffer(size_bytes) if self._host is not None else None
        return made if made is not None else self.ctx.buffer(reserve=size_bytes)

    def buffer_filled_by(self, size_bytes: int, fill):
        """A buffer drawn with the scene's vertices (the levels of detail's indices), of
        ``size_bytes``, whose bytes ``fill(memory)`` writes into ``memory`` (a (size_bytes,)
        uint8 array): the buffer's own host memory where `_host` makes one (no clear by
        llvmpipe, no staging copy beside it), else a temporary then uploaded; free it with
        `release_buffer`."""
        made = self._host.buffer(size_bytes) if self._host is not None else None
        if made is None:
            staging = np.zeros(int(size_bytes), np.uint8)
            fill(staging)
            return self.ctx.buffer(staging)
        fill(self._host.map_for_writing(made))
        return made

    def release_buffer(self, buffer) -> None:
        """Free a buffer of `buffer_filled_by`."""
        self._release_buffer(buffer)

    def _release_buffer(self, buffer) -> None:
        if self._host is not None:
            self._host.release(buffer)     # waits for the GL work reading its memory
        else:
            buffer.release()

    def _write_placed(self, placed: list["_Placed"]) -> None:
        """Write ``placed`` into the buffers, here."""
        for part in placed:
            vertex0 = part.vertex0
            self._write_vertices(part, vertex0, part.positions, part.normals, with_uvs=True)
            self.indices.write_segment(part.draw_index, part.indices.reshape(-1, 3), vertex0,
                                       part.index0, _UPLOAD_ROWS)

    @property
    def uploading(self) -> bool:
        """Whether a background fill of the buffers is still under way (`finish_upload`)."""
        return self._fill is not None and not self._fill.done

    def finish_upload(self) -> None:
        """Wait for a background fill of the geometry buffers and hand them back to GL; a no-op
        once done (and for a synchronous upload).  Call on the context's thread."""
        fill, self._fill = self._fill, None
        if fill is not None:
            ordered_by = fill.finish(self)
            if ordered_by is not None:
                self.cluster_ordered_lod = weakref.ref(ordered_by)

    def _make_groups(self, scene: Scene, grouped: dict) -> None:
        """`GpuInstanceGroup`s of {group number: {member k: DrawItem}}; the members' items take
        their source's material and index range."""
        for g, items in grouped.items():
            order = sorted(items)
            source = items[0]
            for item in items.values():
                item.material_index, item.first = source.material_index, source.first
                item.count, item.base_vertex = source.count, source.base_vertex
            group = GpuInstanceGroup(self.ctx, [items[k] for k in order],
                                     scene.instance_groups[g].transforms[order])
            for item in group.items:
                item.instanced = group
            self.instance_groups.append(group)

    def expand_instances(self, draw_indices) -> None:
        """Give every member of the groups holding ``draw_indices`` geometry of its own
        (appended to the buffers; the source keeps its range), so that those primitives can be
        rewritten (`archwalk.render.moving_parts`).  Levels of detail cover only a group's
        source (`archwalk.lod.build`), whose index range stays: they stay valid."""
        self.finish_upload()
        groups = {id(self.draws[i].instanced): self.draws[i].instanced for i in draw_indices
                  if self.draws[i].instanced is not None}
        if not groups or self.vbo is None:
            return
        prims = _drawn_primitives(self.scene)
        added = [i for i, d in enumerate(self.draws)
                 if id(d.instanced) in groups and d is not d.instanced.source]
        n_vert = sum(len(prims[i].positions) for i in added)
        n_index = sum(3 * prims[i].triangle_count for i in added)
        vertex0 = self.vbo.size // BYTES_PER_VERTEX
        first = self.ibo.size // BYTES_PER_INDEX
        self.vbo = self._grown(self.vbo, n_vert * BYTES_PER_VERTEX)
        self.indices.buffer = self._grown(self.ibo, n_index * BYTES_PER_INDEX)
        if self.uv_vbo is not None:
            self.uv_vbo = self._grown(self.uv_vbo, n_vert * BYTES_PER_UV)
        for i in added:
            prim, item = prims[i], self.draws[i]
            self._write_vertices(prim, vertex0, prim.positions, _normals_of(prim), with_uvs=True)
            self.indices.write_segment(i, prim.indices.reshape(-1, 3), vertex0, first,
                                       _UPLOAD_ROWS)
            item.first, item.base_vertex = first, vertex0
            vertex0 += len(prim.positions)
            first += prim.indices.size
        for group in groups.values():
            for item in group.items:
                item.instanced = None
            group.release()
            self.instance_groups.remove(group)
        for vao, _ in self._vaos.values():
            vao.release()
        self._vaos.clear()
        for group in self.instance_groups:
            group.release_vertex_arrays()

    def _grown(self, buffer, extra_bytes: int):
        """A copy of ``buffer`` with ``extra_bytes`` more at its end (the old one released)."""
        grown = self.ctx.buffer(reserve=buffer.size + extra_bytes)
        self.ctx.copy_buffer(grown, buffer)
        self._release_buffer(buffer)
        return grown

    def _write_vertices(self, prim, vertex0: int, positions, normals, with_uvs: bool) -> None:
        """Write ``positions`` / ``normals`` ((N, 3), scene frame) at vertex ``vertex0`` of the
        buffer in chunks, and ``prim``'s uvs when ``with_uvs``."""
        n_vert = len(positions)
        for s in range(0, n_vert, _UPLOAD_ROWS):
            e = min(n_vert, s + _UPLOAD_ROWS)
            self.vbo.write(pack_vertices(positions[s:e], normals[s:e]),
                           offset=(vertex0 + s) * BYTES_PER_VERTEX)
        if with_uvs and self.uv_vbo is not None and prim.uvs is not None \
                and len(prim.uvs) == n_vert:
            self.uv_vbo.write(np.ascontiguousarray(prim.uvs, dtype=np.float32),
                              offset=vertex0 * BYTES_PER_UV)

    def rewrite_vertices(self, prim, vertex0: int, positions, normals) -> None:
        """Put ``positions`` / ``normals`` ((N, 3), scene frame) in place of ``prim``'s
        vertices, which start at vertex ``vertex0`` of the buffer (moving parts); uvs stay."""
        self.finish_upload()
        if self.vbo is not None:
            self._write_vertices(prim, vertex0, positions, normals, with_uvs=False)

    def _untextured_copy(self, material: int) -> int:
        """Index of an untextured twin of ``material`` (made once per material)."""
        if material not in self._untextured:
            m = self.materials[material]
            self.materials.append(GpuMaterial(m.base_color, None, m.alpha_mode, m.alpha_cutoff,
                                              m.double_sided, m.emissive))
            self._untextured[material] = len(self.materials) - 1
        return self._untextured[material]

    # -- use -----------------------------------------------------------------------------
    @property
    def ibo(self):
        """The 16-bit index buffer (`archwalk.render.index_chunks`), or None if empty."""
        return None if self.indices is None else self.indices.buffer

    def vertex_array(self, program, textured: bool):
        """The (cached) vertex array binding the scene's vertex buffers to ``program``; None
        if empty.  It has no index buffer of its own: `draw` (or the levels' `GpuLod.draw`)
        binds the one it draws from."""
        self.finish_upload()
        if self.vbo is None:
            return None
        key = id(program)
        if key not in self._vaos:
            content = self.vertex_content(textured)
            # skip_errors: a program may not use every attribute (a depth-only one drops normals)
            vao = self.ctx.vertex_array(program, content, skip_errors=True)
            # keep the program referenced so id(program) cannot be reused while cached
            self._vaos[key] = (vao, program)
        return self._vaos[key][0]

    def draw(self, vao, firsts, counts, instances: int | None = None) -> None:
        """Draw index ranges [first, first + count) (ints or sequences, in indices of the
        scene's buffer, e.g. a DrawItem's) with ``vao`` (`vertex_array`, or an instance
        group's); ``instances`` of each (None: not instanced)."""
        self.indices.draw(vao, firsts, counts, instances)

    def vertex_content(self, textured: bool) -> list:
        """The per-vertex part of a moderngl vertex array's content (uvs when ``textured``)."""
        self.finish_upload()
        content = [(self.vbo, VERTEX_FORMAT, "in_position", "in_normal")]
        if textured and self.uv_vbo is not None:
            content.append((self.uv_vbo, UV_FORMAT, "in_uv"))
        return content

    @property
    def triangle_count(self) -> int:
        return sum(d.triangles for d in self.draws)

    @property
    def buffer_bytes(self) -> int:
        """Bytes of the geometry buffers on the GPU: vertices, uvs, indices, instances."""
        return int(sum(b.size for b in (self.vbo, self.uv_vbo) if b is not None)
                   + (self.indices.size_bytes if self.indices is not None else 0)
                   + sum(g.buffer_bytes for g in self.instance_groups))

    def release(self) -> None:
        self.finish_upload()      # the worker must stop writing before the buffers go
        if self.lod is not None:
            self.lod.release()
            self.lod = None
        for vao, _ in self._vaos.values():
            vao.release()
        self._vaos.clear()
        for group in self.instance_groups:
            group.release()
        self.instance_groups = []
        for tex in self._textures:
            tex.release()
        self._textures.clear()
        for buf in (self.vbo, self.uv_vbo):
            if buf is not None:
                self._release_buffer(buf)
        if self.indices is not None:
            self.indices.release()
        self.vbo = self.uv_vbo = self.indices = None
        self.draws = []


def _normals_of(prim) -> np.ndarray:
    """``prim``'s vertex normals (scene frame), or, where a viewer dropped them after an
    earlier upload (`archwalk.render.moving_parts.release_uploaded_normals`), its
    angle-weighted smooth normals over its own vertices (the loader split them at hard edges
    already, so these are the loader's on such edges)."""
    if prim.normals is not None:
        return prim.normals
    from archwalk.loaders.normals import smooth_vertex_normals   # (rare: kept off start-up)

    return smooth_vertex_normals(prim.positions, prim.indices)


def _indexed_primitives(scene: Scene):
    """Yield (object index, primitive index within the object, primitive)."""
    for i, obj in enumerate(scene.objects):
        for j, prim in enumerate(obj.primitives):
            yield i, j, prim


def _drawn_primitives(scene: Scene) -> list:
    """The primitives with a DrawItem, in ``GpuScene.draws`` order."""
    return [p for _, p in scene.primitives() if p.triangle_count > 0 and len(p.positions) > 0]


@dataclass(frozen=True)
class _Placed:
    """One primitive's arrays and where they go: vertex ``vertex0`` and index ``index0`` of the
    buffers (``uvs`` None: it has none).  The arrays are held here, so a fill under way keeps
    reading them even if the primitive's attributes are replaced meanwhile."""

    positions: np.ndarray
    normals: np.ndarray
    uvs: np.ndarray | None
    indices: np.ndarray
    vertex0: int
    index0: int
    draw_index: int = -1     # its item in ``GpuScene.draws``


def _on_two_threads(items: list, work) -> None:
    """``work(*item)`` for every item: every other one on a helper thread, the rest here
    (numpy's loops hand the interpreter lock back, so the two run side by side); the helper's
    error, if any, is raised here once both are done."""
    errors: list = []

    def helper() -> None:
        try:
            for item in items[1::2]:
                work(*item)
        except BaseException as exc:  # noqa: BLE001 - raised again below
            errors.append(exc)

    thread = threading.Thread(target=helper, name="archwalk-upload-2", daemon=True)
    thread.start()
    try:
        for item in items[0::2]:
            work(*item)
    finally:
        thread.join()
    if errors:
        raise errors[0]


class _BackgroundFill:
    """The geometry buffers of a `GpuScene` filled by a worker thread: the window's thread maps
    them (`gl_extras.BufferMapper`), the worker packs vertices and offsets indices straight
    into that memory — no whole-scene staging copy, no GL call off the context's thread — and
    `finish` joins it and unmaps them before anything draws them.  numpy's loops release the
    interpreter lock, so the packing runs beside the window's own start-up work.  The vertex
    buffer is mapped first and packed while the window's thread reserves the others
    (`map_the_rest`); the vertices, then the indices, are split between the worker and a helper
    thread (`_on_two_threads`), and the indices wait (`CLUSTER_ORDER_WAIT_S`) for levels being
    read from the cache, whose cluster order they are written in."""

    def __init__(self, mapper, vbo, vertices, placed, cluster_order=None, draw_count=0):
        self._mapper, self._buffers, self._placed = mapper, [vbo], placed
        self._cluster_order, self._draw_count = cluster_order, draw_count
        self.error: BaseException | None = None
        self.ordered_by = None      # the `SceneLod` whose cluster order the indices got
        # {(draw index, first triangle): (runs, wide rows)} of each packed step
        # (`index_chunks.pack_rows`), handed to the scene's `PackedIndices` by `finish`
        self._runs: dict = {}
        # the index and uv buffers, mapped by `map_the_rest` while the vertices are packed:
        # (indices, uvs) arrays, or None when they could not be mapped
        self._rest: tuple | None = None
        self._rest_mapped = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(vertices,),
                                        name="archwalk-upload", daemon=True)
        self._thread.start()

    @classmethod
    def start(cls, gpu_scene: "GpuScene", placed, cluster_order=None,
              host=None) -> "_BackgroundFill | None":
        """Map ``gpu_scene``'s buffers and start filling them; None where mapping is not
        available (the caller writes them itself).  ``cluster_order``: a
        `archwalk.render.lod.LodJob` made with ``fill_answers``: the fill answers it
        (`LodJob.levels_for_fill` or `LodJob.decline_fill`) and writes its levels' order.
        ``host``: the `HostBuffers` whose memory holds the buffers (then it is filled
        directly, nothing mapped)."""
        from archwalk.render.gl_extras import BufferMapper

        mapper = host if host is not None and host.owns(gpu_scene.vbo) else BufferMapper.load()
        if mapper is None:
            return None
        memory = mapper.map_for_writing(gpu_scene.vbo)
        if memory is None:
            return None
        return cls(mapper, gpu_scene.vbo, memory.view(VERTEX_DTYPE), placed, cluster_order,
                   len(gpu_scene.draws))

    def map_the_rest(self, gpu_scene: "GpuScene") -> None:
        """Map ``gpu_scene``'s index and uv buffers (made after the fill started) and hand
        them to the worker; where they are missing or cannot be mapped the worker stops after
        the vertices and `finish` writes everything on the window's thread."""
        try:
            buffers = [b for b in (gpu_scene.ibo, gpu_scene.uv_vbo) if b is not None]
            if gpu_scene.ibo is None:
                return
            arrays = []
            for buffer in buffers:
                memory = self._mapper.map_for_writing(buffer)
                if memory is None:
                    for mapped in buffers[:len(arrays)]:
                        self._mapper.unmap(mapped)
                    return
                arrays.append(memory)
            self._buffers += buffers
            uvs = arrays[1].view(np.float32).reshape(-1, 2) if len(arrays) > 1 else None
            self._rest = (arrays[0].view(np.uint16), uvs)
        finally:
            self._rest_mapped.set()

    def _run(self, vertices) -> None:
        lod = None
        try:
            _on_two_threads([(part, s) for part in self._placed
                             for s in range(0, len(part.positions), _FILL_ROWS)],
                            lambda part, s: self._write_vertices(part, s, vertices))
            self._rest_mapped.wait()
            if self._rest is None:
                return
            indices, uvs = self._rest
            for part in self._placed:
                if uvs is not None and part.uvs is not None:
                    uvs[part.vertex0:part.vertex0 + len(part.positions)] = part.uvs
            # the vertices first: the levels' read (their key, the file) runs meanwhile
            if self._cluster_order is not None:
                lod = self._cluster_order.levels_for_fill(CLUSTER_ORDER_WAIT_S)
            rows_of = self._cluster_rows(lod)
            _on_two_threads([(part, s) for part in self._placed
                             for s in range(0, part.indices.size // 3, _FILL_ROWS)],
                            lambda part, s: self._write_indices(
                                part, s, indices, rows_of.get(part.draw_index), self._runs))
            self.ordered_by = lod if rows_of else None
        except BaseException as exc:  # noqa: BLE001 - raised again on the window's thread
            self.error = exc
        finally:
            if self._cluster_order is not None:
                self._cluster_order.decline_fill()   # unless answered: the job gathers

    @staticmethod
    def _write_vertices(part, s: int, vertices) -> None:
        """``part``'s vertices s .. s + `_FILL_ROWS` at their place."""
        e = min(len(part.positions), s + _FILL_ROWS)
        rows = vertices[part.vertex0 + s:part.vertex0 + e]
        rows["position"] = part.positions[s:e]
        rows["normal"] = octahedral_encode(part.normals[s:e])

    @staticmethod
    def _write_indices(part, s: int, indices, order, runs: dict) -> None:
        """Triangles s .. s + `_FILL_ROWS` of ``part``'s range, packed in 16-bit chunks
        (`index_chunks.pack_rows`) straight into ``indices`` (the mapped buffer, uint16): its
        own triangles in ``order`` ((T,) triangle numbers) when given, else in the file's
        order; their runs go to ``runs``."""
        triangles = part.indices.reshape(-1, 3)
        e = min(len(triangles), s + _FILL_ROWS)
        rows = triangles[s:e] if order is None else triangles[order[s:e]]
        first = part.index0 + 3 * s
        runs[(part.draw_index, s)] = pack_rows(rows, part.vertex0,
                                               indices[first:first + rows.size], first)

    def _cluster_rows(self, lod) -> dict:
        """{draw index: its (T,) triangle order} from ``lod`` (a `SceneLod`) for the placed
        parts, or {} when ``lod`` is None, has no clusters or does not fit these primitives
        (then every part keeps the file's order, and attaching the levels checks them again)."""
        if lod is None or not len(lod.lo) or not len(lod.primitive):
            return {}
        if lod.primitive.min() < 0 or lod.primitive.max() >= self._draw_count:
            return {}
        by_draw = {part.draw_index: part for part in self._placed}
        out = {}
        for p, draw_index in enumerate(lod.primitive):
            part = by_draw.get(int(draw_index))
            order = lod.order[lod.order_offset[p]:lod.order_offset[p + 1]]
            if part is None:
                continue       # an instance member: its source's range is shared
            n = part.indices.size // 3
            if len(order) != n or (n and (order.min() < 0 or order.max() >= n)):
                return {}
            out[int(draw_index)] = order
        return out

    @property
    def done(self) -> bool:
        return not self._thread.is_alive()

    def finish(self, gpu_scene: "GpuScene"):
        """Join the worker, unmap the buffers; write them here if the fill failed or the
        driver lost their content (then the worker's error, if any, is raised).  The
        `SceneLod` whose cluster order the index buffer holds, or None (the file's order)."""
        self._thread.join()
        intact = all([self._mapper.unmap(b) for b in self._buffers])
        ordered_by = self.ordered_by
        if self.error is not None or not intact or self._rest is None:
            gpu_scene._write_placed(self._placed)     # in the file's order
            ordered_by = None
        else:
            for (draw_index, _), (runs, wide_rows) in sorted(self._runs.items(),
                                                             key=lambda kv: kv[0]):
                gpu_scene.indices.add_runs(draw_index, runs, wide_rows)
        self._runs = {}
        self._placed = []
        if self.error is not None:
            raise self.error
        return ordered_by

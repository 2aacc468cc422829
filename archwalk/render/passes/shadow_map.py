"""Sun shadow maps: depth-only orthographic views from the sun — one of the whole building, and
on a wide site a second, near one around the visitor.

* **Fit**: `archwalk.render.shadow_fit` — the whole map is tight around the shadow casters'
  bounds as seen from the sun, independent of the camera (no shimmer when walking), centre
  snapped to texels.  When that map's window is wider than ``2 * shadow_distance_m`` (a site
  of several houses), a near map of the same size covers a window of that width around the
  visitor (`fit_near_window`: the same light axes and depth range, moved in steps of a quarter
  of its side), so the texel at the visitor no longer grows with the site; the lighting
  shader uses the near map where a point falls inside it and the whole map elsewhere.
* **Casters**: OPAQUE and MASK draws.  BLEND materials (glass) cast no shadow, so sunlight
  comes through windows and draws their shapes on the floors.  MASK materials with a texture
  cut their holes (alpha test); the rest is drawn as merged index ranges (few draw calls).  The
  near map draws only the casters whose box reaches its window as seen from the sun.  With
  levels of detail (`render.lod`), each cluster is drawn at the coarsest level whose error is
  below ``lod_pixel_error`` texels of the map being drawn (orthographic: the same everywhere),
  and the near map skips the clusters whose box does not reach its window; each instance of an
  instance group takes the level of its source's error times its scale
  (`render.lod.instance_levels_for_texels`).
* **A moving sun**: both maps are drawn on every frame of the move, so they draw only the
  casters that can shade what this frame sees (`render.shadow_receivers`: the view frustum in
  the scene's bounds, less the near window for the whole map), inside a scissor around those
  receivers' texels; the whole map also at half its side and with coarser levels.  Once the
  sun stops both are drawn in full again (`_whole_target`).
* **A live view's first frame** of a scene (``coarse_first_map``, set by the renderer): the
  maps are drawn as for a moving sun, and `wants_another_frame` asks for the next frame, which
  draws them in full — so the first picture of a big site comes sooner (the full whole map of
  a 20 M triangle estate costs about a second on llvmpipe) and the second is the still image.
  While its levels of detail are being made and none are drawn yet (a first open), a big
  model's frames on a software rasteriser (`UNSHADOWED_FIRST_TRIANGLES`) are drawn unshadowed
  (both maps cleared, key item `EMPTY`: its casters at full detail would cost each of them
  seconds there); their first frame after levels are attached draws the coarse map and the
  next the full one; a smaller model's coarse first map is kept until then
  (``levels_pending``).
* **Culling is off**: architectural models are full of single-sided planes (a floor slab, a
  roof quad) whose sun-facing side must cast; front-face culling would let light through them.
  Acne is handled in the lookup instead (normal offset + slope-scaled bias, lighting shader).
* **Imported resource**: the maps are not frame-sized, so the pass owns its textures and
  declares them to the frame graph as the imported resource ``shadow_map`` with a cache key —
  the GPU scene object and its ``pose_version`` (moved door leaves), the sun direction, the
  map size and the near window's place (with a near map, the whole map follows moved parts only
  once they stop: `_whole_target`).  The graph re-runs the pass only when the key changes
  (a frame that reuses the maps reports it "cached: sun and scene unchanged"), and the pass then
  draws again only the map whose own key changed (the visitor crossing a step of the near
  window redraws the near map alone); the lighting pass reads the resource optionally and gets
  a `ShadowLookup` from `ShadowMapPass.lookup`.  Options: ``shadows``, ``shadow_map_size``,
  ``shadow_distance_m``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from archwalk.render.context import is_software_rasteriser
from archwalk.render.frame import mat_bytes
from archwalk.render.instancing import draw_instanced_casters
from archwalk.render.lod import (NOT_DRAWN, caster_ranges, instance_levels_for_texels,
                                 levels_for_texels)
from archwalk.render.passes.base import RenderPass
from archwalk.render.shaders import build_program
from archwalk.render.shadow_fit import ShadowFit, fit_near_window, fit_shadow_box, overlaps_window
from archwalk.render.shadow_receivers import ReceiverRegion, frustum_corners
from archwalk.scene import AlphaMode

SHADOW_MAP_SIZES = (512, 1024, 2048, 4096)
# Below this sun elevation (sin) the sun contributes nothing (render/sky.py: sun_radiance fades
# out by sin = -0.02), so no shadow map is needed.
SUN_SET_SIN = -0.02
RESOURCE = "shadow_map"
CACHED = "cached: sun and scene unchanged"
# While the sun moves, the whole-site map (read only beyond the near map) is drawn this many
# times coarser in its levels of detail: on the 10 M estate 287k triangles and about 85 ms at
# 4 texels against 796k and 189 ms at 1 (docs/benchmarks.md, "Level of detail").
SUN_MOVING_LOD_FACTOR = 4.0
# ... with this many times fewer texels a side (the levels then follow its texel: 8 texels of the
# still map), and of the casters only those that can shade what the frame sees beyond the near
# map (`render.shadow_receivers`), in the part of the map those receivers read: on the 10 M
# estate from the street 126k triangles and 0.9 G-buffer passes against 339k and 2.4 without
# (docs/benchmarks.md, "While the sun moves").
SUN_MOVING_SIZE_DIVISOR = 2
# The last item of a map's key when it was cleared and no caster drawn: a big model's frames
# before its levels of detail on a first open (`ShadowMapPass._whole_target`) ...
EMPTY = "empty"
# ... at least this many triangles, on a software rasteriser: below it the coarse first map at
# full detail costs about a tenth of a second on llvmpipe, less than going without shadows
# until the levels come (and a GPU draws a big one in milliseconds).
UNSHADOWED_FIRST_TRIANGLES = 1_000_000


def shadow_map_size(value) -> int:
    """The supported map side nearest to ``value`` (texels); 2048 for nonsense (a bad settings
    file must not crash or allocate a gigabyte)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        return 2048
    if not np.isfinite(v):
        return 2048
    return min(SHADOW_MAP_SIZES, key=lambda s: abs(np.log2(s) - np.log2(max(v, 1.0))))


@dataclass
class ShadowLookup:
    """What the lighting pass needs to sample a map for this frame.

    texture:   depth texture with compare mode (sampler2DShadow), LINEAR (2x2 hardware PCF).
    matrix:    float32 column-major bytes: camera-relative world offset -> (u, v, depth) in [0, 1].
    texel_m:   world size of one texel (metres), for the normal offset and the bias.
    depth_range_m: metres spanned by depth 0..1 (to turn a bias in metres into depth units).
    near:      the near map's lookup (a wide site), tried first; None with one map.
    """

    texture: object
    matrix: bytes
    texel_m: float
    depth_range_m: float
    size_px: int
    near: "ShadowLookup | None" = None


class _Map:
    """One depth texture, its framebuffer and the box it was last drawn for."""

    def __init__(self):
        self.texture = self.fbo = self.fit = self.key = None
        self.renders = 0

    def ensure(self, ctx, size_px: int) -> None:
        if self.texture is not None and self.texture.size == (size_px, size_px):
            return
        self.release()
        self.texture = ctx.depth_texture((size_px, size_px))
        self.texture.compare_func = "<="          # sampler2DShadow: 1 = lit
        self.texture.filter = (ctx.LINEAR, ctx.LINEAR)   # 2x2 hardware PCF per tap
        self.texture.repeat_x = self.texture.repeat_y = False
        self.fbo = ctx.framebuffer(depth_attachment=self.texture)

    def lookup(self, eye_scene) -> ShadowLookup:
        return ShadowLookup(texture=self.texture, matrix=mat_bytes(self.fit.lookup_matrix(eye_scene)),
                            texel_m=self.fit.texel_m, depth_range_m=self.fit.depth_range_m,
                            size_px=self.fit.size_px)

    def release(self) -> None:
        if self.fbo is not None:
            self.fbo.release()
        if self.texture is not None:
            self.texture.release()
        self.texture = self.fbo = self.fit = self.key = None


def _merged(draws) -> list[tuple[int, int, int]]:
    """(first, count, triangles) of ``draws`` (in index order), neighbours merged."""
    ranges = []
    for d in draws:
        if ranges and ranges[-1][0] + ranges[-1][1] == d.first:
            f, c, t = ranges[-1]
            ranges[-1] = (f, c + d.count, t + d.triangles)
        else:
            ranges.append((d.first, d.count, d.triangles))
    return ranges



def _never() -> bool:
    return False


class ShadowMapPass(RenderPass):
    name = "shadow_map"
    gl_default_clip = True      # the fit's projection is made for GL's default depth range

    def __init__(self, ctx):
        super().__init__(ctx)
        self.size_px = 2048           # of the textures it holds (set each frame in setup)
        self.programs = {
            False: build_program(ctx, "shadow_map.vert.glsl", "shadow_map.frag.glsl"),
            True: build_program(ctx, "shadow_map.vert.glsl", "shadow_map.frag.glsl",
                                {"ALPHA_MASK": 1}),
        }
        self.whole, self.near = _Map(), _Map()
        self._pose_seen = None        # the scene's pose_version at the last frame (setup)
        self._sun_seen = None         # the sun direction of the last frame (setup)
        self._whole_wanted = None     # the key the whole map is drawn for this frame (setup)
        self._fits = None             # (key, whole map's fit) for a scene, sun and size
        self._near_casters = None     # (GpuScene, [(draw, textured MASK)], lo, hi) of casters
        self._groups_for = None       # the GpuScene the caster groups were made for
        self._ranges: list[tuple[int, int, int]] = []   # (first, count, triangles), merged
        self._masked: list = []       # DrawItems of textured MASK materials
        self._caster_draws: list = []  # the other casters' DrawItems (levels of detail)
        self._near_draws: list = []    # those of them reaching the near map's window
        self.moving_culled = 0         # draws left out of the last moving-sun whole map (stats)
        self._near_fit_now = None      # this frame's near map box (execute)
        self._bounds_for = None        # ((GpuScene, pose_version), caster boxes)
        # A live view (the renderer sets it): its first whole map of a scene is drawn as for
        # a moving sun, and the full one on the next frame (`_whole_target`)
        self.coarse_first_map = False
        self._first_map_coarse = False  # this frame's whole map is that first, coarse one
        self._first_map_empty = False   # this frame's maps were cleared and left unshadowed
        # Set by the renderer: a function of no arguments, whether levels of detail are being
        # made for the live view's scene and none are drawn yet.  Its coarse first map is kept
        # meanwhile (`_whole_target`): the full map of a big site at full detail would stall a
        # frame for seconds, and the levels (interim ones first) come sooner than that.
        self.levels_pending = _never
        self.software = is_software_rasteriser(ctx)     # (`UNSHADOWED_FIRST_TRIANGLES`)

    @property
    def fit(self) -> ShadowFit | None:
        """The whole map's box (None before the first draw or with nothing to cast)."""
        return self.whole.fit

    @property
    def renders(self) -> int:
        """How many times the whole map was drawn (tests, stats); the near map: ``near.renders``."""
        return self.whole.renders

    # -- casters -------------------------------------------------------------------------
    def _group(self, scene) -> None:
        """Merge the casters' index ranges once per scene (draws are contiguous in upload order)."""
        if self._groups_for is scene:
            return
        ranges, masked, draws = [], [], []
        for d in sorted(scene.draws, key=lambda d: d.first):
            m = scene.materials[d.material_index]
            if m.alpha_mode == AlphaMode.BLEND or d.instanced is not None:
                continue
            if m.alpha_mode == AlphaMode.MASK:
                if m.textured:
                    masked.append(d)
                    continue
                if m.base_color[3] < m.alpha_cutoff:
                    continue          # every fragment would be discarded
            draws.append(d)
            if ranges and ranges[-1][0] + ranges[-1][1] == d.first:
                f, c, t = ranges[-1]
                ranges[-1] = (f, c + d.count, t + d.triangles)
            else:
                ranges.append((d.first, d.count, d.triangles))
        self._ranges, self._masked, self._caster_draws = ranges, masked, draws
        self._groups_for = scene

    def _caster_bounds(self, scene) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) (K, 3) boxes of the draws that cast, scene frame (made once per pose: the
        fit is made again on every frame of a moving sun)."""
        key = (scene, scene.pose_version)
        if self._bounds_for is None or self._bounds_for[0] != key:
            self._bounds_for = (key, self._caster_boxes(scene))
        return self._bounds_for[1]

    @staticmethod
    def _caster_boxes(scene) -> tuple[np.ndarray, np.ndarray]:
        items = [d for d in scene.draws
                 if scene.materials[d.material_index].alpha_mode != AlphaMode.BLEND]
        if not items:
            return np.zeros((0, 3)), np.zeros((0, 3))
        return np.array([d.lo for d in items]), np.array([d.hi for d in items])

    # -- per frame -----------------------------------------------------------------------
    def _whole_key(self, frame) -> tuple:
        scene = frame.gpu_scene
        lod = None if scene is None or scene.lod is None else (
            id(scene.lod), float(frame.options.lod_pixel_error))
        # the last item: drawn for a moving sun (coarser, only this view's casters)
        return (scene, None if scene is None else scene.pose_version,
                tuple(float(c) for c in frame.sun_dir), self.size_px, lod, False)

    def _whole_target(self, whole_key, near_fit, scene) -> tuple:
        """The key the whole map is to be drawn for this frame.  With a near map:

        * parts that are moving (a door leaf swinging: ``pose_version`` grew since the last
          frame) are drawn in the near map only, and the whole map follows once they stop: a
          leaf moves only next to the visitor, inside the near window, where the lookup never
          reads the whole map, and redrawing a whole site's map each frame of a swing would
          stall it;
        * while the sun moves (a drag of the sun's sliders, the day animated), the whole map —
          read only beyond the near window, and drawn again on every frame of the move — draws
          only the casters that can shade what this frame sees there (`render.shadow_receivers`)
          with its levels of detail chosen ``SUN_MOVING_LOD_FACTOR`` times coarser; once the sun
          stops it is drawn again in full at the set error (a still image is unchanged)."""
        pose = None if scene is None else scene.pose_version
        moving = pose != self._pose_seen
        drawn = self.whole.key
        self._first_map_coarse = self._first_map_empty = False
        if (near_fit is not None and moving and drawn is not None and self.whole.texture is not None
                and drawn[:1] + drawn[2:] == whole_key[:1] + whole_key[2:]):
            return drawn
        sun = whole_key[2]
        lod = whole_key[4]
        new_scene = drawn is None or drawn[0] is not scene
        empty_kept = not new_scene and drawn[-1] == EMPTY
        if (self.coarse_first_map and (new_scene or empty_kept) and self.software
                and self.levels_pending() and scene.triangle_count >= UNSHADOWED_FIRST_TRIANGLES):
            # A first open of a big model: with no levels of detail yet its casters at full
            # detail would cost a frame seconds on a software rasteriser, so the frames are
            # unshadowed until levels are attached (`wants_another_frame` then asks for one).
            self._first_map_empty = True
            return drawn if empty_kept else whole_key[:4] + (None, EMPTY)
        first = self.coarse_first_map and (new_scene or empty_kept)
        if (self.coarse_first_map and not first and drawn[-1] is True and self.levels_pending()
                and drawn[2] == sun and self._sun_seen in (None, sun)
                and self.whole.texture is not None):
            self._first_map_coarse = True    # still that first map, until levels are drawn
            return drawn
        if near_fit is not None and (self._sun_seen not in (None, sun) or first):
            coarser = None if lod is None else (lod[0], lod[1] * SUN_MOVING_LOD_FACTOR)
            self._first_map_coarse = first and self._sun_seen in (None, sun)
            return whole_key[:4] + (coarser, True)
        return whole_key

    def wants_another_frame(self) -> bool:
        """True after a live view's first frame of a scene, whose whole map was drawn coarse
        (only this view's casters, half the side, coarser levels): the next frame draws the
        full map, and from then on the image is the one a full first map gives.  While
        ``levels_pending`` the coarse map stays and no frame is asked for; the first poll
        after levels are attached asks for it; so does the first poll after a big model's
        unshadowed first frames, which then draws that coarse first map."""
        return (self._first_map_empty or self._first_map_coarse) and not self.levels_pending()

    def setup(self, frame, builder) -> None:
        self.size_px = shadow_map_size(frame.options.shadow_map_size)
        scene = frame.gpu_scene
        whole_key = self._whole_key(frame)
        near_fit = self._fit(frame, whole_key)
        self._whole_wanted = self._whole_target(whole_key, near_fit, scene)
        self._pose_seen = None if scene is None else scene.pose_version
        self._sun_seen = whole_key[2]
        near_key = None if near_fit is None else (
            tuple(near_fit.offset_xy_m) + (near_fit.half_side_m, whole_key[1]))
        builder.write_imported(RESOURCE, self, (self._whole_wanted, near_key), CACHED)
        if not frame.options.shadows:
            builder.skip("disabled")
        elif scene is None or scene.vbo is None:
            builder.skip("no scene")
        elif frame.sun_dir[1] < SUN_SET_SIN:
            builder.skip("sun below the horizon")

    def _fit(self, frame, whole_key):
        """The near map's box for this frame (None: one map is enough); the whole map's box is
        fitted once per scene, sun and size."""
        scene = frame.gpu_scene
        if scene is None or scene.vbo is None:
            self._fits = None
            return None
        key = (whole_key[0], whole_key[2], whole_key[3])     # a moved leaf keeps the bounds
        if self._fits is None or self._fits[0] != key:
            lo, hi = self._caster_bounds(scene)
            self._fits = (key, fit_shadow_box(lo, hi, frame.sun_dir, self.size_px))
        whole = self._fits[1]
        half = float(frame.options.shadow_distance_m)
        if whole is None or whole.half_side_m <= half * 1.25:
            return None                      # the whole map is already about as fine
        eye = np.asarray(frame.camera.position_m, np.float64) - scene.origin_m
        return fit_near_window(whole, eye, half)

    def execute(self, frame, graph) -> None:
        """Draw the maps whose box changed (GL default clip control must be active)."""
        self._group(frame.gpu_scene)
        whole_key = self._whole_key(frame)
        wanted = self._whole_wanted
        near_fit = self._fit(frame, whole_key)
        self._near_fit_now = near_fit
        if self.whole.key != wanted or self.whole.texture is None:
            fit = self._fits[1] if self._fits else None
            if wanted[5] is True and fit is not None:
                fit = self._moving_fit(frame, fit)
            self._draw(frame, self.whole, fit, wanted)
        if near_fit is None:
            self.near.release()
        else:
            # the last item: drawn for a moving sun (only this view's casters, like the whole)
            near_key = (whole_key, tuple(near_fit.offset_xy_m), near_fit.half_side_m,
                        EMPTY if wanted[5] == EMPTY else bool(wanted[5]))
            if self.near.key != near_key or self.near.texture is None:
                self._draw(frame, self.near, near_fit, near_key)

    def _draw(self, frame, target: _Map, fit: ShadowFit | None, key) -> None:
        ctx = self.ctx
        scene = frame.gpu_scene
        target.ensure(ctx, self.size_px if fit is None else fit.size_px)
        target.fit, target.key = fit, key
        target.fbo.depth_mask = True
        target.fbo.use()
        target.fbo.clear(depth=1.0)
        target.renders += 1
        moving = key[5] if target is self.whole else key[3]
        if fit is None or moving == EMPTY:
            return
        ranges, masked, draws = self._ranges, self._masked, self._caster_draws
        window = None           # (lo, hi) -> (K,) bool: the boxes this map draws; None: all
        scissor = None          # texels (x, y, w, h) this map is drawn in; None: all
        if target is self.near:
            ranges, masked = self._casters_in(scene, fit)
            draws = self._near_draws
            window = lambda lo, hi: overlaps_window(fit, lo, hi)      # noqa: E731
        if moving and scene.bounds_scene is not None:
            region = self._receiver_region(frame, fit, target)
            window = region.casts if window is None else (
                lambda lo, hi: overlaps_window(fit, lo, hi) & region.casts(lo, hi))
            scissor = region.texel_rect()
            draws, masked, culled = self._draws_in(region.casts, draws, masked)
            ranges = _merged(draws)
            if target is self.whole:
                self.moving_culled = culled
        lod_ranges = []
        key_lod = key[4] if target is self.whole else None
        levels = self._lod_levels(frame, fit, key_lod)
        instance_levels = None
        if levels is not None:      # one level per instance, by its scale (render.lod)
            threshold = self._lod_threshold(frame, key_lod)
            instance_levels = lambda group: instance_levels_for_texels(    # noqa: E731
                scene.lod, group, fit.texel_m, threshold)
        if levels is not None and window is not None:
            # a flattened site's primitive reaches every window: its clusters are tested too
            levels[~window(*scene.lod.boxes())] = NOT_DRAWN
        if levels is not None:
            ranges, lod_ranges = caster_ranges(scene.lod, draws, levels)
        mvp = mat_bytes(fit.scene_to_clip())
        ctx.scissor = scissor
        try:
            self._draw_casters(frame, mvp, ranges, lod_ranges, masked, window, instance_levels)
        finally:
            ctx.scissor = None

    def _draw_casters(self, frame, mvp: bytes, ranges, lod_ranges, masked, window,
                      instance_levels=None) -> None:
        """Draw the casters into the bound map: scene-buffer ``ranges`` and ``lod_ranges``
        ((first, count, triangles)), textured MASK draws ``masked``, and the instances whose
        boxes pass ``window`` (None: all), at ``instance_levels(group)`` ((K,) or None: full
        detail)."""
        ctx = self.ctx
        scene = frame.gpu_scene
        ctx.enable(ctx.DEPTH_TEST)
        ctx.disable(ctx.CULL_FACE | ctx.BLEND)
        ctx.depth_func = "<"
        program = self.programs[False]
        program["u_light_mvp"].write(mvp)
        vao = scene.vertex_array(program, textured=False)
        # each list as one multi-draw, in its order (`GpuScene.draw`, `GpuLod.draw`)
        for source, these in ((scene, ranges), (scene.lod, lod_ranges)):
            if these:
                source.draw(vao, [r[0] for r in these], [r[1] for r in these])
            frame.shadow_draw_calls += len(these)
            frame.shadow_triangles += sum(r[2] for r in these)
        if masked:
            program = self.programs[True]
            program["u_light_mvp"].write(mvp)
            vao = scene.vertex_array(program, textured=True)
            for d in masked:
                m = scene.materials[d.material_index]
                m.texture.use(location=0)
                program["u_base_texture"].value = 0
                program["u_base_alpha"].value = float(m.base_color[3])
                program["u_alpha_cutoff"].value = float(m.alpha_cutoff)
                scene.draw(vao, d.first, d.count)
                frame.shadow_draw_calls += 1
                frame.shadow_triangles += d.triangles
        # instanced casters: all in the still whole map, those reaching its window (near map) or
        # shading this view (the whole map while the sun moves) in the others
        draw_instanced_casters(ctx, frame, scene, self.programs, mvp, window, instance_levels)
        ctx.disable(ctx.DEPTH_TEST)

    def _moving_fit(self, frame, fit: ShadowFit) -> ShadowFit:
        """The whole map's box while the sun moves: ``fit``'s, with ``SUN_MOVING_SIZE_DIVISOR``
        times fewer texels a side (none below the smallest map size)."""
        size_px = max(SHADOW_MAP_SIZES[0], self.size_px // SUN_MOVING_SIZE_DIVISOR)
        if size_px == fit.size_px:
            return fit
        return fit_shadow_box(*self._caster_bounds(frame.gpu_scene), frame.sun_dir, size_px)

    def _receiver_region(self, frame, fit: ShadowFit, target: _Map) -> ReceiverRegion:
        """The receivers of ``target``'s map this frame: the view frustum within the scene's
        bounds, less what the near map covers for the whole map."""
        scene = frame.gpu_scene
        w, h = frame.size
        corners = frustum_corners(frame.view_rel, frame.camera.fov_y_deg, w / h, frame.near_m,
                                  frame.far_m)
        lo, hi = scene.bounds_scene
        near = self._near_fit_now if target is self.whole else None
        return ReceiverRegion(fit, near, corners, lo, hi)

    @staticmethod
    def _draws_in(window, draws, masked):
        """(those of ``draws``, those of ``masked`` whose box passes ``window``, how many of
        both were left out)."""
        both = draws + masked
        if not both:
            return [], [], 0
        keep = window(np.array([d.lo for d in both]), np.array([d.hi for d in both]))
        n = len(draws)
        draws = [d for d, k in zip(draws, keep[:n]) if k]
        masked = [d for d, k in zip(masked, keep[n:]) if k]
        return draws, masked, int(len(both) - keep.sum())

    @staticmethod
    def _lod_levels(frame, fit: ShadowFit, key_lod=None):
        """(clusters,) levels for a map of ``fit``'s texels (error in texels below
        ``render.lod_pixel_error``, or below the threshold of the map's key's ``key_lod``
        (levels id, threshold) when given), or None for full detail."""
        lod = frame.gpu_scene.lod
        threshold = ShadowMapPass._lod_threshold(frame, key_lod)
        if lod is None or threshold <= 0.0:
            return None
        return levels_for_texels(lod, fit.texel_m, threshold)

    @staticmethod
    def _lod_threshold(frame, key_lod=None) -> float:
        """The LOD error allowed in a map, texels (`_lod_levels`)."""
        return float(frame.options.lod_pixel_error if key_lod is None else key_lod[1])

    def _casters_in(self, scene, fit: ShadowFit):
        """(merged ranges, textured MASK draws) of the casters reaching ``fit``'s window."""
        if self._near_casters is None or self._near_casters[0] is not scene:
            masked = {id(d) for d in self._masked}
            draws = []
            for d in sorted(scene.draws, key=lambda d: d.first):
                m = scene.materials[d.material_index]
                if d.instanced is not None or m.alpha_mode == AlphaMode.BLEND or (
                        m.alpha_mode == AlphaMode.MASK and id(d) not in masked
                        and m.base_color[3] < m.alpha_cutoff):
                    continue
                draws.append((d, id(d) in masked))
            lo = np.array([d.lo for d, _ in draws]).reshape(-1, 3)
            hi = np.array([d.hi for d, _ in draws]).reshape(-1, 3)
            self._near_casters = (scene, draws, lo, hi)
        _, draws, lo, hi = self._near_casters
        ranges, masked_in, self._near_draws = [], [], []
        for (d, is_masked), inside in zip(draws, overlaps_window(fit, lo, hi)):
            if not inside:
                continue
            if is_masked:
                masked_in.append(d)
                continue
            self._near_draws.append(d)
            if ranges and ranges[-1][0] + ranges[-1][1] == d.first:
                f, c, t = ranges[-1]
                ranges[-1] = (f, c + d.count, t + d.triangles)
            else:
                ranges.append((d.first, d.count, d.triangles))
        return ranges, masked_in

    def lookup(self, frame) -> ShadowLookup | None:
        """The maps and this camera's lookup matrices (camera-relative, float64 on the CPU)."""
        if self.whole.fit is None or self.whole.texture is None:
            return None
        eye_scene = np.asarray(frame.camera.position_m, np.float64) - frame.gpu_scene.origin_m
        out = self.whole.lookup(eye_scene)
        if self.near.fit is not None and self.near.texture is not None:
            out.near = self.near.lookup(eye_scene)
        return out

    def _release_target(self) -> None:
        self.whole.release()
        self.near.release()
        self._fits = self._near_casters = self._bounds_for = None

    def release(self) -> None:
        self._release_target()
        for program in self.programs.values():
            program.release()
        self.programs = {}
        self._groups_for = None

"""Baked bounce light, evaluated at half resolution (quarter where the view's pixels are small
enough: `low_res_scale`), reprojected from the frame before and cached while the view stands
still: ``depth`` + ``normal`` -> ``gi_irradiance``, the probes'
irradiance (inc_gi.glsl, `archwalk.gi.probes.sample` in GLSL, night floor included) at each
pixel's surface: half size while the view moves (the lighting pass upsamples it), full size
from a view's second frame (the lighting pass reads one texel a pixel).

Why: evaluated per pixel in the lighting pass, the probe lookup (8 cage probes: 9 SH fetches, a
bilinear moment lookup and a Chebyshev test each) made that pass 5.9-7.0x slower on llvmpipe.
Here a quarter of the pixels pay for it, and of those only the ones a moving camera has not
seen, and none on a frame whose view did not change:

1. half size, or quarter (a pair of textures owned by the pass, two pairs used in turn): texel
   q stands for the surface of full-size pixel 2q (4q) and stores its irradiance and a key of
   that surface, its plane offset dot(p, n) and normal (gi_irradiance.frag.glsl, packed as
   inc_gi_pack.glsl says: two R32UI words, read four texels a gather).  A first draw
   writes every texel the sky's value and marks, in a depth target, the texels that still need
   the probe lookup; the lookup is a second draw depth-tested against the mark, so blocks with
   no marked texel skip it entirely (llvmpipe shades 4 x 4 blocks):
   - with a valid previous pair (the same grid, scene, door poses, sun ambient, frame size and
     depth convention as the frame before), the first draw reprojects (inc_gi_reproject.glsl):
     irradiance is diffuse, the same from any view, so a texel whose surface point the previous
     camera saw on the same surface (the same normal, the point on the previous texel's plane
     within 5 mm per metre of depth) takes the bilinear blend of the previous texels on that
     surface around the point; only disocclusions, points beyond
     the previous frame's edges and this frame's refresh tiles are marked.  The refresh tiles
     (4 x 4 texels, taking turns by a 4 x 4 Bayer matrix: index = frame number % 16) bound
     every value's age to 16 frames, so repeated resampling cannot drift;
   - without one (the first frame, a new grid, sun or size), every surface texel is marked;
2. full size: each pixel blends the low-resolution texels around it that lie on its own
   surface, bilinearly, or takes the best-matching one at a sliver (inc_gi_upsample.glsl;
   the depth- and normal-aware upsample of ``ao_half`` is the model).  On a frame whose view
   changed the lighting pass does it as it reads (GI_HALF): a full-size pass of its own
   fetched depth and normal again and wrote an image the lighting pass read back, 25-35 ms at
   1280x720 on llvmpipe.  The first frame rendered again for the same view runs only this
   upsample, into ``full`` (RGBA32F: the lighting's own float values), and from then on the
   pass is cached and the lighting pass reads one texel a pixel.

``gi_irradiance`` is an imported resource (the pass owns its textures): its key is everything
the image depends on — the grid, the scene and its door leaves' pose, the camera's view and
projection, the frame size and depth convention, the sun's ambient colours — and while the key
is unchanged the graph skips the pass ("cached: view and grid unchanged") and the lighting pass
reads the texture drawn before (the graph's key is the cache key with the stage: "half" while
the view changes, "full" from its second frame).  The viewer re-renders a still view for other
reasons (exposure adapting, panel options, the frame after motion stops) and then pays only
the lighting pass's one fetch.  Without a grid (``frame.irradiance`` None) the pass is skipped
and the lighting pass is the one of a scene without baked light, bit for bit.  A frame drawn with a previous pair
depends on the frames before it (within 16 frames' refresh); one drawn without (`render`'s
single frame, `reset_history`) only on its own inputs."""

from __future__ import annotations

import numpy as np

from archwalk.render.frame import mat_bytes
from archwalk.render.passes.base import FullscreenProgram, RenderPass

RESOURCE = "gi_irradiance"
CACHED = "cached: view and grid unchanged"
AMBIENT_UNIFORMS = ("u_ambient_sky", "u_ambient_ground", "u_ambient_floor")
# inc_gi_reproject.glsl's refresh: tiles of REFRESH_TILE x REFRESH_TILE half-size texels, tile
# (i, j) refreshed on the frames whose number % 16 is REFRESH_BAYER[j % 4][i % 4]
REFRESH_TILE = 4
REFRESH_BAYER = ((0, 8, 2, 10), (12, 4, 14, 6), (3, 11, 1, 9), (15, 7, 13, 5))
REFRESH_FRAMES = 16
# The low-resolution grid: texel q stands for full-size pixel SCALE q.  Quarter size (1/16 of the
# pixels pay for the reprojection and the lookup) where 4 pixels span at most this angle at the
# view's centre, else half size.  Why an angle: the upsample's error is the irradiance's
# curvature across a texel's footprint; tests/test_render_gi.py holds half size to its
# tolerances at 192 x 144 and 80 deg (a texel 23 mrad), and at twice that footprint (96 x 72)
# it is 13x over them, so quarter size is kept to half that texel (1280 x 720 at 60 deg: 6.4)
QUARTER_MAX_TEXEL_MRAD = 12.0


def low_res_scale(size: tuple[int, int], proj) -> int:
    """Full-size pixels per low-resolution texel on each axis (2 or 4) for a frame of ``size``
    (width, height in pixels) and projection ``proj`` (4x4, the renderer's): 4 where 4 pixels
    at the view's centre span at most QUARTER_MAX_TEXEL_MRAD vertically."""
    pixel_rad = 2.0 / (abs(float(np.asarray(proj)[1][1])) * max(int(size[1]), 1))
    return 4 if 4.0 * pixel_rad * 1000.0 <= QUARTER_MAX_TEXEL_MRAD else 2


class _HalfPair:
    """One low-resolution pair: the surface keys and the RGB9E5 irradiance (two R32UI textures,
    inc_gi_pack.glsl), drawn with the shared lookup mark."""

    def __init__(self, ctx, low: tuple[int, int], mask):
        self.key = ctx.texture(low, 1, dtype="u4")
        self.irradiance = ctx.texture(low, 1, dtype="u4")
        for tex in (self.key, self.irradiance):
            tex.filter = (ctx.NEAREST, ctx.NEAREST)     # integer textures: nearest only
            tex.repeat_x = tex.repeat_y = False         # the gathers clamp at the edges
        self.fbo = ctx.framebuffer(color_attachments=[self.key, self.irradiance],
                                   depth_attachment=mask)

    def release(self) -> None:
        for obj in (self.fbo, self.key, self.irradiance):
            obj.release()


class _Targets:
    """The pass's own textures for one frame size and scale (`low_res_scale`): two
    low-resolution pairs (this frame's and the previous frame's, swapped after each draw), the
    lookup mark and the full-size upsampled irradiance."""

    def __init__(self, ctx, size: tuple[int, int], scale: int):
        w, h = size
        low = (max(1, -(-w // scale)), max(1, -(-h // scale)))
        self.size = size
        self.scale = scale
        self.mask = ctx.depth_texture(low)
        self.pairs = [_HalfPair(ctx, low, self.mask), _HalfPair(ctx, low, self.mask)]
        self.full = ctx.texture(size, 4, dtype="f4")
        self.full.filter = (ctx.NEAREST, ctx.NEAREST)
        self.full.repeat_x = self.full.repeat_y = False
        self.full_fbo = ctx.framebuffer(color_attachments=[self.full])

    def swap(self) -> None:
        self.pairs.reverse()

    def release(self) -> None:
        for pair in self.pairs:
            pair.release()
        for obj in (self.full_fbo, self.mask, self.full):
            obj.release()


class _History:
    """What the half-size pair drawn last was drawn for: the key's parts other than the view
    (a change of any of them makes the pair useless), the camera (float64) and the frame
    number that picks the refresh tiles."""

    def __init__(self, validity: tuple, frame):
        self.validity = validity
        self.position_m = np.array(frame.camera.position_m, np.float64)
        self.rotation = np.array(frame.camera.rotation_matrix(), np.float64)
        self.proj = np.array(frame.proj, np.float64)

    def clip_from_offset(self, position_m) -> np.ndarray:
        """float64 4x4: offset from the eye at ``position_m`` (world axes, metres) -> this
        camera's clip space."""
        t = np.eye(4)
        t[:3, 3] = np.asarray(position_m, np.float64) - self.position_m
        return self.proj @ self.rotation @ t


class GIIrradiancePass(RenderPass):
    name = "gi_irradiance"

    def __init__(self, ctx):
        super().__init__(ctx)
        self._programs: dict[tuple, FullscreenProgram] = {}
        self.program("probes", 2)         # a bad shader fails early
        self.targets: _Targets | None = None
        self.history: _History | None = None
        self.frame_number = 0          # draws so far: picks the refresh tiles
        self.reprojected = False       # whether the last draw reused the previous pair
        self.half_key = None           # cache_key of the half-size pair drawn last
        self.full_key = None           # cache_key the full-size texture was upsampled for

    # the draws' programs: fragment shader and its switches (GI_QUARTER added at scale 4)
    PROGRAMS = {"probes": ("gi_irradiance.frag.glsl", ("HAS_GI",)),
                "sky_mask": ("gi_irradiance.frag.glsl", ("HAS_GI", "SKY_MASK")),
                "reproject": ("gi_irradiance.frag.glsl", ("REPROJECT",)),
                "upsample": ("gi_upsample.frag.glsl", ())}

    def program(self, name: str, scale: int) -> FullscreenProgram:
        """The program of draw ``name`` (PROGRAMS) for ``scale``, compiled on first use."""
        key = (name, scale)
        if key not in self._programs:
            fragment, switches = self.PROGRAMS[name]
            defines = dict.fromkeys(switches + (("GI_QUARTER",) if scale == 4 else ()), 1)
            self._programs[key] = FullscreenProgram(self.ctx, fragment, defines)
        return self._programs[key]

    @property
    def scale(self) -> int:
        """Full-size pixels per texel of the low-resolution pair drawn last (2 or 4)."""
        return self.targets.scale

    def stage(self, frame) -> str:
        """"half": draw the half-size pair (the lighting pass upsamples it); "full": the pair is
        this view's already, upsample it into the full-size texture."""
        return "full" if self.cache_key(frame) == self.half_key else "half"

    def full_ready(self, frame) -> bool:
        """Whether the full-size texture is ``frame``'s (else the lighting pass upsamples)."""
        return self.full_key is not None and self.full_key == self.cache_key(frame)

    @staticmethod
    def history_key(frame) -> tuple:
        """The parts of `cache_key` that the previous frame's half-size pair must share to be
        reused: all but the camera's view and projection."""
        key = GIIrradiancePass.cache_key(frame)
        return key[:5] + key[7:]

    def reset_history(self) -> None:
        """Draw the next frame without the previous pair (every texel looked up afresh)."""
        self.history = None

    @staticmethod
    def cache_key(frame) -> tuple:
        """What the full-size irradiance of ``frame`` depends on (compared with ==)."""
        scene = frame.gpu_scene
        return (frame.irradiance, scene, None if scene is None else scene.pose_version,
                tuple(frame.size), bool(frame.reversed_z), frame.view_rel.tobytes(),
                frame.proj.tobytes(),
                tuple(tuple(float(c) for c in frame.sky.get(k, ())) for k in AMBIENT_UNIFORMS))

    def setup(self, frame, builder) -> None:
        builder.read("depth")
        builder.read("normal")
        builder.write_imported(RESOURCE, self, (self.cache_key(frame), self.stage(frame)), CACHED)
        if frame.irradiance is None:
            builder.skip("no baked grid")

    @property
    def texture(self):
        """The full-size irradiance drawn last (what the lighting pass samples)."""
        return self.targets.full

    @property
    def half_textures(self):
        """(surface keys, RGB9E5 irradiance), inc_gi_pack.glsl, of the low-resolution pair drawn
        last (the upsample's input, and the next frame's previous pair)."""
        last = self.targets.pairs[1]          # swapped after the draw
        return last.key, last.irradiance

    def execute(self, frame, graph) -> None:
        size = (int(frame.size[0]), int(frame.size[1]))
        scale = low_res_scale(size, frame.proj)
        if self.targets is None or (self.targets.size, self.targets.scale) != (size, scale):
            if self.targets is not None:
                self.targets.release()
            self.targets = _Targets(self.ctx, size, scale)
            self.history = None
            self.half_key = self.full_key = None
        values = frame.common_uniforms()
        values.update(frame.irradiance.uniforms)
        textures = {"u_depth": graph.texture("depth"), "u_normal": graph.texture("normal")}
        textures.update(frame.irradiance.textures)
        if self.stage(frame) == "full":
            key, irradiance = self.half_textures
            self.program("upsample", scale).draw(self.targets.full_fbo, {
                "u_depth": textures["u_depth"], "u_normal": textures["u_normal"],
                "u_gi_half_key": key, "u_gi_half_irradiance": irradiance}, values)
            self.full_key = self.cache_key(frame)
            return
        validity = self.history_key(frame)
        current, previous = self.targets.pairs
        # every texel a value and its mark (no clear needed): the sky's, or with a valid
        # previous pair the reprojected one; then the probes where the mark says "look up": the
        # triangle's depth (0, or 0.5 without clip control) is below 1 only
        self.reprojected = self.history is not None and self.history.validity == validity
        if self.reprojected:
            delta = np.asarray(frame.camera.position_m, np.float64) - self.history.position_m
            self.program("reproject", scale).draw(current.fbo, {
                "u_depth": textures["u_depth"], "u_normal": textures["u_normal"],
                "u_gi_previous_key": previous.key,
                "u_gi_previous_irradiance": previous.irradiance,
            }, {**values,
                "u_gi_previous_clip": mat_bytes(self.history.clip_from_offset(
                    frame.camera.position_m)),
                "u_gi_eye_delta": tuple(float(c) for c in delta),
                "u_gi_refresh_index": self.frame_number % REFRESH_FRAMES},
                depth_func="1", depth_write=True)
        else:
            self.program("sky_mask", scale).draw(current.fbo, textures, values, depth_func="1",
                                                 depth_write=True)
        self.program("probes", scale).draw(current.fbo, textures, values, depth_func="<")
        self.half_key = self.cache_key(frame)
        self.history = _History(validity, frame)
        self.frame_number += 1
        self.targets.swap()       # this frame's pair becomes the previous one

    def release(self) -> None:
        for program in self._programs.values():
            program.release()
        self._programs = {}
        if self.targets is not None:
            self.targets.release()
            self.targets = None
        self.history = None
        self.half_key = self.full_key = None

"""Baked bounce light, evaluated at half resolution and cached while the view stands still:
``depth`` + ``normal`` -> ``gi_irradiance``, the probes' irradiance (inc_gi.glsl,
`archwalk.gi.probes.sample` in GLSL, night floor included) at each pixel's surface, full size,
RGBA16F, which the lighting pass reads with one fetch per pixel.

Why: evaluated per pixel in the lighting pass, the probe lookup (8 cage probes: 9 SH fetches, a
bilinear moment lookup and a Chebyshev test each) made that pass 5.9-7.0x slower on llvmpipe.
Here it costs a quarter as much, and nothing on a frame whose view did not change:

1. half size (``_half``, RGBA16F, owned by the pass): texel q evaluates the probes at the
   surface of full-size pixel 2q and stores the plane offset dot(p, n) of that surface beside it
   (gi_irradiance.frag.glsl); a first draw writes every texel the sky's value and marks the
   texels that see a surface in a depth target, and the probe lookup is depth-tested against
   the mark, so blocks of sky skip it (as SSAO does);
2. full size (``gi_irradiance``): each pixel blends the half-size texels around it that lie on
   its own surface, bilinearly, or takes the best-matching one at a one-pixel sliver
   (inc_gi_upsample.glsl; the depth- and normal-aware upsample of ``ao_half`` is the model).

``gi_irradiance`` is an imported resource (the pass owns its textures): its key is everything
the image depends on — the grid, the scene and its door leaves' pose, the camera's view and
projection, the frame size and depth convention, the sun's ambient colours — and while the key
is unchanged the graph skips the pass ("cached: view and grid unchanged") and the lighting pass
reads the texture drawn before.  The viewer re-renders a still view for other reasons (exposure
adapting, panel options, the frame after motion stops) and then pays only the lighting pass's
one fetch.  Without a grid (``frame.irradiance`` None) the pass is skipped and the lighting pass
is the one of a scene without baked light, bit for bit."""

from __future__ import annotations

from archwalk.render.passes.base import FullscreenProgram, RenderPass

RESOURCE = "gi_irradiance"
CACHED = "cached: view and grid unchanged"
AMBIENT_UNIFORMS = ("u_ambient_sky", "u_ambient_ground", "u_ambient_floor")


class _Targets:
    """The pass's own textures for one frame size: the half-size irradiance with its sky mark
    and the full-size upsampled one."""

    def __init__(self, ctx, size: tuple[int, int]):
        w, h = size
        half = (max(1, -(-w // 2)), max(1, -(-h // 2)))
        self.size = size
        self.half = ctx.texture(half, 4, dtype="f2")
        self.mask = ctx.depth_texture(half)
        self.full = ctx.texture(size, 4, dtype="f2")
        for tex in (self.half, self.full):
            tex.filter = (ctx.NEAREST, ctx.NEAREST)
            tex.repeat_x = tex.repeat_y = False
        self.half_fbo = ctx.framebuffer(color_attachments=[self.half], depth_attachment=self.mask)
        self.full_fbo = ctx.framebuffer(color_attachments=[self.full])

    def release(self) -> None:
        for obj in (self.half_fbo, self.full_fbo, self.half, self.mask, self.full):
            obj.release()


class GIIrradiancePass(RenderPass):
    name = "gi_irradiance"

    def __init__(self, ctx):
        super().__init__(ctx)
        self.probes = FullscreenProgram(ctx, "gi_irradiance.frag.glsl", {"HAS_GI": 1})
        self.sky_mask = FullscreenProgram(ctx, "gi_irradiance.frag.glsl",
                                          {"HAS_GI": 1, "SKY_MASK": 1})
        self.upsample = FullscreenProgram(ctx, "gi_upsample.frag.glsl")
        self.targets: _Targets | None = None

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
        builder.write_imported(RESOURCE, self, self.cache_key(frame), CACHED)
        if frame.irradiance is None:
            builder.skip("no baked grid")

    @property
    def texture(self):
        """The full-size irradiance drawn last (what the lighting pass samples)."""
        return self.targets.full

    def execute(self, frame, graph) -> None:
        size = (int(frame.size[0]), int(frame.size[1]))
        if self.targets is None or self.targets.size != size:
            if self.targets is not None:
                self.targets.release()
            self.targets = _Targets(self.ctx, size)
        values = frame.common_uniforms()
        values.update(frame.irradiance.uniforms)
        textures = {"u_depth": graph.texture("depth"), "u_normal": graph.texture("normal")}
        textures.update(frame.irradiance.textures)
        fbo = self.targets.half_fbo
        # every texel the sky's value and its mark (no clear needed), then the probes where the
        # mark says surface: the triangle's depth (0, or 0.5 without clip control) is below 1 only
        self.sky_mask.draw(fbo, textures, values, depth_func="1", depth_write=True)
        self.probes.draw(fbo, textures, values, depth_func="<")
        self.upsample.draw(self.targets.full_fbo,
                           {"u_depth": graph.texture("depth"), "u_normal": graph.texture("normal"),
                            "u_gi_half": self.targets.half}, values)

    def release(self) -> None:
        for program in (self.probes, self.sky_mask, self.upsample):
            program.release()
        if self.targets is not None:
            self.targets.release()
            self.targets = None

"""SSAO pass: screen-space ambient occlusion with a normal-oriented hemisphere (after John
Chapman's tutorial, the method of the thesis this viewer follows), into ``ao_raw`` (RGBA16F:
AO with 1 = unoccluded, plus the surface's 1/depth and its screen-space gradient, which the
depth-aware blur `archwalk.render.passes.ao_blur` uses to turn it into ``ao`` with one fetch
per tap).

Per pixel: the view-space position from the depth buffer and the G-buffer normal; N kernel points
in the hemisphere around the normal (denser near the point), rotated about the normal by a 4x4
noise tile; each point is projected, and it counts as occluded when the surface seen at its pixel
is in front of it (minus ``bias``) *and* above the pixel's tangent plane, weighted by a range
check that fades occluders (the surface seen at the point's pixel) farther than the radius from
the pixel's own surface point.
Sky pixels (nothing drawn) get 1 without sampling.

Options (`RenderOptions`, read from ``frame.options`` each frame): ``ssao``, ``ssao_samples``
(4..64), ``ssao_radius_m``, ``ssao_bias_m``, ``ssao_intensity`` (an exponent on the
visibility), ``ssao_half_res``, ``ssao_blur``.  What the pass writes depends on them (half
resolution; with the blur off at full resolution it also writes ``ao`` itself, through a second
colour attachment, so no pass is spent on a copy).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from archwalk.render.passes.base import FullscreenProgram, RenderPass

MIN_SAMPLES, MAX_SAMPLES = 4, 64
KERNEL_SEED = 20240607      # fixed: the same image on every run and machine
NOISE_SEED = 7
NOISE_TILE = 4              # the blur's footprint matches this tile (see ao_blur.py)


def ssao_kernel(samples: int, seed: int = KERNEL_SEED) -> np.ndarray:
    """(samples, 3) float32 points in the unit hemisphere, tangent frame (z = along the normal).

    Point i is a random direction in the hemisphere at length ``lerp(0.1, 1, (i / N)^2)``, so
    more points lie near the surface point, where occluders matter most.  (Chapman also
    multiplies by a random length in [0, 1]; with 16 samples that leaves only two beyond a
    quarter of the radius and the AO a thin line along creases, so lengths here are the scale
    alone.)  Multiply by the radius (metres) to use them."""
    if not MIN_SAMPLES <= int(samples) <= MAX_SAMPLES:
        raise ValueError(f"ssao samples {samples} outside {MIN_SAMPLES}..{MAX_SAMPLES}")
    n = int(samples)
    rng = np.random.default_rng(seed)
    out = np.empty((n, 3), np.float64)
    for i in range(n):
        while True:   # rejection keeps directions uniform (a normalised cube point is not)
            v = rng.uniform((-1.0, -1.0, 0.0), (1.0, 1.0, 1.0))
            length = float(np.linalg.norm(v))
            if 1e-3 < length <= 1.0:
                break
        v /= length
        t = i / n
        v *= 0.1 + 0.9 * t * t
        out[i] = v
    return out.astype(np.float32)


def noise_angles(seed: int = NOISE_SEED) -> np.ndarray:
    """(4, 4) float32 rotation angles (radians) about the normal, one per pixel of the tile.

    The 16 angles are evenly spaced over the circle and shuffled with a fixed seed, so every
    4x4 window of pixels sees each rotation exactly once and the 4x4 blur averages the kernel
    over 16 evenly spread orientations (Chapman uses independent random vectors)."""
    rng = np.random.default_rng(seed)
    k = NOISE_TILE * NOISE_TILE
    angles = (np.arange(k) + 0.5) * (2.0 * math.pi / k)
    return rng.permutation(angles).reshape(NOISE_TILE, NOISE_TILE).astype(np.float32)


def read_ao_texture(texture) -> np.ndarray:
    """The AO of ``ao`` (R8) or ``ao_raw`` (RGBA16F, channel 0) as (H, W) float32 in [0, 1]
    (1 = unoccluded), rows top-first."""
    w, h = texture.size
    c = texture.components
    if texture.dtype == "f1":
        data = np.frombuffer(texture.read(alignment=1), np.uint8).reshape(h, w, c)[..., 0]
        data = data.astype(np.float32) / 255.0
    else:
        data = np.frombuffer(texture.read(), np.float16).reshape(h, w, c)[..., 0]
        data = np.clip(data.astype(np.float32), 0.0, 1.0)
    return np.ascontiguousarray(data[::-1])


# Depth target of ao_raw's size: 1 where its pixel sees a surface, 0 the sky.  SSAO and the blur
# draw depth-tested against it, so blocks of sky pixels skip their shaders: on llvmpipe a
# branch does not save its texture fetches (all pixels pay for both sides), a failed depth test
# skips the block.
SKY_MASK = "ao_sky_mask"


@dataclass(frozen=True)
class SSAOSettings:
    """This frame's SSAO parameters from `RenderOptions`, clamped into range."""

    samples: int
    radius_m: float
    bias_m: float
    intensity: float
    half_res: bool
    blur: bool

    @classmethod
    def of(cls, options) -> "SSAOSettings":
        return cls(samples=min(MAX_SAMPLES, max(MIN_SAMPLES, int(options.ssao_samples))),
                   radius_m=max(1e-4, float(options.ssao_radius_m)),
                   bias_m=max(0.0, float(options.ssao_bias_m)),
                   intensity=max(0.0, float(options.ssao_intensity)),
                   half_res=bool(options.ssao_half_res), blur=bool(options.ssao_blur))


class SSAOPass(RenderPass):
    """``depth`` + ``normal`` -> ``ao_raw`` (full or half size, RGBA16F) and its sky mark
    ``ao_sky_mask``: two draws, the mark (and the sky's value everywhere) and then SSAO
    depth-tested against the mark."""

    name = "ssao"

    def __init__(self, ctx):
        super().__init__(ctx)
        self.fullscreen = FullscreenProgram(ctx, "ssao.frag.glsl")
        self.sky_mask = FullscreenProgram(ctx, "ssao.frag.glsl", {"SKY_MASK": 1})
        angles = noise_angles()
        rot = np.stack([np.cos(angles), np.sin(angles)], axis=-1).astype(np.float32)
        # texture rows go bottom-up; the tile's orientation does not matter
        self.noise = ctx.texture((NOISE_TILE, NOISE_TILE), 2, rot.tobytes(), dtype="f4")
        self.noise.filter = (ctx.NEAREST, ctx.NEAREST)
        self._kernel_cache: dict[int, bytes] = {}

    def setup(self, frame, builder) -> None:
        options = frame.options
        size = "half" if options.ssao_half_res else "full"
        builder.read("depth")
        builder.read("normal")
        builder.write("ao_raw", "rgba16f", size)
        builder.write(SKY_MASK, "depth", size)
        if not options.ssao_blur and not options.ssao_half_res:   # no blur pass: "ao" is here
            builder.write("ao", "r8", "full")
        if not frame.options.ssao:
            builder.skip("disabled")

    def _kernel_bytes(self, samples: int) -> bytes:
        data = self._kernel_cache.get(samples)
        if data is None:
            kernel = np.zeros((MAX_SAMPLES, 3), np.float32)
            kernel[:samples] = ssao_kernel(samples)
            data = self._kernel_cache[samples] = kernel.tobytes()
        return data

    def execute(self, frame, graph) -> None:
        settings = SSAOSettings.of(frame.options)
        colour = [d.name for d in graph.declaration(self).writes if d.name != SKY_MASK]
        fbo = graph.framebuffer(colour, SKY_MASK)
        values = frame.common_uniforms()
        values.update({
            "u_kernel": self._kernel_bytes(settings.samples), "u_samples": settings.samples,
            "u_radius": settings.radius_m, "u_bias": settings.bias_m,
            "u_intensity": settings.intensity, "u_step": 2 if settings.half_res else 1,
        })
        textures = {"u_depth": graph.texture("depth"), "u_normal": graph.texture("normal"),
                    "u_noise": self.noise}
        # every pixel the sky's value and its mark (no clear needed), then SSAO where the mark
        # says surface: the triangle's depth (0, or 0.5 without clip control) is below 1 only
        self.sky_mask.draw(fbo, textures, values, depth_func="1", depth_write=True)
        self.fullscreen.draw(fbo, textures, values, depth_func="<")

    def release(self) -> None:
        self.fullscreen.release()
        self.sky_mask.release()
        self.noise.release()

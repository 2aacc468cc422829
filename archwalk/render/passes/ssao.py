"""SSAO pass: screen-space ambient occlusion with a normal-oriented hemisphere (after John
Chapman's tutorial, the method of the thesis this viewer follows), into ``ao_raw`` (RGBA16F:
AO with 1 = unoccluded, plus the surface's 1/depth and its screen-space gradient, which the
depth-aware blur `archwalk.render.passes.ao_blur` uses to turn it into ``ao`` with one fetch
per tap).

Per pixel: the view-space position from the depth buffer and the G-buffer normal; N kernel points
in the hemisphere around the normal (denser near the point), rotated about the normal by a 4x4
noise tile; each point is projected, and it counts as occluded when the surface seen at its pixel
is in front of it (minus ``bias``) *and* above the pixel's tangent plane, weighted by a range
check that fades occluders whose depth differs from the pixel's by more than the radius.
Sky pixels (nothing drawn) get 1 without sampling.

Options (`RenderOptions`): ``ssao``, ``ssao_samples`` (4..64), ``ssao_radius_m``,
``ssao_bias_m``, ``ssao_intensity`` (an exponent on the visibility), ``ssao_half_res``,
``ssao_blur``.  The renderer calls `configure` before each frame's plan, since what the pass
writes depends on them (half resolution; with the blur off at full resolution it also writes
``ao`` itself, through a second colour attachment, so no pass is spent on a copy).
"""

from __future__ import annotations

import math

import numpy as np

from archwalk.render.framegraph import ResourceDesc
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


class SSAOPass(RenderPass):
    """``depth`` + ``normal`` -> ``ao_raw`` (full or half size, RGBA16F) and its sky mark
    ``ao_sky_mask``: two draws, the mark (and the sky's value everywhere) and then SSAO
    depth-tested against the mark."""

    name = "ssao"
    reads = ("depth", "normal")

    def __init__(self, ctx):
        super().__init__(ctx)
        self.samples = 16
        self.radius_m = 0.5
        self.bias_m = 0.025
        self.intensity = 2.0
        self.half_res = True
        self.blur = True
        self.fullscreen = FullscreenProgram(ctx, "ssao.frag.glsl")
        self.sky_mask = FullscreenProgram(ctx, "ssao.frag.glsl", {"SKY_MASK": 1})
        angles = noise_angles()
        rot = np.stack([np.cos(angles), np.sin(angles)], axis=-1).astype(np.float32)
        # texture rows go bottom-up; the tile's orientation does not matter
        self.noise = ctx.texture((NOISE_TILE, NOISE_TILE), 2, rot.tobytes(), dtype="f4")
        self.noise.filter = (ctx.NEAREST, ctx.NEAREST)
        self._kernel_cache: dict[int, bytes] = {}

    def configure(self, options) -> None:
        """Take the ``ssao*`` fields of a `RenderOptions` (called before each frame's plan)."""
        self.enabled = bool(options.ssao)
        samples = int(options.ssao_samples)
        self.samples = min(MAX_SAMPLES, max(MIN_SAMPLES, samples))
        self.radius_m = max(1e-4, float(options.ssao_radius_m))
        self.bias_m = max(0.0, float(options.ssao_bias_m))
        self.intensity = max(0.0, float(options.ssao_intensity))
        self.half_res = bool(options.ssao_half_res)
        self.blur = bool(options.ssao_blur)

    @property
    def writes(self) -> tuple:
        size = "half" if self.half_res else "full"
        out = (ResourceDesc("ao_raw", "rgba16f", size), ResourceDesc(SKY_MASK, "depth", size))
        # With the blur pass off at full size this pass writes "ao" too.  So it does while
        # disabled (nothing runs then): the frame graph then reports it "disabled" rather than
        # "output not needed" when lighting asks for "ao".
        if (not self.blur and not self.half_res) or not self.enabled:
            out += (ResourceDesc("ao", "r8", "full"),)
        return out

    def _kernel_bytes(self) -> bytes:
        data = self._kernel_cache.get(self.samples)
        if data is None:
            kernel = np.zeros((MAX_SAMPLES, 3), np.float32)
            kernel[: self.samples] = ssao_kernel(self.samples)
            data = self._kernel_cache[self.samples] = kernel.tobytes()
        return data

    def render(self, frame, graph) -> None:
        fbo = graph.framebuffer([d.name for d in self.writes if d.name != SKY_MASK], SKY_MASK)
        values = frame.common_uniforms()
        values.update({
            "u_kernel": self._kernel_bytes(), "u_samples": self.samples,
            "u_radius": self.radius_m, "u_bias": self.bias_m, "u_intensity": self.intensity,
            "u_step": 2 if self.half_res else 1,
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

"""Rendering options (shared by the CLI flags, the panel and the settings file).

Each field is declared once with `archwalk.options_schema.option`: its range or choices,
unit, label, help text and command-line flag.
"""

from __future__ import annotations

from dataclasses import dataclass

from archwalk.options_schema import option

# The viewer bakes bounce light unasked (`gi` = window) for models of at most this many
# light-scattering triangles: past its probes (the building's, not the triangles'), the bake's
# cost grows with the triangles (the worker's BVH and the building bounds), and at this size
# the wait is about twice the sample house's (docs/benchmarks.md, "Since then: on by default").
GI_WINDOW_MAX_TRIANGLES = 2_000_000


def _spaced(n: int) -> str:
    """``2 000 000``: the docs' way of writing a big count."""
    return f"{n:,}".replace(",", " ")


def gi_bakes(options, live: bool) -> bool:
    """Whether bounce light is baked for ``options``: ``gi`` on, or window in the live viewer
    (``live``), which leaves a model of more than `GI_WINDOW_MAX_TRIANGLES` light-scattering
    triangles unbaked until asked (`archwalk.app.bounce_light`)."""
    return options.gi == "on" or (options.gi == "window" and live)


@dataclass
class RenderOptions:
    """What the renderer draws (see each field's declaration for its meaning and limits)."""

    fov_y_deg: float = option(
        60.0, lo=10.0, hi=150.0, unit="deg", label="Field of view", flag="--fov",
        metavar="DEG", panel=False, help="vertical field of view in degrees.")
    exposure: float = option(
        1.0, lo=0.01, hi=16.0, label="Exposure",
        flag="--exposure", metavar="E", help="linear multiplier before tone mapping.")
    sun_azimuth_deg: float = option(
        135.0, lo=-360.0, hi=360.0, unit="deg", flag="--sun-azimuth", metavar="DEG",
        panel=False, label="Sun azimuth (clockwise from north, -Z)",
        help="compass direction the sun shines *from*, degrees clockwise from north (-Z of "
             "the file frame is north until a north direction is set).")
    sun_elevation_deg: float = option(
        40.0, lo=-90.0, hi=90.0, unit="deg", flag="--sun-elevation", metavar="DEG",
        panel=False, label="Sun elevation",
        help="sun height above the horizon in degrees (negative = below).")
    reversed_z: bool = option(
        True, label="Reversed-Z depth", panel=False,
        help="use reversed-Z with a float32 depth buffer when the driver has glClipControl "
             "(GL 4.5); False forces the standard projection with a 24-bit depth buffer.")
    frustum_culling: bool = option(
        True, label="Frustum culling", help="skip objects whose bounds are outside the view.")
    occlusion_culling: bool = option(
        True, label="Occlusion culling",
        help="skip objects hidden behind others: last frame's visible objects are drawn first "
             "and every other object's bounding box is tested against their depth, so "
             "nothing appears a frame late (`render.occlusion`); with levels of detail each "
             "16 m cluster of a big mesh is tested on its own; only on frames with 100 000 "
             "triangles or more in view, where it pays.")
    lod_pixel_error: float = option(
        1.0, lo=0.0, hi=16.0, unit="px", label="Level of detail (pixel error)",
        help="distant clusters of big primitives are drawn simplified when their geometric "
             "error projects to less than this many pixels (shadow-map texels in the shadow "
             "maps); 0 = always full detail.  A live view makes the levels in the background "
             "after loading and switches them on when ready; they are cached (needs "
             "meshoptimizer: pip install \"archwalk[lod]\").")
    anisotropy: float = option(
        8.0, lo=1.0, hi=16.0, label="Anisotropic filtering",
        help="maximum anisotropic texture filtering (1 = off); ignored on llvmpipe, where it "
             "blurs magnified textures.")
    ssao: bool = option(
        True, label="SSAO", flag="--no-ssao",
        help="screen-space ambient occlusion: darkens the sky (ambient) light in creases and "
             "corners.")
    ssao_samples: int = option(
        16, lo=4, hi=64, label="SSAO samples", flag="--ssao-samples", metavar="N",
        help="SSAO kernel points per pixel.")
    ssao_radius_m: float = option(
        0.5, lo=0.01, hi=5.0, unit="m", label="SSAO radius", flag="--ssao-radius",
        metavar="M",
        help="SSAO hemisphere radius in metres; occluders farther than this from the "
             "pixel's surface point fade out (range check).")
    ssao_bias_m: float = option(
        0.025, lo=0.0, hi=0.2, unit="m", label="SSAO bias",
        help="SSAO depth bias in metres against self-occlusion.")
    ssao_intensity: float = option(
        5.0, lo=0.1, hi=8.0, label="SSAO intensity",
        help="exponent on the SSAO visibility (1 = the fraction of kernel points found open; "
             "larger = darker).  SSAO's error against ray-traced AO over the same radius is "
             "mostly bias (too light); 5 gives the lowest mean error, in the interior corner "
             "and over all views, at 16 samples, half res, blur on, 320x180 (`archwalk bench "
             "--only ssao-calibration`; `--quick`'s 160x90 puts it at 6, 1 % lower; "
             "docs/benchmarks.md).")
    ssao_half_res: bool = option(
        True, label="SSAO half resolution",
        help="compute SSAO at half width and height (about 4x cheaper on llvmpipe), "
             "upsampled by depth.")
    ssao_blur: bool = option(
        True, label="SSAO blur",
        help="depth-aware 4x4 blur of SSAO's noise pattern (without it the 4x4 rotation tile "
             "shows as a dither; with the calibrated intensity it is also the more accurate "
             "setting).")
    shadows: bool = option(
        True, label="Sun shadows", flag="--no-shadows",
        help="sun shadows from a shadow map of the whole building, re-drawn only when the sun "
             "or the scene changes.")
    shadow_map_size: int = option(
        2048, choices=(512, 1024, 2048, 4096), label="Shadow map size",
        flag="--shadow-map-size", metavar="N",
        help="the shadow map's side in texels (texel = building size / this).")
    shadow_distance_m: float = option(
        30.0, lo=5.0, hi=1000.0, unit="m", label="Near shadow distance",
        help="on a site wider than about 2.5 times this, a second shadow map covers this far "
             "around the visitor (its texel: 2 x this / the map size) and the whole-site map "
             "the rest; a single building keeps one map of itself.")
    fxaa: bool = option(
        True, label="FXAA", flag="--no-fxaa",
        help="FXAA 3.11 anti-aliasing of the tone-mapped image.")
    motion_blur: bool = option(
        False, label="Motion blur", flag="--motion-blur",
        help="camera motion blur by depth reprojection; off by default (it makes some users "
             "sick).")
    motion_blur_samples: int = option(
        16, lo=2, hi=64, label="Motion blur samples", flag="--motion-blur-samples",
        metavar="N",
        help="taps along each pixel's motion path; 16 is within 3 % of 20..32 against "
             "32-sub-frame accumulation (docs/benchmarks.md).")
    motion_blur_shutter: float = option(
        0.5, lo=0.0, hi=1.0, label="Motion blur shutter",
        help="fraction of the frame interval the shutter is open (scales the blur length; "
             "0.5 = a 180-degree shutter).")
    motion_blur_max_px: float = option(
        32.0, lo=1.0, hi=128.0, unit="px", label="Motion blur max",
        help="longest blur in pixels (fast turns are clamped).")
    gi: str = option(
        "window", choices=("off", "window", "on"), switch=("on", "off"),
        legacy=((True, "on"), (False, "window")), label="Bounce light", flag="--gi",
        panel=False,
        help="baked bounce light (probe grid, `archwalk.gi`) in place of the hemisphere "
             "ambient: light through windows reaches the room's far walls, rooms without "
             "windows stay dark.  The viewer bakes it in a background process and shows it "
             "when ready, again after the sun moves; ``archwalk render`` bakes it (through the "
             "cache, `<cache>/gi`) before drawing.  `window` (default): the viewer bakes it for "
             f"a model of up to {_spaced(GI_WINDOW_MAX_TRIANGLES)} light-scattering triangles "
             "(a bigger one on the panel's *Bake anyway*) and `archwalk render` draws the "
             "hemisphere ambient, so its images and times stay as they were; `on` (``--gi``): "
             "both bake, whatever the size; `off` (``--no-gi``): neither.  A settings file of "
             "the old switch reads `true` as `on`, `false` (the old default) as `window`.")
    gi_quality: str = option(
        "medium", choices=("low", "medium", "high"), label="Bake quality",
        flag="--gi-quality", metavar="Q", panel=False,
        help="probe spacing / rays per probe / bounces of the bake: low 0.75 m / 128 / 8, "
             "medium 0.75 m / 256 / 8, high 0.75 m / 512 / 8 (docs/algorithms.md, "
             "\"Bounce light (baked)\": about 1.1, 2.5 and 3.8 s on the sample house).")
    auto_exposure: str = option(
        "window", choices=("off", "window", "on"), label="Automatic exposure",
        flag="--auto-exposure", metavar="MODE",
        help="eye adaptation: the exposure follows the log-average luminance of the HDR image "
             "(centre-weighted; the sky counts 1/1000), exposure = key / average, clamped to "
             "the EV range, times `exposure`.  `window` (default): the viewer adapts over "
             "time (the time constants below) and `archwalk render` keeps the fixed exposure, "
             "so its images are reproducible; `on`: a still gets the converged value of its "
             "own image too; `off`: always the fixed exposure.")
    auto_exposure_key: float = option(
        0.5, lo=0.01, hi=2.0, label="Auto exposure key",
        help="the luminance (before tone mapping) the log-average is exposed to; larger is "
             "brighter.  0.5 gives the sample house's garden views about the fixed exposure 1 "
             "the tone curve was tuned for (EV -0.2..+0.3, docs/benchmarks.md).")
    auto_exposure_min_ev: float = option(
        -3.0, lo=-10.0, hi=10.0, unit="EV", label="Auto exposure min", panel=False,
        help="lowest automatic exposure, log2 of the multiplier (-3 = 1/8).")
    auto_exposure_max_ev: float = option(
        4.0, lo=-10.0, hi=10.0, unit="EV", label="Auto exposure max", panel=False,
        help="highest automatic exposure, log2 of the multiplier (4 = 16x): a dark room is "
             "brightened at most this much.")
    auto_exposure_brighten_s: float = option(
        1.0, lo=0.0, hi=10.0, unit="s", label="Auto exposure brighten", panel=False,
        help="time constant (seconds, 63 % of the way) of the adaptation while the exposure "
             "rises (walking into a darker room); 0 = at once.")
    auto_exposure_darken_s: float = option(
        0.4, lo=0.0, hi=10.0, unit="s", label="Auto exposure darken", panel=False,
        help="time constant while the exposure falls (stepping out into the sun): eyes adapt "
             "to light faster than to the dark.")
    fold_tonemap: bool = option(
        True, label="Fold tone map",
        help="fold the tone map into the lighting pass (which also composites the glass over "
             "what it lit, in HDR): the same image up to 1-LSB rounding, one full-screen pass "
             "and the HDR target fewer; stats list tonemap as folded.  Not while automatic "
             "exposure runs: its tone map needs the exposure measured on the HDR image.")

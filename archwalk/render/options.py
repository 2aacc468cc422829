"""Rendering options (shared by the CLI flags, the panel and the settings file)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class RenderOptions:
    """What the renderer draws.

    fov_y_deg:          vertical field of view in degrees.  Default 60.
    exposure:           linear multiplier before tone mapping.  Default 1.0.
    sun_azimuth_deg:    compass direction the sun shines *from*, degrees clockwise from north
                        (-Z of the file frame is north until a north direction is set).  Default 135.
    sun_elevation_deg:  sun height above the horizon in degrees (negative = below).  Default 40.
    reversed_z:         use reversed-Z with a float32 depth buffer when the driver has
                        glClipControl (GL 4.5); False forces the standard projection with a
                        24-bit depth buffer.  Default True.
    frustum_culling:    skip objects whose bounds are outside the view.  Default True.
    occlusion_culling:  skip objects hidden behind others: last frame's visible objects are
                        drawn first and every other object's bounding box is tested against
                        their depth, so nothing appears a frame late (`render.occlusion`);
                        only on frames with 100 000 triangles or more in view, where it pays.
                        Default True.
    anisotropy:         maximum anisotropic texture filtering (1 = off); ignored on llvmpipe,
                        where it blurs magnified textures.  Default 8.
    ssao:               screen-space ambient occlusion: darkens the sky (ambient) light in
                        creases and corners.  Default True.
    ssao_samples:       SSAO kernel points per pixel, 4..64.  Default 16.
    ssao_radius_m:      SSAO hemisphere radius in metres; occluders whose depth differs from
                        the pixel's by more than this fade out (range check).  Default 0.5.
    ssao_bias_m:        SSAO depth bias in metres against self-occlusion.  Default 0.025.
    ssao_intensity:     exponent on the SSAO visibility (1 = the fraction of kernel points
                        found open; larger = darker).  SSAO's error against ray-traced AO over
                        the same radius is mostly bias (too light); 4 gives the lowest mean and
                        p95 error in the interior corner at 16 samples, half res, blur on
                        (`archwalk bench --only ssao-calibration`, docs/benchmarks.md).  Default 4.0.
    ssao_half_res:      compute SSAO at half width and height (about 4x cheaper on llvmpipe),
                        upsampled by depth.  Default True.
    ssao_blur:          depth-aware 4x4 blur of SSAO's noise pattern (without it the 4x4
                        rotation tile shows as a dither; with the calibrated intensity it is
                        also the more accurate setting).  Default True.
    shadows:            sun shadows from a shadow map of the whole building, re-drawn only
                        when the sun or the scene changes.  Default True.
    shadow_map_size:    the shadow map's side in texels: 512, 1024, 2048 or 4096 (texel =
                        building size / this).  Default 2048.
    fxaa:               FXAA 3.11 anti-aliasing of the tone-mapped image.  Default True.
    motion_blur:        camera motion blur by depth reprojection; off by default (it makes
                        some users sick).  Default False.
    motion_blur_samples: taps along each pixel's motion path, 2..64; 16 is within 3 % of 20..32
                        against 32-sub-frame accumulation (docs/benchmarks.md).  Default 16.
    motion_blur_shutter: fraction of the frame interval the shutter is open (scales the blur
                        length; 0.5 = a 180-degree shutter).  Default 0.5.
    motion_blur_max_px: longest blur in pixels (fast turns are clamped).  Default 32.
    fold_tonemap:       fold the tone map into the lighting pass (which also composites the
                        glass over what it lit, in HDR): the same image up to 1-LSB rounding,
                        one full-screen pass and the HDR target fewer; stats list tonemap as
                        folded.  Default True.
    """

    fov_y_deg: float = 60.0
    exposure: float = 1.0
    sun_azimuth_deg: float = 135.0
    sun_elevation_deg: float = 40.0
    reversed_z: bool = True
    frustum_culling: bool = True
    occlusion_culling: bool = True
    anisotropy: float = 8.0
    ssao: bool = True
    ssao_samples: int = 16
    ssao_radius_m: float = 0.5
    ssao_bias_m: float = 0.025
    ssao_intensity: float = 4.0
    ssao_half_res: bool = True
    ssao_blur: bool = True
    shadows: bool = True
    shadow_map_size: int = 2048
    fxaa: bool = True
    motion_blur: bool = False
    motion_blur_samples: int = 16
    motion_blur_shutter: float = 0.5
    motion_blur_max_px: float = 32.0
    fold_tonemap: bool = True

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
    anisotropy:         maximum anisotropic texture filtering (1 = off); ignored on llvmpipe,
                        where it blurs magnified textures.  Default 8.
    """

    fov_y_deg: float = 60.0
    exposure: float = 1.0
    sun_azimuth_deg: float = 135.0
    sun_elevation_deg: float = 40.0
    reversed_z: bool = True
    frustum_culling: bool = True
    anisotropy: float = 8.0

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
    """

    fov_y_deg: float = 60.0
    exposure: float = 1.0
    sun_azimuth_deg: float = 135.0
    sun_elevation_deg: float = 40.0

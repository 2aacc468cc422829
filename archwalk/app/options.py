"""Viewer (window) options (shared by the CLI flags, the panel and the settings file)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class ViewerOptions:
    """Window and input behaviour.

    width, height:              initial window size in pixels.  Default 1280 x 720.
    mouse_sensitivity_deg_px:   degrees of turn per pixel of mouse motion.  Default 0.12.
    invert_y:                   moving the mouse up looks down.  Default False.
    vsync:                      wait for the display's refresh.  Default True.
    fullscreen:                 open full-screen on the primary monitor.  Default False.
    """

    width: int = 1280
    height: int = 720
    mouse_sensitivity_deg_px: float = 0.12
    invert_y: bool = False
    vsync: bool = True
    fullscreen: bool = False


@dataclass
class SunOptions:
    """Where and when the sun is: a place, a local date and time, and the model's north.

    place:          name of the city preset last chosen (`archwalk.sun_places.PLACES`), or ""
                    for coordinates typed in.  Default "London".
    latitude_deg:   north positive, -90..90.  Default 51.5074 (London).
    longitude_deg:  east positive, -180..180.  Default -0.1278.
    time_zone:      IANA name of the zone the clock below is in.  Default "Europe/London".
    local_date:     "YYYY-MM-DD".  Default "2024-06-21" (the June solstice).
    local_time:     wall-clock "HH:MM" in ``time_zone``.  Default "15:00".
    north_deg:      where true north lies in the model, degrees clockwise (seen from above)
                    from the file frame's -Z axis (`archwalk.sun.sun_direction_file_frame`).
                    Default 0.
    enabled:        drive the renderer's sun from place and time (False: the fixed
                    azimuth/elevation of the render options, as ``archwalk render`` uses).
                    Touching any sun control in the panel turns it on.  Default False.
    animate:        sweep the time of day (``animate_hours_per_s`` hours each second).
                    Default False.
    animate_hours_per_s: speed of that sweep.  Default 1.
    """

    place: str = "London"
    latitude_deg: float = 51.5074
    longitude_deg: float = -0.1278
    time_zone: str = "Europe/London"
    local_date: str = "2024-06-21"
    local_time: str = "15:00"
    north_deg: float = 0.0
    enabled: bool = False
    animate: bool = False
    animate_hours_per_s: float = 1.0

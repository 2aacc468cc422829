"""Viewer (window) and sun options (shared by the CLI flags, the panel and the settings file).

Each field is declared once with `archwalk.options_schema.option` (range, unit, help, flag).
"""

from __future__ import annotations

from dataclasses import dataclass

from archwalk.options_schema import option

MAX_WINDOW_SIDE_PX = 16384


@dataclass
class ViewerOptions:
    """Window and input behaviour."""

    width: int = option(1280, lo=1, hi=MAX_WINDOW_SIDE_PX, unit="px", label="Window width",
                        help="initial window width in pixels (`--size WxH`).")
    height: int = option(720, lo=1, hi=MAX_WINDOW_SIDE_PX, unit="px", label="Window height",
                         help="initial window height in pixels (`--size WxH`).")
    mouse_sensitivity_deg_px: float = option(
        0.12, lo=0.01, hi=1.0, unit="deg/px", label="Mouse (deg/px)",
        help="degrees of turn per pixel of mouse motion.")
    invert_y: bool = option(False, label="Invert Y", help="moving the mouse up looks down.")
    vsync: bool = option(True, flag="--no-vsync", label="Vsync",
                         help="wait for the display's refresh.")
    fullscreen: bool = option(False, flag="--fullscreen", label="Full screen",
                              help="open full-screen on the primary monitor.")


@dataclass
class SunOptions:
    """Where and when the sun is: a place, a local date and time, and the model's north."""

    place: str = option("London", label="City",
                        help="name of the city preset last chosen "
                             '(`archwalk.sun_places.PLACES`), or "" for coordinates typed in.')
    latitude_deg: float = option(51.5074, lo=-90.0, hi=90.0, unit="deg", label="Latitude",
                                 help="north positive (default: London).")
    longitude_deg: float = option(-0.1278, lo=-180.0, hi=180.0, unit="deg", label="Longitude",
                                  help="east positive.")
    time_zone: str = option("Europe/London", label="Time zone",
                            help="IANA name of the zone the clock below is in.")
    local_date: str = option("2024-06-21", label="Date",
                             help='"YYYY-MM-DD" (default: the June solstice).')
    local_time: str = option("15:00", label="Time", help='wall-clock "HH:MM" in `time_zone`.')
    north_deg: float = option(
        0.0, lo=-180.0, hi=180.0, unit="deg", label="North (deg)",
        help="where true north lies in the model, degrees clockwise (seen from above) from the "
             "file frame's -Z axis (`archwalk.sun.sun_direction_file_frame`).")
    enabled: bool = option(
        False, label="Sun from place and time",
        help="drive the renderer's sun from place and time (False: the fixed "
             "azimuth/elevation of the render options, as `archwalk render` uses).  Touching "
             "any sun control in the panel turns it on.")
    animate: bool = option(False, label="Animate day",
                           help="sweep the time of day (`animate_hours_per_s` hours each "
                                "second).")
    animate_hours_per_s: float = option(1.0, lo=0.1, hi=6.0, unit="h/s", label="h/s",
                                        help="speed of that sweep.")

"""The panel's sun: `SunOptions` (place, local date and time, north) -> the renderer's sun angles.

Times are wall-clock in the chosen IANA zone (`archwalk.sun.local_datetime`); the angles come
from NOAA's solar position algorithm (`archwalk.sun.solar_position`) turned into the model's
frame by `archwalk.sun.render_sun_angles` (azimuth clockwise from the file frame's -Z plus the
model's north, apparent elevation).
"""

from __future__ import annotations

from dataclasses import dataclass

from archwalk.app.options import SunOptions
from archwalk.errors import InputError


@dataclass
class SunState:
    """What the panel shows: compass ``azimuth_deg`` (from true north), ``elevation_deg``,
    the renderer's ``render_azimuth_deg`` (model frame), sunrise/sunset as "HH:MM" (or "-" in
    polar day/night), and ``error`` (one line) when the inputs are not a valid place/time."""

    azimuth_deg: float = float("nan")
    elevation_deg: float = float("nan")
    render_azimuth_deg: float = float("nan")
    sunrise: str = "-"
    sunset: str = "-"
    error: str = ""


def minutes_of(clock: str) -> float:
    """"HH:MM[:SS]" -> minutes after midnight (InputError for anything else)."""
    from datetime import time

    try:
        t = time.fromisoformat(clock.strip())
    except (ValueError, AttributeError):
        raise InputError("time", f"expected HH:MM, got {clock!r}") from None
    return t.hour * 60.0 + t.minute + t.second / 60.0


def clock_of(minutes: float) -> str:
    """Minutes after midnight (wrapped into one day) -> "HH:MM", or "HH:MM:SS" when not on a
    whole minute (an animation moves in seconds, not minutes)."""
    s = int(round(minutes * 60.0)) % (24 * 3600)
    hh, mm, ss = s // 3600, (s // 60) % 60, s % 60
    return f"{hh:02d}:{mm:02d}" + (f":{ss:02d}" if ss else "")


def compute(sun: SunOptions) -> SunState:
    """The sun for ``sun``'s place and local time; never raises (errors go in ``error``)."""
    from archwalk import sun as solar

    state = SunState()
    try:
        when = solar.local_datetime(sun.local_date, sun.local_time, sun.time_zone)
        pos = solar.solar_position(when, sun.latitude_deg, sun.longitude_deg)
        state.azimuth_deg, state.elevation_deg = float(pos.azimuth_deg), float(pos.elevation_deg)
        state.render_azimuth_deg, _ = solar.render_sun_angles(pos, sun.north_deg)
        rise, _noon, set_ = solar.sunrise_sunset(when.date(), sun.latitude_deg,
                                                 sun.longitude_deg, sun.time_zone)
        state.sunrise = rise.strftime("%H:%M") if rise else "-"
        state.sunset = set_.strftime("%H:%M") if set_ else "-"
    except InputError as exc:
        state.error = exc.one_line()
    return state


def apply_to_render(sun: SunOptions, render) -> SunState:
    """Compute the sun and, when ``sun.enabled`` and valid, set ``render.sun_azimuth_deg`` /
    ``render.sun_elevation_deg`` (a `RenderOptions`).  Returns the state shown in the panel."""
    state = compute(sun)
    if sun.enabled and not state.error:
        render.sun_azimuth_deg = state.render_azimuth_deg
        render.sun_elevation_deg = state.elevation_deg
    return state


def advance(sun: SunOptions, seconds: float) -> None:
    """Animate: move ``sun.local_time`` on by ``animate_hours_per_s`` hours per second of
    ``seconds``, wrapping at midnight (the date stays: a day's sweep, repeated)."""
    minutes = minutes_of(sun.local_time) + float(seconds) * sun.animate_hours_per_s * 60.0
    sun.local_time = clock_of(minutes)


def choose_place(sun: SunOptions, name: str) -> None:
    """Set place, coordinates and time zone from the city preset called ``name``."""
    from archwalk.sun_places import find_place

    place = find_place(name)
    sun.place = place.name
    sun.latitude_deg, sun.longitude_deg = place.latitude_deg, place.longitude_deg
    sun.time_zone = place.time_zone


# The place name shown while the sun stands where the model's file says the site is.
MODEL_SITE_PLACE = "model site"


def adopt_site(sun: SunOptions, site) -> bool:
    """Take place and north from the model's ``site`` (`archwalk.scene.SitePlace`, from an IFC
    file's IfcSite and TrueNorth) when the user has not chosen a place: ``sun`` still holds
    the default place and north, or a previous model's site.  Returns whether it changed
    ``sun``.  The time zone stays (a file states no zone); a model without a site changes
    nothing."""
    if site is None or (site.latitude_deg is None and site.north_deg is None):
        return False
    default = SunOptions()
    untouched = (sun.place, sun.latitude_deg, sun.longitude_deg, sun.north_deg) == \
        (default.place, default.latitude_deg, default.longitude_deg, default.north_deg)
    if not (untouched or sun.place == MODEL_SITE_PLACE):
        return False
    if site.latitude_deg is not None and site.longitude_deg is not None:
        sun.latitude_deg, sun.longitude_deg = float(site.latitude_deg), float(site.longitude_deg)
    if site.north_deg is not None:
        sun.north_deg = float(site.north_deg)
    sun.place = MODEL_SITE_PLACE
    return True

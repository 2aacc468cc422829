"""Where the sun is for a place, a date and a time: pure CPU, numpy float64, no GL.

The equations are NOAA's Solar Calculator spreadsheet (NOAA Global Monitoring Laboratory,
"General Solar Position Calculations" / NOAA_Solar_Calculations_day.xls), which follow Jean Meeus,
*Astronomical Algorithms* (2nd ed., 1998), chapters 7, 22, 25 and 28: Julian day and century,
the sun's geometric mean longitude and anomaly, the orbit's eccentricity, the equation of centre,
the apparent longitude (nutation and aberration), the corrected obliquity, declination, the
equation of time, true solar time, hour angle, zenith with NOAA's atmospheric refraction
correction, and azimuth clockwise from north.

Accuracy.  NOAA states about +-0.0167 deg (1 arc minute) for the sun's position in the years
1800-2100, and sunrise/sunset to about a minute between latitudes +-72 deg (up to about 10 minutes
nearer the poles).  Measured (tests/test_sun.py): within 0.012 deg of NREL SPA's zenith and 0.03
deg of its azimuth at four places in 1910 and 2010; sunrise/sunset within 0.6 min of the US Naval
Observatory's tables, which are rounded to the minute (0.03 deg of azimuth is the sun 9 deg from
the zenith: 0.005 deg on the sky).  The refraction model is a standard atmosphere (about 1010 hPa,
10 C); within a degree or two of the horizon real refraction varies by a good fraction of a
degree, which no formula fixes.  Time
is UTC used as if it were dynamical time (no Delta-T, about 69 s in 2024: under 0.001 deg of sun
motion) and the observer is at the centre of the Earth (no parallax: under 0.0025 deg).  Outside
1800-2100 the results degrade slowly; they are still computed.

Angles are degrees, times aware `datetime` objects (a naive datetime is an error, because
guessing its zone would put the sun in the wrong place), longitudes east-positive.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import date, datetime, time, timedelta, timezone, tzinfo

import numpy as np

from archwalk.errors import InputError

J2000_JD = 2451545.0                      # 2000-01-01 12:00, Julian day number
_J2000 = datetime(2000, 1, 1, 12, tzinfo=timezone.utc)
_UNIX_EPOCH_JD = 2440587.5                # 1970-01-01 00:00 UTC
SUNRISE_ZENITH_DEG = 90.833               # NOAA: 34' mean refraction + 16' solar semidiameter


class SunInputError(InputError, ValueError):
    """A bad place, time or north direction.  An `InputError` (the CLI and the panel print one
    line) and a `ValueError` (what plain Python callers expect for a bad value)."""


@dataclass(frozen=True)
class SunPosition:
    """The sun as seen from a place at an instant.  Floats, or numpy float64 arrays of one shape
    for `solar_positions`.

    azimuth_deg:          direction the sun is IN, degrees clockwise from true north, [0, 360)
                          (90 = east, 180 = south).
    elevation_deg:        apparent height above the horizon, refraction-corrected (negative =
                          below the horizon).
    zenith_deg:           90 - elevation_deg (refraction-corrected too).
    declination_deg:      the sun's apparent declination.
    equation_of_time_min: apparent minus mean solar time, minutes (about +16.4 early November).
    hour_angle_deg:       local hour angle, [-180, 180): 0 at solar noon, negative in the morning.
    refraction_deg:       the refraction correction included in elevation_deg (geometric
                          elevation = elevation_deg - refraction_deg).
    """

    azimuth_deg: float
    elevation_deg: float
    zenith_deg: float
    declination_deg: float
    equation_of_time_min: float
    hour_angle_deg: float
    refraction_deg: float = 0.0


def _fail(source: str, message: str):
    raise SunInputError(source, message)


def _check_place(latitude_deg, longitude_deg) -> tuple[np.ndarray, np.ndarray]:
    lat = np.asarray(latitude_deg, dtype=np.float64)
    lon = np.asarray(longitude_deg, dtype=np.float64)
    if not np.all(np.isfinite(lat)):
        _fail("latitude", f"must be a finite number of degrees, got {latitude_deg!r}")
    if not np.all(np.isfinite(lon)):
        _fail("longitude", f"must be a finite number of degrees, got {longitude_deg!r}")
    if np.any(np.abs(lat) > 90.0):
        _fail("latitude", f"must be between -90 and 90 degrees, got {latitude_deg!r}")
    if np.any(np.abs(lon) > 180.0):
        _fail("longitude", f"must be between -180 and 180 degrees (east positive), "
                           f"got {longitude_deg!r}")
    return lat, lon


def _check_aware(when, source: str = "time") -> datetime:
    if not isinstance(when, datetime):
        _fail(source, f"must be a date and time (datetime), got {type(when).__name__}")
    if when.tzinfo is None or when.utcoffset() is None:
        _fail(source, f"{when.isoformat()} has no time zone; give a zone or a UTC offset")
    return when


def julian_day(when: datetime) -> float:
    """Julian day (UTC-based, days) of an aware datetime; 2451545.0 is 2000-01-01 12:00 UTC."""
    delta = _check_aware(when) - _J2000   # aware subtraction: exact, no local-time conversion
    return J2000_JD + delta.days + (delta.seconds + delta.microseconds * 1e-6) / 86400.0


def _julian_days(times) -> np.ndarray:
    """Julian days of a sequence of aware datetimes, or of a numpy datetime64 array (UTC)."""
    arr = np.asarray(times)
    if np.issubdtype(arr.dtype, np.datetime64):
        if np.any(np.isnat(arr)):
            _fail("time", "contains NaT (not a time)")
        days = (arr - np.datetime64("1970-01-01T00:00:00", "us")) / np.timedelta64(1, "D")
        return _UNIX_EPOCH_JD + days.astype(np.float64)
    flat = [julian_day(t) for t in np.ravel(np.asarray(times, dtype=object))]
    return np.asarray(flat, dtype=np.float64).reshape(arr.shape)


def _sun_coordinates(jd) -> tuple[np.ndarray, np.ndarray]:
    """(declination_deg, equation_of_time_min) at Julian day(s) ``jd`` (NOAA / Meeus ch. 25, 28)."""
    jc = (np.asarray(jd, dtype=np.float64) - J2000_JD) / 36525.0          # Julian century
    mean_long = np.mod(280.46646 + jc * (36000.76983 + jc * 0.0003032), 360.0)
    mean_anom = 357.52911 + jc * (35999.05029 - 0.0001537 * jc)
    ecc = 0.016708634 - jc * (0.000042037 + 0.0000001267 * jc)
    m = np.radians(mean_anom)
    centre = (np.sin(m) * (1.914602 - jc * (0.004817 + 0.000014 * jc))
              + np.sin(2 * m) * (0.019993 - 0.000101 * jc) + np.sin(3 * m) * 0.000289)
    true_long = mean_long + centre
    omega = np.radians(125.04 - 1934.136 * jc)       # longitude of the Moon's ascending node
    app_long = true_long - 0.00569 - 0.00478 * np.sin(omega)   # aberration + nutation in long.
    obliq_arcsec = 21.448 - jc * (46.815 + jc * (0.00059 - jc * 0.001813))
    mean_obliq = 23.0 + (26.0 + obliq_arcsec / 60.0) / 60.0
    obliq = np.radians(mean_obliq + 0.00256 * np.cos(omega))   # + nutation in obliquity
    declination = np.degrees(np.arcsin(np.sin(obliq) * np.sin(np.radians(app_long))))
    y = np.tan(obliq / 2.0) ** 2
    l0 = np.radians(mean_long)
    eot_rad = (y * np.sin(2 * l0) - 2 * ecc * np.sin(m) + 4 * ecc * y * np.sin(m) * np.cos(2 * l0)
               - 0.5 * y * y * np.sin(4 * l0) - 1.25 * ecc * ecc * np.sin(2 * m))
    return declination, 4.0 * np.degrees(eot_rad)


def _hour_angle(jd, longitude_deg, eot_min) -> np.ndarray:
    """Local hour angle in [-180, 180) degrees from true solar time (NOAA)."""
    utc_minutes = np.mod(np.asarray(jd, dtype=np.float64) + 0.5, 1.0) * 1440.0
    true_solar_min = np.mod(utc_minutes + eot_min + 4.0 * longitude_deg, 1440.0)
    return true_solar_min / 4.0 - 180.0         # true solar time in [0, 1440) minutes


def noaa_refraction_deg(elevation_geometric_deg) -> np.ndarray:
    """NOAA's atmospheric refraction correction (degrees, to add) for a geometric elevation.

    Standard atmosphere; above 85 deg it is taken as 0 (it is under 0.0015 deg there).  Below the
    horizon NOAA keeps a small positive term, so the apparent sun sinks smoothly at dusk."""
    e = np.asarray(elevation_geometric_deg, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t = np.tan(np.radians(e))
        high = 58.1 / t - 0.07 / t ** 3 + 0.000086 / t ** 5
        low = 1735.0 + e * (-518.2 + e * (103.4 + e * (-12.79 + e * 0.711)))
        below = -20.772 / t
    arcsec = np.where(e > 85.0, 0.0, np.where(e > 5.0, high, np.where(e > -0.575, low, below)))
    return arcsec / 3600.0


def _position(jd, lat, lon) -> SunPosition:
    """The vectorised core: numpy arrays in (broadcast together), a SunPosition of arrays out."""
    decl, eot = _sun_coordinates(jd)
    ha = _hour_angle(jd, lon, eot)
    phi, d, h = np.radians(lat), np.radians(decl), np.radians(ha)
    # The observer's east/north/up components of the unit vector toward the sun.  Equivalent to
    # NOAA's arccos forms for zenith and azimuth, but defined everywhere: at the poles (cos(lat) =
    # 0, where NOAA's azimuth divides by zero) and straight overhead (azimuth taken as north).
    east = -np.cos(d) * np.sin(h)
    north = np.cos(phi) * np.sin(d) - np.sin(phi) * np.cos(d) * np.cos(h)
    up = np.sin(phi) * np.sin(d) + np.cos(phi) * np.cos(d) * np.cos(h)
    geometric = np.degrees(np.arctan2(up, np.hypot(east, north)))
    refraction = noaa_refraction_deg(geometric)
    elevation = geometric + refraction
    azimuth = np.mod(np.degrees(np.arctan2(east, north)), 360.0)
    azimuth = np.where(azimuth >= 360.0, 0.0, azimuth)       # mod can round up to 360.0
    return SunPosition(azimuth_deg=azimuth, elevation_deg=elevation, zenith_deg=90.0 - elevation,
                       declination_deg=np.broadcast_to(decl, azimuth.shape).copy(),
                       equation_of_time_min=np.broadcast_to(eot, azimuth.shape).copy(),
                       hour_angle_deg=np.broadcast_to(ha, azimuth.shape).copy(),
                       refraction_deg=refraction)


def _scalar(sun: SunPosition) -> SunPosition:
    return SunPosition(*(float(v) for v in (sun.azimuth_deg, sun.elevation_deg, sun.zenith_deg,
                                            sun.declination_deg, sun.equation_of_time_min,
                                            sun.hour_angle_deg, sun.refraction_deg)))


def solar_position(when: datetime, latitude_deg: float, longitude_deg: float) -> SunPosition:
    """The sun at instant ``when`` (timezone-aware) seen from latitude/longitude in degrees
    (north and east positive), as floats.  Raises SunInputError (a ValueError) on a naive
    datetime, a latitude outside +-90, a longitude outside +-180 or a non-finite number."""
    jd = julian_day(when)
    lat, lon = _check_place(latitude_deg, longitude_deg)
    if lat.ndim or lon.ndim:
        _fail("latitude", "solar_position takes one place; use solar_positions for arrays")
    return _scalar(_position(jd, lat, lon))


def solar_positions(times, latitude_deg, longitude_deg) -> SunPosition:
    """Vectorised `solar_position`: ``times`` is a sequence/array of aware datetimes or a numpy
    datetime64 array read as UTC; latitude/longitude may be arrays that broadcast with it.
    Returns a SunPosition whose fields are float64 arrays of the broadcast shape."""
    lat, lon = _check_place(latitude_deg, longitude_deg)
    return _position(_julian_days(times), lat, lon)


def solar_position_from_julian_day(jd, latitude_deg, longitude_deg) -> SunPosition:
    """The same at UTC-based Julian day(s) ``jd`` (float or array), for tables and tests."""
    jd = np.asarray(jd, dtype=np.float64)
    if not np.all(np.isfinite(jd)):
        _fail("julian day", "must be finite")
    lat, lon = _check_place(latitude_deg, longitude_deg)
    sun = _position(jd, lat, lon)
    return _scalar(sun) if sun.azimuth_deg.ndim == 0 else sun


def model_azimuth_deg(azimuth_deg, north_deg):
    """Compass azimuth -> azimuth in the model, clockwise (seen from above) from the file
    frame's -Z axis: ``(azimuth_deg + north_deg) mod 360``.  See `sun_direction_file_frame`."""
    return np.mod(np.asarray(azimuth_deg, dtype=np.float64) + north_deg, 360.0)


def sun_direction_file_frame(sun: SunPosition, north_deg: float = 0.0) -> np.ndarray:
    """Unit vector pointing TOWARD the sun in archwalk's file frame (+Y up, metres' axes).

    ``north_deg`` is where true north lies in the model: the angle, clockwise seen from above
    (looking down -Y, with -Z up the page and +X to the right), from the file frame's -Z axis to
    true north.  north_deg = 0: north is -Z, east +X, south +Z, west -X.  north_deg = 90: north
    is +X, east +Z.  So a sun at compass azimuth A lies at model azimuth A + north_deg from -Z,
    and the vector is (sin a cos e, sin e, -cos a cos e) with a = A + north_deg, e the apparent
    elevation.  Shape (3,) for a scalar SunPosition, (..., 3) for arrays."""
    north = float(north_deg)
    if not math.isfinite(north):
        _fail("north", f"must be a finite number of degrees, got {north_deg!r}")
    a = np.radians(model_azimuth_deg(sun.azimuth_deg, north))
    e = np.radians(np.asarray(sun.elevation_deg, dtype=np.float64))
    return np.stack([np.sin(a) * np.cos(e), np.sin(e), -np.cos(a) * np.cos(e)], axis=-1)


def render_sun_angles(sun: SunPosition, north_deg: float = 0.0) -> tuple[float, float]:
    """(sun_azimuth_deg, sun_elevation_deg) for `RenderOptions`, whose azimuth is measured
    clockwise from the file frame's -Z (archwalk.render.frame.sun_direction): the model azimuth
    ``(azimuth + north_deg) mod 360`` and the apparent elevation.  Scalar SunPosition only."""
    sun_direction_file_frame(sun, north_deg)      # validates north_deg
    return float(model_azimuth_deg(sun.azimuth_deg, north_deg)), float(sun.elevation_deg)


def time_zone(tz) -> tzinfo:
    """A tzinfo from an IANA name ("Europe/Ljubljana", "UTC") or a tzinfo passed through.

    Python's zoneinfo reads the system time-zone database (/usr/share/zoneinfo) or, where there
    is none (Windows), the ``tzdata`` package; a missing database is reported as such."""
    if isinstance(tz, tzinfo):
        return tz
    if not isinstance(tz, str) or not tz.strip():
        _fail("time zone", f"must be an IANA name such as 'Europe/London', got {tz!r}")
    import zoneinfo

    try:
        return zoneinfo.ZoneInfo(tz.strip())
    except (zoneinfo.ZoneInfoNotFoundError, ValueError, OSError):
        if not zoneinfo.available_timezones():
            _fail("time zone", f"cannot look up {tz!r}: this system has no time-zone database; "
                               "install the 'tzdata' package (pip install tzdata)")
        _fail("time zone", f"unknown IANA time zone {tz!r} (e.g. 'Europe/London', 'Asia/Tokyo')")


def local_datetime(day, clock, tz, fold: int = 0) -> datetime:
    """An aware datetime from a local calendar date and wall-clock time in zone ``tz``.

    ``day``: a date or "YYYY-MM-DD"; ``clock``: a time or "HH:MM[:SS]"; ``tz``: IANA name or
    tzinfo.  A wall time that the zone skips (clocks going forward) is an error; one that occurs
    twice (clocks going back) is the first of the two (``fold=0``) unless ``fold=1``."""
    try:
        day = date.fromisoformat(day) if isinstance(day, str) else day
        clock = time.fromisoformat(clock) if isinstance(clock, str) else clock
    except ValueError as exc:
        _fail("date/time", f"{exc} (expected YYYY-MM-DD and HH:MM[:SS])")
    if isinstance(day, datetime) or not isinstance(day, date):
        _fail("date", f"must be a calendar date, got {day!r}")
    if not isinstance(clock, time) or clock.tzinfo is not None:
        _fail("time", f"must be a local wall-clock time without a zone, got {clock!r}")
    zone = time_zone(tz)
    when = datetime.combine(day, clock, tzinfo=zone).replace(fold=fold)
    # A skipped wall time does not survive a round trip through UTC.
    back = when.astimezone(timezone.utc).astimezone(zone)
    if back.replace(tzinfo=None, fold=0) != when.replace(tzinfo=None, fold=0):
        _fail("time", f"{day} {clock} does not exist in {tz} (the clocks skip it)")
    return when


def _wrap180(deg):
    return (deg + 180.0) % 360.0 - 180.0


def _sunrise_hour_angle(jd: float, lat: float) -> float | None:
    """Hour angle (deg, > 0) at which the sun's centre is at SUNRISE_ZENITH_DEG, or None when
    it stays above (polar day) or below (polar night) that all day."""
    decl, _ = _sun_coordinates(jd)
    phi, d = math.radians(lat), math.radians(float(decl))
    denom = math.cos(phi) * math.cos(d)
    if abs(denom) < 1e-12:                      # at a pole the sun circles at constant height
        return None
    c = (math.cos(math.radians(SUNRISE_ZENITH_DEG)) - math.sin(phi) * math.sin(d)) / denom
    return None if abs(c) > 1.0 else math.degrees(math.acos(c))


def _refine(jd: float, lon: float, target_ha) -> float | None:
    """Julian day near ``jd`` where the hour angle equals ``target_ha(jd)`` (Newton-like steps:
    the hour angle grows about 360 deg a day).  None if the target stops existing."""
    for _ in range(6):
        target = target_ha(jd)
        if target is None:
            return None
        _, eot = _sun_coordinates(jd)
        step = _wrap180(float(_hour_angle(jd, lon, eot)) - target) / 360.0
        jd -= step
        if abs(step) < 1e-7:                    # ~0.01 s
            break
    return jd


def _to_datetime(jd: float, zone: tzinfo) -> datetime:
    seconds = round((jd - J2000_JD) * 86400.0)
    return (_J2000 + timedelta(seconds=seconds)).astimezone(zone)


def sunrise_sunset(day: date, latitude_deg: float, longitude_deg: float, tz):
    """(sunrise, solar_noon, sunset) of local calendar date ``day`` in zone ``tz`` (IANA name or
    tzinfo), as aware datetimes in that zone, to the second.

    Solar noon is the transit nearest local noon; sunrise/sunset are when the sun's centre is
    at zenith 90.833 deg (NOAA's convention, sea-level horizon) before/after that transit, so at
    high latitudes one may fall on the neighbouring date.  Sunrise and sunset are None in polar
    day or polar night (tell them apart by the elevation at solar noon)."""
    if isinstance(day, datetime) or not isinstance(day, date):
        _fail("date", f"must be a calendar date, got {day!r}")
    lat_arr, lon_arr = _check_place(latitude_deg, longitude_deg)
    if lat_arr.ndim or lon_arr.ndim:
        _fail("latitude", "sunrise_sunset takes one place, not arrays")
    lat, lon = float(lat_arr), float(lon_arr)
    zone = time_zone(tz)
    noon_local = datetime.combine(day, time(12, 0), tzinfo=zone)
    noon = _refine(julian_day(noon_local), lon, lambda jd: 0.0)
    h0 = _sunrise_hour_angle(noon, lat)
    if h0 is None:
        return None, _to_datetime(noon, zone), None

    def rising(jd):
        h = _sunrise_hour_angle(jd, lat)
        return None if h is None else -h

    rise = _refine(noon - h0 / 360.0, lon, rising)
    set_ = _refine(noon + h0 / 360.0, lon, lambda jd: _sunrise_hour_angle(jd, lat))
    return (None if rise is None else _to_datetime(rise, zone), _to_datetime(noon, zone),
            None if set_ is None else _to_datetime(set_, zone))

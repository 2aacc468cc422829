"""archwalk.sun against published solar-position references, plus stress cases.

References (each cited where used):
* NREL SPA: Reda & Andreas, "Solar Position Algorithm for Solar Radiation Applications",
  NREL/TP-560-34302 (2003, rev. 2008), the worked example of Table A5.1 and spa_tester.c.
* NREL spa.c output tables and US Naval Observatory sunrise/sunset tables (see SPA_TABLE and
  USNO_TABLE below for where they were published).
* Jean Meeus, Astronomical Algorithms, 2nd ed. (Willmann-Bell 1998): Examples 7.a, 25.a, 28.a.
* US Naval Observatory, "Earth's Seasons - Equinoxes, Solstices" (aa.usno.navy.mil), instants to
  the minute, UTC.
* Equation-of-time extremes and zeros: e.g. Wikipedia "Equation of time" / any almanac.
NOAA's own stated accuracy is about 0.0167 deg for 1800-2100, which is what bounds most tolerances.
"""

from __future__ import annotations

import math
from datetime import date, datetime, time, timedelta, timezone

import numpy as np
import pytest

from archwalk.errors import InputError
from archwalk.sun import (
    SunInputError, SunPosition, julian_day, local_datetime, render_sun_angles,
    solar_position, solar_position_from_julian_day, solar_positions, sun_direction_file_frame,
    sunrise_sunset, time_zone,
)
from archwalk.sun_places import PLACES, find_place

UTC = timezone.utc

# ---- Published reference tables ----
#
# SPA_TABLE is a subset (years 1910 and 2010) of ``spa_reference_testdata.csv`` in the MIT-licensed
# github.com/klausbrunner/solarpositioning (src/test/resources/azimuth_zenith/), output of NREL's
# reference implementation spa.c (Reda & Andreas, revised 2014-09-08) run with delta_ut1 = 0,
# delta_t = 0, elevation 0 m, pressure 1000 hPa, temperature 10 C, atmos_refract 0.5667.
# Each row: place, lat, lon, UTC date, then (azimuth deg east of north, topocentric zenith deg)
# at 00:30, 03:30, 06:30, ..., 21:30 UTC.
#
# USNO_TABLE: sunrise/sunset (UTC, minute resolution) from the US Naval Observatory's annual tables
# (aa.usno.navy.mil/data/RS_OneYear), as stored in the same repository
# (src/test/resources/net/e175/klaus/solarpositioning/test/sunrise/usno_reference_testdata.csv).
# Each row: place, lat, lon, UTC date, then the sunrise and the sunset (UTC "HH:MM") that happen
# on that UTC date: USNO tables for zone 0 list each UTC date's events, so west of Greenwich the
# listed sunset is the previous local day's.
SPA_TABLE = [
    ("Auckland", -36.840556, 174.74, "1910-03-15", [
        (0.188643, 34.269919), (298.894756, 53.637925), (268.082350, 88.143823),
        (237.156205, 122.642657), (180.112832, 140.797480), (122.890311, 122.811609),
        (91.845075, 88.357339), (60.974132, 53.948692)]),
    ("Auckland", -36.840556, 174.74, "1910-06-15", [
        (357.619081, 60.119781), (315.659667, 74.741966), (287.807996, 105.407758),
        (261.979741, 140.957107), (171.343049, 166.318534), (94.877361, 137.430172),
        (69.790467, 102.059470), (40.884175, 72.370887)]),
    ("Auckland", -36.840556, 174.74, "1910-09-15", [
        (354.858152, 40.403083), (300.840729, 60.282730), (270.679691, 94.702959),
        (238.829051, 129.186829), (173.911173, 146.280127), (115.284158, 124.349854),
        (85.425042, 88.805135), (53.447517, 55.568866)]),
    ("Auckland", -36.840556, 174.74, "1910-12-15", [
        (346.322994, 13.957268), (274.081533, 43.652673), (249.131767, 78.893537),
        (219.878080, 108.318219), (176.294129, 119.821349), (134.715526, 104.516274),
        (107.136893, 73.608623), (81.039473, 38.070905)]),
    ("Auckland", -36.840556, 174.74, "2010-03-15", [
        (0.047502, 34.572436), (299.087594, 53.909325), (268.277401, 88.368814),
        (237.329270, 122.919913), (179.987515, 141.100523), (122.577523, 122.982258),
        (91.554972, 88.465367), (60.642514, 54.110066)]),
    ("Auckland", -36.840556, 174.74, "2010-06-15", [
        (357.723597, 60.142480), (315.749511, 74.707383), (287.881224, 105.346747),
        (262.084542, 140.891298), (171.709584, 166.352971), (94.915064, 137.519745),
        (69.825681, 102.145945), (40.949751, 72.439564)]),
    ("Auckland", -36.840556, 174.74, "2010-09-15", [
        (354.747454, 40.093360), (300.550270, 60.088983), (270.397528, 94.554291),
        (238.505672, 128.991311), (173.871388, 145.962695), (115.518369, 124.097300),
        (85.646656, 88.599396), (53.647771, 55.296815)]),
    ("Auckland", -36.840556, 174.74, "2010-12-15", [
        (346.427128, 13.924050), (274.070527, 43.612177), (249.128890, 78.853100),
        (219.890796, 108.279652), (176.332089, 119.798622), (134.756453, 104.517154),
        (107.175261, 73.622171), (81.096955, 38.086833)]),
    ("Brasilia", -15.793889, -47.882778, "1910-03-15", [
        (250.298631, 133.947050), (172.784353, 161.557171), (107.096379, 129.824010),
        (91.698897, 86.905246), (76.696929, 44.107547), (350.169284, 13.667777),
        (281.265296, 48.491060), (267.232403, 91.641749)]),
    ("Brasilia", -15.793889, -47.882778, "1910-06-15", [
        (287.675987, 141.349715), (29.448320, 171.347435), (72.670034, 132.869551),
        (66.374593, 92.102022), (46.200118, 55.546164), (353.340292, 39.337550),
        (307.817474, 62.243241), (291.511317, 100.270204)]),
    ("Brasilia", -15.793889, -47.882778, "1910-09-15", [
        (256.453000, 139.450612), (154.958105, 166.393242), (98.504710, 128.603240),
        (85.235519, 85.216737), (67.219720, 43.221278), (342.804792, 19.842118),
        (286.217529, 53.647940), (271.437440, 96.419654)]),
    ("Brasilia", -15.793889, -47.882778, "1910-12-15", [
        (225.275284, 125.403012), (171.419718, 140.552255), (126.995848, 116.758265),
        (111.175172, 78.494267), (107.772438, 37.492172), (215.571686, 9.279282),
        (252.679739, 48.249550), (246.070009, 88.629772)]),
    ("Brasilia", -15.793889, -47.882778, "2010-03-15", [
        (250.634651, 134.146094), (172.414161, 161.847814), (106.692778, 129.868650),
        (91.385435, 86.910752), (76.249630, 44.139862), (350.052467, 13.979658),
        (281.611831, 48.665788), (267.502498, 91.800704)]),
    ("Brasilia", -15.793889, -47.882778, "2010-06-15", [
        (287.708285, 141.258464), (28.847986, 171.371646), (72.637148, 132.959702),
        (66.377077, 92.195238), (46.250557, 55.629466), (353.486073, 39.348829),
        (307.895135, 62.180549), (291.552569, 100.186500)]),
    ("Brasilia", -15.793889, -47.882778, "2010-09-15", [
        (255.974419, 139.385792), (155.305560, 166.086109), (98.868465, 128.461019),
        (85.524802, 85.085716), (67.595957, 43.034097), (342.396181, 19.555300),
        (285.832743, 53.575069), (271.119245, 96.382823)]),
    ("Brasilia", -15.793889, -47.882778, "2010-12-15", [
        (225.276020, 125.361380), (171.475116, 140.530814), (127.039502, 116.770369),
        (111.207259, 78.519479), (107.808808, 37.525486), (215.325977, 9.278971),
        (252.649317, 48.217547), (246.057721, 88.596414)]),
    ("Longyearbyen", 78.22, 15.65, "1910-03-15", [
        (21.406301, 103.558119), (66.737974, 97.267676), (110.890257, 87.960919),
        (155.578446, 81.566954), (201.070511, 81.258185), (245.866629, 87.235138),
        (290.017862, 96.393391), (335.213632, 102.947137)]),
    ("Longyearbyen", 78.22, 15.65, "1910-06-15", [
        (21.707496, 77.555496), (64.027955, 71.469917), (107.896417, 62.542498),
        (155.594211, 55.848996), (205.807954, 55.952995), (253.390236, 62.772395),
        (297.182395, 71.672219), (339.485624, 77.607374)]),
    ("Longyearbyen", 78.22, 15.65, "1910-09-15", [
        (24.409907, 97.287400), (69.006922, 90.197018), (113.182013, 81.781485),
        (158.622121, 75.628430), (205.039107, 75.962152), (250.322722, 82.591348),
        (294.450338, 91.712664), (339.149532, 97.903343)]),
    ("Longyearbyen", 78.22, 15.65, "1910-12-15", [
        (27.272818, 123.832368), (74.712397, 116.869672), (118.419873, 107.976504),
        (160.710520, 102.165490), (202.882146, 102.454034), (245.212057, 108.696879),
        (289.150908, 117.651566), (336.951894, 124.214311)]),
    ("Longyearbyen", 78.22, 15.65, "2010-03-15", [
        (21.464356, 103.250279), (66.759150, 96.955354), (110.910237, 87.669511),
        (155.632395, 81.261729), (201.172973, 80.964845), (246.001043, 86.966460),
        (290.154444, 96.111092), (335.320958, 102.651846)]),
    ("Longyearbyen", 78.22, 15.65, "2010-06-15", [
        (21.613694, 77.537134), (63.929743, 71.463205), (107.791425, 62.537633),
        (155.483089, 55.833654), (205.702181, 55.921375), (253.296236, 62.731393),
        (297.093417, 71.633251), (339.394774, 77.579648)]),
    ("Longyearbyen", 78.22, 15.65, "2010-09-15", [
        (24.485816, 97.596380), (69.114990, 91.103337), (113.290254, 82.077427),
        (158.696735, 75.936890), (205.061527, 76.278152), (250.310430, 82.904854),
        (294.440276, 92.030811), (339.176203, 98.220594)]),
    ("Longyearbyen", 78.22, 15.65, "2010-12-15", [
        (27.238589, 123.862789), (74.684375, 116.902452), (118.392727, 108.008114),
        (160.680221, 102.192985), (202.847721, 102.475749), (245.174237, 108.713828),
        (289.110415, 117.667508), (336.911258, 124.233866)]),
    ("Singapore", 1.283333, 103.833333, "1910-03-15", [
        (93.147570, 71.052596), (98.302270, 26.266337), (258.853389, 19.360615),
        (266.693089, 64.073045), (267.942528, 109.058498), (267.350230, 154.024728),
        (93.222491, 160.945411), (91.839310, 115.981181)]),
    ("Singapore", 1.283333, 103.833333, "1910-06-15", [
        (65.638396, 69.892395), (44.425372, 31.778559), (318.376014, 30.188078),
        (294.703709, 67.773443), (295.209039, 108.963307), (318.303434, 146.303806),
        (38.818998, 147.844548), (64.345225, 111.118294)]),
    ("Singapore", 1.283333, 103.833333, "1910-09-15", [
        (86.791307, 67.497098), (84.218636, 22.631912), (275.679791, 22.522472),
        (273.052722, 67.391453), (274.058385, 112.353530), (281.348140, 157.050524),
        (78.764546, 157.076794), (86.096570, 112.377795)]),
    ("Singapore", 1.283333, 103.833333, "1910-12-15", [
        (115.366507, 69.774623), (139.772448, 32.767392), (220.529913, 32.940660),
        (244.656917, 70.012585), (245.491728, 111.208701), (223.005434, 149.084565),
        (136.837266, 148.984415), (114.510732, 111.078542)]),
    ("Singapore", 1.283333, 103.833333, "2010-03-15", [
        (92.830890, 70.962038), (97.647061, 26.147108), (259.794538, 19.383306),
        (267.033298, 64.138730), (268.264016, 109.134524), (268.038196, 154.111824),
        (92.287120, 160.877938), (91.502850, 115.899906)]),
    ("Singapore", 1.283333, 103.833333, "2010-06-15", [
        (65.623548, 69.984593), (44.499284, 31.863390), (318.535156, 30.140031),
        (294.743664, 67.688009), (295.216470, 108.870386), (318.220373, 146.222907),
        (38.666742, 147.890426), (64.304505, 111.203218)]),
    ("Singapore", 1.283333, 103.833333, "2010-09-15", [
        (87.131439, 67.448472), (85.023986, 22.558624), (274.852472, 22.547357),
        (272.712424, 67.440895), (273.721222, 112.417299), (280.577124, 157.156823),
        (79.581587, 157.085502), (86.438707, 112.342758)]),
    ("Singapore", 1.283333, 103.833333, "2010-12-15", [
        (115.389032, 69.810409), (139.765747, 32.808439), (220.455211, 32.936773),
        (244.624397, 69.986212), (245.470436, 111.173954), (223.012303, 149.045094),
        (136.911785, 148.992566), (114.539274, 111.106866)]),
]

USNO_TABLE = [
    ("Anchorage", 61.216667, -149.866667, "2020-01-05", "19:11", "00:57"),
    ("Anchorage", 61.216667, -149.866667, "2020-03-15", "16:14", "04:01"),
    ("Anchorage", 61.216667, -149.866667, "2020-06-15", "12:21", "07:40"),
    ("Anchorage", 61.216667, -149.866667, "2020-09-25", "15:53", "03:51"),
    ("Anchorage", 61.216667, -149.866667, "2020-12-15", "19:10", "00:40"),
    ("Auckland", -36.833333, 174.8, "2020-01-05", "17:09", "07:44"),
    ("Auckland", -36.833333, 174.8, "2020-04-15", "18:47", "05:55"),
    ("Auckland", -36.833333, 174.8, "2020-06-25", "19:34", "05:13"),
    ("Auckland", -36.833333, 174.8, "2020-10-05", "17:49", "06:28"),
    ("Brasilia", -15.8, -47.85, "2020-02-15", "09:07", "21:44"),
    ("Brasilia", -15.8, -47.85, "2020-07-05", "09:40", "20:53"),
    ("Brasilia", -15.8, -47.85, "2020-11-25", "08:30", "21:27"),
    ("Singapore", 1.283333, 103.833333, "2020-02-15", "23:17", "11:21"),
    ("Singapore", 1.283333, 103.833333, "2020-05-15", "22:56", "11:06"),
    ("Singapore", 1.283333, 103.833333, "2020-11-05", "22:46", "10:50"),
]


def _utc(text: str) -> datetime:
    return datetime.fromisoformat(text).replace(tzinfo=UTC)


def _sky_vector(azimuth_deg, zenith_deg) -> np.ndarray:
    """Unit vector (east, north, up) for an azimuth east of north and a zenith angle."""
    a, z = np.radians(azimuth_deg), np.radians(zenith_deg)
    return np.stack([np.sin(z) * np.sin(a), np.sin(z) * np.cos(a), np.cos(z)], axis=-1)


def _separation_deg(u, v) -> np.ndarray:
    """Great-circle angle between unit vectors (stable for tiny angles)."""
    return np.degrees(2 * np.arcsin(np.clip(np.linalg.norm(u - v, axis=-1) / 2, 0, 1)))


# ---- NREL SPA (Reda & Andreas 2004) ----

SPA_TZ = timezone(timedelta(hours=-7))
SPA_LAT, SPA_LON = 39.742476, -105.1786


def test_spa_paper_example():
    # Table A5.1 / spa_tester.c: 2003-10-17 12:30:30 at UTC-7, Golden CO, 1830.14 m, 820 hPa,
    # 11 C, Delta-T 67 s -> topocentric zenith 50.11162 deg, azimuth 194.34024 deg, observer hour
    # angle H = 11.105902 deg, geocentric declination -9.31434 deg.  What differs from NOAA: SPA
    # evaluates the sun at TT (67 s later: < 0.001 deg of solar motion), applies parallax for
    # the observer (< 0.0025 deg) and scales refraction to 820 hPa / 11 C (~0.004 deg less than
    # NOAA's standard atmosphere at 40 deg elevation); with NOAA's own 0.0167 deg that stays
    # well inside 0.05 deg.
    sun = solar_position(datetime(2003, 10, 17, 12, 30, 30, tzinfo=SPA_TZ), SPA_LAT, SPA_LON)
    assert sun.zenith_deg == pytest.approx(50.11162, abs=0.05)
    assert sun.azimuth_deg == pytest.approx(194.34024, abs=0.05)
    assert sun.elevation_deg == pytest.approx(90.0 - 50.11162, abs=0.05)
    assert sun.hour_angle_deg == pytest.approx(11.105902, abs=0.02)
    assert sun.declination_deg == pytest.approx(-9.31434, abs=0.02)


def test_spa_example_sunrise_sunset():
    # spa_tester.c prints "Sunrise: 06:12:43, Sunset: 17:20:19 Local Time" (SPA claims +-30 s).
    # SPA computes both for the UT day 2003-10-17, whose sunset at UTC-7 is the sunset of local
    # 2003-10-16 (00:20 UT); NOAA's and SPA's horizon is the same zenith 90.833 deg.
    rise, noon, _ = sunrise_sunset(date(2003, 10, 17), SPA_LAT, SPA_LON, SPA_TZ)
    _, _, set_before = sunrise_sunset(date(2003, 10, 16), SPA_LAT, SPA_LON, SPA_TZ)
    assert abs((rise - datetime(2003, 10, 17, 6, 12, 43, tzinfo=SPA_TZ)).total_seconds()) <= 60
    set_want = datetime(2003, 10, 16, 17, 20, 19, tzinfo=SPA_TZ)
    assert abs((set_before - set_want).total_seconds()) <= 60
    assert rise < noon and rise.utcoffset() == timedelta(hours=-7)


@pytest.mark.parametrize("name,lat,lon,day,pairs", SPA_TABLE,
                         ids=[f"{r[0]}-{r[3]}" for r in SPA_TABLE])
def test_spa_reference_table(name, lat, lon, day, pairs):
    # spa.c runs with Delta-T = 0, so both sides read the instant the same way.  Above the horizon
    # compare refracted zeniths (SPA at 1000 hPa/10 C against NOAA's standard atmosphere: under
    # 0.01 deg apart down to a few degrees of elevation); below -0.83 deg spa.c applies no
    # refraction, so compare NOAA's geometric zenith; skip the band in between, where the two
    # refraction models legitimately differ by tenths of a degree.  The bound is on the angle
    # between the two sky directions, so azimuth near the zenith is not over-weighted.
    times = [_utc(f"{day}T00:30") + timedelta(hours=3 * k) for k in range(8)]
    sun = solar_positions(times, lat, lon)
    ref_az = np.array([p[0] for p in pairs])
    ref_zen = np.array([p[1] for p in pairs])
    geometric_zen = 90.0 - (sun.elevation_deg - sun.refraction_deg)
    zen = np.where(ref_zen < 90.0, sun.zenith_deg, geometric_zen)
    compared = (ref_zen < 90.0) | (ref_zen > 90.9)
    sep = _separation_deg(_sky_vector(sun.azimuth_deg, zen), _sky_vector(ref_az, ref_zen))
    assert compared.sum() >= 6
    assert np.all(sep[compared] < 0.03), (sep, ref_zen)
    assert np.all(np.abs(zen - ref_zen)[compared] < 0.03)


@pytest.mark.parametrize("name,lat,lon,day,rise,set_", USNO_TABLE,
                         ids=[f"{r[0]}-{r[3]}" for r in USNO_TABLE])
def test_usno_sunrise_sunset(name, lat, lon, day, rise, set_):
    # USNO rounds to the minute (+-0.5 min); NOAA's rise/set is good to about a minute below
    # 72 deg latitude.  Gather the events of neighbouring days and pick the one on the UTC date.
    utc_day = date.fromisoformat(day)
    events = [sunrise_sunset(utc_day + timedelta(days=k), lat, lon, UTC) for k in (-1, 0, 1)]
    for index, published in ((0, rise), (2, set_)):
        found = [e[index] for e in events if e[index] is not None and e[index].date() == utc_day]
        assert len(found) == 1, found
        want = datetime.combine(utc_day, time.fromisoformat(published), tzinfo=UTC)
        assert abs((found[0] - want).total_seconds()) <= 60.0, (found[0], want)


# ---- Meeus, Astronomical Algorithms ----

def test_julian_day_meeus_example_7a():
    # Example 7.a: 1957 October 4.81 (Sputnik 1) = JD 2436116.31; J2000.0 = JD 2451545.0.
    sputnik = datetime(1957, 10, 4, 19, 26, 24, tzinfo=UTC)
    assert julian_day(sputnik) == pytest.approx(2436116.31, abs=1e-7)
    assert julian_day(datetime(2000, 1, 1, 13, 0, tzinfo=timezone(timedelta(hours=1)))) == 2451545.0


def test_meeus_low_accuracy_sun_and_equation_of_time():
    # NOAA's series are Meeus's low-accuracy ones, so Meeus's worked examples must come out to
    # their printed digits.  Example 25.a, 1992 October 13.0 (JD 2448908.5): apparent
    # declination -7.78507 deg.  Example 28.a, same instant: equation of time +13m42.6s.
    sun = solar_position_from_julian_day(2448908.5, 0.0, 0.0)
    assert sun.declination_deg == pytest.approx(-7.78507, abs=2e-5)
    assert sun.equation_of_time_min == pytest.approx(13 + 42.6 / 60, abs=1.0 / 60)


# ---- Equinoxes, solstices, equation of time ----

# USNO "Earth's Seasons" instants (UTC, to the minute) and the sign of the declination there.
SEASONS = [
    ("2023-03-20T21:24", 0), ("2023-06-21T14:58", 1), ("2023-09-23T06:50", 0),
    ("2023-12-22T03:27", -1), ("2024-03-20T03:06", 0), ("2024-06-20T20:51", 1),
    ("2024-09-22T12:44", 0), ("2024-12-21T09:20", -1), ("2025-03-20T09:01", 0),
    ("2025-06-21T02:42", 1), ("2025-09-22T18:19", 0), ("2025-12-21T15:03", -1),
]


@pytest.mark.parametrize("instant,kind", SEASONS)
def test_declination_at_equinoxes_and_solstices(instant, kind):
    # At an equinox the apparent longitude is 0/180 deg, so the declination is 0 (it moves 0.4
    # deg/day there: the minute rounding is worth 0.0003 deg).  At a solstice it equals the true
    # obliquity, 23.44 deg (Astronomical Almanac, rounded), and is at its extreme.
    t = _utc(instant)
    sun = solar_position(t, 0.0, 0.0)
    if kind == 0:
        assert abs(sun.declination_deg) < 0.01
    else:
        assert kind * sun.declination_deg == pytest.approx(23.44, abs=0.01)
        for days in (-2, 2):
            other = solar_position(t + timedelta(days=days), 0.0, 0.0)
            assert kind * other.declination_deg < kind * sun.declination_deg


@pytest.mark.parametrize("place", ["Ljubljana", "Singapore", "Sydney", "Reykjavik", "Tokyo"])
def test_solstice_noon_elevation(place):
    # At solar noon the geometric elevation is 90 - |lat - decl|, with decl = +23.44 deg on the
    # day of the 2024 June solstice (above): a check of hour angle and zenith at five latitudes.
    p = find_place(place)
    _, noon, _ = sunrise_sunset(date(2024, 6, 20), p.latitude_deg, p.longitude_deg, p.time_zone)
    sun = solar_position(noon, p.latitude_deg, p.longitude_deg)
    assert abs(sun.hour_angle_deg) < 0.01
    assert sun.elevation_deg - sun.refraction_deg == pytest.approx(
        90.0 - abs(p.latitude_deg - 23.44), abs=0.015)


def test_equation_of_time_extremes_and_zeros():
    # Published values: -14m15s about 11 Feb, +3m41s about 14 May, -6m30s about 26 Jul,
    # +16m25s about 3 Nov; zero about 15 Apr, 13 Jun, 1 Sep, 25 Dec (they drift by seconds and
    # a day between years, hence 0.15 min and +-2 days).
    days = [datetime(2024, 1, 1, 12, tzinfo=UTC) + timedelta(days=i) for i in range(366)]
    eot = solar_positions(days, 0.0, 0.0).equation_of_time_min
    for (lo, hi), pick, value, when in [((20, 60), np.argmin, -14.25, date(2024, 2, 11)),
                                        ((110, 160), np.argmax, 3.68, date(2024, 5, 14)),
                                        ((180, 240), np.argmin, -6.50, date(2024, 7, 26)),
                                        ((280, 330), np.argmax, 16.42, date(2024, 11, 3))]:
        i = lo + int(pick(eot[lo:hi]))
        assert eot[i] == pytest.approx(value, abs=0.15)
        assert abs((days[i].date() - when).days) <= 2
    crossings = np.nonzero(np.sign(eot[:-1]) != np.sign(eot[1:]))[0]
    published = [date(2024, 4, 15), date(2024, 6, 13), date(2024, 9, 1), date(2024, 12, 25)]
    assert len(crossings) == 4
    for i, want in zip(crossings, published):
        assert abs((days[int(i)].date() - want).days) <= 2


def test_subsolar_point_at_equinox():
    # At the 2024 March equinox instant the sun stands over the equator, at the longitude where
    # the hour angle is 0; there it must be overhead (a consistency check of the geometry).
    t = _utc("2024-03-20T03:06")
    sun0 = solar_position(t, 0.0, 0.0)
    lon = (-sun0.hour_angle_deg + 180.0) % 360.0 - 180.0
    sun = solar_position(t, 0.0, lon)
    assert sun.elevation_deg > 89.99
    assert 0.0 <= sun.azimuth_deg < 360.0
    lats = np.linspace(-2, 2, 81)
    grid = solar_positions([t] * len(lats), lats, lon)
    assert abs(lats[int(np.argmax(grid.elevation_deg))]) <= 0.05


# ---- Sunrise/sunset at high latitude ----

def test_polar_day_and_night():
    p = find_place("Tromso")           # 69.65 N: midnight sun in June, polar night in December
    for day, above in ((date(2024, 6, 21), True), (date(2024, 12, 21), False)):
        rise, noon, set_ = sunrise_sunset(day, p.latitude_deg, p.longitude_deg, p.time_zone)
        assert rise is None and set_ is None
        elevation = solar_position(noon, p.latitude_deg, p.longitude_deg).elevation_deg
        assert (elevation > 0) == above
    rise, noon, set_ = sunrise_sunset(date(2024, 3, 20), p.latitude_deg, p.longitude_deg,
                                      p.time_zone)
    assert rise < noon < set_
    for pole in (90.0, -90.0):
        rise, noon, set_ = sunrise_sunset(date(2024, 6, 21), pole, 0.0, "UTC")
        assert rise is None and set_ is None and noon is not None


# ---- Stress ----

@pytest.mark.parametrize("place,midnight", [
    ("Ljubljana", "2024-06-20T22:00"),   # local midnight (CEST)
    ("Ljubljana", "2024-06-21T00:00"),   # UTC midnight
    ("Singapore", "2024-06-20T16:00"),   # local midnight (+08)
    ("Sydney", "2024-06-21T00:00"),      # UTC midnight, sun high at 10:00 local
    ("Los Angeles", "2024-12-31T08:00"), # local midnight at the turn of the year
])
def test_continuity_across_midnight(place, midnight):
    # The sun moves at most 0.25 deg per minute across the sky; a day or hour-angle wrap would
    # show as a jump.  One-minute grid over two hours centred on midnight.
    p = find_place(place)
    centre = _utc(midnight)
    times = [centre + timedelta(minutes=m) for m in range(-60, 61)]
    sun = solar_positions(times, p.latitude_deg, p.longitude_deg)
    v = _sky_vector(sun.azimuth_deg, sun.zenith_deg)
    steps = _separation_deg(v[1:], v[:-1])
    assert np.all(steps < 0.26) and np.all(steps > 0.05)
    assert np.all(np.abs(np.diff(sun.elevation_deg)) < 0.26)
    assert np.all(np.isfinite(sun.azimuth_deg))


@pytest.mark.parametrize("instant", ["2024-06-20T20:51", "2024-12-21T09:20", "2024-03-20T03:06",
                                     "1900-01-01T00:00", "2100-12-31T23:59"])
def test_poles(instant):
    t = _utc(instant)
    for hour in range(0, 24, 3):
        north = solar_position(t + timedelta(hours=hour), 90.0, 0.0)
        south = solar_position(t + timedelta(hours=hour), -90.0, 37.0)
        for sun in (north, south):
            assert all(math.isfinite(v) for v in vars(sun).values())
            assert 0.0 <= sun.azimuth_deg < 360.0
        # At a pole the sun circles at a constant height equal to (minus) its declination.
        north_geometric = north.elevation_deg - north.refraction_deg
        south_geometric = south.elevation_deg - south.refraction_deg
        assert north_geometric == pytest.approx(north.declination_deg, abs=1e-9)
        assert south_geometric == pytest.approx(-south.declination_deg, abs=1e-9)


def test_date_line_longitudes_agree():
    t = _utc("2024-02-29T06:00")
    for lat in (-60.0, 0.0, 35.0):
        east, west = solar_position(t, lat, 180.0), solar_position(t, lat, -180.0)
        for a, b in zip(vars(east).values(), vars(west).values()):
            assert a == pytest.approx(b, abs=1e-9)


def test_leap_years_and_century_years():
    sun = solar_position(datetime(2024, 2, 29, 12, tzinfo=UTC), 46.0569, 14.5058)
    assert -90 < sun.elevation_deg < 90
    assert local_datetime("2024-02-29", "12:00", "Europe/Ljubljana").day == 29
    with pytest.raises(ValueError):
        datetime(2023, 2, 29)
    with pytest.raises(SunInputError):
        local_datetime("2023-02-29", "12:00", "Europe/Ljubljana")
    # 1900 (not a leap year) and 2100 (not one either) at the edges of NOAA's 1800-2100 range.
    # The June declination peak is the obliquity: 23.452 deg in 1900 (Newcomb's 23 27' 08.26"),
    # which decreases by about 47" (0.013 deg) per century.
    with pytest.raises(ValueError):
        datetime(1900, 2, 29)
    for year, obliquity in ((1900, 23.452), (2100, 23.426)):
        days = [datetime(year, 6, 10, 12, tzinfo=UTC) + timedelta(days=i) for i in range(25)]
        sun = solar_positions(days, 51.5, 0.0)
        assert np.all(np.isfinite(sun.elevation_deg))
        assert sun.declination_deg.max() == pytest.approx(obliquity, abs=0.006)
    march_first, feb_28 = datetime(2100, 3, 1, tzinfo=UTC), datetime(2100, 2, 28, tzinfo=UTC)
    assert julian_day(march_first) - julian_day(feb_28) == 1


def test_vectorised_equals_scalar():
    rng = np.random.default_rng(7)
    seconds = rng.uniform(-3.0e9, 4.0e9, size=40).round()       # ~1875..2096
    lats = rng.uniform(-90, 90, size=40)
    lons = rng.uniform(-180, 180, size=40)
    times = [datetime(1970, 1, 1, tzinfo=UTC) + timedelta(seconds=float(s)) for s in seconds]
    many = solar_positions(times, lats, lons)
    stamps = np.array(seconds.astype(np.int64), dtype="datetime64[s]")
    as_datetime64 = solar_positions(stamps, lats, lons)
    for i, t in enumerate(times):
        one = solar_position(t, lats[i], lons[i])
        for field, value in vars(one).items():
            assert getattr(many, field)[i] == pytest.approx(value, abs=1e-9), field
            assert getattr(as_datetime64, field)[i] == pytest.approx(value, abs=1e-7), field
    directions = sun_direction_file_frame(many, 30.0)
    assert directions.shape == (40, 3)
    one = solar_position(times[5], lats[5], lons[5])
    assert np.allclose(directions[5], sun_direction_file_frame(one, 30.0))


# ---- Input validation ----

@pytest.mark.parametrize("when,lat,lon,words", [
    (datetime(2024, 6, 21, 12), 46.0, 14.5, "no time zone"),
    (date(2024, 6, 21), 46.0, 14.5, "datetime"),
    (datetime(2024, 6, 21, 12, tzinfo=UTC), 90.5, 14.5, "between -90 and 90"),
    (datetime(2024, 6, 21, 12, tzinfo=UTC), -91.0, 14.5, "between -90 and 90"),
    (datetime(2024, 6, 21, 12, tzinfo=UTC), float("nan"), 14.5, "finite"),
    (datetime(2024, 6, 21, 12, tzinfo=UTC), 46.0, float("inf"), "finite"),
    (datetime(2024, 6, 21, 12, tzinfo=UTC), 46.0, 180.5, "between -180 and 180"),
])
def test_bad_inputs_are_value_errors(when, lat, lon, words):
    with pytest.raises(ValueError) as info:
        solar_position(when, lat, lon)
    assert isinstance(info.value, InputError)
    assert words in str(info.value) and "\n" not in str(info.value)


def test_bad_north_zone_and_wall_times(monkeypatch):
    sun = solar_position(datetime(2024, 6, 21, 12, tzinfo=UTC), 46.0, 14.5)
    with pytest.raises(SunInputError, match="finite"):
        sun_direction_file_frame(sun, float("nan"))
    with pytest.raises(SunInputError, match="unknown IANA time zone"):
        time_zone("Europe/Atlantis")
    with pytest.raises(SunInputError, match="does not exist"):
        local_datetime("2024-03-31", "02:30", "Europe/Ljubljana")      # clocks skip 02:00-03:00
    first = local_datetime("2024-10-27", "02:30", "Europe/Ljubljana")  # 02:30 happens twice
    second = local_datetime("2024-10-27", "02:30", "Europe/Ljubljana", fold=1)
    assert first.utcoffset() == timedelta(hours=2) and second.utcoffset() == timedelta(hours=1)
    with pytest.raises(SunInputError):
        local_datetime("2024-06-21", "25:00", "UTC")
    import zoneinfo
    monkeypatch.setattr(zoneinfo, "available_timezones", lambda: set())
    with pytest.raises(SunInputError, match="tzdata"):
        time_zone("Nowhere/Missing")


# ---- The file frame ----

def _sun(azimuth_deg, elevation_deg) -> SunPosition:
    return SunPosition(azimuth_deg, elevation_deg, 90.0 - elevation_deg, 0.0, 0.0, 0.0)


@pytest.mark.parametrize("azimuth,elevation,north,expected", [
    (90.0, 0.0, 0.0, (1, 0, 0)),        # east is +X
    (180.0, 0.0, 0.0, (0, 0, 1)),       # south is +Z
    (0.0, 0.0, 0.0, (0, 0, -1)),        # north is -Z
    (270.0, 0.0, 0.0, (-1, 0, 0)),      # west is -X
    (123.0, 90.0, 45.0, (0, 1, 0)),     # overhead is +Y whatever the azimuth
    (0.0, 0.0, 90.0, (1, 0, 0)),        # model north turned clockwise to +X: a northern sun is +X
    (90.0, 0.0, 90.0, (0, 0, 1)),       # ... and east is then +Z
    (180.0, 30.0, -90.0, (math.cos(math.radians(30)), 0.5, 0)),  # north at -X: south is +X
])
def test_sun_direction_file_frame(azimuth, elevation, north, expected):
    v = sun_direction_file_frame(_sun(azimuth, elevation), north)
    assert v.shape == (3,)
    assert np.allclose(v, expected, atol=1e-12)
    assert np.linalg.norm(v) == pytest.approx(1.0)


def test_render_sun_angles_match_the_direction():
    # RenderOptions.sun_azimuth_deg is measured clockwise from -Z; the renderer's vector is
    # (sin a cos e, sin e, -cos a cos e).
    when = local_datetime("2024-06-21", "17:00", "Europe/Ljubljana")
    sun = solar_position(when, 46.0569, 14.5058)
    azimuth, elevation = render_sun_angles(sun, north_deg=-20.0)
    assert azimuth == pytest.approx((sun.azimuth_deg - 20.0) % 360.0)
    a, e = math.radians(azimuth), math.radians(elevation)
    assert np.allclose(sun_direction_file_frame(sun, -20.0),
                       [math.sin(a) * math.cos(e), math.sin(e), -math.cos(a) * math.cos(e)])
    assert 240 < sun.azimuth_deg < 300 and 20 < sun.elevation_deg < 40   # late afternoon, west


# ---- City presets ----

def test_places_are_valid_and_their_noon_is_near_midday():
    assert {"Ljubljana", "London", "New York", "Sydney", "Tokyo", "Reykjavik", "Singapore",
            "Cape Town", "Los Angeles"} <= {p.name for p in PLACES}
    for p in PLACES:
        time_zone(p.time_zone)
        for day in (date(2024, 1, 15), date(2024, 7, 15)):
            rise, noon, set_ = sunrise_sunset(day, p.latitude_deg, p.longitude_deg, p.time_zone)
            # A preset's longitude and zone belong together: solar noon lands within 11:00-14:00.
            assert time(11, 0) <= noon.time() <= time(14, 0), (p.name, noon)
            if rise is not None:
                assert rise < noon < set_
    assert find_place("  new   YORK ").name == "New York"
    with pytest.raises(SunInputError, match="known places"):
        find_place("Atlantis")

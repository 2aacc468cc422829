"""City presets for the sun panel: a name, a place (degrees, north and east positive) and the
IANA time zone its clocks keep.  Coordinates are city centres to about 0.01 deg (1 km), which
moves the sun by under 0.01 deg and sunrise by under a minute."""

from __future__ import annotations

from dataclasses import dataclass

from archwalk.sun import SunInputError


@dataclass(frozen=True)
class Place:
    """name; latitude_deg (north +), longitude_deg (east +), time_zone (IANA name)."""

    name: str
    latitude_deg: float
    longitude_deg: float
    time_zone: str


PLACES: tuple[Place, ...] = (
    Place("Ljubljana", 46.0569, 14.5058, "Europe/Ljubljana"),
    Place("London", 51.5074, -0.1278, "Europe/London"),
    Place("New York", 40.7128, -74.0060, "America/New_York"),
    Place("Los Angeles", 34.0522, -118.2437, "America/Los_Angeles"),
    Place("Reykjavik", 64.1466, -21.9426, "Atlantic/Reykjavik"),
    Place("Tromso", 69.6492, 18.9553, "Europe/Oslo"),
    Place("Cape Town", -33.9249, 18.4241, "Africa/Johannesburg"),
    Place("Singapore", 1.3521, 103.8198, "Asia/Singapore"),
    Place("Tokyo", 35.6762, 139.6503, "Asia/Tokyo"),
    Place("Sydney", -33.8688, 151.2093, "Australia/Sydney"),
)


def find_place(name: str) -> Place:
    """The preset called ``name`` (case and surrounding spaces ignored); SunInputError if none."""
    want = " ".join(str(name).split()).casefold()
    for place in PLACES:
        if place.name.casefold() == want:
            return place
    known = ", ".join(p.name for p in PLACES)
    raise SunInputError("place", f"unknown place {name!r}; known places: {known}")

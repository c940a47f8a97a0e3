"""A synthetic GPS track for a simulated drive: latitude and longitude channels.

A measurement's position channels are ``lat_deg`` and ``lon_deg`` (WGS84 degrees, one sample
per sample of the drive); ``modelgen batch`` maps its segments with them. The simulator's road
is straight, so the synthetic track is the great-circle line of the travelled distance from a
start point along a heading (a local flat-earth step, within 1 m over 100 km at mid
latitudes): enough to give the demo and the tests a map.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from modelgen.errors import SpecError

#: The position channels a measurement may carry.
LATITUDE, LONGITUDE = "lat_deg", "lon_deg"
EARTH_RADIUS_M = 6_371_008.8  #: mean Earth radius (IUGG)


def parse_start(text: str) -> tuple[float, float, float]:
    """``"LAT,LON[,HEADING]"`` (degrees, heading clockwise from north, default 0)."""
    try:
        values = [float(v) for v in str(text).split(",")]
    except ValueError:
        raise SpecError(f"GPS start must be LAT,LON[,HEADING] in degrees, got {text!r}") from None
    if len(values) not in (2, 3):
        raise SpecError(f"GPS start must be LAT,LON[,HEADING] in degrees, got {text!r}")
    lat, lon, heading = (*values, 0.0)[:3]
    if not (-85.0 <= lat <= 85.0 and -180.0 <= lon <= 180.0 and np.isfinite(heading)):
        raise SpecError(f"GPS start needs -85 <= LAT <= 85 and -180 <= LON <= 180, got {text!r}")
    return lat, lon, heading


def track(distance: NDArray[np.float64], start: tuple[float, float, float]
          ) -> dict[str, NDArray[np.float64]]:
    """``lat_deg`` and ``lon_deg`` (N,) of a drive's distance (m) from ``start``."""
    lat0, lon0, heading = start
    h = np.radians(heading)
    north, east = distance * np.cos(h), distance * np.sin(h)
    lat = lat0 + np.degrees(north / EARTH_RADIUS_M)
    lon = lon0 + np.degrees(east / (EARTH_RADIUS_M * np.cos(np.radians(lat0))))
    return {LATITUDE: lat, LONGITUDE: lon}

"""The one geodesy model of the Python tools and tests: a local tangent plane on the mean sphere.

Good to well under a metre for the offsets of a few kilometres that missions, RTL checks and
offboard setpoints use here. `offset` goes from a reference point to a point `north_m`,
`east_m` away; `north_east_m` is its inverse; `distance_m` is the length of that offset.
"""

from __future__ import annotations

import math

EARTH_R_M = 6371008.8  # mean Earth radius (IUGG) [m]


def offset(lat_deg: float, lon_deg: float, north_m: float, east_m: float) -> tuple[float, float]:
    """(lat_deg, lon_deg) of the point `north_m`, `east_m` from (lat_deg, lon_deg)."""
    dlat = math.degrees(north_m / EARTH_R_M)
    dlon = math.degrees(east_m / (EARTH_R_M * math.cos(math.radians(lat_deg))))
    return lat_deg + dlat, lon_deg + dlon


def north_east_m(
    ref_lat_deg: float, ref_lon_deg: float, lat_deg: float, lon_deg: float
) -> tuple[float, float]:
    """(north_m, east_m) of (lat_deg, lon_deg) from the reference point: `offset`'s inverse."""
    north = math.radians(lat_deg - ref_lat_deg) * EARTH_R_M
    east = math.radians(lon_deg - ref_lon_deg) * EARTH_R_M * math.cos(math.radians(ref_lat_deg))
    return north, east


def distance_m(lat1_deg: float, lon1_deg: float, lat2_deg: float, lon2_deg: float) -> float:
    """Horizontal distance between two points [m] (the length of `north_east_m`)."""
    return math.hypot(*north_east_m(lat1_deg, lon1_deg, lat2_deg, lon2_deg))

"""Coordinates in scenario files: great-circle and segment distances, the network's centre,
and the swapped-latitude check that runs before the type checks (:mod:`.semantic` and the
loader use them)."""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from quietsky.limits import MAX_NETWORK_RADIUS_KM
from quietsky.units import EARTH_RADIUS_M

if TYPE_CHECKING:  # the loader imports this module
    from quietsky.scenario.reader import _Reader


def haversine_m(lat1: float, lon1: float, lat2: float, lon2: float) -> float:
    """Great-circle distance between two WGS84 points (spherical earth), metres."""
    p1, p2 = math.radians(lat1), math.radians(lat2)
    h = (
        math.sin((p2 - p1) / 2.0) ** 2
        + math.cos(p1) * math.cos(p2) * math.sin(math.radians(lon2 - lon1) / 2.0) ** 2
    )
    return 2.0 * EARTH_RADIUS_M * math.asin(min(1.0, math.sqrt(h)))


def network_centre(points: Sequence[tuple[float, float]]) -> tuple[float, float]:
    """(lat, lon) median of the vertiports' coordinates: one far-off row does not move it."""
    return (
        statistics.median(p[0] for p in points),
        statistics.median(p[1] for p in points),
    )


def _point_segment_m(p, a, b) -> float:
    (px, py), (ax, ay), (bx, by) = p, a, b
    dx, dy = bx - ax, by - ay
    den = dx * dx + dy * dy
    t = 0.0 if den == 0.0 else max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / den))
    return math.hypot(px - ax - t * dx, py - ay - t * dy)


def _cross(o, a, b) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def segment_distance_m(a, b, c, d) -> float:
    """Minimum distance between plane segments ab and cd (0 when they cross)."""
    d1, d2 = _cross(c, d, a), _cross(c, d, b)
    d3, d4 = _cross(a, b, c), _cross(a, b, d)
    if ((d1 > 0 > d2) or (d1 < 0 < d2)) and ((d3 > 0 > d4) or (d3 < 0 < d4)):
        return 0.0
    return min(
        _point_segment_m(a, c, d),
        _point_segment_m(b, c, d),
        _point_segment_m(c, a, b),
        _point_segment_m(d, a, b),
    )


def _swap_fits(lat: float, lon: float, centre: tuple[float, float] | None) -> bool:
    """Would (lon, lat) be a valid point within range of ``centre`` (any valid point if None)?"""
    if not (-90.0 <= lon <= 90.0 and -180.0 <= lat <= 180.0):
        return False
    if centre is None:
        return True
    return haversine_m(lon, lat, *centre) <= MAX_NETWORK_RADIUS_KM * 1000.0


# ---------------------------------------------------------------------------------------------
# Before the type checks: a latitude out of range that is really a longitude
# ---------------------------------------------------------------------------------------------

VERTIPORT_POINTS = (("lat_deg", "lon_deg"),)
LINK_POINTS = (("start_lat_deg", "start_lon_deg"), ("end_lat_deg", "end_lon_deg"))


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def raw_centre(raw_vertiports: list) -> tuple[float, float] | None:
    """The network centre from the raw vertiport rows whose coordinates are valid, if any."""
    pts = [
        (row["lat_deg"], row["lon_deg"])
        for row in raw_vertiports
        if _number(row.get("lat_deg"))
        and _number(row.get("lon_deg"))
        and -90.0 <= row["lat_deg"] <= 90.0
        and -180.0 <= row["lon_deg"] <= 180.0
    ]
    return network_centre(pts) if pts else None


def check_swapped_latitudes(
    r: _Reader,
    raw_rows: list,
    table: str,
    key: str,
    pairs: Sequence[tuple[str, str]],
    centre: tuple[float, float] | None,
) -> None:
    """A latitude beyond +-90 deg whose row reads right with latitude and longitude swapped
    (the usual slip in the Americas, where |lon| > 90) fails with that hint, before the generic
    range check would reject it without one."""
    for k, row in enumerate(raw_rows):
        for lat_key, lon_key in pairs:
            lat, lon = row.get(lat_key), row.get(lon_key)
            if not (_number(lat) and _number(lon)) or -90.0 <= lat <= 90.0:
                continue
            if _swap_fits(lat, lon, centre):
                raise r.fail(
                    r.row_where(table, key, k, row),
                    f"key {lat_key!r}: expected a latitude in degrees in [-90, 90], got "
                    f"{lat!r}; latitude and longitude look swapped ({lat_key} = {lon!r}, "
                    f"{lon_key} = {lat!r} would be a valid point)",
                )

"""Pure, vectorised plane and sphere geometry (metres and degrees as named).

Projection
----------
:class:`LocalProjection` is the spherical **azimuthal equidistant** projection (R = 6,371,000 m)
centred on the scenario centre: distance and bearing from the centre are exact on the sphere, and
other distances are compressed or stretched by at most ~ (rho/R)^2 / 3 in relative terms, rho being
the distance from the centre. Over the South Austin network (every point within 17 km of the
centre) the largest relative error of a projected distance between any two waypoints against the
haversine great-circle distance is below 1e-5 (about 0.1 m on a 13.8 km link; checked in
``tests/test_geometry.py``). The reference implementation used BlueSky's flat-earth distance
and EPSG:2163 polylines, whose scale error at Austin is ~0.8 %; we do not copy that.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from quietsky.units import EARTH_RADIUS_M


@dataclass(frozen=True)
class LocalProjection:
    """Azimuthal equidistant projection around (lat0_deg, lon0_deg); x east, y north, metres."""

    lat0_deg: float
    lon0_deg: float
    radius_m: float = EARTH_RADIUS_M

    def to_xy(self, lat_deg, lon_deg) -> tuple[np.ndarray, np.ndarray]:
        """WGS84 degrees (treated as spherical) -> (x_m, y_m)."""
        phi = np.radians(np.asarray(lat_deg, dtype=np.float64))
        dlam = np.radians(np.asarray(lon_deg, dtype=np.float64) - self.lon0_deg)
        phi0 = np.radians(self.lat0_deg)
        cos_c = np.sin(phi0) * np.sin(phi) + np.cos(phi0) * np.cos(phi) * np.cos(dlam)
        c = np.arccos(np.clip(cos_c, -1.0, 1.0))
        with np.errstate(invalid="ignore", divide="ignore"):
            k = np.where(c > 1e-12, c / np.sin(c), 1.0)
        x = self.radius_m * k * np.cos(phi) * np.sin(dlam)
        y = (
            self.radius_m
            * k
            * (np.cos(phi0) * np.sin(phi) - np.sin(phi0) * np.cos(phi) * np.cos(dlam))
        )
        return x, y

    def to_latlon(self, x_m, y_m) -> tuple[np.ndarray, np.ndarray]:
        """Inverse of :meth:`to_xy`: (x_m, y_m) -> (lat_deg, lon_deg)."""
        x = np.asarray(x_m, dtype=np.float64)
        y = np.asarray(y_m, dtype=np.float64)
        rho = np.hypot(x, y)
        c = rho / self.radius_m
        phi0 = np.radians(self.lat0_deg)
        with np.errstate(invalid="ignore", divide="ignore"):
            frac = np.where(rho > 0, y * np.sin(c) / np.where(rho > 0, rho, 1.0), 0.0)
        phi = np.arcsin(np.cos(c) * np.sin(phi0) + frac * np.cos(phi0))
        lam = np.arctan2(
            x * np.sin(c), rho * np.cos(phi0) * np.cos(c) - y * np.sin(phi0) * np.sin(c)
        )
        return np.degrees(phi), self.lon0_deg + np.degrees(lam)


def haversine_m(lat1_deg, lon1_deg, lat2_deg, lon2_deg, radius_m: float = EARTH_RADIUS_M):
    """Great-circle distance on the sphere, metres."""
    p1, p2 = np.radians(lat1_deg), np.radians(lat2_deg)
    dp = p2 - p1
    dl = np.radians(np.asarray(lon2_deg) - np.asarray(lon1_deg))
    a = np.sin(dp / 2) ** 2 + np.cos(p1) * np.cos(p2) * np.sin(dl / 2) ** 2
    return 2 * radius_m * np.arcsin(np.sqrt(np.clip(a, 0.0, 1.0)))


def _cross(ax, ay, bx, by):
    return ax * by - ay * bx


def point_segment_distance_m(px, py, ax, ay, bx, by):
    """Distance from points P to segments AB (all arrays broadcast), metres."""
    dx, dy = bx - ax, by - ay
    ll = dx * dx + dy * dy
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(ll > 0, ((px - ax) * dx + (py - ay) * dy) / np.where(ll > 0, ll, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    return np.hypot(px - (ax + t * dx), py - (ay + t * dy))


def segments_intersect(p1, p2, q1, q2, tol_m: float = 1e-3) -> np.ndarray:
    """Do segments P1P2 and Q1Q2 intersect? Touching or overlapping counts (within ``tol_m``).

    Points are ``[..., 2]`` arrays (x, y in metres) broadcast against each other. A segment of
    zero length is a point. True exactly when the minimum distance between the two segments is
    at most ``tol_m``.
    """
    p1, p2, q1, q2 = (np.asarray(a, dtype=np.float64) for a in (p1, p2, q1, q2))
    rx, ry = p2[..., 0] - p1[..., 0], p2[..., 1] - p1[..., 1]
    sx, sy = q2[..., 0] - q1[..., 0], q2[..., 1] - q1[..., 1]
    o1 = _cross(rx, ry, q1[..., 0] - p1[..., 0], q1[..., 1] - p1[..., 1])
    o2 = _cross(rx, ry, q2[..., 0] - p1[..., 0], q2[..., 1] - p1[..., 1])
    o3 = _cross(sx, sy, p1[..., 0] - q1[..., 0], p1[..., 1] - q1[..., 1])
    o4 = _cross(sx, sy, p2[..., 0] - q1[..., 0], p2[..., 1] - q1[..., 1])
    proper = (o1 * o2 < 0) & (o3 * o4 < 0)
    d = np.minimum.reduce(
        [
            point_segment_distance_m(
                q1[..., 0], q1[..., 1], p1[..., 0], p1[..., 1], p2[..., 0], p2[..., 1]
            ),
            point_segment_distance_m(
                q2[..., 0], q2[..., 1], p1[..., 0], p1[..., 1], p2[..., 0], p2[..., 1]
            ),
            point_segment_distance_m(
                p1[..., 0], p1[..., 1], q1[..., 0], q1[..., 1], q2[..., 0], q2[..., 1]
            ),
            point_segment_distance_m(
                p2[..., 0], p2[..., 1], q1[..., 0], q1[..., 1], q2[..., 0], q2[..., 1]
            ),
        ]
    )
    return proper | (d <= tol_m)


def segment_circle_crossings(p0, d_unit, length_m, centre, radius_m) -> np.ndarray:
    """Arc lengths t in (0, length_m) where the ray p0 + t*d_unit crosses a circle's boundary.

    Points ``[..., 2]`` (m), ``length_m`` and ``radius_m`` ``[...]``, all broadcast together.
    Returns ``[..., 2]``: the entry and exit crossings, NaN where there is none in range.
    """
    p0, d_unit, centre = (np.asarray(a, dtype=np.float64) for a in (p0, d_unit, centre))
    fx, fy = p0[..., 0] - centre[..., 0], p0[..., 1] - centre[..., 1]
    b = fx * d_unit[..., 0] + fy * d_unit[..., 1]
    c = fx * fx + fy * fy - np.asarray(radius_m) * radius_m
    disc = b * b - c
    root = np.sqrt(np.maximum(disc, 0.0))
    t = np.stack([-b - root, -b + root], axis=-1)
    length = np.asarray(length_m, dtype=np.float64)[..., None]
    ok = (disc > 0)[..., None] & (t > 0.0) & (t < length)
    return np.where(ok, t, np.nan)


def segment_distance_m(p1, p2, q1, q2) -> np.ndarray:
    """Minimum distance between segments P1P2 and Q1Q2 ([..., 2] arrays, m); 0 if they cross."""
    p1, p2, q1, q2 = (np.asarray(a, dtype=np.float64) for a in (p1, p2, q1, q2))
    d = np.minimum.reduce(
        [
            point_segment_distance_m(
                q1[..., 0], q1[..., 1], p1[..., 0], p1[..., 1], p2[..., 0], p2[..., 1]
            ),
            point_segment_distance_m(
                q2[..., 0], q2[..., 1], p1[..., 0], p1[..., 1], p2[..., 0], p2[..., 1]
            ),
            point_segment_distance_m(
                p1[..., 0], p1[..., 1], q1[..., 0], q1[..., 1], q2[..., 0], q2[..., 1]
            ),
            point_segment_distance_m(
                p2[..., 0], p2[..., 1], q1[..., 0], q1[..., 1], q2[..., 0], q2[..., 1]
            ),
        ]
    )
    return np.where(segments_intersect(p1, p2, q1, q2, tol_m=0.0), 0.0, d)

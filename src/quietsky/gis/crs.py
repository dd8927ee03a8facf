"""The local CRS of quietsky's x/y (PROJ string, WKT, metadata) and its error against the
WGS84 geodesic; the optional-dependency check of the GIS outputs."""

from __future__ import annotations

import numpy as np

from quietsky.errors import QuietskyError
from quietsky.geometry import LocalProjection, haversine_m

WGS84_A_M = 6_378_137.0  # WGS84 semi-major axis
WGS84_F = 1.0 / 298.257223563  # WGS84 flattening
COORD_DECIMALS = 7  # degrees in written files: ~1 cm


class GisDependencyError(QuietskyError, ImportError):
    """An optional GIS library (the ``gis`` extra) is not installed."""


def _require(module: str, purpose: str):
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise GisDependencyError(
            f"{purpose} needs {module}, which is not installed: pip install 'quietsky[gis]'"
        ) from None


# -- the local CRS ---------------------------------------------------------------------------------


def crs_proj(projection: LocalProjection) -> str:
    """The PROJ string of ``projection`` (x east, y north, metres)."""
    return (
        f"+proj=aeqd +lat_0={projection.lat0_deg!r} +lon_0={projection.lon0_deg!r} "
        f"+x_0=0 +y_0=0 +R={projection.radius_m:.17g} +units=m +no_defs +type=crs"
    )


def crs_wkt(projection: LocalProjection) -> str:
    """The WKT2:2019 of ``projection``: the same CRS as :func:`crs_proj`, with its meaning."""
    lat0, lon0 = repr(projection.lat0_deg), repr(projection.lon0_deg)
    r = f"{projection.radius_m:.17g}"
    deg = 'ANGLEUNIT["degree",0.0174532925199433]'
    metre = 'LENGTHUNIT["metre",1]'
    return f"""PROJCRS["quietsky local azimuthal equidistant about {lat0}, {lon0}",
    BASEGEOGCRS["WGS84 latitudes and longitudes on a sphere of R = {r} m",
        DATUM["quietsky sphere",ELLIPSOID["sphere R = {r} m",{r},0,{metre}]],
        PRIMEM["Greenwich",0,{deg}]],
    CONVERSION["quietsky local projection",
        METHOD["Azimuthal Equidistant",ID["EPSG",1125]],
        PARAMETER["Latitude of natural origin",{lat0},{deg},ID["EPSG",8801]],
        PARAMETER["Longitude of natural origin",{lon0},{deg},ID["EPSG",8802]],
        PARAMETER["False easting",0,{metre},ID["EPSG",8806]],
        PARAMETER["False northing",0,{metre},ID["EPSG",8807]]],
    CS[Cartesian,2],
        AXIS["easting (x_m)",east,ORDER[1],{metre}],
        AXIS["northing (y_m)",north,ORDER[2],{metre}],
    REMARK["quietsky.geometry.LocalProjection; its latitudes and longitudes are the WGS84
        numbers (a null datum shift to EPSG:4326)"]]"""


def crs_metadata(projection: LocalProjection) -> dict:
    """The projection as written into output metadata (trajectories, noise-map summaries)."""
    return {
        "lat0_deg": projection.lat0_deg,
        "lon0_deg": projection.lon0_deg,
        "radius_m": projection.radius_m,
        "crs_proj": crs_proj(projection),
        "crs_wkt": crs_wkt(projection),
    }


def radii_of_curvature_m(lat_deg: float) -> tuple[float, float]:
    """WGS84 meridional (M) and prime-vertical (N) radii of curvature at ``lat_deg``, metres."""
    e2 = WGS84_F * (2.0 - WGS84_F)
    w2 = 1.0 - e2 * np.sin(np.radians(lat_deg)) ** 2
    return WGS84_A_M * (1.0 - e2) / w2**1.5, WGS84_A_M / np.sqrt(w2)


def projection_error(net) -> dict:
    """Projected distances of ``net`` against the WGS84 geodesic (pyproj.Geod).

    ``links``: each link's length, start to end waypoint; ``pairs``: every pair of distinct
    points (vertiports and waypoints) at least 100 m apart. Errors are projected minus geodesic
    (relative: over the geodesic), the ``*_max_*`` ones signed, of the largest magnitude (the
    pairs' absolute one unsigned); ``sphere_max_rel`` is the projection alone, against the
    great circle of its own sphere. ``north_scale`` / ``east_scale``: true metres per projected
    metre at the centre (M / R, N / R).
    """
    pyproj = _require("pyproj", "measuring the projection against WGS84")
    geod = pyproj.Geod(ellps="WGS84")
    sc = net.scenario
    lat1 = np.array([lk.start_lat_deg for lk in sc.links])
    lon1 = np.array([lk.start_lon_deg for lk in sc.links])
    lat2 = np.array([lk.end_lat_deg for lk in sc.links])
    lon2 = np.array([lk.end_lon_deg for lk in sc.links])
    d_proj = np.hypot(*(net.link_end_xy_m - net.link_start_xy_m).T)
    d_geod = np.asarray(geod.inv(lon1, lat1, lon2, lat2)[2])
    rel = (d_proj - d_geod) / d_geod
    worst, far_off = int(np.argmax(np.abs(rel))), int(np.argmax(np.abs(d_proj - d_geod)))
    lat = np.concatenate([[v.lat_deg for v in sc.vertiports], lat1, lat2])
    lon = np.concatenate([[v.lon_deg for v in sc.vertiports], lon1, lon2])
    x, y = net.projection.to_xy(lat, lon)
    i, j = np.triu_indices(lat.size, k=1)
    p_proj = np.hypot(x[i] - x[j], y[i] - y[j])
    p_geod = np.asarray(geod.inv(lon[i], lat[i], lon[j], lat[j])[2])
    p_sphere = haversine_m(lat[i], lon[i], lat[j], lon[j], net.projection.radius_m)
    far = p_geod >= 100.0
    p_rel = (p_proj - p_geod)[far] / p_geod[far]
    m, n = radii_of_curvature_m(net.projection.lat0_deg)
    return {
        "scenario": sc.name,
        "links": int(d_proj.size),
        "links_max_rel": float(rel[worst]),
        "links_max_rel_link": sc.links[worst].id,
        "links_max_rel_geodesic_m": float(d_geod[worst]),
        "links_max_abs_m": float(d_proj[far_off] - d_geod[far_off]),
        "links_max_abs_link": sc.links[far_off].id,
        "links_max_abs_geodesic_m": float(d_geod[far_off]),
        "pairs": int(far.sum()),
        "pairs_max_rel": float(p_rel[np.argmax(np.abs(p_rel))]),
        "pairs_max_abs_m": float(np.max(np.abs(p_proj - p_geod)[far])),
        "sphere_max_rel": float(np.max(np.abs(p_proj - p_sphere)[far] / p_sphere[far])),
        "max_from_centre_m": float(np.hypot(x, y).max()),
        "north_scale": float(m / net.projection.radius_m),
        "east_scale": float(n / net.projection.radius_m),
    }

"""GIS views of quietsky's outputs: the local CRS, GeoTIFF grids, GeoJSON contours and tracks.

The local CRS
-------------
Every x/y quietsky writes is in the scenario's :class:`~quietsky.geometry.LocalProjection`: the
spherical azimuthal equidistant projection (R = 6,371,000 m) about the network centre. That is
exactly the PROJ CRS ``+proj=aeqd +lat_0=LAT0 +lon_0=LON0 +x_0=0 +y_0=0 +R=6371000 +units=m``
(:func:`crs_proj`, :func:`crs_wkt`): pyproj maps our x/y to our latitudes and longitudes within
1e-13 degrees. The sphere's latitudes and longitudes are the scenario's WGS84 numbers taken as
they are (what PROJ's "ballpark" null datum shift does between this CRS and EPSG:4326), so a GIS
puts every vertiport and waypoint exactly where the scenario says. What differs from WGS84 is the
metric between them: a distance in x/y is off the WGS84 geodesic by up to 0.31 % over the built-in
networks (:func:`projection_error`; ``python -m quietsky.gis`` prints it). That is the sphere,
not the projection (against the sphere's own great circles it is below 1e-5): north-south metres
are R/M and east-west metres R/N of true ones, M and N the ellipsoid's radii of curvature at the
centre, and no single sphere can do better than (N - M) / (N + M), 0.25 % at Austin.

Outputs
-------
* :func:`write_geotiff`: a single-band float32 GeoTIFF in the local CRS, georeferenced by GeoKeys
  (user-defined azimuthal equidistant on the user-defined sphere; GDAL, QGIS and rasterio read
  them as the CRS above), pixel-is-area, row 0 the northernmost receivers.
* :func:`contours_geojson`: RFC 7946 FeatureCollection, one MultiPolygon feature per level (the
  area above ``level_db``; exterior rings anticlockwise, holes clockwise), [lon, lat] in WGS84.
* :func:`write_trajectory`: a recorded episode as CSV (one row per aircraft and decision time)
  or GeoJSON (one LineString per aircraft, [lon, lat, alt_m], times in its properties).

pyproj (:func:`projection_error`) and tifffile (:func:`write_geotiff`) are the ``gis`` extra,
imported only where they are used.
"""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from quietsky.errors import QuietskyError
from quietsky.geometry import LocalProjection, haversine_m
from quietsky.io import atomic_write_bytes, atomic_write_csv, atomic_write_text
from quietsky.units import EARTH_RADIUS_M, M_TO_FT

if TYPE_CHECKING:
    from quietsky.viz.trajectory import Trajectory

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


# -- GeoTIFF ---------------------------------------------------------------------------------------

# GeoKey ids and codes (OGC GeoTIFF 1.1, annex of key and code values)
_USER_DEFINED = 32767
_GEO_DOUBLES, _GEO_ASCII = 34736, 34737


def _geokeys(projection: LocalProjection) -> tuple[list[int], list[float], str]:
    """GeoKeyDirectory, GeoDoubleParams and GeoAsciiParams of the local CRS."""
    shorts = {
        1024: 1,  # GTModelType: projected
        1025: 1,  # GTRasterType: pixel is area
        2048: _USER_DEFINED,  # GeographicType
        2050: _USER_DEFINED,  # GeogGeodeticDatum
        2051: 8901,  # GeogPrimeMeridian: Greenwich
        2054: 9102,  # GeogAngularUnits: degree
        2056: _USER_DEFINED,  # GeogEllipsoid
        3072: _USER_DEFINED,  # ProjectedCSType
        3074: _USER_DEFINED,  # Projection
        3075: 12,  # ProjCoordTrans: CT_AzimuthalEquidistant
        3076: 9001,  # ProjLinearUnits: metre
    }
    r = projection.radius_m
    doubles = {  # GeogSemiMajor/MinorAxis, ProjFalseEasting/Northing, ProjCenterLong/Lat
        2057: r,
        2058: r,
        3082: 0.0,
        3083: 0.0,
        3088: projection.lon0_deg,
        3089: projection.lat0_deg,
    }
    texts = {
        1026: "quietsky local CRS: " + crs_proj(projection),  # GTCitation
        2049: f"WGS84 latitudes and longitudes on a sphere of R = {r:.17g} m",  # GeogCitation
        3073: "quietsky local azimuthal equidistant",  # PCSCitation
    }
    entries, dvals, ascii_ = [], [], ""
    for key in sorted({**shorts, **doubles, **texts}):
        if key in shorts:
            entries.append((key, 0, 1, shorts[key]))
        elif key in doubles:
            entries.append((key, _GEO_DOUBLES, 1, len(dvals)))
            dvals.append(float(doubles[key]))
        else:
            text = texts[key].replace("|", "/") + "|"
            entries.append((key, _GEO_ASCII, len(text), len(ascii_)))
            ascii_ += text
    directory = [1, 1, 0, len(entries)] + [v for e in entries for v in e]  # GeoTIFF 1.0 keys
    return directory, dvals, ascii_


def geotiff_bytes(
    values: np.ndarray,
    x0_m: float,
    y0_m: float,
    cell_m: float,
    projection: LocalProjection,
    description: str = "",
    units: str = "",
    tags: dict | None = None,
) -> bytes:
    """A float32 GeoTIFF of ``values[ny, nx]`` whose [0, 0] is the receiver at (x0_m, y0_m),
    rows going north and columns east at ``cell_m`` spacing; each value fills the cell around
    its receiver."""
    tifffile = _require("tifffile", "writing a GeoTIFF")
    from xml.sax.saxutils import escape

    data = np.ascontiguousarray(np.asarray(values, dtype=np.float32)[::-1])
    ny = data.shape[0]
    west, north = x0_m - cell_m / 2, y0_m + (ny - 1) * cell_m + cell_m / 2
    directory, dvals, ascii_ = _geokeys(projection)
    items = [f'<Item name="{escape(k)}">{escape(str(v))}</Item>' for k, v in (tags or {}).items()]
    if description:
        items.append(
            f'<Item name="DESCRIPTION" sample="0" role="description">{escape(description)}</Item>'
        )
    if units:
        items.append(f'<Item name="UNITTYPE" sample="0" role="unittype">{escape(units)}</Item>')
    extratags = [
        (33550, "d", 3, (cell_m, cell_m, 0.0), False),  # ModelPixelScale
        (33922, "d", 6, (0.0, 0.0, 0.0, west, north, 0.0), False),  # ModelTiepoint
        (34735, "H", len(directory), directory, False),  # GeoKeyDirectory
        (_GEO_DOUBLES, "d", len(dvals), dvals, False),
        (_GEO_ASCII, "s", 0, ascii_, False),
        (42112, "s", 0, "<GDALMetadata>" + "".join(items) + "</GDALMetadata>", False),
    ]
    buf = io.BytesIO()
    tifffile.imwrite(
        buf,
        data,
        photometric="minisblack",
        description=description or None,
        software="quietsky",
        metadata=None,
        extratags=extratags,
    )
    return buf.getvalue()


def write_geotiff(path: str | Path, values: np.ndarray, x0_m, y0_m, cell_m, projection, **kw):
    """:func:`geotiff_bytes` written atomically to ``path``."""
    return atomic_write_bytes(path, geotiff_bytes(values, x0_m, y0_m, cell_m, projection, **kw))


# -- GeoJSON ---------------------------------------------------------------------------------------


def geojson_text(obj: dict) -> str:
    """Compact strict JSON (no NaN), as GeoJSON files are read by web maps."""
    return json.dumps(obj, separators=(",", ":"), allow_nan=False) + "\n"


def _lonlat(projection: LocalProjection, xy: np.ndarray) -> list:
    lat, lon = projection.to_latlon(xy[:, 0], xy[:, 1])
    return np.round(np.stack([lon, lat], axis=1), COORD_DECIMALS).tolist()


def _ring_area(ring: np.ndarray) -> float:
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.sum(x[:-1] * y[1:] - x[1:] * y[:-1]))


def contours_geojson(
    x_m: np.ndarray,
    y_m: np.ndarray,
    values: np.ndarray,
    projection: LocalProjection,
    levels_db,
    properties: dict | None = None,
) -> dict:
    """The areas where ``values[ny, nx]`` (over receivers ``x_m[nx]``, ``y_m[ny]``) exceed each
    level, as one MultiPolygon feature per level with ``level_db`` (and ``properties``)."""
    import contourpy  # matplotlib's contour engine, installed with it

    gen = contourpy.contour_generator(
        np.asarray(x_m, float),
        np.asarray(y_m, float),
        np.asarray(values, float),
        fill_type="OuterOffset",
    )
    features = []
    for level in levels_db:
        points, offsets = gen.filled(float(level), np.inf)
        polygons = []
        for pts, offs in zip(points, offsets):
            rings = []
            for k, (a, b) in enumerate(zip(offs[:-1], offs[1:])):
                ring = pts[a:b]
                if (_ring_area(ring) > 0) != (k == 0):  # RFC 7946: exterior anticlockwise
                    ring = ring[::-1]
                rings.append(_lonlat(projection, ring))
            polygons.append(rings)
        if polygons:
            features.append(
                {
                    "type": "Feature",
                    "geometry": {"type": "MultiPolygon", "coordinates": polygons},
                    "properties": {"level_db": float(level), **(properties or {})},
                }
            )
    return {"type": "FeatureCollection", "features": features}


# -- trajectories ----------------------------------------------------------------------------------

TRAJECTORY_FORMATS = ("csv", "geojson")
TRAJECTORY_COLUMNS = (
    "aircraft", "route", "time_s", "lat_deg", "lon_deg", "alt_m", "alt_ft", "layer",
    "layer_ft", "airborne",
)  # fmt: skip


def trajectory_projection(traj: Trajectory) -> LocalProjection:
    """The projection a trajectory's x/y are in (from its metadata)."""
    from quietsky.viz.trajectory import TrajectoryError

    p = traj.meta.get("projection")
    try:
        return LocalProjection(
            float(p["lat0_deg"]), float(p["lon0_deg"]), float(p.get("radius_m", EARTH_RADIUS_M))
        )
    except (TypeError, KeyError, ValueError):
        raise TrajectoryError("the trajectory's metadata lacks its projection centre") from None


def _samples(traj: Trajectory) -> dict[str, np.ndarray]:
    """Every recorded row, ordered by aircraft then time, with lat/lon."""
    order = np.lexsort((traj.step, traj.ac))
    lat, lon = trajectory_projection(traj).to_latlon(traj.x_m[order], traj.y_m[order])
    return {
        "ac": traj.ac[order],
        "time_s": traj.step[order] * traj.dt_s,
        "lat": lat,
        "lon": lon,
        "alt_m": traj.alt_m[order].astype(np.float64),
        "layer": traj.layer[order].astype(np.int64),
        "airborne": traj.airborne[order],
    }


def trajectory_rows(traj: Trajectory):
    """CSV rows (:data:`TRAJECTORY_COLUMNS`): every aircraft at every decision time it was
    present, waiting on the ground (``airborne`` 0) or flying; altitudes above ground."""
    s = _samples(traj)
    ids = traj.meta["aircraft"]
    routes = traj.meta.get("routes") or [""] * len(ids)
    layers_ft = traj.meta["layers_ft"]
    for k in range(s["ac"].size):
        a, lay = int(s["ac"][k]), int(s["layer"][k])
        yield {
            "aircraft": ids[a],
            "route": routes[a],
            "time_s": f"{s['time_s'][k]:g}",
            "lat_deg": f"{s['lat'][k]:.{COORD_DECIMALS}f}",
            "lon_deg": f"{s['lon'][k]:.{COORD_DECIMALS}f}",
            "alt_m": f"{s['alt_m'][k]:.1f}",
            "alt_ft": f"{s['alt_m'][k] * M_TO_FT:.1f}",
            "layer": lay,
            "layer_ft": f"{layers_ft[lay]:g}" if 0 <= lay < len(layers_ft) else "",
            "airborne": int(s["airborne"][k]),
        }


def trajectory_geojson(traj: Trajectory) -> dict:
    """One LineString per aircraft over its airborne samples ([lon, lat, alt_m], altitude
    above ground), with ``times_s`` and ``layers`` per coordinate in its properties."""
    s = _samples(traj)
    fly = s["airborne"]
    ids = traj.meta["aircraft"]
    routes = traj.meta.get("routes") or [""] * len(ids)
    deps = traj.meta.get("departure_s") or [None] * len(ids)
    features = []
    for a in np.unique(s["ac"][fly]):
        m = fly & (s["ac"] == a)
        coords = np.round(np.stack([s["lon"][m], s["lat"][m]], axis=1), COORD_DECIMALS)
        pos = [[lo, la, round(float(z), 1)] for (lo, la), z in zip(coords.tolist(), s["alt_m"][m])]
        geom = (
            {"type": "LineString", "coordinates": pos}
            if len(pos) > 1
            else {"type": "Point", "coordinates": pos[0]}
        )
        props = {
            "aircraft": ids[int(a)],
            "route": routes[int(a)],
            "scheduled_departure_s": deps[int(a)],
            "times_s": [float(t) for t in s["time_s"][m]],
            "layers": s["layer"][m].tolist(),
        }
        features.append({"type": "Feature", "geometry": geom, "properties": props})
    meta = {k: traj.meta.get(k) for k in ("scenario", "policy", "seed", "layers_ft")}
    return {
        "type": "FeatureCollection",
        "features": features,
        "quietsky": {**meta, "altitude": "metres above ground level"},
    }


def write_trajectory(traj: Trajectory, path: str | Path, fmt: str) -> Path:
    """Write ``traj`` as ``fmt`` (``csv`` or ``geojson``) to ``path``, atomically."""
    if fmt == "csv":
        return atomic_write_csv(path, trajectory_rows(traj), TRAJECTORY_COLUMNS)
    if fmt == "geojson":
        return atomic_write_text(path, geojson_text(trajectory_geojson(traj)))
    raise ValueError(f"unknown trajectory format {fmt!r}; one of {', '.join(TRAJECTORY_FORMATS)}")


def main() -> None:
    """``python -m quietsky.gis``: the projection's error over the built-in scenarios."""
    from quietsky.network import build_network
    from quietsky.scenario import load_scenario

    for name in ("south-austin", "lakeside"):
        e = projection_error(build_network(load_scenario(name)))
        print(
            f"{name}: {e['links']} links: max rel {e['links_max_rel']:+.4%} "
            f"({e['links_max_rel_link']}, {e['links_max_rel_geodesic_m']:.0f} m), max abs "
            f"{e['links_max_abs_m']:+.2f} m ({e['links_max_abs_link']}, "
            f"{e['links_max_abs_geodesic_m']:.0f} m); "
            f"{e['pairs']} point pairs: max rel {e['pairs_max_rel']:+.4%}, max abs "
            f"{e['pairs_max_abs_m']:.2f} m; vs its own sphere {e['sphere_max_rel']:.1e}; "
            f"scale N-S {e['north_scale']:.5f}, E-W {e['east_scale']:.5f}; "
            f"within {e['max_from_centre_m'] / 1e3:.1f} km of the centre"
        )


if __name__ == "__main__":
    main()

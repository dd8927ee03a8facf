"""GeoJSON noise contours and recorded tracks (RFC 7946, [lon, lat] in WGS84); tracks as CSV."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from quietsky.errors import TrajectoryError
from quietsky.geometry import LocalProjection
from quietsky.gis.crs import COORD_DECIMALS
from quietsky.io import atomic_write_csv, atomic_write_text
from quietsky.units import EARTH_RADIUS_M, M_TO_FT

if TYPE_CHECKING:
    from quietsky.viz.trajectory import Trajectory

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
        points, offsets = cast(
            "tuple[list[np.ndarray], list[np.ndarray]]", gen.filled(float(level), np.inf)
        )  # fill_type OuterOffset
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
    p: Any = traj.meta.get("projection")  # JSON; None or a bad value fail below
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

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

from quietsky.gis.crs import (
    COORD_DECIMALS,
    WGS84_A_M,
    WGS84_F,
    GisDependencyError,
    crs_metadata,
    crs_proj,
    crs_wkt,
    projection_error,
    radii_of_curvature_m,
)
from quietsky.gis.raster import geotiff_bytes, write_geotiff
from quietsky.gis.vector import (
    TRAJECTORY_COLUMNS,
    TRAJECTORY_FORMATS,
    contours_geojson,
    geojson_text,
    trajectory_geojson,
    trajectory_rows,
    write_trajectory,
)

__all__ = [
    "COORD_DECIMALS",
    "TRAJECTORY_COLUMNS",
    "TRAJECTORY_FORMATS",
    "WGS84_A_M",
    "WGS84_F",
    "GisDependencyError",
    "contours_geojson",
    "crs_metadata",
    "crs_proj",
    "crs_wkt",
    "geojson_text",
    "geotiff_bytes",
    "projection_error",
    "radii_of_curvature_m",
    "trajectory_geojson",
    "trajectory_rows",
    "write_geotiff",
    "write_trajectory",
]

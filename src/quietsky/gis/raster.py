"""Noise grids as GeoTIFF in the local CRS (GeoKeys written by hand; tifffile writes the file)."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from quietsky.geometry import LocalProjection
from quietsky.gis.crs import _require, crs_proj
from quietsky.io import atomic_write_bytes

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
    dvals: list[float]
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

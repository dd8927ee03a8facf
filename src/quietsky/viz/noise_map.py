"""Noise maps over the city from recorded episodes (``quietsky noise-map``).

A regular receiver grid (``grid_m`` spacing, in the scenario's local projection) covers the
network's bounding box plus a margin. Every aircraft flight is one flyover event for every
receiver: its single-event level is the NPD value at the slant distance of the flight's closest
approach (:func:`quietsky.noise.closest_approach`, :func:`quietsky.noise.event_levels_db`, the
centreline/side blending documented there), and a receiver's level is the one-hour equivalent
of the energy sum of its events (``- 10 log10 3600 s``).

Outputs: ``noise_map.png`` (heat map with corridors, labelled vertiports, colour bar in dB(A)),
``noise_grid.csv`` (lat, lon, x_m, y_m, leq_db per receiver, for GIS tools), ``noise_grid.tif``
(the grid as a GeoTIFF in the local CRS, one pixel per receiver), ``noise_contours.geojson``
(the areas above 40, 45, ... dB as WGS84 polygons), ``local_crs.wkt`` (the CRS of every x_m /
y_m and of the GeoTIFFs, :mod:`quietsky.gis`) and ``noise_map.json`` (grid definition,
projection with its CRS, summary: areas above 45, 50, 55 dB). ``--compare`` adds the same for
the second policy, the difference map (PNG and GeoTIFF) and an area table for both policies.
Without tifffile (the ``gis`` extra) the GeoTIFFs are skipped, and the summary says so.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from quietsky import gis, noise
from quietsky.errors import ConfigError, LimitError
from quietsky.io import atomic_write_csv, atomic_write_json, atomic_write_text
from quietsky.limits import MAX_NOISE_PAIRS
from quietsky.viz.trajectory import Trajectory

THRESHOLDS_DB = (45.0, 50.0, 55.0)
CONTOUR_STEP_DB = 5.0
CONTOUR_FROM_DB = 40.0


@dataclass
class NoiseGrid:
    x_m: np.ndarray  # [nx] receiver x
    y_m: np.ndarray  # [ny] receiver y
    leq_db: np.ndarray  # [ny, nx] one-hour equivalent level, dB(A)
    grid_m: float
    flights: int
    seconds: float  # compute time

    @property
    def cell_km2(self) -> float:
        return (self.grid_m / 1000.0) ** 2

    def area_above_km2(self, threshold_db: float) -> float:
        return float((self.leq_db > threshold_db).sum() * self.cell_km2)


def _bounds(net, margin_m: float) -> tuple[np.ndarray, np.ndarray]:
    pts = np.concatenate([net.vport_xy_m, net.link_start_xy_m, net.link_end_xy_m])
    return pts.min(axis=0) - margin_m, pts.max(axis=0) + margin_m


def grid_receivers(net, grid_m: float, margin_m: float = 2000.0) -> int:
    """Receivers of the grid at ``grid_m`` spacing (computed without building it)."""
    if not (np.isfinite(grid_m) and grid_m > 0):
        raise ConfigError(f"grid_m must be a finite number > 0, got {grid_m!r}")
    lo, hi = _bounds(net, margin_m)
    n = np.floor((hi - lo) / grid_m + 0.5) + 1
    return int(n[0] * n[1]) if np.all(n < 2**31) else 2**62


def check_grid_budget(net, grid_m: float, flights: int) -> int:
    """The receiver count, or a :class:`LimitError` when receivers x flights exceed
    :data:`quietsky.limits.MAX_NOISE_PAIRS` (each pair costs 16 bytes of results)."""
    n = grid_receivers(net, grid_m)
    if n * flights > MAX_NOISE_PAIRS:
        size = _bounds(net, 2000.0)
        area_m2 = float(np.prod(size[1] - size[0]))
        finest = float(np.sqrt(area_m2 * flights / MAX_NOISE_PAIRS))
        raise LimitError(
            f"--grid-m {grid_m:g}: {n:,} receivers x {flights} flights is more than the budget "
            f"of {MAX_NOISE_PAIRS:,} receiver-flight pairs; use --grid-m {np.ceil(finest):g} "
            "or coarser"
        )
    return n


def receiver_grid(net, grid_m: float, margin_m: float = 2000.0) -> tuple[np.ndarray, np.ndarray]:
    """The receiver coordinates ``(x_m [nx], y_m [ny])``, m, at ``grid_m`` spacing over the
    network's bounding box plus ``margin_m``."""
    lo, hi = _bounds(net, margin_m)
    return np.arange(lo[0], hi[0] + grid_m / 2, grid_m), np.arange(
        lo[1], hi[1] + grid_m / 2, grid_m
    )


def compute_grid(traj: Trajectory, net, grid_m: float = 100.0) -> NoiseGrid:
    """The hourly level, dB(A), at every receiver of the ``grid_m`` grid from the flights of
    ``traj`` (each airborne aircraft one flyover event); a :class:`LimitError` beyond the
    receiver-flight budget."""
    tracks = [traj.aircraft_track(k)[1] for k in np.unique(traj.ac[traj.airborne])]
    check_grid_budget(net, grid_m, max(1, len(tracks)))
    t0 = time.perf_counter()
    xs, ys = receiver_grid(net, grid_m)
    gx, gy = np.meshgrid(xs, ys)
    rec = np.stack([gx.ravel(), gy.ravel()], axis=1)
    tracks = [t for t in tracks if len(t)]
    a, b = noise.flight_segments(tracks)
    slant, elev = noise.closest_approach(rec, a, b)
    npd = net.scenario.npd
    centre = noise.npd_curve("L-centreline", npd)
    side = next((c for c in npd if c.condition == "L-side"), None)
    sel = noise.event_levels_db(slant, elev, centre, side)
    leq = noise.hourly_leq_db(sel, axis=1).reshape(gx.shape)
    return NoiseGrid(xs, ys, leq, grid_m, len(tracks), time.perf_counter() - t0)


def _draw_network(ax, net, labels: bool = True) -> None:
    import matplotlib.pyplot as plt

    for a, b in zip(net.link_start_xy_m, net.link_end_xy_m):
        ax.plot([a[0] / 1e3, b[0] / 1e3], [a[1] / 1e3, b[1] / 1e3], color="k", lw=0.6, alpha=0.7)
    for (x, y), r, v in zip(net.vport_xy_m, net.vport_radius_m, net.scenario.vertiports):
        ax.add_patch(plt.Circle((x / 1e3, y / 1e3), r / 1e3, fill=False, ec="k", lw=0.8))
        if labels:
            ax.annotate(
                v.id,
                (x / 1e3, y / 1e3),
                ha="center",
                va="center",
                fontsize=8,
                weight="bold",
                color="k",
                bbox={"boxstyle": "round,pad=0.15", "fc": "white", "alpha": 0.75, "lw": 0},
            )


def _plot(grid: NoiseGrid, net, title: str, path: Path, diff: bool = False, vmin=None, vmax=None):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 6.4), dpi=110)
    ext = (grid.x_m[0] / 1e3, grid.x_m[-1] / 1e3, grid.y_m[0] / 1e3, grid.y_m[-1] / 1e3)
    data = grid.leq_db
    if diff:
        lim = vmax if vmax is not None else float(np.nanmax(np.abs(data))) or 1.0
        im = ax.imshow(data, origin="lower", extent=ext, cmap="RdBu_r", vmin=-lim, vmax=lim)
        label = "level difference, dB(A)"
    else:
        lo = vmin if vmin is not None else 30.0
        hi = vmax if vmax is not None else float(np.ceil(np.nanmax(data)))
        im = ax.imshow(data, origin="lower", extent=ext, cmap="magma", vmin=lo, vmax=hi)
        label = "L_Aeq,1h, dB(A)"
    _draw_network(ax, net)
    cb = fig.colorbar(im, ax=ax, shrink=0.85)
    cb.set_label(label)
    ax.set_xlabel("east, km")
    ax.set_ylabel("north, km")
    ax.set_title(title, fontsize=10)
    ax.set_aspect("equal")
    fig.tight_layout()
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, format="png")
    plt.close(fig)
    tmp.replace(path)
    return path


def write_grid(grid: NoiseGrid, net, out: Path, stem: str = "noise_grid") -> Path:
    """``<stem>.csv`` in ``out``: lat, lon, x_m, y_m and leq_db of every receiver; returns its
    path."""
    gx, gy = np.meshgrid(grid.x_m, grid.y_m)
    lat, lon = net.projection.to_latlon(gx.ravel(), gy.ravel())
    rows = (
        {
            "lat_deg": f"{la:.6f}",
            "lon_deg": f"{lo:.6f}",
            "x_m": f"{x:.1f}",
            "y_m": f"{y:.1f}",
            "leq_db": f"{v:.2f}",
        }
        for la, lo, x, y, v in zip(lat, lon, gx.ravel(), gy.ravel(), grid.leq_db.ravel())
    )
    return atomic_write_csv(
        out / f"{stem}.csv", rows, ["lat_deg", "lon_deg", "x_m", "y_m", "leq_db"]
    )


def contour_levels_db(grid: NoiseGrid) -> list[float]:
    """Every :data:`CONTOUR_STEP_DB` from :data:`CONTOUR_FROM_DB` up to the grid's maximum."""
    top = float(np.max(grid.leq_db))
    return [float(v) for v in np.arange(CONTOUR_FROM_DB, top, CONTOUR_STEP_DB)]


def write_geotiff(grid: NoiseGrid, net, path: Path, what: str) -> Path | None:
    """The grid as a GeoTIFF in the local CRS; None (nothing written) without tifffile."""
    try:
        return gis.write_geotiff(
            path,
            grid.leq_db,
            float(grid.x_m[0]),
            float(grid.y_m[0]),
            grid.grid_m,
            net.projection,
            description=what,
            units="dB(A)",
            tags={"scenario": net.scenario.name, "grid_m": f"{grid.grid_m:g}"},
        )
    except gis.GisDependencyError:
        return None


def write_contours(grid: NoiseGrid, net, path: Path, label: str) -> Path:
    """The areas above each of :func:`contour_levels_db` as GeoJSON (WGS84 lon/lat)."""
    fc = gis.contours_geojson(
        grid.x_m,
        grid.y_m,
        grid.leq_db,
        net.projection,
        contour_levels_db(grid),
        {"policy": label, "metric": "L_Aeq,1h above level_db, dB(A)"},
    )
    return atomic_write_text(path, gis.geojson_text(fc))


def write_gis(grid: NoiseGrid, net, out: Path, label: str, suffix: str = "") -> list[Path]:
    """GeoTIFF and contours of one map (``suffix``: "" or "_compare"); the files written."""
    tif = write_geotiff(grid, net, out / f"noise_grid{suffix}.tif", f"L_Aeq,1h dB(A), {label}")
    geo = write_contours(grid, net, out / f"noise_contours{suffix}.geojson", label)
    return [p for p in (tif, geo) if p is not None]


def grid_summary(grid: NoiseGrid, net, label: str) -> dict:
    """The ``noise_map.json`` entry of ``grid``: its definition and CRS, flights, maximum level (dB)
    and the areas above :data:`THRESHOLDS_DB` (km²)."""
    return {
        "policy": label,
        "grid_m": grid.grid_m,
        "receivers": int(grid.leq_db.size),
        "flights": grid.flights,
        "max_db": float(np.max(grid.leq_db)),
        "area_above_km2": {f"{t:g}": grid.area_above_km2(t) for t in THRESHOLDS_DB},
        "projection": {
            "type": "azimuthal equidistant (sphere, R = 6371 km)",
            **gis.crs_metadata(net.projection),
        },
        "x0_m": float(grid.x_m[0]),
        "y0_m": float(grid.y_m[0]),
        "nx": int(grid.x_m.size),
        "ny": int(grid.y_m.size),
        "compute_s": grid.seconds,
    }


def noise_map(
    traj: Trajectory,
    net,
    out_dir: str | Path,
    grid_m: float = 100.0,
    compare: Trajectory | None = None,
) -> dict:
    """Compute the noise map of ``traj`` (and of ``compare``, with the difference) and write the
    files of the module doc into ``out_dir``; returns the summary written to ``noise_map.json``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    grid = compute_grid(traj, net, grid_m)
    label = traj.meta["policy"]
    hi = float(np.ceil(np.max(grid.leq_db)))
    summary: dict[str, Any] = {"map": grid_summary(grid, net, label)}
    other = None
    if compare is not None:
        other = compute_grid(compare, net, grid_m)
        hi = max(hi, float(np.ceil(np.max(other.leq_db))))
        summary["compare"] = grid_summary(other, net, compare.meta["policy"])
    _plot(
        grid,
        net,
        f"{net.scenario.name}: hourly noise level, {label} "
        f"(seed {traj.meta['seed']}, {grid.flights} flights, {grid_m:g} m grid)",
        out / "noise_map.png",
        vmax=hi,
    )
    write_grid(grid, net, out)
    written = [atomic_write_text(out / "local_crs.wkt", gis.crs_wkt(net.projection) + "\n")]
    written += write_gis(grid, net, out, label)
    if other is not None:
        assert compare is not None  # other is its grid
        olabel = compare.meta["policy"]
        _plot(
            other,
            net,
            f"{net.scenario.name}: hourly noise level, {olabel} "
            f"(seed {compare.meta['seed']}, {other.flights} flights)",
            out / "noise_map_compare.png",
            vmax=hi,
        )
        write_grid(other, net, out, "noise_grid_compare")
        written += write_gis(other, net, out, olabel, "_compare")
        diff = NoiseGrid(grid.x_m, grid.y_m, other.leq_db - grid.leq_db, grid_m, 0, 0.0)
        what = f"L_Aeq,1h difference, {olabel} minus {label}, dB"
        tif = write_geotiff(diff, net, out / "noise_grid_difference.tif", what)
        written += [tif] if tif is not None else []
        _plot(
            diff,
            net,
            f"{net.scenario.name}: {olabel} minus {label}, hourly level "
            "(red: louder with the second)",
            out / "noise_map_difference.png",
            diff=True,
        )
        lines = [
            "| threshold | " + f"{label} km² | {olabel} km² | difference km² |",
            "|---:|---:|---:|---:|",
        ]
        for t in THRESHOLDS_DB:
            a, b = grid.area_above_km2(t), other.area_above_km2(t)
            lines.append(f"| > {t:g} dB(A) | {a:.2f} | {b:.2f} | {b - a:+.2f} |")
        table = "\n".join(lines)
        atomic_write_text(out / "areas.md", table + "\n")
        summary["areas_table"] = table
    if not any(p.suffix == ".tif" for p in written):
        summary["geotiff_skipped"] = (
            "GeoTIFF not written: needs tifffile (pip install 'quietsky[gis]')"
        )
    summary["gis_files"] = [p.name for p in written]
    atomic_write_json(out / "noise_map.json", summary)
    return summary

"""Semantic checks of a scenario file: geometry and meaning, after the syntax and type checks.

:func:`check_semantics` runs on the rows :mod:`quietsky.scenario.loader` has already parsed and
type-checked, so every problem keeps the row's location (``[network] links[3] ('AABB'), line
21``). It raises a :class:`~quietsky.scenario.loader.ScenarioError` for what cannot be a working
scenario and returns :class:`ScenarioWarning` s for what is legal but suspicious.

Errors
    * a vertiport or link waypoint more than ``MAX_NETWORK_RADIUS_KM`` (great circle) from the
      network centre, the median of the vertiports' latitudes and longitudes; the message says
      when swapping the row's latitude and longitude would bring it in range;
    * a link shorter than ``MIN_LINK_LENGTH_M`` (start and end waypoints the same);
    * a link whose start waypoint lies outside its ``from`` vertiport's zone, or whose end
      waypoint lies outside its ``to`` vertiport's zone, by more than ``LINK_END_TOLERANCE_M``;
    * consecutive layers closer than ``MIN_LAYER_SPACING_M``;
    * ``los_distance_m``, ``ground_hold_distance_m`` or ``goal_distance_m`` not less than
      ``communication_distance_m``;
    * a route with no departures (explicit schedule);
    * an ``[noise] npd`` row naming an unknown operating condition.

Warnings
    * the two directions of a corridor (links A->B and B->A) closer than ``los_distance_m``
      anywhere: aircraft on reverse lanes at one layer pass within the LOS distance;
    * consecutive layers not more than ``los_distance_m`` apart;
    * overlapping vertiport zones (centres closer than the sum of the radii);
    * an ambient level outside [30, 80] dB(A).

Every check is linear in the number of rows (zone overlaps use a grid of cells), so validation
stays linear in the file's size.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from quietsky.geometry import LocalProjection
from quietsky.limits import (
    LINK_END_TOLERANCE_M,
    MAX_NETWORK_RADIUS_KM,
    MIN_LAYER_SPACING_M,
    MIN_LINK_LENGTH_M,
)
from quietsky.npd import BUILTIN_NPD, NPD_CONDITIONS
from quietsky.scenario.coords import (
    LINK_POINTS,
    VERTIPORT_POINTS,
    _swap_fits,
    haversine_m,
    network_centre,
    segment_distance_m,
)
from quietsky.units import FT_TO_M

if TYPE_CHECKING:  # the loader imports this module
    from quietsky.scenario.model import Route
    from quietsky.scenario.reader import _Reader

PLAUSIBLE_AMBIENT_DB = (30.0, 80.0)  # outside: a warning (urban ambient levels, dB(A))
MAX_WARNINGS_PER_KIND = 50  # more of one kind are summed up in one last warning

Rows = Sequence[tuple[str, Mapping[str, Any]]]  # (where, row) as the loader's _Reader.rows gives


@dataclass(frozen=True)
class ScenarioWarning:
    """Legal but suspicious input: the file, the row (with its line) and what looks wrong."""

    file: str
    where: str
    message: str
    kind: str = ""  # "reverse-lanes", "layer-spacing", "zone-overlap" or "ambient"

    def __str__(self) -> str:
        return (
            f"{self.file}: {self.where}: {self.message}"
            if self.where
            else f"{self.file}: {self.message}"
        )


# ---------------------------------------------------------------------------------------------
# Geometry helpers
# ---------------------------------------------------------------------------------------------


# ---------------------------------------------------------------------------------------------
# After the type checks
# ---------------------------------------------------------------------------------------------


class _Warnings:
    """Collects warnings: the first ``MAX_WARNINGS_PER_KIND`` of each kind, then one line
    saying there are more (the search for that kind stops there, so a file with millions of
    overlapping zones is not searched pair by pair)."""

    def __init__(self, file: str) -> None:
        self.file = file
        self.items: list[ScenarioWarning] = []
        self.counts: dict[str, int] = defaultdict(int)

    def done(self, kind: str) -> bool:
        """True once the line saying there are more of ``kind`` is written: stop searching."""
        return self.counts[kind] > MAX_WARNINGS_PER_KIND

    def add(self, kind: str, where: str, message: str) -> None:
        if self.counts[kind] >= MAX_WARNINGS_PER_KIND:
            if not self.done(kind):
                self.items.append(
                    ScenarioWarning(
                        self.file,
                        "",
                        f"more {kind} warnings like the ones above, not listed (only the "
                        f"first {MAX_WARNINGS_PER_KIND} of each kind are)",
                        kind,
                    )
                )
                self.counts[kind] += 1
            return
        self.counts[kind] += 1
        self.items.append(ScenarioWarning(self.file, where, message, kind))


def check_semantics(
    r: _Reader,
    *,
    sep: Mapping[str, float],
    layers_ft: Sequence[float],
    vrows: Rows,
    lrows: Rows,
    rrows: Rows,
    routes: Sequence[Route],
    nrows: Rows,
) -> list[ScenarioWarning]:
    """Raise a ScenarioError for the first semantic error; return the warnings."""
    w = _Warnings(r.file)
    _check_separation(r, sep)
    _check_layers(r, w, layers_ft, sep["los_distance_m"])
    centre = network_centre([(d["lat_deg"], d["lon_deg"]) for _, d in vrows])
    _check_radius(r, centre, vrows, VERTIPORT_POINTS)
    _check_radius(r, centre, lrows, LINK_POINTS)
    _check_links(r, vrows, lrows)
    _check_routes(r, rrows, routes)
    _check_npd(r, nrows)
    proj = LocalProjection(*centre)
    _warn_zone_overlaps(w, proj, vrows)
    _warn_reverse_lanes(w, proj, lrows, sep["los_distance_m"])
    _warn_ambient(w, vrows, "vertiport")
    _warn_ambient(w, lrows, "link")
    return w.items


def _check_separation(r: _Reader, sep: Mapping[str, float]) -> None:
    comm = sep["communication_distance_m"]
    for key in ("los_distance_m", "ground_hold_distance_m", "goal_distance_m"):
        if sep[key] >= comm:
            raise r.fail(
                "[separation]",
                f"key {key!r}: {sep[key]:g} m is not less than communication_distance_m = "
                f"{comm:g} m; expected {key} < communication_distance_m (an aircraft must see "
                "the traffic that this distance is about)",
            )


def _check_layers(r: _Reader, w: _Warnings, layers_ft: Sequence[float], los_m: float) -> None:
    gap_ft, i = min((b - a, i) for i, (a, b) in enumerate(zip(layers_ft, layers_ft[1:])))
    lo, hi = layers_ft[i], layers_ft[i + 1]
    gap_m = gap_ft * FT_TO_M
    if gap_m < MIN_LAYER_SPACING_M:
        raise r.fail(
            "[layers]",
            f"key 'altitudes_ft': layers {lo:g} ft and {hi:g} ft are {gap_ft:g} ft "
            f"({gap_m:.1f} m) apart; expected consecutive layers at least "
            f"{MIN_LAYER_SPACING_M:g} m (about {MIN_LAYER_SPACING_M / FT_TO_M:.0f} ft) apart "
            "(MIN_LAYER_SPACING_M)",
        )
    if gap_m <= los_m:
        w.add(
            "layer-spacing",
            "[layers]",
            f"key 'altitudes_ft': layers {lo:g} ft and {hi:g} ft are {gap_m:.1f} m apart, not "
            f"more than los_distance_m = {los_m:g} m: aircraft at one place on adjacent layers "
            "are in loss of separation",
        )


def _check_radius(
    r: _Reader, centre: tuple[float, float], rows: Rows, pairs: Sequence[tuple[str, str]]
) -> None:
    limit_m = MAX_NETWORK_RADIUS_KM * 1000.0
    for where, d in rows:
        for lat_key, lon_key in pairs:
            lat, lon = d[lat_key], d[lon_key]
            dist = haversine_m(lat, lon, *centre)
            if dist <= limit_m:
                continue
            hint = (
                "; latitude and longitude look swapped"
                f" ({lat_key} = {lon:g}, {lon_key} = {lat:g} is within range)"
                if _swap_fits(lat, lon, centre)
                else ""
            )
            raise r.fail(
                where,
                f"keys {lat_key!r}/{lon_key!r}: ({lat:g}, {lon:g}) is {dist / 1000:,.0f} km from "
                f"the network centre ({centre[0]:.4f}, {centre[1]:.4f}: the median of the "
                f"vertiports' coordinates); expected at most {MAX_NETWORK_RADIUS_KM:g} km "
                f"(MAX_NETWORK_RADIUS_KM){hint}",
            )


def _check_links(r: _Reader, vrows: Rows, lrows: Rows) -> None:
    vport = {d["id"]: d for _, d in vrows}
    for where, d in lrows:
        length = haversine_m(
            d["start_lat_deg"], d["start_lon_deg"], d["end_lat_deg"], d["end_lon_deg"]
        )
        if length < MIN_LINK_LENGTH_M:
            raise r.fail(
                where,
                f"keys 'start_lat_deg'/'start_lon_deg'/'end_lat_deg'/'end_lon_deg': the link is "
                f"{length:.2f} m long; expected its start and end waypoints at least "
                f"{MIN_LINK_LENGTH_M:g} m apart (MIN_LINK_LENGTH_M)",
            )
        for end, vkey in (("start", "from"), ("end", "to")):
            v = vport[d[vkey]]
            dist = haversine_m(v["lat_deg"], v["lon_deg"], d[f"{end}_lat_deg"], d[f"{end}_lon_deg"])
            limit = v["zone_radius_m"] + LINK_END_TOLERANCE_M
            if dist > limit:
                raise r.fail(
                    where,
                    f"keys '{end}_lat_deg'/'{end}_lon_deg': the {end} waypoint is {dist:,.0f} m "
                    f"from the centre of its {vkey!r} vertiport {v['id']!r}; expected it within "
                    f"that vertiport's zone: at most zone_radius_m + {LINK_END_TOLERANCE_M:,.0f} "
                    f"m = {limit:,.0f} m (LINK_END_TOLERANCE_M = {LINK_END_TOLERANCE_M:,.0f} m)",
                )


def _check_routes(r: _Reader, rrows: Rows, routes: Sequence[Route]) -> None:
    for (where, _), route in zip(rrows, routes):
        if route.demand < 1:
            raise r.fail(
                where,
                f"route {route.od!r} has no departures; expected at least one in [schedule] "
                "departures (or remove the route)",
            )


def _check_npd(r: _Reader, nrows: Rows) -> None:

    known = tuple(dict.fromkeys((*BUILTIN_NPD, *NPD_CONDITIONS)))
    for where, d in nrows:
        if d["condition"] not in known:
            raise r.fail(
                where,
                f"key 'condition': unknown NPD condition {d['condition']!r}; expected one of "
                f"{', '.join(known)} (built-in coefficients: {', '.join(BUILTIN_NPD)})",
            )


def _warn_zone_overlaps(w: _Warnings, proj: LocalProjection, vrows: Rows) -> None:
    if len(vrows) < 2:
        return
    xa, ya = proj.to_xy(
        np.array([d["lat_deg"] for _, d in vrows]), np.array([d["lon_deg"] for _, d in vrows])
    )
    x, y = xa.tolist(), ya.tolist()
    radius = [d["zone_radius_m"] for _, d in vrows]
    # projected distances are within 0.3 % of great-circle ones out to 500 km: with cells of
    # 1.01 x the largest radius, any two overlapping zones are at most 2 cells apart
    margin = 1.01
    cell = margin * max(radius)
    grid: dict[tuple[int, int], list[int]] = defaultdict(list)
    for j, (where, dj) in enumerate(vrows):
        if w.done("zone-overlap"):
            return
        cx, cy = math.floor(x[j] / cell), math.floor(y[j] / cell)
        for gx in range(cx - 2, cx + 3):
            for gy in range(cy - 2, cy + 3):
                for i in grid.get((gx, gy), ()):
                    reach = radius[i] + radius[j]
                    if math.hypot(x[i] - x[j], y[i] - y[j]) >= margin * reach:
                        continue
                    di = vrows[i][1]
                    dist = haversine_m(di["lat_deg"], di["lon_deg"], dj["lat_deg"], dj["lon_deg"])
                    if dist < reach:
                        w.add(
                            "zone-overlap",
                            where,
                            f"key 'zone_radius_m': the zone of {dj['id']!r} "
                            f"({dj['zone_radius_m']:,.0f} m) overlaps the zone of vertiport "
                            f"{di['id']!r} ({di['zone_radius_m']:,.0f} m, {vrows[i][0]}): the "
                            f"centres are {dist:,.0f} m apart, less than the sum of the radii",
                        )
        grid[(cx, cy)].append(j)


def _warn_reverse_lanes(w: _Warnings, proj: LocalProjection, lrows: Rows, los_m: float) -> None:
    sx, sy = proj.to_xy(
        np.array([d["start_lat_deg"] for _, d in lrows]),
        np.array([d["start_lon_deg"] for _, d in lrows]),
    )
    ex, ey = proj.to_xy(
        np.array([d["end_lat_deg"] for _, d in lrows]),
        np.array([d["end_lon_deg"] for _, d in lrows]),
    )
    seen: dict[tuple[str, str], list[int]] = defaultdict(list)
    for j, (where, dj) in enumerate(lrows):
        if w.done("reverse-lanes"):
            return
        for i in seen.get((dj["to"], dj["from"]), ()):
            gap = segment_distance_m((sx[j], sy[j]), (ex[j], ey[j]), (sx[i], sy[i]), (ex[i], ey[i]))
            if gap < los_m:
                w.add(
                    "reverse-lanes",
                    where,
                    f"link {dj['id']!r} comes within {gap:,.0f} m of its reverse link "
                    f"{lrows[i][1]['id']!r} ({lrows[i][0]}), less than los_distance_m = "
                    f"{los_m:g} m: aircraft on reverse lanes at one layer pass within d_LOS",
                )
        seen[(dj["from"], dj["to"])].append(j)


def _warn_ambient(w: _Warnings, rows: Rows, what: str) -> None:
    lo, hi = PLAUSIBLE_AMBIENT_DB
    for where, d in rows:
        v = d["ambient_db"]
        if not lo <= v <= hi:
            w.add(
                "ambient",
                where,
                f"key 'ambient_db': {v:g} dB(A) is outside [{lo:g}, {hi:g}] dB(A), the range "
                f"of plausible ambient levels for a {what}",
            )

"""Scenario -> static arrays, computed once per scenario.

Everything the simulator needs that does not change during an episode lives here: projected
vertiport and link geometry, each route's waypoint polyline as a table of legs, the noise zones
and which zone an aircraft is over at every point of every route, the reference intruder filter's
"can the remaining paths intersect" table, and the schedule as arrays.

Conventions
-----------
* Zones: ids ``0 .. V-1`` are vertiport circles, ``V .. V+L-1`` are link corridors.
* A route with links L1..Ln flies the waypoints L1.start, L1.end, L2.start, ..., Ln.end, so it
  has ``2n - 1`` legs: link legs and, between them, short connector legs (``leg_link == -1``)
  that cross each intermediate vertiport zone.
* Positions along a route are arc lengths ``s_m`` from the first waypoint. Lookups over all
  routes at once use a global key ``route * route_key_spacing_m + s_m``, so one
  ``np.searchsorted`` serves every aircraft whatever its route.
* Aircraft fly fly-by waypoints with bank-limited turns (:mod:`quietsky.sim.lateral`), so they
  leave the polyline near corners. Their *progress* along the route is defined from where they
  are and which waypoint is active (the end of their active leg ``g``), as the spec defines
  the remaining route (2.5): ``remaining = |position - end of g| + leg_rest_m[g]`` and
  ``s = route length - remaining`` (:meth:`Network.progress`). Zone tables, the goal test and
  every "remaining route" quantity read that progress.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from quietsky.geometry import LocalProjection
from quietsky.network.tables import fly_by_tables, path_tables, route_legs, zone_tables
from quietsky.scenario import Scenario, builtin_scenarios, load_scenario
from quietsky.segments import unique_segments
from quietsky.units import FT_TO_M, KT_TO_MPS


@dataclass(frozen=True, eq=False)
class Network:
    scenario: Scenario
    projection: LocalProjection
    # vertiports [V]
    vport_xy_m: np.ndarray  # [V, 2] m
    vport_radius_m: np.ndarray  # [V] m
    # links [L]
    link_start_xy_m: np.ndarray  # [L, 2] m
    link_end_xy_m: np.ndarray  # [L, 2] m
    link_reverse: np.ndarray  # [L] int, index of the opposite-direction link or -1
    # zones [Z = V + L]
    zone_ambient_db: np.ndarray  # [Z] dB(A)
    zone_names: tuple[str, ...]
    # layers
    layers_m: np.ndarray  # [NL] m
    # legs [G] (global table; route r owns legs route_leg_first[r] .. + route_n_legs[r] - 1)
    leg_start_xy_m: np.ndarray  # [G, 2] m
    leg_end_xy_m: np.ndarray  # [G, 2] m
    leg_dir: np.ndarray  # [G, 2] unit vector (zero for a zero-length leg)
    leg_len_m: np.ndarray  # [G] m
    leg_s0_m: np.ndarray  # [G] arc length of the leg start along its route, m
    leg_link: np.ndarray  # [G] int link index, -1 for a connector leg
    leg_route: np.ndarray  # [G] int
    leg_key_m: np.ndarray  # [G] global key of the leg start (ascending)
    route_leg_first: np.ndarray  # [R] int
    route_n_legs: np.ndarray  # [R] int
    route_length_m: np.ndarray  # [R] m
    route_key_spacing_m: float
    # zone membership along routes [B] (intervals start at zb_key_m, ascending)
    zb_key_m: np.ndarray  # [B] global key where the interval starts
    zb_vport: np.ndarray  # [B] int vertiport zone the point is inside, -1 if none
    zb_zone: np.ndarray  # [B] int zone actually occupied (clean protocol)
    zb_link_paper: np.ndarray  # [B] int "current link" of the reference traffic manager, -1 if none
    # distinct segments (quietsky.segments) and the reference intruder filter's tables
    leg_seg: np.ndarray  # [G] int, the distinct segment each leg flies
    leg_last: np.ndarray  # [G] int, the last leg of the leg's route
    seg_start_xy_m: np.ndarray  # [U, 2]
    seg_end_xy_m: np.ndarray  # [U, 2]
    route_segs: np.ndarray  # [R, Kmax] int, segments of each route's legs, -1 padded
    suffix_hits: np.ndarray  # [G + 1, W] uint64: segments hit by legs g..end of its route
    route_legs_xy_m: np.ndarray  # [R, Kmax, 2, 2] leg endpoints, padded with NaN
    # fly-by navigation: the active waypoint of leg g is its end, leg_end_xy_m[g]
    leg_next: np.ndarray  # [G] int, the next leg of non-zero length on the route, -1 if none
    leg_turn_rad: np.ndarray  # [G] heading change at the end of leg g (0 when none follows)
    leg_rest_m: np.ndarray  # [G] m, route length after the end of leg g
    leg_s1_m: np.ndarray  # [G] m, progress at the end of leg g (route length - rest)
    # schedule [N] (aircraft sorted by departure time, then index)
    ac_ids: tuple[str, ...]
    ac_route: np.ndarray  # [N] int
    ac_dep_time_s: np.ndarray  # [N] s

    # -- convenience -------------------------------------------------------------------------
    @property
    def num_vertiports(self) -> int:
        return len(self.vport_radius_m)

    @property
    def num_links(self) -> int:
        return len(self.link_reverse)

    @property
    def num_zones(self) -> int:
        return len(self.zone_ambient_db)

    @property
    def num_routes(self) -> int:
        return len(self.route_length_m)

    @property
    def num_aircraft(self) -> int:
        return len(self.ac_route)

    @property
    def num_layers(self) -> int:
        return len(self.layers_m)

    @cached_property
    def max_legs(self) -> int:
        return int(self.route_n_legs.max())

    @cached_property
    def expected_airborne(self) -> float:
        """Rough mean number of aircraft airborne at once: scheduled flight time at cruise
        speed over the span from the first departure to the mean arrival (sizes work, e.g.
        the ``auto`` inference threads; not a result)."""
        if not self.num_aircraft:
            return 0.0
        flight_s = self.route_length_m[self.ac_route] / (
            self.scenario.performance.cruise_cas_kt * KT_TO_MPS
        )
        span_s = float(np.ptp(self.ac_dep_time_s)) + float(flight_s.mean())
        return float(flight_s.sum() / max(span_s, 1.0))

    def route_key(self, route: np.ndarray, s_m: np.ndarray) -> np.ndarray:
        return route * self.route_key_spacing_m + s_m

    def locate(self, route: np.ndarray, s_m: np.ndarray):
        """Global leg index and (x, y) in metres for aircraft at arc length ``s_m`` on ``route``."""
        key = self.route_key(route, s_m)
        leg = np.searchsorted(self.leg_key_m, key, side="right") - 1
        along = s_m - self.leg_s0_m[leg]
        x = self.leg_start_xy_m[leg, 0] + along * self.leg_dir[leg, 0]
        y = self.leg_start_xy_m[leg, 1] + along * self.leg_dir[leg, 1]
        return leg, x, y

    def progress(
        self, route: np.ndarray, leg: np.ndarray, x_m: np.ndarray, y_m: np.ndarray
    ) -> np.ndarray:
        """Arc-length progress (m) of aircraft at (x, y) whose active leg is ``leg``:
        route length minus the remaining route through the active waypoint (>= 0)."""
        end = self.leg_end_xy_m[leg]
        d = np.hypot(end[..., 0] - x_m, end[..., 1] - y_m)
        return np.maximum(self.route_length_m[route] - self.leg_rest_m[leg] - d, 0.0)

    def zone_interval(self, route: np.ndarray, s_m: np.ndarray) -> np.ndarray:
        """Index into the ``zb_*`` tables for aircraft at ``s_m`` along ``route``."""
        return np.searchsorted(self.zb_key_m, self.route_key(route, s_m), side="right") - 1


def build_network(scenario: Scenario) -> Network:
    """Compute every static table for ``scenario`` (pure; milliseconds for South Austin)."""
    sc = scenario
    lats = [v.lat_deg for v in sc.vertiports]
    lons = [v.lon_deg for v in sc.vertiports]
    proj = LocalProjection(0.5 * (min(lats) + max(lats)), 0.5 * (min(lons) + max(lons)))

    vx, vy = proj.to_xy(lats, lons)
    vport_xy = np.stack([vx, vy], axis=1)
    radius = np.array([v.zone_radius_m for v in sc.vertiports])
    sx, sy = proj.to_xy(
        [lk.start_lat_deg for lk in sc.links], [lk.start_lon_deg for lk in sc.links]
    )
    ex, ey = proj.to_xy([lk.end_lat_deg for lk in sc.links], [lk.end_lon_deg for lk in sc.links])
    link_start = np.stack([sx, sy], axis=1)
    link_end = np.stack([ex, ey], axis=1)
    pair = {(lk.from_id, lk.to_id): i for i, lk in enumerate(sc.links)}
    reverse = np.array([pair.get((lk.to_id, lk.from_id), -1) for lk in sc.links], dtype=np.int64)
    zone_ambient = np.array(
        [v.ambient_db for v in sc.vertiports] + [lk.ambient_db for lk in sc.links]
    )
    zone_names = tuple(v.id for v in sc.vertiports) + tuple(lk.id for lk in sc.links)

    legs = route_legs(sc, link_start, link_end)
    spacing = float(10.0 ** np.ceil(np.log10(legs["route_length"].max() + 1.0)) * 10.0)
    leg_key = legs["leg_route"] * spacing + legs["leg_s0"]
    # the distinct segments routes are made of: every pairwise table is built over them
    legs["seg"], legs["seg_start"], legs["seg_end"] = unique_segments(
        legs["leg_start"], legs["leg_end"]
    )
    zb = zone_tables(sc, legs, vport_xy, radius, spacing)
    paths = path_tables(legs)

    index = sc.route_index
    return Network(
        scenario=sc,
        projection=proj,
        vport_xy_m=vport_xy,
        vport_radius_m=radius,
        link_start_xy_m=link_start,
        link_end_xy_m=link_end,
        link_reverse=reverse,
        zone_ambient_db=zone_ambient,
        zone_names=zone_names,
        layers_m=np.array(sc.layers_ft) * FT_TO_M,
        leg_start_xy_m=legs["leg_start"],
        leg_end_xy_m=legs["leg_end"],
        leg_dir=legs["leg_dir"],
        leg_len_m=legs["leg_len"],
        leg_s0_m=legs["leg_s0"],
        leg_link=legs["leg_link"],
        leg_route=legs["leg_route"],
        leg_key_m=leg_key,
        route_leg_first=legs["route_first"],
        route_n_legs=legs["route_n"],
        route_length_m=legs["route_length"],
        route_key_spacing_m=spacing,
        zb_key_m=zb["key"],
        zb_vport=zb["vport"],
        zb_zone=zb["zone"],
        zb_link_paper=zb["link_paper"],
        **paths,
        **fly_by_tables(legs),
        ac_ids=tuple(d.id for d in sc.departures),
        ac_route=np.array([index[d.route] for d in sc.departures], dtype=np.int64),
        ac_dep_time_s=np.array([d.time_s for d in sc.departures], dtype=np.float64),
    )


_NETWORKS: dict[tuple, Network] = {}
_NETWORKS_KEPT = 8


def load_network(ref: str | Path) -> Network:
    """The network of a built-in scenario name or a scenario file path, built once per process
    and reused (a file is re-read when its size or modification time changes). Treat it as
    read-only: it is shared by every caller."""
    s = str(ref)
    p = Path(s)
    key: tuple = (s,)
    if s not in builtin_scenarios() and p.is_file():
        st = p.stat()
        key = (str(p.resolve()), st.st_mtime_ns, st.st_size)
    net = _NETWORKS.get(key)
    if net is None:
        net = build_network(load_scenario(s))
        if len(_NETWORKS) >= _NETWORKS_KEPT:
            _NETWORKS.pop(next(iter(_NETWORKS)))
        _NETWORKS[key] = net
    return net

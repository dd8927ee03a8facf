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

import numpy as np

from quietsky.geometry import LocalProjection, segment_circle_crossings
from quietsky.scenario import Scenario
from quietsky.segments import (
    hit_bits,
    route_segments,
    segment_pairs,
    suffix_hits,
    unique_segments,
)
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

    legs = _route_legs(sc, link_start, link_end)
    spacing = float(10.0 ** np.ceil(np.log10(legs["route_length"].max() + 1.0)) * 10.0)
    leg_key = legs["leg_route"] * spacing + legs["leg_s0"]
    # the distinct segments routes are made of: every pairwise table is built over them
    legs["seg"], legs["seg_start"], legs["seg_end"] = unique_segments(
        legs["leg_start"], legs["leg_end"]
    )
    zb = _zone_tables(sc, legs, vport_xy, radius, spacing)
    paths = _path_tables(legs)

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
        **_fly_by_tables(legs),
        ac_ids=tuple(d.id for d in sc.departures),
        ac_route=np.array([index[d.route] for d in sc.departures], dtype=np.int64),
        ac_dep_time_s=np.array([d.time_s for d in sc.departures], dtype=np.float64),
    )


def _route_legs(sc: Scenario, link_start: np.ndarray, link_end: np.ndarray) -> dict:
    li = sc.link_index
    starts, ends, link_of, route_of, s0s, first, count, total = [], [], [], [], [], [], [], []
    for r, route in enumerate(sc.routes):
        pts, kinds = [], []
        for k, lid in enumerate(route.links):
            j = li[lid]
            if k:
                kinds.append(-1)  # connector from the previous link's end to this link's start
            pts += [link_start[j], link_end[j]]
            kinds.append(j)
        first.append(len(starts))
        s = 0.0
        for a, b, kind in zip(pts[:-1], pts[1:], kinds):
            starts.append(a)
            ends.append(b)
            link_of.append(kind)
            route_of.append(r)
            s0s.append(s)
            s += float(np.hypot(*(b - a)))
        count.append(len(kinds))
        total.append(s)
    leg_start, leg_end = np.array(starts), np.array(ends)
    leg_len = np.hypot(*(leg_end - leg_start).T)
    with np.errstate(invalid="ignore", divide="ignore"):
        leg_dir = np.where(leg_len[:, None] > 0, (leg_end - leg_start) / leg_len[:, None], 0.0)
    return {
        "leg_start": leg_start,
        "leg_end": leg_end,
        "leg_len": leg_len,
        "leg_dir": leg_dir,
        "leg_link": np.array(link_of, dtype=np.int64),
        "leg_route": np.array(route_of, dtype=np.int64),
        "leg_s0": np.array(s0s),
        "route_first": np.array(first, dtype=np.int64),
        "route_n": np.array(count, dtype=np.int64),
        "route_length": np.array(total),
    }


def _fly_by_tables(legs: dict) -> dict:
    """Per leg: the next leg to fly (zero-length legs skipped), the heading change at the leg's
    end waypoint, and the route length left after it."""
    G = len(legs["leg_len"])
    nxt = np.full(G, -1, dtype=np.int64)
    turn = np.zeros(G)
    rest = np.zeros(G)
    for r in range(len(legs["route_n"])):
        g0, n = int(legs["route_first"][r]), int(legs["route_n"][r])
        after = -1
        for g in range(g0 + n - 1, g0 - 1, -1):
            nxt[g] = after
            if legs["leg_len"][g] > 0:
                after = g
        total = float(legs["route_length"][r])
        for g in range(g0, g0 + n):
            rest[g] = total - float(legs["leg_s0"][g] + legs["leg_len"][g])
            if nxt[g] >= 0:
                a, b = legs["leg_dir"][g], legs["leg_dir"][nxt[g]]
                cross, dot = a[0] * b[1] - a[1] * b[0], a[0] * b[0] + a[1] * b[1]
                turn[g] = abs(float(np.arctan2(cross, dot)))
    rest = np.maximum(rest, 0.0)
    s1 = legs["route_length"][legs["leg_route"]] - rest
    return {"leg_next": nxt, "leg_turn_rad": turn, "leg_rest_m": rest, "leg_s1_m": s1}


def _zone_tables(
    sc: Scenario, legs: dict, vport_xy: np.ndarray, radius: np.ndarray, spacing: float
):
    """Piecewise-constant zone membership along every route.

    * ``vport``: the vertiport circle containing the point (nearest centre if circles overlap).
    * ``zone`` (clean protocol): that vertiport's zone inside a circle, else the zone of the link
      being flown (a connector outside every circle keeps the previous link's zone).
    * ``link_paper`` (reference traffic manager, spec 6.2): unset at take-off inside the origin
      circle, set to the link being flown on *leaving* a vertiport circle (or at the start when
      the route starts outside every circle), and kept while crossing the next circle.
    """
    V = len(radius)
    seg, seg_start = legs["seg"], legs["seg_start"]
    first_leg = np.zeros(len(seg_start), dtype=np.int64)
    first_leg[seg[::-1]] = np.arange(len(seg))[::-1]  # a leg flying each segment
    cross = segment_circle_crossings(
        seg_start[:, None],
        legs["leg_dir"][first_leg][:, None],
        legs["leg_len"][first_leg][:, None],
        vport_xy[None],
        radius[None],
    ).reshape(len(seg_start), 2 * V)  # [U, 2V] in the order (vertiport, entry/exit)
    # every cut of every route: leg starts, then circle crossings; sorted and deduplicated
    cu, ck = np.nonzero(~np.isnan(cross))  # the crossings, by segment
    per_seg = np.bincount(cu, minlength=len(seg_start))
    offset = np.cumsum(per_seg) - per_seg
    count = per_seg[seg]  # crossings of each leg
    leg_of = np.repeat(np.arange(len(seg)), count)
    nth = np.arange(leg_of.size) - np.repeat(np.cumsum(count) - count, count)
    at = offset[seg[leg_of]] + nth
    cut_g = np.concatenate([np.arange(len(seg)), leg_of])
    cut_s = np.concatenate([legs["leg_s0"], legs["leg_s0"][leg_of] + cross[cu[at], ck[at]]])
    cut_r = legs["leg_route"][cut_g]
    order = np.lexsort((cut_s, cut_r))
    cut_r, cut_s = cut_r[order], cut_s[order]
    fresh = np.ones(cut_s.size, dtype=bool)
    fresh[1:] = (cut_r[1:] != cut_r[:-1]) | (cut_s[1:] != cut_s[:-1])
    cut_r, cut_s = cut_r[fresh], cut_s[fresh]
    # intervals [a, b): consecutive cuts of a route, the last one up to the route's end
    a_s = cut_s
    b_s = np.append(cut_s[1:], 0.0)
    last = np.append(cut_r[1:] != cut_r[:-1], True)
    b_s[last] = legs["route_length"][cut_r[last]]
    live = b_s > a_s
    iv_r, a_s, b_s = cut_r[live], a_s[live], b_s[live]
    mid = 0.5 * (a_s + b_s)
    first, n = legs["route_first"][iv_r], legs["route_n"][iv_r]
    # the leg holding the midpoint: legs of a route are contiguous, with ascending starts
    key = legs["leg_route"] * spacing + legs["leg_s0"]
    g = np.searchsorted(key, iv_r * spacing + mid, side="right") - 1
    g = np.clip(g, first, first + n - 1)
    s0 = legs["leg_s0"]
    g += (g + 1 < first + n) & (s0[np.minimum(g + 1, len(s0) - 1)] <= mid)  # key rounding
    g -= (g > first) & (s0[g] > mid)
    p = legs["leg_start"][g] + (mid - legs["leg_s0"][g])[:, None] * legs["leg_dir"][g]
    vp_all = np.full(mid.size, -1, dtype=np.int64)
    for lo in range(0, mid.size, 8192):  # [chunk, V] distances
        sl = slice(lo, lo + 8192)
        dx = vport_xy[None, :, 0] - p[sl, None, 0]
        dist = np.hypot(dx, vport_xy[None, :, 1] - p[sl, None, 1])
        inside = dist < radius[None]
        near = np.argmin(np.where(inside, dist, np.inf), axis=1)
        vp_all[sl] = np.where(inside.any(axis=1), near, -1)
    keys, vps, zones, lpaper = [], [], [], []
    leg_link = legs["leg_link"]
    start = np.flatnonzero(np.append(True, iv_r[1:] != iv_r[:-1]))
    stop = np.append(start[1:], iv_r.size)
    for i0, i1 in zip(start.tolist(), stop.tolist()):
        r = int(iv_r[i0])
        prev_inside, link_p, last_link = True, -1, -1
        for a, gi, vp in zip(a_s[i0:i1].tolist(), g[i0:i1].tolist(), vp_all[i0:i1].tolist()):
            link = int(leg_link[gi])
            if link >= 0:
                last_link = link
            if vp < 0 and (prev_inside or link_p < 0) and last_link >= 0:
                link_p = last_link
            zone = vp if vp >= 0 else (V + last_link if last_link >= 0 else -1)
            if zone < 0:  # a route starting on a connector outside all circles: use its first link
                zone = V + int(leg_link[gi + 1])
            prev_inside = vp >= 0
            if (
                vps
                and (vps[-1], zones[-1], lpaper[-1]) == (vp, zone, link_p)
                and keys[-1] // spacing == r
            ):
                continue
            keys.append(r * spacing + a)
            vps.append(vp)
            zones.append(zone)
            lpaper.append(link_p)
    return {
        "key": np.array(keys),
        "vport": np.array(vps, dtype=np.int64),
        "zone": np.array(zones, dtype=np.int64),
        "link_paper": np.array(lpaper, dtype=np.int64),
    }


def _path_tables(legs: dict) -> dict:
    """Distinct segments, the padded per-route legs and the suffix hit bitsets of the
    reference filter (e) (:mod:`quietsky.segments`)."""
    first, n = legs["route_first"], legs["route_n"]
    R, kmax = len(n), int(n.max())
    k = np.arange(kmax)
    valid = k[None, :] < n[:, None]
    g = np.where(valid, first[:, None] + k[None, :], 0)
    padded = np.full((R, kmax, 2, 2), np.nan)
    padded[valid, 0] = legs["leg_start"][g[valid]]
    padded[valid, 1] = legs["leg_end"][g[valid]]
    leg_seg, seg_start, seg_end = legs["seg"], legs["seg_start"], legs["seg_end"]
    u, v = segment_pairs(seg_start, seg_end)
    bits = hit_bits(len(seg_start), u, v)
    return {
        "leg_seg": leg_seg,
        "leg_last": first[legs["leg_route"]] + n[legs["leg_route"]] - 1,
        "seg_start_xy_m": seg_start,
        "seg_end_xy_m": seg_end,
        "route_segs": route_segments(leg_seg, first, n),
        "suffix_hits": suffix_hits(bits, leg_seg, first, n),
        "route_legs_xy_m": padded,
    }

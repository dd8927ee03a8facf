"""Synthetic cities: a seeded generator of UAM networks in the normal scenario format.

Pipeline (:func:`generate_city`, every step seeded from one ``numpy`` generator, offline):

1. **Population**: a polycentric density, the sum of negative-exponential centres
   ``P_c exp(-r / b_c)`` (Clark's urban density model), one main centre and ``~sqrt(N)/2``
   smaller ones, over a disk whose radius grows with ``sqrt(N)`` (South Austin's 10 vertiports
   span ~15 km).
2. **Vertiports** by population-weighted k-means++ (Arthur & Vassilvitskii 2007) on points drawn
   from the density, then weighted Lloyd iterations: vertiports sit where people are.
3. **Corridors**: the Gabriel graph of the vertiports (an edge where no other vertiport lies in
   the circle on it as diameter: planar, short, no long edge passing another vertiport) joined
   with its minimum spanning tree (contained in it; kept so that the network is connected by
   construction). Each corridor is two directional links whose lanes lie ``lane_offset_m``
   right of the vertiport-to-vertiport line (reverse lanes ``2 x lane_offset_m`` apart, more
   than the LOS distance) and start and end inside the vertiports' zones.
4. **Demand** from a gravity model, ``g_ij = P_i P_j / d_ij`` for pairs at least
   ``MIN_TRIP_M`` (4 km) apart, with ``P`` the population each vertiport serves, scaled to
   ``traffic`` times South Austin's flights per hour over ``duration_s`` and rounded to whole
   flights by largest remainder (pairs without a flight are left out); **routes** are the
   length-shortest paths through the corridor graph.
5. **Schedule**: round-robin by first link (the built-in rule) with a spacing that spreads the
   busiest first link over ``duration_s``, never below the time an aircraft needs to clear the
   ground-hold distance (the simulator holds departures while an airborne aircraft is closer).
6. **Residents** of each noise zone (its ``population`` key): the density at its centre times
   its area (a link zone: its length x ``LINK_ZONE_WIDTH_M``); the planner's ``population``
   zone weights use them.
7. **Ambient** levels from the population density: ``40 + 8 log10(1 + density / density_ref)``
   dB(A), clipped to [40, 70].

:func:`city_toml` writes the scenario text; ``quietsky scenario generate`` is the CLI shell.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quietsky.geometry import LocalProjection

#: South Austin's rate: 136 flights departing over 1,800 s at 120 s spacing per first link
#: (1,920 s), i.e. 255 flights per hour.
SOUTH_AUSTIN_FLIGHTS_PER_HOUR = 136 * 3600.0 / 1920.0
LAT0, LON0 = 40.0, -100.0  # the generated cities' centre (a fictional place on the plains)
TAS_MPS = 31.3  # 60 kt CAS near 1,000 ft, to time the ground-hold clearance
MIN_TRIP_M = 4000.0  # no demand between vertiports closer than this (a taxi ride, not a flight)
GRAVITY_EXPONENT = 1.0  # demand ~ P_i P_j / d^gamma
LINK_ZONE_WIDTH_M = 1000.0  # the band under a corridor whose residents a link zone counts


@dataclass(frozen=True)
class CityParams:
    vertiports: int = 10
    traffic: float = 1.0  # x South Austin's flights per hour
    seed: int = 0
    duration_s: float = 1800.0  # departures spread over this long
    lane_offset_m: float = 112.5  # lanes right of the centre line (0.75 x the 150 m LOS)
    los_distance_m: float = 150.0
    ground_hold_distance_m: float = 225.0
    accel_mps2: float = 3.5  # from rest after take-off (the EC35 envelope)

    def __post_init__(self) -> None:
        from quietsky.errors import ConfigError

        n = self.vertiports
        if isinstance(n, bool) or not isinstance(n, int) or not 3 <= n <= 500:
            raise ConfigError(f"vertiports must be an integer in [3, 500], got {n!r}")
        t = self.traffic
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not 0 < t <= 1000:
            raise ConfigError(f"traffic must be a number in (0, 1000], got {t!r}")
        if 2 * self.lane_offset_m <= self.los_distance_m:
            raise ConfigError("reverse lanes must be more than the LOS distance apart")

    @property
    def radius_m(self) -> float:
        return 7500.0 * math.sqrt(self.vertiports / 10.0)


@dataclass(frozen=True)
class City:
    """A generated network in local metres (x east, y north)."""

    params: CityParams
    centres: np.ndarray  # [C, 4] x, y, peak density, decay length m
    xy_m: np.ndarray  # [N, 2] vertiports
    population: np.ndarray  # [N] people served (density-weighted sample mass)
    zone_radius_m: np.ndarray  # [N]
    edges: np.ndarray  # [M, 2] corridors i < j
    routes: list  # [(origin, destination, [vertiport indices along the path], demand)]
    spacing_s: float

    @property
    def flights(self) -> int:
        return int(sum(r[3] for r in self.routes))


# -- pure pieces -----------------------------------------------------------------------------------


def density(x, y, centres: np.ndarray) -> np.ndarray:
    """Polycentric negative-exponential density at (x, y), people per km^2."""
    x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    r = np.hypot(x[..., None] - centres[:, 0], y[..., None] - centres[:, 1])
    return (centres[:, 2] * np.exp(-r / centres[:, 3])).sum(axis=-1)


def weighted_kmeans(points: np.ndarray, w: np.ndarray, k: int, rng, iters: int = 25):
    """k-means++ seeding with probabilities ~ w x D^2, then weighted Lloyd iterations; returns
    the centroids [k, 2] and each point's cluster."""
    n = len(points)
    first = rng.choice(n, p=w / w.sum())
    cent = [points[first]]
    d2 = ((points - cent[0]) ** 2).sum(axis=1)
    for _ in range(1, k):
        p = w * d2
        nxt = rng.choice(n, p=p / p.sum()) if p.sum() > 0 else rng.integers(n)
        cent.append(points[nxt])
        d2 = np.minimum(d2, ((points - points[nxt]) ** 2).sum(axis=1))
    c = np.array(cent)
    for _ in range(iters):
        label = ((points[:, None, :] - c[None]) ** 2).sum(axis=2).argmin(axis=1)
        mass = np.bincount(label, weights=w, minlength=k)
        for dim in range(2):
            s = np.bincount(label, weights=w * points[:, dim], minlength=k)
            c[:, dim] = np.where(mass > 0, s / np.maximum(mass, 1e-300), c[:, dim])
    label = ((points[:, None, :] - c[None]) ** 2).sum(axis=2).argmin(axis=1)
    return c, label


def gabriel_edges(xy: np.ndarray) -> np.ndarray:
    """Edges (i < j) of the Gabriel graph: no third point strictly inside the circle with the
    edge as diameter (``|p - m|^2 < |i - j|^2 / 4``, ``m`` its midpoint)."""
    n = len(xy)
    out = []
    for i in range(n - 1):
        j = np.arange(i + 1, n)
        mid = 0.5 * (xy[i] + xy[j])  # [J, 2]
        r2 = 0.25 * ((xy[j] - xy[i]) ** 2).sum(axis=1)  # [J]
        d2 = ((xy[None, :, :] - mid[:, None, :]) ** 2).sum(axis=2)  # [J, N]
        d2[np.arange(len(j)), j] = np.inf
        d2[:, i] = np.inf
        ok = (d2 >= r2[:, None] - 1e-9).all(axis=1)
        out += [(i, int(jj)) for jj in j[ok]]
    return np.array(out, dtype=np.int64).reshape(-1, 2)


def minimum_spanning_tree(xy: np.ndarray) -> np.ndarray:
    """Edges (i < j) of the Euclidean minimum spanning tree (Prim, O(N^2))."""
    n = len(xy)
    d = np.sqrt(((xy[:, None] - xy[None]) ** 2).sum(axis=2))
    inside = np.zeros(n, dtype=bool)
    inside[0] = True
    best, parent = d[0].copy(), np.zeros(n, dtype=np.int64)
    edges = []
    for _ in range(n - 1):
        cand = np.where(inside, np.inf, best)
        k = int(cand.argmin())
        edges.append(tuple(sorted((int(parent[k]), k))))
        inside[k] = True
        closer = d[k] < best
        best = np.where(closer, d[k], best)
        parent = np.where(closer, k, parent)
    return np.array(edges, dtype=np.int64).reshape(-1, 2)


def shortest_paths(xy: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Next-hop table ``nxt[i, j]`` of the length-shortest paths (Floyd-Warshall, vectorised)."""
    n = len(xy)
    dist = np.full((n, n), np.inf)
    np.fill_diagonal(dist, 0.0)
    length = np.hypot(*(xy[edges[:, 0]] - xy[edges[:, 1]]).T)
    dist[edges[:, 0], edges[:, 1]] = dist[edges[:, 1], edges[:, 0]] = length
    nxt = np.where(np.isfinite(dist), np.arange(n)[None, :], -1)
    for k in range(n):
        via = dist[:, k : k + 1] + dist[k : k + 1, :]
        better = via < dist - 1e-9
        dist = np.where(better, via, dist)
        nxt = np.where(better, nxt[:, k : k + 1], nxt)
    return nxt


def path(nxt: np.ndarray, i: int, j: int) -> list[int]:
    """The vertiport indices from ``i`` to ``j`` (both included) along the next-hop table ``nxt`` of
    :func:`shortest_paths`."""
    out = [i]
    while out[-1] != j:
        out.append(int(nxt[out[-1], j]))
    return out


def largest_remainder(weights: np.ndarray, total: int) -> np.ndarray:
    """Whole numbers proportional to ``weights`` that add up to ``total``."""
    share = weights / weights.sum() * total
    base = np.floor(share).astype(np.int64)
    left = total - int(base.sum())
    order = np.argsort(-(share - base), kind="stable")
    base[order[:left]] += 1
    return base


# -- the pipeline ----------------------------------------------------------------------------------


def generate_city(params: CityParams) -> City:
    """The city of ``params`` by the pipeline of the module doc, seeded from ``params.seed`` and
    ``params.vertiports``: vertiports, corridors, routes with their demand, and the departure
    spacing (s)."""
    rng = np.random.default_rng([params.seed, params.vertiports])
    n, radius = params.vertiports, params.radius_m
    n_sub = max(1, round(math.sqrt(n) / 2))
    ang = rng.uniform(0, 2 * np.pi, n_sub)
    dist = radius * np.sqrt(rng.uniform(0.15, 0.7, n_sub))
    centres = np.vstack(
        [
            [0.0, 0.0, 8000.0, 0.35 * radius],
            np.stack(
                [
                    dist * np.cos(ang),
                    dist * np.sin(ang),
                    rng.uniform(1500.0, 4000.0, n_sub),
                    rng.uniform(0.08, 0.2, n_sub) * radius,
                ],
                axis=1,
            ),
        ]
    )
    # points on the disk, weighted by density
    m = 60 * n
    r = radius * np.sqrt(rng.uniform(0, 1, m))
    t = rng.uniform(0, 2 * np.pi, m)
    pts = np.stack([r * np.cos(t), r * np.sin(t)], axis=1)
    w = density(pts[:, 0], pts[:, 1], centres)
    xy, label = weighted_kmeans(pts, w, n, rng)
    population = np.bincount(label, weights=w, minlength=n)
    population = np.maximum(population, 1e-6 * population.max())
    nn = np.sqrt(((xy[:, None] - xy[None]) ** 2).sum(axis=2) + np.diag(np.full(n, np.inf)))
    zone = np.clip(0.3 * nn.min(axis=1), 300.0, 1200.0)
    gab = gabriel_edges(xy)
    mst = minimum_spanning_tree(xy)
    edges = np.unique(np.vstack([gab, mst]), axis=0)
    # demand: gravity model over every ordered pair, whole flights by largest remainder
    nxt = shortest_paths(xy, edges)
    i, j = np.nonzero(~np.eye(n, dtype=bool))
    d = np.hypot(*(xy[i] - xy[j]).T)
    # UAM trips are not short hops: pairs closer than MIN_TRIP_M have no demand
    grav = np.where(d >= MIN_TRIP_M, population[i] * population[j] / d**GRAVITY_EXPONENT, 0.0)
    if not grav.any():
        grav = population[i] * population[j] / np.maximum(d, 1.0) ** GRAVITY_EXPONENT
    flights = max(
        1, round(params.traffic * SOUTH_AUSTIN_FLIGHTS_PER_HOUR * params.duration_s / 3600)
    )
    demand = largest_remainder(grav, flights)
    keep = np.flatnonzero(demand > 0)
    routes = [(int(i[k]), int(j[k]), path(nxt, int(i[k]), int(j[k])), int(demand[k])) for k in keep]
    # schedule: the busiest first link spread over the duration, never faster than the
    # ground-hold clearance (time to accelerate and fly twice the hold distance)
    per_first: dict[tuple[int, int], int] = {}
    for _, _, p, dem in routes:
        per_first[(p[0], p[1])] = per_first.get((p[0], p[1]), 0) + dem
    accel_s = TAS_MPS / params.accel_mps2
    accel_m = 0.5 * params.accel_mps2 * accel_s**2
    clear_s = accel_s + max(0.0, 2 * params.ground_hold_distance_m - accel_m) / TAS_MPS
    spacing = max(math.ceil(clear_s), math.floor(params.duration_s / max(per_first.values())))
    return City(params, centres, xy, population, zone, edges, routes, float(spacing))


def city_name(params: CityParams) -> str:
    """The default scenario name of ``params``: ``city-n<vertiports>-x<traffic>-s<seed>`` with ``.``
    written ``p``."""
    return f"city-n{params.vertiports}-x{params.traffic:g}-s{params.seed}".replace(".", "p")


def _vid(k: int) -> str:
    return f"V{k:03d}"


def _ambient(dens: np.ndarray) -> np.ndarray:
    return np.clip(40.0 + 8.0 * np.log10(1.0 + dens / 500.0), 40.0, 70.0).round(1)


def city_toml(city: City, name: str | None = None) -> str:
    """The scenario file of a generated city (``quietsky-scenario/1``)."""
    p = city.params
    name = name or city_name(p)
    proj = LocalProjection(LAT0, LON0)
    xy, zone = city.xy_m, city.zone_radius_m
    lat, lon = proj.to_latlon(xy[:, 0], xy[:, 1])
    amb_v = _ambient(density(xy[:, 0], xy[:, 1], city.centres))
    lines = [
        f"# Generated by quietsky scenario generate --vertiports {p.vertiports} --traffic "
        f"{p.traffic:g} --seed {p.seed} (quietsky.scenario.generate): a synthetic city, not a",
        "# real place. Population, vertiports, corridors, demand and ambient levels are modelled;",
        "# see the module docstring for the pipeline.",
        "",
        'format = "quietsky-scenario/1"',
        f'name = "{name}"',
        f'description = "Synthetic city: {p.vertiports} vertiports, {2 * len(city.edges)} '
        f"directional links, {len(city.routes)} routes, {city.flights} aircraft "
        f'(traffic x{p.traffic:g} of South Austin, seed {p.seed})"',
        "",
        "[aircraft]",
        'type = "EC35"',
        "cruise_cas_kt = 60.0",
        "max_vertical_speed_mps = 7.62",
        "vertical_accel_mps2 = 1.524",
        f"horizontal_accel_mps2 = {p.accel_mps2:g}",
        "",
        "[separation]",
        f"los_distance_m = {p.los_distance_m:g}",
        "communication_distance_m = 2500.0",
        f"ground_hold_distance_m = {p.ground_hold_distance_m:g}",
        "goal_distance_m = 500.0",
        "",
        "[layers]",
        "altitudes_ft = [1000, 1500, 2000, 2500, 3000]",
        "",
        "[network]",
        "vertiports = [",
    ]
    # residents of each noise zone: the density at its centre times its area (a link's zone:
    # its length x LINK_ZONE_WIDTH_M)
    people_v = density(xy[:, 0], xy[:, 1], city.centres) * np.pi * (zone / 1000.0) ** 2
    for k in range(len(xy)):
        lines.append(
            f'  {{ id = "{_vid(k)}", lat_deg = {lat[k]:.8f}, lon_deg = {lon[k]:.8f}, '
            f"ambient_db = {amb_v[k]:g}, zone_radius_m = {zone[k]:.1f}, "
            f"population = {people_v[k]:.0f} }},"
        )
    lines += ["]", "links = ["]
    for a, b in city.edges:
        for f, t in ((int(a), int(b)), (int(b), int(a))):
            u = xy[t] - xy[f]
            u = u / np.hypot(*u)
            right = np.array([u[1], -u[0]]) * p.lane_offset_m
            s = xy[f] + u * 0.5 * zone[f] + right
            e = xy[t] - u * 0.5 * zone[t] + right
            (la, lb), (oa, ob) = proj.to_latlon(np.array([s[0], e[0]]), np.array([s[1], e[1]]))
            mid = 0.5 * (s + e)
            dens = density(mid[0], mid[1], city.centres)
            amb = _ambient(dens)
            people = float(dens) * (np.hypot(*(e - s)) / 1000.0) * (LINK_ZONE_WIDTH_M / 1000.0)
            lines.append(
                f'  {{ id = "{_vid(f)}{_vid(t)}", from = "{_vid(f)}", to = "{_vid(t)}", '
                f"start_lat_deg = {la:.8f}, start_lon_deg = {oa:.8f}, "
                f"end_lat_deg = {lb:.8f}, end_lon_deg = {ob:.8f}, ambient_db = {float(amb):g}, "
                f"population = {people:.0f} }},"
            )
    lines += ["]", "", "[demand]", "routes = ["]
    for o, d, pth, dem in city.routes:
        links = ", ".join(f'"{_vid(a)}{_vid(b)}"' for a, b in zip(pth, pth[1:]))
        lines.append(f'  {{ od = "{_vid(o)}{_vid(d)}", links = [{links}], demand = {dem} }},')
    lines += [
        "]",
        "",
        "[schedule]",
        'rule = "round-robin-by-first-link"',
        f"spacing_s = {city.spacing_s:g}",
        "start_s = 0.0",
        'id_prefix = "G"',
    ]
    return "\n".join(lines) + "\n"

"""The layer-assignment problem: costs per (flight, layer) and separation windows.

One binary per (flight, layer). **Noise cost** in energy units: over the zones of the flight's
route, ``sum_z w_z 10^((SEL(layer) - L_ref) / 10)`` with SEL the scenario's NPD curve at the
layer's height overhead and ``L_ref`` the SEL at the top layer (so a flight at the top costs
its zone count); zone weights 1 (``weights="ones"``), 1 only where the SEL exceeds the
zone's ambient level (``"ambient"``), or the people living in the zone over the mean zone's
(``"population"``, from the scenario's optional ``population`` keys, which generated cities
carry). **Energy cost**: the battery energy of climbing from the
first layer to the layer (:func:`quietsky.energy.climb_energy_j`, kWh), weighted by
``energy_weight`` (kWh count like one unit of noise cost each; default 0).

**Separation as windows**: at every node (:func:`quietsky.dcb.nodes.network_nodes`: the
vertiports and link crossings), the flights planned to pass within ``headway_s`` of each other
form a window; each window may use each layer at most once (a soft constraint, its slack
penalised by ``penalty``). Windows are the maximal runs of passages within the headway, so
their number grows with the passages, never with pairs of flights.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from quietsky.units import KT_TO_MPS, M_TO_FT

HEADWAY_MARGIN = 2.0  # default headway: this many times the LOS distance at cruise speed


@dataclass(frozen=True)
class Problem:
    cost: np.ndarray  # [F, L] noise cost of flight f at layer l
    windows: tuple[np.ndarray, ...]  # flight indices of each window (sorted, size >= 2)
    penalty: float  # cost of one unit of slack (one extra flight on a layer in a window)
    headway_s: float
    order_s: np.ndarray | None = None  # [F] time key (e.g. departure) for the MILP's blocks

    @property
    def num_flights(self) -> int:
        return self.cost.shape[0]

    @property
    def num_layers(self) -> int:
        return self.cost.shape[1]


def default_headway_s(net) -> float:
    """The default window headway, s: :data:`HEADWAY_MARGIN` times the LOS distance over the cruise
    speed (the cruise CAS in m/s)."""
    sc = net.scenario
    speed = sc.performance.cruise_cas_kt * KT_TO_MPS
    return HEADWAY_MARGIN * sc.separation.los_distance_m / speed


def route_zones(net) -> list[np.ndarray]:
    """Per route: the distinct zones (clean protocol) it flies through."""
    route = (net.zb_key_m // net.route_key_spacing_m).astype(np.int64)
    pairs = np.unique(np.stack([route, net.zb_zone.astype(np.int64)], axis=1), axis=0)
    cut = np.searchsorted(pairs[:, 0], np.arange(1, net.num_routes))
    return np.split(pairs[:, 1], cut)


WEIGHTS = ("ones", "ambient", "population")


def zone_population(net) -> np.ndarray:
    """[Z] people of each noise zone over the mean zone's (vertiports, then links), from the
    scenario's ``population`` keys; a :class:`ConfigError` naming the zones without one."""
    from quietsky.errors import ConfigError

    sc = net.scenario
    zones = [*sc.vertiports, *sc.links]
    missing = [z.id for z in zones if z.population is None]
    if missing:
        raise ConfigError(
            f"scenario {sc.name!r} ({sc.source}): weights 'population' need a population for "
            f"every vertiport and link; {len(missing)} zone(s) have none (e.g. "
            f"{', '.join(missing[:5])}); add `population = N` (people in the zone) to them"
        )
    people = np.array([z.population for z in zones], dtype=np.float64)
    return people / max(float(people.mean()), 1e-12)


def noise_cost(net, weights: str = "ones") -> np.ndarray:
    """[F, L] noise cost of every scheduled flight at every layer (module doc)."""
    from quietsky.noise import npd_curve, sel_db

    if weights not in WEIGHTS:
        raise ValueError(f"weights must be one of {', '.join(WEIGHTS)}, got {weights!r}")
    sel = sel_db(net.layers_m * M_TO_FT, npd_curve("L-centreline", net.scenario.npd))  # [L]
    rel = 10.0 ** ((sel - sel[-1]) / 10.0)
    zones = route_zones(net)
    per_route = np.zeros((net.num_routes, net.num_layers))
    people = zone_population(net) if weights == "population" else None
    for r, z in enumerate(zones):
        if weights == "ones":
            per_route[r] = z.size * rel
        elif people is not None:  # people in the zones, in units of the mean zone's
            per_route[r] = np.where(z >= 0, people[np.maximum(z, 0)], 0.0).sum() * rel
        else:
            loud = sel[None, :] > net.zone_ambient_db[z][:, None]  # [Z, L]
            per_route[r] = (loud * rel[None, :]).sum(axis=0)
    return per_route[net.ac_route]


def windows_of(times: np.ndarray, flights: np.ndarray, headway_s: float) -> list[np.ndarray]:
    """Maximal windows of passages at one node: for each passage, the passages from it to
    less than ``headway_s`` later, kept when not inside the previous window."""
    order = np.argsort(times, kind="stable")
    t, f = times[order], flights[order]
    stop = np.searchsorted(t, t + headway_s - 1e-9, side="left")
    out, last_stop = [], -1
    for i, j in enumerate(stop.tolist()):
        if j - i >= 2 and j > last_stop:
            out.append(np.unique(f[i:j]))
            last_stop = j
    return [w for w in out if w.size >= 2]


def energy_cost_kwh(net) -> np.ndarray:
    """[F, L] battery energy (kWh) of climbing from the first layer to each layer."""
    from quietsky.energy import POWER_PRESETS, climb_energy_j

    power = POWER_PRESETS[net.scenario.performance.power_model]
    per_layer = climb_energy_j(net.layers_m - net.layers_m[0], power) / 3.6e6
    return np.broadcast_to(per_layer, (net.num_aircraft, net.num_layers)).copy()


def node_windows(
    node: np.ndarray, time_s: np.ndarray, flight: np.ndarray, headway_s: float
) -> list[np.ndarray]:
    """The windows of every node of a passage table (``node``, ``time_s``, ``flight`` [M])."""
    windows: list[np.ndarray] = []
    for v in np.unique(node):
        sel = node == v
        windows += windows_of(time_s[sel], flight[sel], headway_s)
    return windows


def build_problem(
    net,
    headway_s: float | None = None,
    weights: str = "ones",
    sched_s: np.ndarray | None = None,
    energy_weight: float = 0.0,
) -> Problem:
    """The layer-assignment problem of ``net``'s schedule (or ``sched_s``, e.g. delayed)."""
    from quietsky.dcb.nodes import node_passages

    if not energy_weight >= 0:
        raise ValueError(f"energy_weight must be >= 0, got {energy_weight!r}")
    h = default_headway_s(net) if headway_s is None else float(headway_s)
    cost = noise_cost(net, weights)
    if energy_weight:
        cost = cost + energy_weight * energy_cost_kwh(net)
    ptr, node, off = node_passages(net)
    sched = net.ac_dep_time_s if sched_s is None else np.asarray(sched_s, dtype=np.float64)
    flight = np.repeat(np.arange(net.num_aircraft), np.diff(ptr))
    windows = node_windows(node, sched[flight] + off, flight, h)
    penalty = 1000.0 * float(cost.max(initial=1.0))
    return Problem(cost, tuple(windows), penalty, h, sched.copy())


def synthetic_problem(rng, flights: int, layers: int, windows: int, size: int = 4) -> Problem:
    """A random instance (tests): costs decreasing with layer, random windows."""
    base = rng.uniform(1.0, 5.0, (flights, 1))
    cost = base * np.linspace(3.0, 1.0, layers)[None, :] * rng.uniform(0.9, 1.1, (flights, layers))
    size = min(size, flights)
    ws = tuple(
        np.unique(rng.choice(flights, size=int(rng.integers(2, size + 1)), replace=False))
        for _ in range(windows)
    )
    return Problem(cost, ws, 1000.0 * float(cost.max()), 10.0)

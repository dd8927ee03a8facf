"""Demand-capacity balancing (DCB) by ground delay, ahead of the tactical layer.

Capacities are minimum headways at **nodes**: the vertiports a route departs from, passes
through (the hubs where routes merge and cross) and arrives at, and the points where links
cross (:mod:`quietsky.dcb.nodes`). One headway for every node, or per node
(:func:`node_headways`: all vertiports, all crossings, or one vertiport by id).
:func:`quietsky.dcb.rbs.ration_by_schedule` gives each flight, first scheduled first served,
the smallest ground delay at which its predicted passage at every node of its route is at
least the node's headway away from every earlier-served flight's passage there. The simulator
applies the delays to the departure schedule before the episode (``SimConfig.dcb_headway_s``,
``dcb_nodes``; ``--dcb HEADWAY_S`` and ``--dcb-node NAME=S`` on ``simulate``, ``evaluate``,
``train``, ``sweep``) and, with ``dcb_replan_s`` > 0 (``--dcb-replan S``), re-plans the flights
not yet created every so often from the env's own traffic (:mod:`quietsky.dcb.rolling`); it
reports the delays with the episode's metrics (:func:`delay_metrics`).
"""

from __future__ import annotations

import numpy as np

from quietsky.dcb.nodes import network_nodes, node_passages
from quietsky.dcb.rbs import check_plan, ration_by_schedule
from quietsky.errors import ConfigError

__all__ = [
    "NODE_GROUPS",
    "check_dcb_nodes",
    "check_plan",
    "dcb_active",
    "delay_metrics",
    "ground_delays",
    "node_headways",
    "node_passages",
    "ration_by_schedule",
]

#: Names that set the headway of a group of nodes (a vertiport's id sets that one's).
NODE_GROUPS = ("vertiports", "crossings")


def check_dcb_nodes(nodes) -> tuple[tuple[str, float], ...]:
    """Per-node DCB headways as a tuple of ``(name, seconds)`` pairs (from pairs or a mapping,
    as a config file gives them), each in [0, 3600] s."""
    items = nodes.items() if isinstance(nodes, dict) else nodes
    out = []
    try:
        for name, h in items:
            if not isinstance(name, str) or isinstance(h, bool) or not isinstance(h, (int, float)):
                raise TypeError
            if not 0.0 <= h <= 3600.0:
                raise ConfigError(f"DCB headway of node {name!r} must be in [0, 3600] s, got {h!r}")
            out.append((name, float(h)))
    except (TypeError, ValueError):
        raise ConfigError(
            f"dcb_nodes must be (name, seconds) pairs or a name -> seconds table, got {nodes!r}"
        ) from None
    return tuple(out)


def dcb_active(headway_s: float, nodes=()) -> bool:
    """Whether a default headway and per-node overrides ask for any DCB at all."""
    return headway_s > 0 or any(float(s) > 0 for _, s in nodes)


def node_headways(net, headway_s: float, nodes=()) -> np.ndarray:
    """[M] headway (s) of every node of :func:`network_nodes`: ``headway_s`` everywhere, then
    the overrides ``nodes`` (``(name, seconds)`` pairs): ``"vertiports"`` and ``"crossings"``
    first, then single vertiports by id, whatever their order. 0 = no limit at that node."""
    n_nodes = network_nodes(net)[1].size
    V = net.num_vertiports
    h = np.full(n_nodes, float(headway_s))
    ids = [v.id for v in net.scenario.vertiports]
    given = dict(nodes)
    for name in given:
        if name not in NODE_GROUPS and name not in ids:
            raise ConfigError(
                f"DCB node {name!r} is neither a group ({', '.join(NODE_GROUPS)}) nor a "
                f"vertiport of scenario {net.scenario.name!r} ({', '.join(ids)})"
            )
    if "vertiports" in given:
        h[:V] = float(given["vertiports"])
    if "crossings" in given:
        h[V:] = float(given["crossings"])
    for k, vid in enumerate(ids):
        if vid in given:
            h[k] = float(given[vid])
    return h


def ground_delays(net, headway_s, quantum_s: float = 0.0, nodes=()) -> np.ndarray:
    """[N] seconds of ground delay per scheduled aircraft of ``net`` for a headway of
    ``headway_s`` at every node (with the per-node overrides ``nodes``), in multiples of
    ``quantum_s`` (the simulator passes its decision interval, so a delayed flight is created
    exactly when due)."""
    ptr, node, offset = node_passages(net)
    h = node_headways(net, float(headway_s), nodes)
    return ration_by_schedule(net.ac_dep_time_s, ptr, node, offset, h, quantum_s)


def delay_metrics(delay_s: np.ndarray) -> dict:
    """Episode scalars of a plan: total and maximum delay, flights delayed."""
    d = np.asarray(delay_s, dtype=np.float64)
    return {
        "dcb_delay_total_s": float(d.sum()),
        "dcb_delay_max_s": float(d.max(initial=0.0)),
        "dcb_delayed_flights": int((d > 0).sum()),
    }

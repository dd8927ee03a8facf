"""Demand-capacity balancing (DCB) by ground delay, ahead of the tactical layer.

Capacities are minimum headways at **nodes**: the vertiports a route departs from, passes
through (the hubs where routes merge and cross) and arrives at (:mod:`quietsky.dcb.nodes`).
:func:`quietsky.dcb.rbs.ration_by_schedule` gives each flight, first scheduled first served,
the smallest ground delay at which its predicted passage at every node of its route is at
least the headway away from every earlier-served flight's passage there. The simulator applies
the delays to the departure schedule (``SimConfig.dcb_headway_s``; ``--dcb HEADWAY_S`` on
``simulate``, ``evaluate``, ``train`` and ``sweep``) and reports them with the episode's
metrics (:func:`delay_metrics`).
"""

from __future__ import annotations

import numpy as np

from quietsky.dcb.nodes import node_passages
from quietsky.dcb.rbs import check_plan, ration_by_schedule

__all__ = ["check_plan", "delay_metrics", "ground_delays", "node_passages", "ration_by_schedule"]


def ground_delays(net, headway_s: float, quantum_s: float = 0.0) -> np.ndarray:
    """[N] seconds of ground delay per scheduled aircraft of ``net`` for ``headway_s``, in
    multiples of ``quantum_s`` (the simulator passes its decision interval, so a delayed
    flight is created exactly when due)."""
    ptr, node, offset = node_passages(net)
    return ration_by_schedule(net.ac_dep_time_s, ptr, node, offset, headway_s, quantum_s)


def delay_metrics(delay_s: np.ndarray) -> dict:
    """Episode scalars of a plan: total and maximum delay, flights delayed."""
    d = np.asarray(delay_s, dtype=np.float64)
    return {
        "dcb_delay_total_s": float(d.sum()),
        "dcb_delay_max_s": float(d.max(initial=0.0)),
        "dcb_delayed_flights": int((d > 0).sum()),
    }

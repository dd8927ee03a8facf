"""The ``rich`` observation features (beyond the reference's information): how they are computed.

Ownship, appended after the 5 base features: heading (sin, cos mapped to [0, 1]), remaining
route fraction, distance to the active waypoint (the next hub's zone) over
``WAYPOINT_SCALE`` x the communication range. Intruder rows, after the 3 base features: bearing
relative to the ownship's heading (sin, cos), closure rate over twice the fastest cruise TAS,
time to closest approach over ``TCPA_HORIZON_S`` (1 when diverging), crossing remaining routes.

The ``rich-priority`` set adds one intruder feature, ``right_of_way``: 1 when the intruder comes
before the ownship in a fixed order of the aircraft (took off earlier; at the same time, the
lower schedule index), else 0. Two aircraft in mirror-image geometries otherwise see the same
rows and, sharing one policy, decide alike; with it exactly one of any pair sees a 1, so the
policy can learn which of the two gives way. The order never changes during an encounter.

The ``rich-plan`` set adds two ownship features from the network's static route-layer plan
(:func:`quietsky.network.layers.route_layer_plan`, the assignment ``layer-by-route`` flies):
the planned layer's altitude over the top layer's (the scale of the target altitude feature)
and the offset of the planned layer from the target layer, ``((planned - target) / (L - 1) +
1) / 2`` (0.5: on the plan). A policy may follow the plan, which keeps crossing routes apart, or
leave it where that is quieter or clears a conflict; the plan is computed from the network
alone, for any network.
"""

from __future__ import annotations

import functools

import numpy as np

from quietsky.network.layers import route_layer_plan
from quietsky.sim.separation import remaining_paths_intersect
from quietsky.units import M_TO_FT

RICH_OWN_FEATURES = ("heading_sin", "heading_cos", "route_remaining", "waypoint_distance")
RICH_INTRUDER_FEATURES = (
    "bearing_sin",
    "bearing_cos",
    "closure_rate",
    "time_to_closest",
    "paths_cross",
)
PRIORITY_INTRUDER_FEATURES = RICH_INTRUDER_FEATURES + ("right_of_way",)
PLAN_OWN_FEATURES = ("planned_altitude", "plan_offset")
TCPA_HORIZON_S = 120.0  # time to closest approach is scaled by this (1: diverging or later)
WAYPOINT_SCALE = 4.0  # distance to the active waypoint in units of the communication range


def rich_own_features(sim, own, w, hi: int) -> None:
    """Ownship features 5-8 of the ``rich`` set: heading (sin, cos mapped to [0, 1]), the
    remaining route fraction, and the distance to the active waypoint (the next hub's zone)."""
    st, net = sim.state, sim.net
    d_comm = net.scenario.separation.communication_distance_m
    ux, uy = st.ux[:, :hi], st.uy[:, :hi]
    own[:, :hi, 5] = w * (ux + 1.0) / 2.0
    own[:, :hi, 6] = w * (uy + 1.0) / 2.0
    route = st.route[:, :hi]
    length = net.route_length_m[route]
    own[:, :hi, 7] = w * np.clip((length - st.s_m[:, :hi]) / length, 0.0, 1.0)
    end = net.leg_end_xy_m[st.leg[:, :hi]]
    d = np.hypot(end[..., 0] - st.x_m[:, :hi], end[..., 1] - st.y_m[:, :hi])
    own[:, :hi, 8] = w * np.clip(d / (WAYPOINT_SCALE * d_comm), 0.0, 1.0)


def rich_intruder_features(sim, fo, ft, d) -> np.ndarray:
    """Intruder features 3-7 of the ``rich`` set for pairs (own ``fo``, other ``ft``) [n, 5]:
    bearing relative to the ownship's heading (sin, cos), closure rate over twice the fastest
    cruise TAS, time to closest approach over 120 s (1 when diverging), and whether the
    remaining routes cross, touch or overlap (1) or not (0)."""
    st, net = sim.state, sim.net
    flat = lambda a: a.reshape(-1)  # noqa: E731
    x, y = flat(st.x_m), flat(st.y_m)
    vx, vy = flat(st.ux) * flat(st.gs_mps), flat(st.uy) * flat(st.gs_mps)
    rx, ry = x[ft] - x[fo], y[ft] - y[fo]
    wx, wy = vx[ft] - vx[fo], vy[ft] - vy[fo]
    hx, hy = flat(st.ux)[fo], flat(st.uy)[fo]
    dd = np.maximum(d, 1e-9)
    sin_b = (hx * ry - hy * rx) / dd  # the intruder's direction relative to our heading
    cos_b = (hx * rx + hy * ry) / dd
    closing = -(rx * wx + ry * wy) / dd  # m/s, > 0 when approaching
    vmax = 2.0 * float(sim.tas.max_tas_mps)
    w2 = wx * wx + wy * wy
    with np.errstate(divide="ignore", invalid="ignore"):
        tcpa = np.where(w2 > 1e-12, -(rx * wx + ry * wy) / w2, np.inf)
    t_feat = np.where(tcpa > 0, np.minimum(tcpa / TCPA_HORIZON_S, 1.0), 1.0)
    cross = remaining_paths_intersect(
        net,
        flat(st.route)[fo],
        flat(st.leg)[fo],
        x[fo],
        y[fo],
        flat(st.route)[ft],
        flat(st.leg)[ft],
        x[ft],
        y[ft],
    )
    return np.stack(
        [
            (sin_b + 1.0) / 2.0,
            (cos_b + 1.0) / 2.0,
            np.clip((closing / vmax + 1.0) / 2.0, 0.0, 1.0),
            t_feat,
            cross.astype(np.float64),
        ],
        axis=-1,
    )


def right_of_way(sim, fo, ft) -> np.ndarray:
    """[n] float: 1 where the intruder ``ft`` comes before the ownship ``fo`` (flat slot
    indices) in the order of take-off time, then schedule index; else 0. Strict: of two
    aircraft exactly one has the right of way over the other."""
    st = sim.state
    t, ac = st.t_takeoff_s.reshape(-1), st.ac.reshape(-1)
    first = (t[ft] < t[fo]) | ((t[ft] == t[fo]) & (ac[ft] < ac[fo]))
    return first.astype(np.float64)


@functools.lru_cache(maxsize=16)
def _network_plan(net) -> tuple[np.ndarray, np.ndarray]:
    """(planned layer [R], its altitude over the top layer's [R]) of a network, once per
    network (networks hash by identity)."""
    layer = route_layer_plan(net)
    frac = net.layers_m[layer] * M_TO_FT / float(net.scenario.layers_ft[-1])
    return layer, np.clip(frac, 0.0, 1.0)


def plan_own_features(sim, own, w, hi: int, col: int) -> None:
    """Ownship features ``col``, ``col + 1`` of the ``rich-plan`` set: the planned layer's
    altitude over the top layer's, and the planned layer's offset from the target layer mapped
    to [0, 1] (0.5 on the plan)."""
    st, net = sim.state, sim.net
    layer, frac = _network_plan(net)
    route = st.route[:, :hi]
    offset = (layer[route] - st.layer[:, :hi]) / max(net.num_layers - 1, 1)
    own[:, :hi, col] = w * frac[route]
    own[:, :hi, col + 1] = w * (offset + 1.0) / 2.0

"""A static layer per route: the route-conflict graph of a network, coloured into its layers.

Two routes conflict when their polylines come within a distance of each other anywhere
(crossings, merges, shared links, the parallel reverse corridors). :func:`assign_route_layers`
colours the graph greedily: routes in decreasing order of their number of conflicts (ties: file
order), each taking the highest layer that none of its already-coloured conflicting routes uses,
or, when every layer is taken, the layer used by the fewest of them (ties: higher). Higher layers
come first because they are quieter.

The ``layer-by-route`` rule flies this plan (:mod:`quietsky.policies.baselines`); the
``rich-plan`` observation shows it to a learned policy (:mod:`quietsky.env.rich`).
"""

from __future__ import annotations

import numpy as np

from quietsky.segments import segment_pairs

#: routes conflict when they come within this many times the LOS distance of each other
PLAN_CONFLICT_LOS_MULTIPLE = 2.0


def route_conflicts(net, distance_m: float) -> np.ndarray:
    """[R, R] bool: routes whose polylines come within ``distance_m`` (diagonal False).

    Asked of the network's distinct segments (:mod:`quietsky.segments`): the close segment
    pairs, then routes sharing a close pair, as a product of incidence matrices in row blocks.
    """
    R = net.num_routes
    U = len(net.seg_start_xy_m)
    u, v = segment_pairs(net.seg_start_xy_m, net.seg_end_xy_m, distance_m)
    close = np.zeros((U, U), dtype=np.float32)
    close[u, v] = close[v, u] = 1.0
    rows = np.repeat(np.arange(R), (net.route_segs >= 0).sum(axis=1))
    on = np.zeros((R, U), dtype=np.float32)  # route r flies segment u
    on[rows, net.route_segs[net.route_segs >= 0]] = 1.0
    near = on @ close  # [R, U]: segments close to some segment of route r
    out = np.zeros((R, R), dtype=bool)
    for lo in range(0, R, 1024):
        out[lo : lo + 1024] = (near[lo : lo + 1024] @ on.T) > 0
    np.fill_diagonal(out, False)
    return out


def assign_route_layers(conflict: np.ndarray, num_layers: int) -> np.ndarray:
    """Greedy colouring of the conflict graph into layers (rule in the module docstring)."""
    R = conflict.shape[0]
    degree = conflict.sum(axis=1)
    order = sorted(range(R), key=lambda r: (-degree[r], r))
    layer = np.full(R, -1, dtype=np.int64)
    for r in order:
        used = layer[conflict[r] & (layer >= 0)]
        counts = np.bincount(used, minlength=num_layers)
        free = np.flatnonzero(counts == 0)
        if free.size:
            layer[r] = free.max()
        else:
            best = counts.min()
            layer[r] = np.flatnonzero(counts == best).max()
    return layer


def route_layer_plan(net) -> np.ndarray:
    """[R] int: each route's layer index in the network's plan (routes conflict within
    :data:`PLAN_CONFLICT_LOS_MULTIPLE` x the LOS distance)."""
    distance_m = PLAN_CONFLICT_LOS_MULTIPLE * net.scenario.separation.los_distance_m
    return assign_route_layers(route_conflicts(net, distance_m), net.num_layers)

"""Where and when each flight passes the network's nodes, as planned.

A node is a vertiport; a flight passes it where its route comes within the vertiport's zone
radius of the centre (the origin at take-off, the hubs on the way, the destination), at the
along-route distance of its closest approach. Planned times assume the cruise speed from the
start (no acceleration, no holds, no turns): DCB plans with nominal trajectories and leaves the
rest to the tactical layer.
"""

from __future__ import annotations

import numpy as np

from quietsky.units import KT_TO_MPS


def route_nodes(net, chunk: int = 512) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Per route: the vertiports it passes (ordered along the route) and the along-route
    distance (m) of the closest approach to each centre."""
    legs = net.route_legs_xy_m  # [R, K, 2, 2], NaN padded
    R, K = legs.shape[:2]
    c = net.vport_xy_m  # [V, 2]
    s0 = np.full((R, K), np.nan)
    k = np.arange(K)
    valid = k[None, :] < net.route_n_legs[:, None]
    g = np.where(valid, net.route_leg_first[:, None] + k[None, :], 0)
    s0[valid] = net.leg_s0_m[g[valid]]
    nodes, dists = [], []
    for lo in range(0, R, chunk):
        a = legs[lo : lo + chunk, :, 0][:, :, None]  # [r, K, 1, 2]
        b = legs[lo : lo + chunk, :, 1][:, :, None]
        ab = b - a
        len2 = (ab**2).sum(-1)
        with np.errstate(invalid="ignore", divide="ignore"):
            t = np.clip(((c[None, None] - a) * ab).sum(-1) / len2, 0.0, 1.0)
        t = np.where(len2 > 0, t, 0.0)
        p = a + t[..., None] * ab
        d = np.hypot(*(p - c[None, None]).transpose(3, 0, 1, 2))  # [r, K, V]
        d = np.where(np.isnan(d), np.inf, d)
        best = np.argmin(d, axis=1)  # [r, V] closest leg
        dmin = np.take_along_axis(d, best[:, None], axis=1)[:, 0]
        tb = np.take_along_axis(t, best[:, None], axis=1)[:, 0]
        s = np.take_along_axis(s0[lo : lo + chunk], best, axis=1) + tb * np.sqrt(
            np.take_along_axis(len2, best[:, None], axis=1)[:, 0]
        )
        for i in range(dmin.shape[0]):
            v = np.flatnonzero(dmin[i] < net.vport_radius_m)
            order = np.argsort(s[i, v], kind="stable")
            nodes.append(v[order])
            dists.append(s[i, v][order])
    return nodes, dists


def node_passages(net) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Planned node passages of every scheduled aircraft, as a CSR table: ``ptr`` [N + 1],
    ``node`` [M] (vertiport index) and ``offset_s`` [M] (seconds after take-off, at the cruise
    speed); aircraft f's passages are ``ptr[f]:ptr[f + 1]``."""
    nodes, dists = route_nodes(net)
    speed = net.scenario.performance.cruise_cas_kt * KT_TO_MPS
    counts = np.array([nodes[r].size for r in net.ac_route], dtype=np.int64)
    ptr = np.concatenate([[0], np.cumsum(counts)])
    node = np.concatenate([nodes[r] for r in net.ac_route] or [np.zeros(0, np.int64)])
    offset = np.concatenate([dists[r] for r in net.ac_route] or [np.zeros(0)]) / speed
    return ptr, node.astype(np.int64), offset

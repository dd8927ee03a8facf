"""Where and when each flight passes the network's nodes, as planned.

Nodes (:func:`network_nodes`) are the vertiports, where routes depart, merge at hubs and
arrive, and the points where two links cross outside every vertiport. A flight passes a
vertiport where its route comes within the vertiport's zone radius of the centre, and a
crossing where its route runs through it (within 1 m), at the along-route distance of its
closest approach. Planned times assume the cruise speed from the
start (no acceleration, no holds, no turns): DCB plans with nominal trajectories and leaves the
rest to the tactical layer.
"""

from __future__ import annotations

import numpy as np

from quietsky.units import KT_TO_MPS

CROSSING_TOL_M = 1.0


def network_nodes(net) -> tuple[np.ndarray, np.ndarray]:
    """``(xy [M, 2], radius [M])``: the vertiports (their zone radii), then every point where
    two links that are not each other's reverse cross outside all vertiport zones (radius
    :data:`CROSSING_TOL_M`), merged when closer than that."""
    from quietsky.segments import segment_pairs

    a, b = net.link_start_xy_m, net.link_end_xy_m
    u, v = segment_pairs(a, b)
    keep = (u != v) & (net.link_reverse[u] != v)
    u, v = u[keep], v[keep]
    r, q = b[u] - a[u], b[v] - a[v]
    den = r[:, 0] * q[:, 1] - r[:, 1] * q[:, 0]
    ok = np.abs(den) > 1e-9  # parallel links touch only at shared ends (vertiports)
    u, v, r, q, den = u[ok], v[ok], r[ok], q[ok], den[ok]
    w = a[v] - a[u]
    t = (w[:, 0] * q[:, 1] - w[:, 1] * q[:, 0]) / den
    pts = a[u] + t[:, None] * r
    far = np.hypot(*(pts[:, None] - net.vport_xy_m[None]).transpose(2, 0, 1))
    pts = pts[(far >= net.vport_radius_m[None]).all(axis=1)]
    merged: list[np.ndarray] = []
    for p in pts[np.lexsort((pts[:, 1], pts[:, 0]))]:
        if not merged or np.hypot(*(p - merged[-1])) >= CROSSING_TOL_M:
            merged.append(p)
    xy = np.vstack([net.vport_xy_m, *merged]) if merged else net.vport_xy_m.copy()
    radius = np.concatenate([net.vport_radius_m, np.full(len(merged), CROSSING_TOL_M)])
    return xy, radius


def route_nodes(net, chunk: int = 512) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Per route: the nodes it passes (ordered along the route) and the along-route distance
    (m) of the closest approach to each."""
    legs = net.route_legs_xy_m  # [R, K, 2, 2], NaN padded
    R, K = legs.shape[:2]
    c, radius = network_nodes(net)  # [M, 2], [M]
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
            v = np.flatnonzero(dmin[i] < radius)
            order = np.argsort(s[i, v], kind="stable")
            nodes.append(v[order])
            dists.append(s[i, v][order])
    return nodes, dists


def node_passages(net) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Planned node passages of every scheduled aircraft, as a CSR table: ``ptr`` [N + 1],
    ``node`` [M] (index into :func:`network_nodes`: vertiports first) and ``offset_s`` [M]
    (seconds after take-off, at the cruise speed); aircraft f's passages are
    ``ptr[f]:ptr[f + 1]``."""
    nodes, dists = route_nodes(net)
    speed = net.scenario.performance.cruise_cas_kt * KT_TO_MPS
    counts = np.array([nodes[r].size for r in net.ac_route], dtype=np.int64)
    ptr = np.concatenate([[0], np.cumsum(counts)])
    node = np.concatenate([nodes[r] for r in net.ac_route] or [np.zeros(0, np.int64)])
    offset = np.concatenate([dists[r] for r in net.ac_route] or [np.zeros(0)]) / speed
    return ptr, node.astype(np.int64), offset

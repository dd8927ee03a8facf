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


def segment_nodes(net, chunk: int = 256):
    """Nodes within their radius of each distinct route segment: ``(seg, node, dist_m,
    along_m)`` for every such pair, where ``along_m`` is the distance from the segment's start
    to the closest approach and ``dist_m`` the distance there. Segments are computed once,
    not per route leg (routes share them)."""
    c, radius = network_nodes(net)  # [M, 2], [M]
    A, B = net.seg_start_xy_m, net.seg_end_xy_m
    out: tuple[list[np.ndarray], ...] = ([], [], [], [])
    for lo in range(0, len(A), chunk):
        a, b = A[lo : lo + chunk, None], B[lo : lo + chunk, None]  # [g, 1, 2]
        ab = b - a
        len2 = (ab**2).sum(-1)  # [g, 1]
        with np.errstate(invalid="ignore", divide="ignore"):
            t = np.clip(((c[None] - a) * ab).sum(-1) / len2, 0.0, 1.0)
        t = np.where(len2 > 0, t, 0.0)  # [g, M]
        p = a + t[..., None] * ab
        d = np.hypot(*(p - c[None]).transpose(2, 0, 1))
        g, v = np.nonzero(d < radius[None])
        out[0].append(g + lo)
        out[1].append(v)
        out[2].append(d[g, v])
        out[3].append(t[g, v] * np.sqrt(len2[g, 0]))
    return tuple(np.concatenate(x) if x else np.zeros(0) for x in out)


def route_nodes(net) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Per route: the nodes it passes (ordered along the route) and the along-route distance
    (m) of the closest approach to each: of the route's legs, the one that comes closest to
    the node (the first of equals), where it comes within the node's radius."""
    seg, node, dist, along = segment_nodes(net)
    R = len(net.route_n_legs)
    # every (route, leg k, node) pair: the legs' segments' candidate nodes
    order = np.argsort(seg, kind="stable")
    seg, node, dist, along = seg[order], node[order], dist[order], along[order]
    starts = np.searchsorted(seg, np.arange(len(net.seg_start_xy_m) + 1))
    route = np.repeat(np.arange(R), net.route_n_legs)
    k = np.arange(route.size) - np.repeat(
        np.cumsum(net.route_n_legs) - net.route_n_legs, net.route_n_legs
    )
    leg = net.route_leg_first[route] + k
    sg = net.leg_seg[leg]
    n_pairs = starts[sg + 1] - starts[sg]
    row = np.repeat(np.arange(leg.size), n_pairs)
    pair = np.repeat(starts[sg], n_pairs) + (
        np.arange(row.size) - np.repeat(np.cumsum(n_pairs) - n_pairs, n_pairs)
    )
    r, kk, v = route[row], k[row], node[pair]
    s_m = net.leg_s0_m[leg[row]] + along[pair]
    # per (route, node): the closest leg, the first of equals
    best = np.lexsort((kk, dist[pair], v, r))
    r, v, s_m = r[best], v[best], s_m[best]
    first = np.ones(r.size, dtype=bool)
    first[1:] = (r[1:] != r[:-1]) | (v[1:] != v[:-1])
    r, v, s_m = r[first], v[first], s_m[first]
    # along each route, by distance (ties by node index)
    o = np.lexsort((v, s_m, r))
    r, v, s_m = r[o], v[o], s_m[o]
    cut = np.searchsorted(r, np.arange(1, R))
    return list(np.split(v, cut)), list(np.split(s_m, cut))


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

"""Compiled separation: continuous LOS over the substeps (``recorder.record_clean_los``), the
neighbour list (grid search, refresh, dropped pairs), and the paper protocol's LOS flags and
intruder filter with the reference filters of :mod:`quietsky.sim.separation`."""

from __future__ import annotations

import math

import numba
import numpy as np

from quietsky.sim.kernels.npmath import clip01, np_max, np_min


@numba.njit(cache=True, inline="always")
def _slot_position(k, e, a, act, row, k_last, x0, y0, alt0, ux, uy, tas0, xp, yp, altp, dt):
    """StepMotion.positions of slot (e, a) at substep k: x, y, alt, flying."""
    c = row[e, a]
    if c >= 0:
        x, y, alt = xp[k, c], yp[k, c], altp[k, c]
    else:
        run = tas0[e, a] * (dt * (k + 1.0))
        x = x0[e, a] + ux[e, a] * run
        y = y0[e, a] + uy[e, a] * run
        alt = alt0[e, a]
    return x, y, alt, act[e, a] and k <= k_last[e, a]


@numba.njit(cache=True)
def clean_los(
    pe, pi, pj, idx, act, row, k_last, x0, y0, alt0, ux, uy, tas0, xp, yp, altp,
    cand_los, los_events, los_seconds, min_sep, dt, S, d_los,
):  # fmt: skip
    """``recorder.record_clean_los`` for the pairs ``(pe, pi, pj)``: continuous LOS over the ``S``
    substeps adds onsets to ``los_events``, seconds to ``los_seconds`` and lowers ``min_sep`` (m);
    ``cand_los[idx]`` carries each pair's LOS state into the next step."""
    E = los_events.shape[0]
    seconds = np.zeros(E)
    d_los2 = d_los * d_los
    for p in range(pe.size):
        e, i, j = pe[p], pi[p], pj[p]
        rx = x0[e, i] - x0[e, j]
        ry = y0[e, i] - y0[e, j]
        rz = alt0[e, i] - alt0[e, j]
        start_in = cand_los[idx[p]]
        onsets = 0
        los_s = 0.0
        d_lo = np.inf
        end_in = False
        for k in range(S):
            xi, yi, zi, fi = _slot_position(
                k, e, i, act, row, k_last, x0, y0, alt0, ux, uy, tas0, xp, yp, altp, dt
            )
            xj, yj, zj, fj = _slot_position(
                k, e, j, act, row, k_last, x0, y0, alt0, ux, uy, tas0, xp, yp, altp, dt
            )
            sx, sy, sz = xi - xj, yi - yj, zi - zj
            both = fi and fj
            # los_in_interval from (rx, ry, rz) to (sx, sy, sz)
            wx, wy, wz = sx - rx, sy - ry, sz - rz
            ww = wx * wx + wy * wy + wz * wz
            b = rx * wx + ry * wy + rz * wz
            c = rx * rx + ry * ry + rz * rz
            moving = ww > 0
            safe_ww = ww if moving else 1.0
            u = clip01(-b / safe_ww) if moving else 0.0
            px, py, pz = rx + wx * u, ry + wy * u, rz + wz * u
            d_min = np.sqrt(px * px + py * py + pz * pz)
            c0 = c - d_los2
            disc = b * b - ww * c0
            root = np.sqrt(np_max(disc, 0.0))
            span = clip01((root - b) / safe_ww) - clip01((-b - root) / safe_ww)
            if moving:
                frac = span if disc > 0 else 0.0
            else:
                frac = 1.0 if c0 < 0 else 0.0
            t_los = frac * dt
            # onsets, time in LOS, minimum separation (recorder.record_clean_los)
            if both and d_min < d_los and not start_in:
                onsets += 1
            v = t_los if both else 0.0
            los_s = v if k == 0 else los_s + v
            d_lo = min(d_lo, d_min if both else np.inf)
            end_in = both and (sx * sx + sy * sy + sz * sz < d_los2)
            start_in = end_in
            rx, ry, rz = sx, sy, sz
        los_events[e] += onsets
        seconds[e] += los_s
        if d_lo < min_sep[e]:
            min_sep[e] = d_lo
        cand_los[idx[p]] = end_in
    for e in range(E):
        los_seconds[e] += seconds[e]


@numba.njit(cache=True)
def close_pairs(fe, fa, x, y, alt, radius_h, radius_v, rank_key):
    """:func:`quietsky.sim.separation.close_pairs` on the masked points ``(fe, fa)`` with
    positions ``x, y, alt`` [n]: the same pairs in the same order. ``rank_key`` [n] is its
    (env, x) key; ranks break ties by index (a stable sort)."""
    n = fe.size
    xmin = x.min()
    ymin = y.min()
    cx = np.empty(n, dtype=np.int64)
    cy = np.empty(n, dtype=np.int64)
    for p in range(n):
        cx[p] = np.int64(np.floor((x[p] - xmin) / radius_h))
        cy[p] = np.int64(np.floor((y[p] - ymin) / radius_h)) + 1
    rows = cy.max() + 2
    cols = cx.max() + 2
    key = (fe * cols + cx) * rows + cy
    order = np.argsort(key, kind="mergesort")
    ks = key[order]
    r2 = radius_h * radius_h
    check_v = np.isfinite(radius_v)
    cap = 16 * n + 16
    pp = np.empty(cap, dtype=np.int64)
    qq = np.empty(cap, dtype=np.int64)
    m = 0
    for u in range(n):
        for c in range(5):  # own cell (later points), then the half stencil
            if c == 0:
                lo, hi = u + 1, np.searchsorted(ks, ks[u], side="right")
            else:
                dcx = 0 if c == 1 else 1
                dcy = 1 if c == 1 else c - 3
                t = ks[u] + dcx * rows + dcy
                lo = np.searchsorted(ks, t, side="left")
                hi = np.searchsorted(ks, t, side="right")
            for v in range(lo, hi):
                p, q = order[u], order[v]
                dx = x[p] - x[q]
                dy = y[p] - y[q]
                if not dx * dx + dy * dy < r2:
                    continue
                if check_v and not abs(alt[p] - alt[q]) < radius_v:
                    continue
                if m == cap:
                    cap *= 2
                    pp2 = np.empty(cap, dtype=np.int64)
                    qq2 = np.empty(cap, dtype=np.int64)
                    pp2[:m] = pp[:m]
                    qq2[:m] = qq[:m]
                    pp, qq = pp2, qq2
                pp[m] = p
                qq[m] = q
                m += 1
    rank = np.empty(n, dtype=np.int64)
    by_x = np.argsort(rank_key, kind="mergesort")
    for r in range(n):
        rank[by_x[r]] = r
    pair_key = np.empty(m, dtype=np.int64)
    for k in range(m):
        rp, rq = rank[pp[k]], rank[qq[k]]
        pair_key[k] = min(rp, rq) * n + max(rp, rq)
    srt = np.argsort(pair_key)  # unique keys: any sort gives this order
    ce = np.empty(m, dtype=np.int64)
    ci = np.empty(m, dtype=np.int64)
    cj = np.empty(m, dtype=np.int64)
    for k in range(m):
        p, q = pp[srt[k]], qq[srt[k]]
        ce[k] = fe[p]
        ci[k] = min(fa[p], fa[q])
        cj[k] = max(fa[p], fa[q])
    return ce, ci, cj


@numba.njit(cache=True)
def refresh_pairs(ce, ci, cj, A, x, y, alt):
    """Flat slot indices and current separations of the listed pairs (flat state arrays)."""
    m = ce.size
    fi = np.empty(m, dtype=np.int64)
    fj = np.empty(m, dtype=np.int64)
    d2 = np.empty(m)
    dz = np.empty(m)
    for k in range(m):
        a = ce[k] * A + ci[k]
        b = ce[k] * A + cj[k]
        fi[k] = a
        fj[k] = b
        dx = x[a] - x[b]
        dy = y[a] - y[b]
        d2[k] = dx * dx + dy * dy
        dz[k] = alt[a] - alt[b]
    return fi, fj, d2, dz


@numba.njit(cache=True)
def drop_pairs(gone, ce, ci, cj, fi, fj, d2, dz, los):
    """The neighbour list without the pairs that have an end in ``gone`` (flat [E * A] bool):
    ``Simulator._free_arrived``'s filter of the ``CAND_FIELDS`` arrays, in one pass."""
    m = ce.size
    n = 0
    for k in range(m):
        if not (gone[fi[k]] or gone[fj[k]]):
            n += 1
    o = (
        np.empty(n, dtype=ce.dtype), np.empty(n, dtype=ci.dtype), np.empty(n, dtype=cj.dtype),
        np.empty(n, dtype=fi.dtype), np.empty(n, dtype=fj.dtype), np.empty(n, dtype=d2.dtype),
        np.empty(n, dtype=dz.dtype), np.empty(n, dtype=los.dtype),
    )  # fmt: skip
    r = 0
    for k in range(m):
        if not (gone[fi[k]] or gone[fj[k]]):
            o[0][r], o[1][r], o[2][r], o[3][r] = ce[k], ci[k], cj[k], fi[k]
            o[4][r], o[5][r], o[6][r], o[7][r] = fj[k], d2[k], dz[k], los[k]
            r += 1
    return o


@numba.njit(cache=True, inline="always")
def _point_segment_distance(px, py, ax, ay, bx, by):  # geometry.point_segment_distance_m
    dx, dy = bx - ax, by - ay
    ll = dx * dx + dy * dy
    t = ((px - ax) * dx + (py - ay) * dy) / ll if ll > 0 else 0.0
    t = np_min(np_max(t, 0.0), 1.0)
    return math.hypot(px - (ax + t * dx), py - (ay + t * dy))


@numba.njit(cache=True)
def _segments_intersect(p1x, p1y, p2x, p2y, q1x, q1y, q2x, q2y, tol):
    """:func:`quietsky.geometry.segments_intersect` for one pair of segments."""
    rx, ry = p2x - p1x, p2y - p1y
    sx, sy = q2x - q1x, q2y - q1y
    o1 = rx * (q1y - p1y) - ry * (q1x - p1x)
    o2 = rx * (q2y - p1y) - ry * (q2x - p1x)
    o3 = sx * (p1y - q1y) - sy * (p1x - q1x)
    o4 = sx * (p2y - q1y) - sy * (p2x - q1x)
    if o1 * o2 < 0 and o3 * o4 < 0:
        return True
    d = _point_segment_distance(q1x, q1y, p1x, p1y, p2x, p2y)
    d = np_min(d, _point_segment_distance(q2x, q2y, p1x, p1y, p2x, p2y))
    d = np_min(d, _point_segment_distance(p1x, p1y, q1x, q1y, q2x, q2y))
    d = np_min(d, _point_segment_distance(p2x, p2y, q1x, q1y, q2x, q2y))
    return d <= tol


@numba.njit(cache=True)
def _paths_meet(suffix, route_segs, route_first, leg_last, g, rh, h, include_current):
    """:func:`quietsky.segments.paths_meet` for one pair."""
    G = suffix.shape[0] - 1
    if include_current:
        row = g
        k0 = h - route_first[rh]
    else:
        row = g + 1 if g < leg_last[g] else G
        k0 = h - route_first[rh] + 1
    for k in range(route_segs.shape[1]):
        v = route_segs[rh, k]
        if k >= k0 and v >= 0:
            word = suffix[row, v >> 6]
            if (word >> np.uint64(v & 63)) & np.uint64(1):
                return True
    return False


@numba.njit(cache=True)
def _remaining_paths_intersect(
    ri, gi, xi, yi, rj, gj, xj, yj, suffix, route_segs, route_first, leg_last, leg_end_xy,
    route_legs_xy,
):  # fmt: skip
    """:func:`quietsky.sim.separation.remaining_paths_intersect` for one pair."""
    if _paths_meet(suffix, route_segs, route_first, leg_last, gi, rj, gj, False):
        return True
    if not _paths_meet(suffix, route_segs, route_first, leg_last, gi, rj, gj, True):
        return False
    ex_i, ey_i = leg_end_xy[gi, 0], leg_end_xy[gi, 1]
    ex_j, ey_j = leg_end_xy[gj, 0], leg_end_xy[gj, 1]
    if _segments_intersect(xi, yi, ex_i, ey_i, xj, yj, ex_j, ey_j, 1e-3):
        return True
    K = route_legs_xy.shape[1]
    for side in range(2):
        if side == 0:
            px, py, ex, ey, r, g = xi, yi, ex_i, ey_i, rj, gj
        else:
            px, py, ex, ey, r, g = xj, yj, ex_j, ey_j, ri, gi
        first = g - route_first[r]
        for k in range(K):
            if k > first and _segments_intersect(
                px, py, ex, ey, route_legs_xy[r, k, 0, 0], route_legs_xy[r, k, 0, 1],
                route_legs_xy[r, k, 1, 0], route_legs_xy[r, k, 1, 1], 1e-3,
            ):  # fmt: skip
                return True
    return False


@numba.njit(cache=True)
def paper_los_flags(
    ce, ci, cj, x, y, alt, zi, zb_link, link_reverse, route, leg, own, d_los2, suffix,
    route_segs, route_first, leg_last, leg_end_xy, route_legs_xy,
):  # fmt: skip
    """The paper LOS flags [E, W] of ``recorder.record_paper_samples``: each end that may count as
    ownship (``own``) of a pair within d_los that the reference filters (f), (g), (e) keep."""
    E, W = own.shape
    flag = np.zeros((E, W), dtype=np.bool_)
    for k in range(ce.size):
        e, i, j = ce[k], ci[k], cj[k]
        dx = x[e, i] - x[e, j]
        dy = y[e, i] - y[e, j]
        dz = alt[e, i] - alt[e, j]
        if not dx * dx + dy * dy + dz * dz < d_los2:
            continue
        li, lj = zb_link[zi[e, i]], zb_link[zi[e, j]]
        if li >= 0 and lj >= 0 and (li == lj or link_reverse[max(li, 0)] == lj):
            continue
        if not _remaining_paths_intersect(
            route[e, i], leg[e, i], x[e, i], y[e, i], route[e, j], leg[e, j], x[e, j], y[e, j],
            suffix, route_segs, route_first, leg_last, leg_end_xy, route_legs_xy,
        ):  # fmt: skip
            continue
        flag[e, i] |= own[e, i]
        flag[e, j] |= own[e, j]
    return flag


@numba.njit(cache=True)
def paper_intruder_keep(
    fo, ft, d, A, route, s_m, leg, x, y, zone_iv, zb_link, link_reverse, route_length, goal_m,
    los_m, suffix, route_segs, route_first, leg_last, leg_end_xy, route_legs_xy,
):  # fmt: skip
    """:func:`quietsky.env.pairs.paper_intruder_filter` over directed pairs of flat slot
    indices (flat state arrays)."""
    keep = np.zeros(fo.size, dtype=np.bool_)
    for k in range(fo.size):
        i, j = fo[k], ft[k]
        if route_length[route[j]] - s_m[j] < goal_m and d[k] > los_m:
            continue
        li, lj = zb_link[zone_iv[i]], zb_link[zone_iv[j]]
        if li >= 0 and lj >= 0 and (li == lj or link_reverse[max(li, 0)] == lj):
            continue
        keep[k] = _remaining_paths_intersect(
            route[i], leg[i], x[i], y[i], route[j], leg[j], x[j], y[j], suffix, route_segs,
            route_first, leg_last, leg_end_xy, route_legs_xy,
        )  # fmt: skip
    return keep

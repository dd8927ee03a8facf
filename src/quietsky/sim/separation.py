"""Separation geometry: close pairs, loss of separation within a substep, the reference filter.

All functions are pure and vectorised. Pair lists are sparse ``(env, i, j)`` index arrays with
``i < j``; a dense ``[E, A, A]`` pass is only used to find the candidates.

Loss of separation (LOS) is a 3-D distance below ``d_los`` (150 m). Between two samples each
aircraft is taken to move in a straight line, so the relative position is linear in time and the
closest approach, and the exact time spent below ``d_los``, follow from one quadratic
(:func:`los_in_interval`). Fast crossings between samples are therefore never missed.
"""

from __future__ import annotations

import numpy as np

from quietsky.geometry import segments_intersect
from quietsky.segments import paths_meet


def close_pairs(
    x_m: np.ndarray,
    y_m: np.ndarray,
    alt_m: np.ndarray,
    mask: np.ndarray,
    radius_h_m: float,
    radius_v_m: float = np.inf,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairs ``(e, i, j)``, i < j, both in ``mask`` [E, W], closer than both radii.

    Horizontal distance < ``radius_h_m`` and |altitude difference| < ``radius_v_m``; positions
    [E, W] in metres. A uniform grid of ``radius_h_m`` cells, batched over envs
    (:func:`grid_candidates`): only aircraft in the same or a neighbouring cell are tested, so
    the work grows with the aircraft and their nearby pairs, never with W^2 or with a strip of
    the city. Pairs come out in a fixed order: by the (env, x) rank of their lower-ranked end,
    then of the other (the order of the sort-and-sweep search this replaced, so results that
    sum over pairs are unchanged to the bit).
    """
    fe, fa = np.nonzero(mask)
    if fe.size < 2:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, empty
    x, y = x_m[fe, fa], y_m[fe, fa]
    p, q = grid_candidates(fe, x, y, radius_h_m)
    dx = x[p] - x[q]
    dy = y[p] - y[q]
    ok = dx * dx + dy * dy < radius_h_m * radius_h_m
    if np.isfinite(radius_v_m):
        ok &= np.abs(alt_m[fe[p], fa[p]] - alt_m[fe[q], fa[q]]) < radius_v_m
    p, q = p[ok], q[ok]
    # the fixed order: (env, x) ranks, ties by index (a stable sort)
    span = float(np.ptp(x)) + 2.0 * radius_h_m + 1.0
    rank = np.empty(fe.size, dtype=np.int64)
    rank[np.argsort(fe * span + (x - x.min()), kind="stable")] = np.arange(fe.size)
    lo, hi = np.minimum(rank[p], rank[q]), np.maximum(rank[p], rank[q])
    order = np.argsort(lo * fe.size + hi, kind="stable")
    p, q = p[order], q[order]
    i, j = fa[p], fa[q]
    return fe[p], np.minimum(i, j), np.maximum(i, j)


#: the half stencil of a cell: itself (pairs within it once) and four of its eight neighbours
_HALF_STENCIL = ((0, 1), (1, -1), (1, 0), (1, 1))


def grid_candidates(
    env: np.ndarray, x_m: np.ndarray, y_m: np.ndarray, cell_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs ``(p, q)``, p != q, each unordered pair once, of points in the same env
    whose cells of ``cell_m`` metres are the same or adjacent: every pair closer than
    ``cell_m`` is among them. Points [n] (env int, x and y in metres).

    The points are sorted by (env, cell column, cell row); each point finds its own cell's
    later points and the points of four neighbouring cells by binary search, so the work is
    ``O(n log n)`` plus the candidates (about ``4.5 x`` the pairs closer than ``cell_m`` at
    uniform density).
    """
    cx = np.floor((x_m - x_m.min()) / cell_m).astype(np.int64)
    cy = np.floor((y_m - y_m.min()) / cell_m).astype(np.int64) + 1  # a free row below
    rows = int(cy.max()) + 2  # and one above
    cols = int(cx.max()) + 2  # a free column right of every env's block
    key = (env * cols + cx) * rows + cy
    order = np.argsort(key, kind="stable")
    ks = key[order]
    n = ks.size
    starts = [np.arange(1, n + 1)]  # own cell: the points after this one
    stops = [np.searchsorted(ks, ks, side="right")]
    for dcx, dcy in _HALF_STENCIL:
        target = ks + dcx * rows + dcy
        starts.append(np.searchsorted(ks, target, side="left"))
        stops.append(np.searchsorted(ks, target, side="right"))
    start = np.concatenate(starts)
    counts = np.maximum(np.concatenate(stops) - start, 0)
    total = int(counts.sum())
    first = np.repeat(np.tile(np.arange(n), len(starts)), counts)
    nth = np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)
    second = np.repeat(start, counts) + nth
    return order[first], order[second]


def cross_pairs(
    e_p: np.ndarray,
    x_p: np.ndarray,
    y_p: np.ndarray,
    e_q: np.ndarray,
    x_q: np.ndarray,
    y_q: np.ndarray,
    radius_m: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs ``(p, q)`` of points of set P and set Q in the same env closer than
    ``radius_m`` horizontally (metres; env arrays int). Sort and sweep in x, as
    the reference search before :func:`close_pairs` moved to a grid: the work grows with the
    pairs less than the radius apart in x, never with |P| x |Q|."""
    empty = np.zeros(0, dtype=np.int64)
    if e_p.size == 0 or e_q.size == 0 or not radius_m > 0:
        return empty, empty
    lo = min(float(x_p.min()), float(x_q.min()))
    span = max(float(x_p.max()), float(x_q.max())) - lo + 2.0 * radius_m + 1.0
    key_q = e_q * span + (x_q - lo)
    order = np.argsort(key_q, kind="stable")
    key_q = key_q[order]
    key_p = e_p * span + (x_p - lo)
    start = np.searchsorted(key_q, key_p - radius_m, side="left")
    stop = np.searchsorted(key_q, key_p + radius_m, side="right")
    counts = stop - start
    total = int(counts.sum())
    p = np.repeat(np.arange(e_p.size), counts)
    q = order[start[p] + np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)]
    dx = x_p[p] - x_q[q]
    dy = y_p[p] - y_q[q]
    ok = (dx * dx + dy * dy < radius_m * radius_m) & (e_p[p] == e_q[q])
    return p[ok], q[ok]


def los_in_interval(
    r0: tuple[np.ndarray, np.ndarray, np.ndarray],
    r1: tuple[np.ndarray, np.ndarray, np.ndarray],
    dt_s: float,
    d_los_m: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Minimum distance and time below ``d_los_m`` for a relative position moving r0 -> r1.

    ``r0``, ``r1``: (dx, dy, dz) relative positions (m, arrays of one shape) at the start and end
    of an interval of ``dt_s`` seconds, joined by a straight line. Returns ``(d_min_m, t_los_s)``.
    """
    wx, wy, wz = r1[0] - r0[0], r1[1] - r0[1], r1[2] - r0[2]
    ww = wx * wx + wy * wy + wz * wz
    b = r0[0] * wx + r0[1] * wy + r0[2] * wz
    c = r0[0] * r0[0] + r0[1] * r0[1] + r0[2] * r0[2]
    moving = ww > 0
    safe_ww = np.where(moving, ww, 1.0)
    u_star = np.where(moving, np.clip(-b / safe_ww, 0.0, 1.0), 0.0)
    px, py, pz = r0[0] + wx * u_star, r0[1] + wy * u_star, r0[2] + wz * u_star
    d_min = np.sqrt(px * px + py * py + pz * pz)
    c0 = c - d_los_m * d_los_m
    disc = b * b - ww * c0
    root = np.sqrt(np.maximum(disc, 0.0))
    span = np.clip((root - b) / safe_ww, 0.0, 1.0) - np.clip((-b - root) / safe_ww, 0.0, 1.0)
    frac = np.where(moving, np.where(disc > 0, span, 0.0), c0 < 0)
    return d_min, frac * dt_s


def remaining_paths_intersect(
    net, route_i, leg_i, x_i, y_i, route_j, leg_j, x_j, y_j
) -> np.ndarray:
    """Reference filter (e) of spec 3.3: do the two remaining paths cross, touch or overlap?

    A remaining path is the current position, then the end of the current leg, then every later
    waypoint of the route. All arguments are [P] arrays (global leg indices); returns [P] bool.
    Static tables settle most pairs: the later full legs already intersect, or not even the full
    current legs do; only the rest need segment tests on the partial current legs.
    """
    hit = legs_meet(net, leg_i, route_j, leg_j, include_current=False)
    open_ = ~hit
    open_[open_] = legs_meet(net, leg_i[open_], route_j[open_], leg_j[open_], include_current=True)
    if open_.any():
        idx = np.flatnonzero(open_)
        hit[idx] = _partial_paths_intersect(
            net,
            route_i[idx],
            leg_i[idx],
            x_i[idx],
            y_i[idx],
            route_j[idx],
            leg_j[idx],
            x_j[idx],
            y_j[idx],
        )
    return hit


def legs_meet(net, leg_i, route_j, leg_j, include_current: bool) -> np.ndarray:
    """[P] bool: does a full leg of i's route after ``leg_i`` meet one of j's after ``leg_j``
    (from them on with ``include_current``)? Static tables of :mod:`quietsky.segments`."""
    if leg_i.size == 0:
        return np.zeros(0, dtype=bool)
    return paths_meet(
        net.suffix_hits,
        net.route_segs,
        net.route_leg_first,
        net.leg_last,
        leg_i,
        route_j,
        leg_j,
        include_current,
    )


def _partial_paths_intersect(net, route_i, leg_i, x_i, y_i, route_j, leg_j, x_j, y_j):
    """Segment tests for pairs whose later full legs do not intersect (so only the partial
    current legs can make the paths meet)."""
    p_i = np.stack([x_i, y_i], axis=-1)
    p_j = np.stack([x_j, y_j], axis=-1)
    e_i = net.leg_end_xy_m[leg_i]
    e_j = net.leg_end_xy_m[leg_j]
    hit = segments_intersect(p_i, e_i, p_j, e_j)
    k = np.arange(net.max_legs)
    for p, e, route, leg in ((p_i, e_i, route_j, leg_j), (p_j, e_j, route_i, leg_i)):
        legs = net.route_legs_xy_m[route]  # [P, K, 2, 2]
        later = k[None, :] > (leg - net.route_leg_first[route])[:, None]
        cross = segments_intersect(p[:, None], e[:, None], legs[:, :, 0], legs[:, :, 1])
        hit |= (cross & later).any(axis=1)
    return hit


def paper_link_filter(
    link_i: np.ndarray, link_j: np.ndarray, link_reverse: np.ndarray
) -> np.ndarray:
    """Reference filters (f) and (g): False when both have a link and it is the same or reversed."""
    both = (link_i >= 0) & (link_j >= 0)
    same = link_i == link_j
    rev = link_reverse[np.maximum(link_i, 0)] == link_j
    return ~(both & (same | rev))


def pairs_with(
    x_m: np.ndarray,
    y_m: np.ndarray,
    alt_m: np.ndarray,
    mask: np.ndarray,
    e_new: np.ndarray,
    a_new: np.ndarray,
    radius_h_m: float,
    radius_v_m: float = np.inf,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairs ``(e, i, j)``, i < j, between the slots ``(e_new, a_new)`` and every slot in ``mask``.

    Used to add newly airborne aircraft to a neighbour list without a full rebuild. A pair of two
    new slots appears once.
    """
    dx = x_m[e_new] - x_m[e_new, a_new][:, None]
    dy = y_m[e_new] - y_m[e_new, a_new][:, None]
    m = mask[e_new] & (dx * dx + dy * dy < radius_h_m * radius_h_m)
    if np.isfinite(radius_v_m):
        m &= np.abs(alt_m[e_new] - alt_m[e_new, a_new][:, None]) < radius_v_m
    is_new = np.zeros(mask.shape, dtype=bool)
    is_new[e_new, a_new] = True
    cols = np.arange(mask.shape[1])[None, :]
    # a new-new pair is kept from the row of its lower slot only; never a slot with itself
    m &= ~is_new[e_new] | (cols > a_new[:, None])
    rows, other = np.nonzero(m)
    e = e_new[rows]
    a = a_new[rows]
    return e, np.minimum(a, other), np.maximum(a, other)

"""Compiled observation kernels (numba): the nearest-K intruder ranking and the intruder rows of
:func:`quietsky.env.observation.build_observation`.

:func:`quietsky.env.observation._rank_nearest` and the numpy row fill are the reference: the
ranks are those of the same total order (ownship, distance to 1/1024 m, input position), and the
rows hold the same float64 values rounded to float32, so observations are identical bit for bit
(tests compare them). Used when the simulator runs its compiled kernels
(``SimConfig.kernel``); numba is optional (the ``fast`` extra).
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def rank_nearest(group, d_m, n_groups, K):
    """``min(rank, K)`` of each pair among the pairs of its ``group`` (0 <= group < n_groups)
    by distance to 1/1024 m, ties in input order: ``_rank_nearest``'s ranks below ``K``, and
    ``K`` for every pair beyond the ``K`` nearest (the caller keeps only those below ``K``).

    Each group keeps a sorted buffer of its ``K`` nearest so far, so the work is linear in the
    pairs (plus the buffer insertions), not ``m log m`` per group."""
    n = group.size
    rank = np.full(n, K, dtype=np.int64)
    if n == 0:
        return rank
    count = np.zeros(n_groups + 1, dtype=np.int64)
    for p in range(n):
        count[group[p] + 1] += 1
    for g in range(n_groups):
        count[g + 1] += count[g]
    pos = count[:-1].copy()
    order = np.empty(n, dtype=np.int64)  # by group, input order within a group
    for p in range(n):
        order[pos[group[p]]] = p
        pos[group[p]] += 1
    bd = np.empty(K, dtype=np.int64)  # the buffer: quantised distances, ascending
    bp = np.empty(K, dtype=np.int64)  # and their pairs
    for g in range(n_groups):
        c = 0
        for u in range(count[g], count[g + 1]):
            p = order[u]
            v = d_m[p] * 1024.0
            dq = np.int64(v if v < 2.0**22 - 1 else 2.0**22 - 1)
            if c == K and dq >= bd[K - 1]:  # not nearer than the K-th: a later equal loses
                continue
            i = c if c < K else K - 1
            while i > 0 and bd[i - 1] > dq:  # strictly: an earlier equal stays first
                bd[i] = bd[i - 1]
                bp[i] = bp[i - 1]
                i -= 1
            bd[i] = dq
            bp[i] = p
            if c < K:
                c += 1
        for r in range(c):
            rank[bp[r]] = r
    return rank


@numba.njit(cache=True)
def fill_intruders(intr, mask, fo, ft, d, dz, rank, K, prev, d_comm, m_to_ft, span_ft):
    """Rows ``fo * K + rank`` of ``intr`` [E * A * K, G] (features 0-2) and ``mask``, for the
    pairs ranked below ``K``; returns the kept pairs' indices."""
    kept = np.empty(fo.size, dtype=np.int64)
    n = 0
    for p in range(fo.size):
        k = rank[p]
        if k >= K:
            continue
        row = fo[p] * K + k
        intr[row, 0] = d[p] / d_comm
        v = (dz[p] * m_to_ft / span_ft + 1.0) / 2.0
        intr[row, 1] = min(max(v, 0.0), 1.0) if v == v else v
        intr[row, 2] = prev[ft[p]] / 2.0
        mask[row] = True
        kept[n] = p
        n += 1
    return kept[:n]


@numba.njit(cache=True)
def own_rows(
    own, airborne, done_now, alt, tgt, prev, zone_iv, zb_zone, ambient, route, layer, s_m, ac,
    route_length, hi, alt_scale, a_lo, a_span, num_layers,
):  # fmt: skip
    """The base ownship features 0-4 (into ``own``, the first ``hi`` slots), the action mask
    and the per-slot arrays of :class:`~quietsky.env.observation.Observation`."""
    E, A = airborne.shape
    mask = np.zeros((E, A, 3), dtype=np.bool_)
    route_o = np.zeros((E, A), dtype=np.int64)
    layer_o = np.zeros((E, A), dtype=np.int64)
    remaining = np.zeros((E, A))
    aircraft = np.full((E, A), -1, dtype=np.int64)
    for e in range(E):
        for a in range(A):
            mask[e, a, 1] = True
            act = airborne[e, a]
            if act:
                route_o[e, a] = route[e, a]
                layer_o[e, a] = layer[e, a]
                remaining[e, a] = route_length[route[e, a]] - s_m[e, a]
                aircraft[e, a] = ac[e, a]
            if a >= hi:
                continue
            w = 1.0 if (act or done_now[e, a]) else 0.0
            level = act and alt[e, a] == tgt[e, a]
            mask[e, a, 0] = level and layer[e, a] > 0
            mask[e, a, 2] = level and layer[e, a] < num_layers - 1
            own[e, a, 0] = min(max(alt[e, a] * alt_scale, 0.0), 1.0) * w
            own[e, a, 1] = 1.0 if (alt[e, a] != tgt[e, a] and w == 1.0) else 0.0
            own[e, a, 2] = min(max(tgt[e, a] * alt_scale, 0.0), 1.0) * w
            own[e, a, 3] = prev[e, a] * w / 2.0
            amb = ambient[zb_zone[zone_iv[e, a]]]
            own[e, a, 4] = w * min(max((amb - a_lo) / a_span, 0.0), 1.0)
    return mask, route_o, layer_o, remaining, aircraft


@numba.njit(cache=True)
def pair_table(fi, fj, d2, dz, present, radius2):
    """The directed pairs of :func:`quietsky.env.pairs.pair_table`: every listed pair
    closer than ``sqrt(radius2)`` with both ends present, first as (i, j), then as (j, i)."""
    m = fi.size
    n = 0
    for k in range(m):
        if d2[k] < radius2 and present[fi[k]] and present[fj[k]]:
            n += 1
    own = np.empty(2 * n, dtype=np.int64)
    other = np.empty(2 * n, dtype=np.int64)
    d = np.empty(2 * n)
    dzo = np.empty(2 * n)
    r = 0
    for k in range(m):
        if d2[k] < radius2 and present[fi[k]] and present[fj[k]]:
            own[r], other[r] = fi[k], fj[k]
            own[n + r], other[n + r] = fj[k], fi[k]
            d[r] = d[n + r] = np.sqrt(d2[k])
            dzo[r] = dz[k]
            dzo[n + r] = -dz[k]
            r += 1
    return own, other, d, dzo


@numba.njit(cache=True)
def noise_rewards(r_noise, acted, alt, target, layer, layer_noise, paper, prm):
    """R_noise of :class:`quietsky.env.reward.Reward` into ``r_noise`` [E, W]: the layer's value
    for level aircraft, :func:`~quietsky.env.reward.noise_term` for the others (``paper``: its
    paper variant). ``prm``: (m_to_ft, a, b, c, lo, span, lo_ft, hi_ft, lg_hi, slope)."""
    E, W = acted.shape
    m_to_ft, a_, b_, c_, lo, span = prm[0], prm[1], prm[2], prm[3], prm[4], prm[5]
    for e in range(E):
        for s in range(W):
            if not acted[e, s]:
                continue
            if alt[e, s] == target[e, s]:
                r_noise[e, s] = layer_noise[layer[e, s]]
                continue
            d = alt[e, s] * m_to_ft
            if paper:
                if d > 0:
                    lg = np.log10(d)
                    n = a_ + b_ * lg + c_ * lg * lg
                else:
                    n = 0.0
                r_noise[e, s] = (n - lo) / span
            else:  # noise.sel_db, then clipped
                lg = np.log10(min(max(d, prm[6]), prm[7]))
                n = a_ + b_ * lg + c_ * lg * lg
                if d > prm[7]:
                    n = n + prm[9] * (np.log10(max(d, prm[7])) - prm[8])
                r_noise[e, s] = min(max((n - lo) / span, 0.0), 1.0)


@numba.njit(cache=True)
def same_layer_counts(
    fi, fj, d, dz, acted, airborne, alt, route, s_m, route_length, d_comm, v_thr, paper,
    goal_m, los_m, paper_m_to_ft, gate_ft, floor_m,
):  # fmt: skip
    """n_same of :func:`quietsky.env.reward.same_layer_counts` (flat [E * A] inputs)."""
    n = np.zeros(acted.size, dtype=np.int64)
    for k in range(fi.size):
        i, j = fi[k], fj[k]
        if not (d[k] < d_comm and abs(dz[k]) < v_thr and acted[i]):
            continue
        if paper:
            remaining = route_length[route[j]] - s_m[j]
            if remaining < goal_m and d[k] > los_m:
                continue
            if not alt[i] * paper_m_to_ft >= gate_ft:
                continue
        else:
            if not airborne[j] or not alt[i] >= floor_m:
                continue
        n[i] += 1
    return n

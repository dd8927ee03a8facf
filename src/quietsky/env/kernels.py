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
def rank_nearest(group, d_m, n_groups):
    """Rank of each pair among the pairs of its ``group`` (0 <= group < n_groups) by distance
    to 1/1024 m, ties in input order: ``_rank_nearest``'s result."""
    n = group.size
    rank = np.empty(n, dtype=np.int64)
    if n == 0:
        return rank
    dq = np.empty(n, dtype=np.int64)
    for p in range(n):
        v = d_m[p] * 1024.0
        dq[p] = np.int64(v if v < 2.0**22 - 1 else 2.0**22 - 1)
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
    for g in range(n_groups):
        lo, hi = count[g], count[g + 1]
        m = hi - lo
        if m == 0:
            continue
        if m == 1:
            rank[order[lo]] = 0
            continue
        keys = dq[order[lo:hi]]
        within = np.argsort(keys, kind="mergesort")  # stable: ties keep input order
        for r in range(m):
            rank[order[lo + within[r]]] = r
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

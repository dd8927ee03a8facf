"""Compiled ration-by-schedule (numba): the algorithm of
:func:`quietsky.dcb.rbs.ration_by_schedule_py`, the same floating-point operations in the same
order, so the same delays bit for bit (tests compare them on random instances).

A node's busy blocks live in one slice of two flat arrays (``firsts``, ``lasts``), sized to
the node's passages (a node never has more blocks than passages); inserting a block shifts the
slice's tail, which is short because flights are served in schedule order and most passages go
at the end. numba is optional (the ``fast`` extra): importing this module fails without it. Compiled
on first use and cached on disk for later processes.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_EPS = 1e-9


def ration_by_schedule(sched, ptr, node, offset, h, d0, fixed_node, fixed_t, quantum_s):
    """Checked inputs as :func:`quietsky.dcb.rbs.ration_by_schedule_py` takes them."""
    n = len(sched)
    if n == 0 or (not (h > 0).any() and not d0.any()):
        return np.zeros(n)
    counts = np.bincount(node, minlength=h.size) + np.bincount(fixed_node, minlength=h.size)
    start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    order = np.argsort(sched, kind="stable").astype(np.int64)
    return _rbs(
        order, sched, ptr, node, offset, h, d0, fixed_node, fixed_t, float(quantum_s), start
    )


@numba.njit(cache=True)
def _find(firsts, lo, n, x):  # bisect_left over firsts[lo:lo + n]
    a, b = 0, n
    while a < b:
        m = (a + b) // 2
        if firsts[lo + m] < x:
            a = m + 1
        else:
            b = m
    return a


@numba.njit(cache=True)
def _occupy(firsts, lasts, lo, nblk, v, t, h):
    n = nblk[v]
    k = _find(firsts, lo, n, t)
    first, last = t, t
    a, b = k, k
    if k > 0 and t - lasts[lo + k - 1] < 2 * h - 2 * _EPS:
        a = k - 1
        first = firsts[lo + k - 1]
        last = max(t, lasts[lo + k - 1])
    if k < n and firsts[lo + k] - t < 2 * h - 2 * _EPS:
        b = k + 1
        last = max(last, lasts[lo + k])
    shift = 1 - (b - a)  # blocks a..b-1 become one
    if shift > 0:
        for i in range(n - 1, b - 1, -1):
            firsts[lo + i + shift] = firsts[lo + i]
            lasts[lo + i + shift] = lasts[lo + i]
    elif shift < 0:
        for i in range(b, n):
            firsts[lo + i + shift] = firsts[lo + i]
            lasts[lo + i + shift] = lasts[lo + i]
    firsts[lo + a] = first
    lasts[lo + a] = last
    nblk[v] = n + shift


@numba.njit(cache=True)
def _rbs(order, sched, ptr, node, offset, h, d0, fixed_node, fixed_t, quantum, start):
    firsts = np.empty(start[-1])
    lasts = np.empty(start[-1])
    nblk = np.zeros(h.size, dtype=np.int64)
    for i in range(fixed_node.size):
        v = fixed_node[i]
        if h[v] > 0:
            _occupy(firsts, lasts, start[v], nblk, v, fixed_t[i], h[v])
    delay = np.zeros(sched.size)
    for f in order:
        d = d0[f]
        if d > 0 and quantum > 0:
            d = math.ceil(d / quantum - 1e-9) * quantum
        moved = True
        while moved:
            moved = False
            for p in range(ptr[f], ptr[f + 1]):
                v = node[p]
                nb = nblk[v]
                if nb == 0:
                    continue
                hv = h[v]
                lo = start[v]
                base = sched[f] + offset[p]
                t = base + d
                k = _find(firsts, lo, nb, t + hv - _EPS) - 1
                if k >= 0 and t < lasts[lo + k] + hv - _EPS:
                    d = lasts[lo + k] + hv - base
                    if quantum > 0:
                        d = math.ceil(d / quantum - 1e-9) * quantum
                    moved = True
        delay[f] = d
        for p in range(ptr[f], ptr[f + 1]):
            v = node[p]
            if h[v] > 0:
                _occupy(firsts, lasts, start[v], nblk, v, sched[f] + d + offset[p], h[v])
    return delay

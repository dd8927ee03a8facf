"""First-come-first-served ration-by-schedule ground delays at node headways."""

from __future__ import annotations

import math
from bisect import bisect_left

import numpy as np

_EPS = 1e-9


def ration_by_schedule(
    sched_s: np.ndarray,
    ptr: np.ndarray,
    node: np.ndarray,
    offset_s: np.ndarray,
    headway_s: float,
    quantum_s: float = 0.0,
) -> np.ndarray:
    """[N] ground delays (s, >= 0; multiples of ``quantum_s`` when it is > 0): flights in order
    of scheduled departure (ties by index) each take the smallest delay at which every planned
    passage ``sched + delay + offset`` at its nodes is at least ``headway_s`` from every
    passage of the flights served before it.

    ``ptr``, ``node``, ``offset_s``: the CSR passage table of :func:`quietsky.dcb.nodes.
    node_passages`. Each node keeps its passages as *busy blocks*: maximal runs whose
    forbidden intervals ``(p - h, p + h)`` overlap, as (first, last) passage times. A passage
    time inside a block is infeasible, and the block's end ``last + h`` is the next time that
    block allows, so the search jumps over a whole queue at once (the delay only grows, and
    every time it skips is infeasible: the result is the smallest feasible delay, the same as
    stepping past one passage at a time). ``headway_s <= 0`` gives no delays.
    """
    n = len(sched_s)
    delay = np.zeros(n)
    if headway_s <= 0 or n == 0:
        return delay
    h = float(headway_s)
    blocks: dict[int, tuple[list[float], list[float]]] = {}  # node -> (firsts, lasts)
    sched = np.asarray(sched_s, dtype=np.float64).tolist()
    nodes = np.asarray(node).tolist()
    offs = np.asarray(offset_s, dtype=np.float64).tolist()
    bounds = np.asarray(ptr).tolist()
    for f in np.argsort(sched_s, kind="stable").tolist():
        mine = list(zip(nodes[bounds[f] : bounds[f + 1]], offs[bounds[f] : bounds[f + 1]]))
        d = 0.0
        moved = True
        while moved:  # until one pass over the nodes moves nothing
            moved = False
            for v, o in mine:
                blk = blocks.get(v)
                if blk is None:
                    continue
                firsts, lasts = blk
                base = sched[f] + o
                t = base + d
                # the last block starting before t (its forbidden interval opens at first - h)
                k = bisect_left(firsts, t + h - _EPS) - 1
                if k >= 0 and t < lasts[k] + h - _EPS:
                    d = lasts[k] + h - base
                    if quantum_s > 0:
                        d = math.ceil(d / quantum_s - 1e-9) * quantum_s
                    moved = True
        delay[f] = d
        for v, o in mine:
            _occupy(blocks.setdefault(v, ([], [])), sched[f] + d + o, h)
    return delay


def _occupy(blk: tuple[list[float], list[float]], t: float, h: float) -> None:
    """Add a (feasible) passage at ``t`` to a node's busy blocks, merging the blocks whose
    forbidden intervals its own ``(t - h, t + h)`` overlaps."""
    firsts, lasts = blk
    k = bisect_left(firsts, t)  # blocks before k start before t
    lo, hi = k, k
    first, last = t, t
    if k > 0 and t - lasts[k - 1] < 2 * h - 2 * _EPS:  # overlaps the block before
        lo = k - 1
        first = firsts[k - 1]
    if k < len(firsts) and firsts[k] - t < 2 * h - 2 * _EPS:  # and the one after
        hi = k + 1
        last = lasts[k]
    firsts[lo:hi] = [first]
    lasts[lo:hi] = [last]


def check_plan(
    sched_s: np.ndarray,
    delay_s: np.ndarray,
    ptr: np.ndarray,
    node: np.ndarray,
    offset_s: np.ndarray,
    headway_s: float,
) -> list[str]:
    """Independent feasibility check: every problem found (empty when the plan is feasible):
    a negative delay, or two passages at one node closer than the headway."""
    problems = []
    if (np.asarray(delay_s) < 0).any():
        problems.append("negative delay")
    counts = np.diff(ptr)
    flight = np.repeat(np.arange(len(sched_s)), counts)
    t = np.asarray(sched_s)[flight] + np.asarray(delay_s)[flight] + offset_s
    for v in np.unique(node):
        sel = np.flatnonzero(node == v)
        order = sel[np.argsort(t[sel], kind="stable")]
        gaps = np.diff(t[order])
        for k in np.flatnonzero(gaps < headway_s - 1e-6):
            problems.append(
                f"node {int(v)}: flights {int(flight[order[k]])} and {int(flight[order[k + 1]])} "
                f"{gaps[k]:.3f} s apart (headway {headway_s:g} s)"
            )
    return problems

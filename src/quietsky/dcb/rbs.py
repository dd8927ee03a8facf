"""First-come-first-served ration-by-schedule ground delays at node headways."""

from __future__ import annotations

import math
from bisect import bisect_right, insort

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
    node_passages`. The delay only grows while it is searched (each step moves the passage
    past the next conflicting one at that node), so the search ends; ``headway_s <= 0`` gives
    no delays.
    """
    n = len(sched_s)
    delay = np.zeros(n)
    if headway_s <= 0 or n == 0:
        return delay
    h = float(headway_s)
    taken: dict[int, list[float]] = {}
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
                lst = taken.get(v)
                if not lst:
                    continue
                base = sched[f] + o
                # passages in (t - h, t + h) conflict: step past each in turn
                i = bisect_right(lst, base + d - h + _EPS)
                while i < len(lst) and lst[i] < base + d + h - _EPS:
                    d = lst[i] + h - base
                    if quantum_s > 0:
                        d = math.ceil(d / quantum_s - 1e-9) * quantum_s
                    moved = True
                    i = bisect_right(lst, base + d - h + _EPS, i)
        delay[f] = d
        for v, o in mine:
            insort(taken.setdefault(v, []), sched[f] + d + o)
    return delay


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

"""First-come-first-served ration-by-schedule ground delays at node headways.

Two implementations of one algorithm: :func:`ration_by_schedule_py`, plain Python (the
reference), and a compiled kernel (:mod:`quietsky.dcb.kernel`, numba, installed with the
``fast`` extra) that :func:`ration_by_schedule` uses when numba is importable (about 10x
faster: 0.08 s instead of 0.86 s for 12,750 flights). Tests hold the two to the same delays,
bit for bit.
"""

from __future__ import annotations

import math
from bisect import bisect_left

import numpy as np

from quietsky.logs import LOG

_EPS = 1e-9
KERNELS = ("auto", "numba", "python")
#: "auto" compiles only problems with at least this many passages: below it Python is faster
#: than importing numba and loading the cached kernel (about 0.6 s).
AUTO_KERNEL_PASSAGES = 5_000


def node_headway_array(headway_s, n_nodes: int) -> np.ndarray:
    """``headway_s`` (a number for every node, or one per node) as a float array [n_nodes]."""
    h = np.asarray(headway_s, dtype=np.float64)
    if h.ndim == 0:
        return np.full(n_nodes, float(h))
    if h.shape != (n_nodes,):
        raise ValueError(f"headway_s has {h.size} entries for {n_nodes} nodes")
    return h.copy()


def _inputs(
    sched_s, ptr, node, offset_s, headway_s, earliest_s, fixed_node, fixed_t
) -> tuple[
    np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray
]:
    sched = np.asarray(sched_s, dtype=np.float64)
    node = np.asarray(node, dtype=np.int64)
    fixed_node = np.zeros(0, np.int64) if fixed_node is None else np.asarray(fixed_node, np.int64)
    fixed_t = np.zeros(0) if fixed_t is None else np.asarray(fixed_t, dtype=np.float64)
    if fixed_node.shape != fixed_t.shape:
        raise ValueError("fixed_node and fixed_t must have the same length")
    n_nodes = int(max(node.max(initial=-1), fixed_node.max(initial=-1))) + 1
    h = np.asarray(headway_s, dtype=np.float64)
    h = node_headway_array(h, n_nodes) if h.ndim == 0 else h
    if h.size < n_nodes:
        raise ValueError(f"headway_s has {h.size} entries but node indices reach {n_nodes - 1}")
    d0 = np.zeros(sched.size)
    if earliest_s is not None:
        d0 = np.maximum(np.asarray(earliest_s, dtype=np.float64) - sched, 0.0)
    return (
        sched,
        np.asarray(ptr, dtype=np.int64),
        node,
        np.asarray(offset_s, dtype=np.float64),
        h,
        d0,
        fixed_node,
        fixed_t,
    )


def ration_by_schedule(
    sched_s: np.ndarray,
    ptr: np.ndarray,
    node: np.ndarray,
    offset_s: np.ndarray,
    headway_s,
    quantum_s: float = 0.0,
    *,
    earliest_s: np.ndarray | None = None,
    fixed_node: np.ndarray | None = None,
    fixed_t: np.ndarray | None = None,
    kernel: str = "auto",
) -> np.ndarray:
    """[N] ground delays (s, >= 0; multiples of ``quantum_s`` when it is > 0): flights in order
    of scheduled departure (ties by index) each take the smallest delay at which every planned
    passage ``sched + delay + offset`` at its nodes is at least the node's headway from every
    passage of the flights served before it and from every *fixed* passage.

    ``ptr``, ``node``, ``offset_s``: the CSR passage table of :func:`quietsky.dcb.nodes.
    node_passages`. ``headway_s``: one number for every node, or an array indexed by node (a
    node with headway 0 has no capacity limit). ``earliest_s`` [N]: no flight leaves before
    it (a rolling re-plan: not before now). ``fixed_node``, ``fixed_t``: passages that cannot
    move (airborne flights'), which planned ones keep their headway from.

    Each node keeps its passages as *busy blocks*: maximal runs whose forbidden intervals
    ``(p - h, p + h)`` overlap, as (first, last) passage times. A passage time inside a block is
    infeasible, and the block's end ``last + h`` is the next time that block allows, so the
    search jumps over a whole queue at once (the delay only grows, and every time it skips is
    infeasible: the result is the smallest feasible delay, the same as stepping past one
    passage at a time). ``kernel``: "auto" (the compiled kernel when numba is installed and
    there are :data:`AUTO_KERNEL_PASSAGES` passages or more), "numba" or "python" (the
    reference); all three give the same delays.
    """
    if kernel not in KERNELS:
        raise ValueError(f"kernel must be one of {', '.join(KERNELS)}, got {kernel!r}")
    args = _inputs(sched_s, ptr, node, offset_s, headway_s, earliest_s, fixed_node, fixed_t)
    big = args[2].size + args[6].size >= AUTO_KERNEL_PASSAGES
    if kernel == "numba" or (kernel == "auto" and big):
        try:
            from quietsky.dcb import kernel as K
        except ImportError:
            if kernel == "numba":
                raise ImportError(
                    "the compiled DCB kernel needs numba: pip install 'quietsky[fast]'"
                ) from None
            LOG.debug("numba not installed: ration-by-schedule runs in Python")
        else:
            return K.ration_by_schedule(*args, float(quantum_s))
    return ration_by_schedule_py(*args, float(quantum_s))


def ration_by_schedule_py(sched, ptr, node, offset, h, d0, fixed_node, fixed_t, quantum_s):
    """The reference implementation (checked inputs from :func:`ration_by_schedule`)."""
    n = len(sched)
    delay = np.zeros(n)
    if n == 0 or (not (h > 0).any() and not d0.any()):
        return delay
    blocks: dict[int, tuple[list[float], list[float]]] = {}  # node -> (firsts, lasts)
    hs = h.tolist()
    for v, t in zip(fixed_node.tolist(), fixed_t.tolist()):
        if hs[v] > 0:
            _occupy(blocks.setdefault(v, ([], [])), t, hs[v])
    sched_l = sched.tolist()
    nodes = node.tolist()
    offs = offset.tolist()
    bounds = ptr.tolist()
    d_first = d0.tolist()
    for f in np.argsort(sched, kind="stable").tolist():
        mine = [
            (v, o)
            for v, o in zip(nodes[bounds[f] : bounds[f + 1]], offs[bounds[f] : bounds[f + 1]])
        ]
        d = d_first[f]
        if d > 0 and quantum_s > 0:
            d = math.ceil(d / quantum_s - 1e-9) * quantum_s
        moved = True
        while moved:  # until one pass over the nodes moves nothing
            moved = False
            for v, o in mine:
                blk = blocks.get(v)
                if blk is None:
                    continue
                hv = hs[v]
                firsts, lasts = blk
                base = sched_l[f] + o
                t = base + d
                # the last block starting before t (its forbidden interval opens at first - h)
                k = bisect_left(firsts, t + hv - _EPS) - 1
                if k >= 0 and t < lasts[k] + hv - _EPS:
                    d = lasts[k] + hv - base
                    if quantum_s > 0:
                        d = math.ceil(d / quantum_s - 1e-9) * quantum_s
                    moved = True
        delay[f] = d
        for v, o in mine:
            if hs[v] > 0:
                _occupy(blocks.setdefault(v, ([], [])), sched_l[f] + d + o, hs[v])
    return delay


def _occupy(blk: tuple[list[float], list[float]], t: float, h: float) -> None:
    """Add a passage at ``t`` to a node's busy blocks, merging the blocks whose forbidden
    intervals its own ``(t - h, t + h)`` overlaps (a fixed passage may fall inside a block)."""
    firsts, lasts = blk
    k = bisect_left(firsts, t)  # blocks before k start before t
    lo, hi = k, k
    first, last = t, t
    if k > 0 and t - lasts[k - 1] < 2 * h - 2 * _EPS:  # overlaps the block before
        lo = k - 1
        first = firsts[k - 1]
        last = max(t, lasts[k - 1])
    if k < len(firsts) and firsts[k] - t < 2 * h - 2 * _EPS:  # and the one after
        hi = k + 1
        last = max(last, lasts[k])
    firsts[lo:hi] = [first]
    lasts[lo:hi] = [last]


def check_plan(
    sched_s: np.ndarray,
    delay_s: np.ndarray,
    ptr: np.ndarray,
    node: np.ndarray,
    offset_s: np.ndarray,
    headway_s,
    fixed_node: np.ndarray | None = None,
    fixed_t: np.ndarray | None = None,
) -> list[str]:
    """Independent feasibility check: every problem found (empty when the plan is feasible):
    a negative delay, two planned passages at one node closer than its headway, or a planned
    passage closer than that to a fixed one (fixed passages among themselves are not
    checked: nobody can move them)."""
    problems = []
    if (np.asarray(delay_s) < 0).any():
        problems.append("negative delay")
    counts = np.diff(ptr)
    flight = np.repeat(np.arange(len(sched_s)), counts)
    t = np.asarray(sched_s)[flight] + np.asarray(delay_s)[flight] + offset_s
    fn = np.zeros(0, np.int64) if fixed_node is None else np.asarray(fixed_node)
    ft = np.zeros(0) if fixed_t is None else np.asarray(fixed_t, dtype=np.float64)
    n_nodes = int(max(np.max(node, initial=-1), fn.max(initial=-1))) + 1
    h = node_headway_array(headway_s, n_nodes) if np.ndim(headway_s) == 0 else headway_s
    who = np.concatenate([flight, np.full(fn.size, -1)])
    t_all = np.concatenate([t, ft])
    n_all = np.concatenate([np.asarray(node), fn])
    for v in np.unique(n_all):
        sel = np.flatnonzero(n_all == v)
        order = sel[np.argsort(t_all[sel], kind="stable")]
        gaps = np.diff(t_all[order])
        for k in np.flatnonzero(gaps < h[v] - 1e-6):
            a, b = int(who[order[k]]), int(who[order[k + 1]])
            if a < 0 and b < 0:
                continue
            name = lambda f: "a fixed passage" if f < 0 else f"flight {f}"  # noqa: E731
            problems.append(
                f"node {int(v)}: {name(a)} and {name(b)} {gaps[k]:.3f} s apart (headway {h[v]:g} s)"
            )
    return problems

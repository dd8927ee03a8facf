"""Solvers of the layer-assignment problem and the independent objective / feasibility check.

* :func:`solve_milp`: ``scipy.optimize.milp`` (HiGHS) per connected component of the window
  graph (exact), in time blocks where a component is large, with a deterministic node limit
  per solve; a solve stopped by a limit is reported as such (``status`` ``node_limit`` or
  ``time_limit``) with the better of its plan and the greedy one.
* :func:`solve_greedy`: DSATUR colouring of the window conflict graph (the flights sharing a
  window), each flight taking its cheapest layer among those its coloured neighbours leave
  free (or the least used); a cheap baseline and the MILP's fallback.
* :func:`evaluate`: the objective of any assignment, slack counted window by window, never
  trusting a solver's own report.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

import numpy as np

from quietsky.planning.problem import Problem


@dataclass(frozen=True)
class Solution:
    layer: np.ndarray  # [F] int
    objective: float  # cost + penalty x slack (evaluate)
    slack: int  # extra flights on a layer within a window, summed
    status: str  # "optimal" | "time_limit" | "heuristic"
    method: str


def evaluate(problem: Problem, layer: np.ndarray) -> tuple[float, int]:
    """``(objective, slack)`` of an assignment: noise cost plus penalty x slack."""
    layer = np.asarray(layer, dtype=np.int64)
    cost = float(problem.cost[np.arange(problem.num_flights), layer].sum())
    slack = 0
    for w in problem.windows:
        counts = np.bincount(layer[w], minlength=problem.num_layers)
        slack += int(np.maximum(counts - 1, 0).sum())
    return cost + problem.penalty * slack, slack


#: Flights per block of the decomposed MILP (see :func:`solve_milp`).
BLOCK_FLIGHTS = 200
#: Branch-and-bound nodes per block: a deterministic limit (a wall-clock limit is not: the
#: same input could give another plan on a busier machine).
BLOCK_NODE_LIMIT = 500


def _milp(cost, mem, wi, used, penalty, options):
    """One HiGHS solve: ``cost`` [n, L]; the windows as flat ``(mem, wi)`` [E] pairs (member
    flight, its window); ``used`` [W, L] flights already fixed on each (window, layer). Where
    a layer of a window is taken, every member put there adds one unit of slack (a cost);
    where it is free, at most one member goes there without slack. Returns ``(layer [n] or
    None, scipy status)``."""
    from scipy.optimize import Bounds, LinearConstraint, milp
    from scipy.sparse import coo_matrix

    F, L = cost.shape
    cost = cost.copy()
    taken = used > 0  # [W, L]
    # taken: each member put there is one more flight of slack
    for lay in range(L):
        np.add.at(cost[:, lay], mem[taken[wi, lay]], penalty)
    # free: at most one member without slack; one slack column per free (window, layer)
    row_of = np.where(~taken, np.cumsum(~taken).reshape(taken.shape) - 1, -1)  # [W, L]
    ns = int((~taken).sum())
    nx = F * L
    lay_e = np.tile(np.arange(L), mem.size)  # every (member, layer)
    row_e = row_of[np.repeat(wi, L), lay_e]
    ok = row_e >= 0
    slack_rows = np.arange(ns)
    r = np.concatenate([row_e[ok], slack_rows])
    cc = np.concatenate([(np.repeat(mem, L) * L + lay_e)[ok], nx + slack_rows])
    vals = np.concatenate([np.ones(int(ok.sum())), -np.ones(ns)])
    c = np.concatenate([cost.ravel(), np.full(ns, penalty)])
    a_one = coo_matrix((np.ones(nx), (np.repeat(np.arange(F), L), np.arange(nx))), (F, nx + ns))
    constraints = [LinearConstraint(a_one.tocsr(), 1.0, 1.0)]
    if ns:
        a_win = coo_matrix((vals, (r, cc)), shape=(ns, nx + ns))
        constraints.append(LinearConstraint(a_win.tocsr(), -np.inf, 1.0))
    res = milp(
        c,
        constraints=constraints,
        integrality=np.concatenate([np.ones(nx), np.zeros(ns)]),
        bounds=Bounds(np.zeros(nx + ns), np.concatenate([np.ones(nx), np.full(ns, np.inf)])),
        options={"mip_rel_gap": 0.0, "disp": False, **options},
    )
    if res.x is None:
        return None, res.status
    return np.argmax(res.x[:nx].reshape(F, L), axis=1), res.status


def components(num_flights: int, windows) -> np.ndarray:
    """[F] label of each flight's connected component of the window graph (flights sharing
    a window are connected): separate components are separate problems."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    r = [w[0] for w in windows for _ in range(w.size - 1)]
    c = [x for w in windows for x in w[1:].tolist()]
    g = coo_matrix((np.ones(len(r)), (r, c)), shape=(num_flights, num_flights))
    return connected_components(g, directed=False)[1]


def solve_milp(
    problem: Problem,
    time_limit_s: float = 60.0,
    block_flights: int = BLOCK_FLIGHTS,
    node_limit: int = BLOCK_NODE_LIMIT,
) -> Solution:
    """The MILP, decomposed when it is large. A problem of at most ``block_flights`` flights
    is solved whole. In a larger one, flights that share no window, even through others, form
    separate problems (the connected components of the window graph): solving them apart is
    exact. A component of more than ``block_flights`` flights is solved in blocks of that
    many, in order of ``problem.order_s`` (time: windows are short, so the graph is a band),
    each block with the layers of the blocks before it fixed. Each solve stops at
    ``node_limit`` branch-and-bound nodes (deterministic) and at what is left of
    ``time_limit_s`` (a safety net: a plan it cut says so, status ``time_limit``).

    Status: ``optimal`` (every component in one block, each solved to optimality: the global
    optimum), ``blocks`` (every block optimal given the ones before it), ``node_limit`` or
    ``time_limit``; the plan is never worse than the greedy one (its plan is taken instead when
    it is better)."""
    import time

    F, L = problem.num_flights, problem.num_layers
    t_end = time.perf_counter() + float(time_limit_s)
    # a problem of one block is solved whole; a larger one component by component
    label = components(F, problem.windows) if block_flights < F else np.zeros(F, np.int64)
    key = problem.order_s if problem.order_s is not None else np.arange(F, dtype=np.float64)
    order = np.lexsort((np.arange(F), key, label))  # by component, then time, then index
    win_of: list[list[int]] = [[] for _ in range(F)]
    for w, members in enumerate(problem.windows):
        for f in members.tolist():
            win_of[f].append(w)
    sizes = np.array([m.size for m in problem.windows], dtype=np.int64)
    mem_all = np.concatenate(problem.windows) if sizes.size else np.zeros(0, np.int64)
    wi_all = np.repeat(np.arange(sizes.size), sizes)
    layer = np.full(F, -1, dtype=np.int64)
    used = np.zeros((len(problem.windows), L), dtype=np.int64)
    statuses = set()
    bounds = np.flatnonzero(np.diff(label[order])) + 1
    for comp in np.split(order, bounds):
        n_blocks = max(1, -(-comp.size // block_flights))
        if n_blocks > 1:
            statuses.add("blocks")
        for block in np.array_split(comp, n_blocks):
            block = np.sort(block)  # flight order within a block (one block: the old model)
            local = np.full(F, -1, dtype=np.int64)
            local[block] = np.arange(block.size)
            inb = local[mem_all] >= 0  # window entries of this block's flights
            ws, wi = np.unique(wi_all[inb], return_inverse=True)
            left = t_end - time.perf_counter()
            got, code = None, 1
            if left > 0:
                got, code = _milp(
                    problem.cost[block],
                    local[mem_all[inb]],
                    wi.reshape(-1),
                    used[ws],
                    problem.penalty,
                    {"time_limit": left, "node_limit": int(node_limit)},
                )
            if got is None:  # nothing found: the cheapest layer left, flight by flight
                got = _fill_greedily(problem, block, win_of, used)
                statuses.add("time_limit" if time.perf_counter() >= t_end else "node_limit")
            elif code != 0:  # 1: time or node limit, 4: HiGHS's node limit among others
                statuses.add("time_limit" if time.perf_counter() >= t_end else "node_limit")
            layer[block] = got
            for f, lay in zip(block.tolist(), got.tolist()):
                used[win_of[f], lay] += 1
    objective, slack = evaluate(problem, layer)
    status = next((s for s in ("time_limit", "node_limit", "blocks") if s in statuses), "optimal")
    if status != "optimal":
        greedy = solve_greedy(problem)  # never worse than the heuristic
        if greedy.objective < objective:
            return Solution(greedy.layer, greedy.objective, greedy.slack, status, "milp")
    return Solution(layer, objective, slack, status, "milp")


def _fill_greedily(problem, block, win_of, used) -> np.ndarray:
    """Layers for ``block`` one flight at a time: the cheapest counting the slack it adds."""
    out = np.empty(block.size, dtype=np.int64)
    used = used.copy()
    for k, f in enumerate(block.tolist()):
        busy = (used[win_of[f]] > 0).sum(axis=0) if win_of[f] else 0
        out[k] = int(np.argmin(problem.cost[f] + problem.penalty * busy))
        used[win_of[f], out[k]] += 1
    return out


def solve_greedy(problem: Problem) -> Solution:
    """Layers by greedy (DSatur) colouring of the flights sharing a window: the flight whose
    coloured neighbours use the most layers first (ties: most neighbours), each at the layer
    cheapest with ``penalty`` per neighbour already on it; status ``heuristic``."""
    F, L = problem.num_flights, problem.num_layers
    nbrs: list[set[int]] = [set() for _ in range(F)]
    for w in problem.windows:
        ws = w.tolist()
        for f in ws:
            nbrs[f].update(ws)
    for f in range(F):
        nbrs[f].discard(f)
    layer = np.full(F, -1, dtype=np.int64)
    seen: list[set[int]] = [set() for _ in range(F)]  # layers of coloured neighbours
    heap = [(0, -len(nbrs[f]), f) for f in range(F)]  # (-saturation, -degree, index)
    heapq.heapify(heap)
    while heap:
        neg_sat, _, f = heapq.heappop(heap)
        if layer[f] >= 0 or -neg_sat != len(seen[f]):
            continue  # coloured, or a stale entry
        used = np.bincount([layer[g] for g in nbrs[f] if layer[g] >= 0], minlength=L)
        score = problem.cost[f] + problem.penalty * used
        layer[f] = int(np.argmin(score))
        for g in nbrs[f]:
            if layer[g] < 0 and layer[f] not in seen[g]:
                seen[g].add(int(layer[f]))
                heapq.heappush(heap, (-len(seen[g]), -len(nbrs[g]), g))
    objective, slack = evaluate(problem, layer)
    return Solution(layer, objective, slack, "heuristic", "greedy")

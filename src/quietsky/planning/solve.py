"""Solvers of the layer-assignment problem and the independent objective / feasibility check.

* :func:`solve_milp`: ``scipy.optimize.milp`` (HiGHS), exact up to ``time_limit_s``; a solve
  stopped by the limit is reported as such (``status="time_limit"``) with the better of its
  incumbent and the greedy plan.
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


def solve_milp(problem: Problem, time_limit_s: float = 60.0) -> Solution:
    from scipy.optimize import Bounds, LinearConstraint, milp
    from scipy.sparse import coo_matrix

    F, L, W = problem.num_flights, problem.num_layers, len(problem.windows)
    nx = F * L
    c = np.concatenate([problem.cost.ravel(), np.full(W * L, problem.penalty)])
    # one layer per flight
    rows = np.repeat(np.arange(F), L)
    cols = np.arange(nx)
    a_one = coo_matrix((np.ones(nx), (rows, cols)), shape=(F, nx + W * L))
    # each window uses each layer at most once, up to its slack
    r, cc, vals = [], [], []
    for w, members in enumerate(problem.windows):
        for lay in range(L):
            row = w * L + lay
            r += [row] * (members.size + 1)
            cc += (members * L + lay).tolist() + [nx + row]
            vals += [1.0] * members.size + [-1.0]
    a_win = coo_matrix((vals, (r, cc)), shape=(W * L, nx + W * L))
    constraints = [LinearConstraint(a_one.tocsr(), 1.0, 1.0)]
    if W:
        constraints.append(LinearConstraint(a_win.tocsr(), -np.inf, 1.0))
    integrality = np.concatenate([np.ones(nx), np.zeros(W * L)])
    bounds = Bounds(np.zeros(nx + W * L), np.concatenate([np.ones(nx), np.full(W * L, np.inf)]))
    res = milp(
        c,
        constraints=constraints,
        integrality=integrality,
        bounds=bounds,
        options={"time_limit": float(time_limit_s), "mip_rel_gap": 0.0, "disp": False},
    )
    if res.x is None:  # no incumbent within the limit: the heuristic's plan
        greedy = solve_greedy(problem)
        return Solution(greedy.layer, greedy.objective, greedy.slack, "time_limit", "milp")
    layer = np.argmax(res.x[:nx].reshape(F, L), axis=1)
    objective, slack = evaluate(problem, layer)
    if res.status == 0:
        return Solution(layer, objective, slack, "optimal", "milp")
    greedy = solve_greedy(problem)  # stopped early: never worse than the heuristic
    if greedy.objective < objective:
        return Solution(greedy.layer, greedy.objective, greedy.slack, "time_limit", "milp")
    return Solution(layer, objective, slack, "time_limit", "milp")


def solve_greedy(problem: Problem) -> Solution:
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

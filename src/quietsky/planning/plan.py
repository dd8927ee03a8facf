"""Static plans: solve, write ``plan.json``, fly it as a policy (``--policy plan:plan.json``).

A plan file names its scenario (name and content hash), the method, headway, weights, status
and objective, and the layer index of every scheduled aircraft by id. It holds no timings, so
one input gives one file, byte for byte. :class:`PlanPolicy` climbs or descends each airborne
aircraft one layer at a time towards its planned layer, through the same policy interface and
metrics as every other policy.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from quietsky.errors import ConfigError
from quietsky.policies.base import CLIMB, DESCEND, HOLD

METHODS = ("milp", "greedy")
PLAN_FORMAT = "quietsky-plan/1"


def make_plan(
    net,
    method: str = "milp",
    headway_s: float | None = None,
    weights: str = "ones",
    time_limit_s: float = 60.0,
    dcb_headway_s: float = 0.0,
    decision_interval_s: float = 4.0,
    energy_weight: float = 0.0,
    dcb_nodes: tuple[tuple[str, float], ...] = (),
) -> tuple[dict, float]:
    """``(plan, solve seconds)`` for ``net``'s schedule, ground-delayed first by DCB at
    ``dcb_headway_s`` with the per-node headways ``dcb_nodes`` (as the simulator will fly it
    with ``--dcb``, ``--dcb-node``) when any is > 0."""
    from quietsky.planning.problem import build_problem
    from quietsky.planning.solve import solve_greedy, solve_milp

    if method not in METHODS:
        raise ConfigError(f"unknown planning method {method!r}; expected {', '.join(METHODS)}")
    sched = net.ac_dep_time_s
    from quietsky.dcb import dcb_active, ground_delays

    if dcb_active(dcb_headway_s, dcb_nodes):
        sched = sched + ground_delays(net, dcb_headway_s, decision_interval_s, dcb_nodes)
    problem = build_problem(net, headway_s, weights, sched, energy_weight)
    t0 = time.perf_counter()
    sol = solve_milp(problem, time_limit_s) if method == "milp" else solve_greedy(problem)
    seconds = time.perf_counter() - t0
    sc = net.scenario
    plan = {
        "format": PLAN_FORMAT,
        "scenario": sc.name,
        "scenario_sha256": sc.content_hash(),
        "method": method,
        "headway_s": problem.headway_s,
        "dcb_headway_s": float(dcb_headway_s),
        **({"dcb_nodes": [list(x) for x in dcb_nodes]} if dcb_nodes else {}),
        "energy_weight": float(energy_weight),
        "weights": weights,
        "status": sol.status,
        "objective": sol.objective,
        "slack": sol.slack,
        "windows": len(problem.windows),
        "layers_ft": list(sc.layers_ft),
        "layer": {ac: int(k) for ac, k in zip(net.ac_ids, sol.layer.tolist())},
    }
    return plan, seconds


def plan_text(plan: dict) -> str:
    """The plan file's text: JSON with sorted keys, a one-space indent and a final newline (one
    plan, one byte string)."""
    return json.dumps(plan, indent=1, sort_keys=True) + "\n"


def load_plan(path: str | Path, net) -> np.ndarray:
    """[N] planned layer of each scheduled aircraft of ``net``, from a plan file (checked
    against the network: the same scenario content and every aircraft planned)."""
    p = Path(path)
    try:
        plan = json.loads(p.read_text())
    except (OSError, ValueError) as e:
        raise ConfigError(f"plan {p}: cannot read a JSON plan ({e})") from None
    if not isinstance(plan, dict) or plan.get("format") != PLAN_FORMAT:
        raise ConfigError(f"plan {p}: field 'format': expected {PLAN_FORMAT!r}")
    if plan.get("scenario_sha256") != net.scenario.content_hash():
        raise ConfigError(
            f"plan {p}: field 'scenario_sha256': made for scenario {plan.get('scenario')!r} "
            f"with other content than {net.scenario.name!r}; plan it again"
        )
    layers: Any = plan.get("layer")  # JSON; checked below
    missing = [ac for ac in net.ac_ids if not isinstance(layers, dict) or ac not in layers]
    if missing:
        raise ConfigError(f"plan {p}: field 'layer': no layer for aircraft {missing[0]!r}")
    out = np.array([layers[ac] for ac in net.ac_ids], dtype=np.int64)
    if ((out < 0) | (out >= net.num_layers)).any():
        raise ConfigError(f"plan {p}: field 'layer': indices must be in [0, {net.num_layers})")
    return out


class PlanPolicy:
    """Fly a static plan (module doc)."""

    needs_intruders = False

    def __init__(self, path: str | Path, net) -> None:
        self.name = f"plan:{path}"
        self.layer = load_plan(path, net)

    def reset(self, envs: np.ndarray, seeds) -> None:
        pass

    def act(self, obs) -> np.ndarray:
        want = self.layer[np.maximum(obs.aircraft, 0)]
        return np.where(want > obs.layer, CLIMB, np.where(want < obs.layer, DESCEND, HOLD))

"""Receding-horizon planning: re-plan the layer assignment as the episode unfolds.

Every ``replan_s`` (60 s) of simulated time, each env's plan is remade over the flights
airborne now or departing within ``horizon_s`` (300 s): their node passages from where they
are (airborne: the nodes still ahead at the cruise speed; waiting or scheduled: from their
departure time), the noise cost of each layer (airborne flights: of the route still ahead), a
cost per layer of change for airborne flights (``change_cost`` x the route's cost at the top
layer) and the **lock rule**: a flight in the middle of a level change keeps its target layer
(the climb from take-off to the first layer is not a level change). Aircraft then climb or
descend one layer at a time towards their planned layer.

``info="global"`` sees every flight: an upper bound for decentralised policies.
``info="local"`` keeps only the information a decentralised aircraft has: a window's members
are split into groups of flights linked by chains of aircraft within the communication
distance of each other now (waiting flights sit at their origin), so flights that cannot hear
each other are never separated by the plan. The planner needs the world state: the episode
runner binds it to the env (:meth:`RecedingHorizonPolicy.bind`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from quietsky.errors import ConfigError
from quietsky.planning.problem import Problem, default_headway_s, node_windows, noise_cost
from quietsky.policies.base import CLIMB, DESCEND, HOLD
from quietsky.units import KT_TO_MPS

if TYPE_CHECKING:
    from quietsky.sim.core import Simulator

INFO_MODES = ("global", "local")


def _components(n: int, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Connected-component label of each of ``n`` points linked by pairs (i, j)."""
    parent = np.arange(n)

    def find(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for a, b in zip(i.tolist(), j.tolist()):
        ra, rb = find(a), find(b)
        if ra != rb:
            parent[max(ra, rb)] = min(ra, rb)
    return np.array([find(a) for a in range(n)])


class RecedingHorizonPolicy:
    """Receding-horizon layer planning (module doc); ``rh-plan[:method=M,info=I]``."""

    needs_intruders = False

    def __init__(
        self,
        net,
        method: str = "milp",
        info: str = "global",
        headway_s: float | None = None,
        replan_s: float = 60.0,
        horizon_s: float = 300.0,
        change_cost: float = 0.05,
        time_limit_s: float = 2.0,
    ) -> None:
        from quietsky.dcb.nodes import network_nodes, route_nodes

        if method not in ("milp", "greedy"):
            raise ConfigError(f"rh-plan: method must be milp or greedy, got {method!r}")
        if info not in INFO_MODES:
            raise ConfigError(f"rh-plan: info must be global or local, got {info!r}")
        self.name = f"rh-plan:method={method},info={info}"
        self.net, self.method, self.info = net, method, info
        self.headway_s = default_headway_s(net) if headway_s is None else float(headway_s)
        self.replan_s, self.horizon_s = float(replan_s), float(horizon_s)
        self.change_cost, self.time_limit_s = float(change_cost), float(time_limit_s)
        self.speed = net.scenario.performance.cruise_cas_kt * KT_TO_MPS
        self.route_node, self.route_s = route_nodes(net)
        self.node_xy, _ = network_nodes(net)
        self.cost = noise_cost(net)  # [N, L]
        self.comm_m = net.scenario.separation.communication_distance_m
        self.sim: Simulator | None = None

    def bind(self, env) -> None:
        """Give the planner the world state of ``env`` (a ``VectorEnv``)."""
        self.sim = env.sim
        self.target = np.full((env.num_envs, self.net.num_aircraft), -1, dtype=np.int64)
        self.next_plan_s = np.zeros(env.num_envs)

    def reset(self, envs: np.ndarray, seeds) -> None:
        if self.sim is None:
            raise RuntimeError("rh-plan needs the world state: call bind(env) first")
        self.target[envs] = -1
        self.next_plan_s[envs] = 0.0

    def act(self, obs) -> np.ndarray:
        assert self.sim is not None, "rh-plan needs the world state: call bind(env) first"
        st = self.sim.state
        for e in np.flatnonzero(st.t_s >= self.next_plan_s - 1e-9):
            if obs.active[e].any() or (st.next_dep[e] < self.net.num_aircraft):
                self._plan(int(e))
            self.next_plan_s[e] = st.t_s[e] + self.replan_s
        ac = np.maximum(obs.aircraft, 0)
        want = np.take_along_axis(self.target, ac, axis=1)
        want = np.where(want >= 0, want, self.net.num_layers - 1)
        return np.where(want > obs.layer, CLIMB, np.where(want < obs.layer, DESCEND, HOLD))

    # -- one re-plan ------------------------------------------------------------------------------
    def _plan(self, e: int) -> None:
        from quietsky.planning.solve import solve_greedy, solve_milp

        assert self.sim is not None
        st, net = self.sim.state, self.net
        t = float(st.t_s[e])
        slots = np.flatnonzero(st.used[e])
        flying = slots[st.airborne[e, slots]]
        waiting = slots[~st.airborne[e, slots]]  # held on the ground (or just arrived)
        waiting = waiting[~st.done_now[e, waiting]]
        dep = st.dep_time_s[e]
        sched = np.flatnonzero((dep <= t + self.horizon_s) & (dep > t))
        created = set(st.ac[e, slots].tolist())
        sched = np.array([f for f in sched.tolist() if f not in created], dtype=np.int64)
        flights = np.concatenate([st.ac[e, flying], st.ac[e, waiting], sched]).astype(np.int64)
        if flights.size == 0:
            return
        nf = flights.size
        # positions now (for the local variant) and progress along the route
        xy = np.zeros((nf, 2))
        s_now = np.zeros(nf)
        start = np.full(nf, t)
        nfly = flying.size
        xy[:nfly] = np.stack([st.x_m[e, flying], st.y_m[e, flying]], axis=1)
        s_now[:nfly] = st.s_m[e, flying]
        rest = flights[nfly:]
        origin = np.array(
            [self.route_node[r][0] if self.route_node[r].size else 0 for r in net.ac_route[rest]],
            dtype=np.int64,
        )
        xy[nfly:] = self.node_xy[origin] if rest.size else xy[nfly:]
        start[nfly + waiting.size :] = dep[sched]
        # passages within the horizon
        pf, pn, pt = [], [], []
        for k, f in enumerate(flights.tolist()):
            r = int(net.ac_route[f])
            ahead = self.route_s[r] > s_now[k]
            times = start[k] + (self.route_s[r][ahead] - s_now[k]) / self.speed
            keep = times <= t + self.horizon_s + self.headway_s
            pf += [k] * int(keep.sum())
            pn += self.route_node[r][ahead][keep].tolist()
            pt += times[keep].tolist()
        pf_a, pn_a, pt_a = np.array(pf, dtype=np.int64), np.array(pn), np.array(pt)
        windows = node_windows(pn_a, pt_a, pf_a, self.headway_s)
        if self.info == "local" and windows:
            d = np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1))
            i, j = np.nonzero(np.triu(d < self.comm_m, 1))
            group = _components(nf, i, j)
            split = []
            for w in windows:
                for g in np.unique(group[w]):
                    part = w[group[w] == g]
                    if part.size >= 2:
                        split.append(part)
            windows = split
        cost = self.cost[flights].copy()
        penalty = 1000.0 * float(cost.max(initial=1.0))
        if nfly:
            # airborne: the noise of the route still ahead, a cost per layer of change, and the
            # lock rule (a level change under way keeps its target; not the take-off climb)
            left = 1.0 - s_now[:nfly] / net.route_length_m[net.ac_route[flights[:nfly]]]
            top = cost[:nfly, -1:].copy()
            cost[:nfly] *= np.clip(left, 0.0, 1.0)[:, None]
            layer_now = st.layer[e, flying].astype(np.int64)
            L = net.num_layers
            change = np.abs(np.arange(L)[None, :] - layer_now[:, None])
            cost[:nfly] += self.change_cost * change * top
            alt, tgt = st.alt_m[e, flying], st.target_alt_m[e, flying]
            locked = (alt != tgt) & (alt >= net.layers_m[0] - 1e-6)
            other = np.arange(L)[None, :] != layer_now[:, None]
            cost[:nfly] += np.where(locked[:, None] & other, 10.0 * penalty, 0.0)
        problem = Problem(cost, tuple(windows), penalty, self.headway_s, start)
        if self.method == "milp":
            sol = solve_milp(problem, self.time_limit_s)
        else:
            sol = solve_greedy(problem)
        self.target[e, flights] = sol.layer


def parse_rh_plan(name: str, net) -> RecedingHorizonPolicy:
    """``rh-plan`` or ``rh-plan:method=greedy,info=local``."""
    _, _, opts = name.partition(":")
    kw: dict[str, Any] = {}
    for item in filter(None, (x.strip() for x in opts.split(","))):
        key, sep, value = item.partition("=")
        if not sep or key not in ("method", "info"):
            raise ConfigError(
                f"policy {name!r}: expected rh-plan[:method=milp|greedy,info=global|local]"
            )
        kw[key] = value
    return RecedingHorizonPolicy(net, **kw)

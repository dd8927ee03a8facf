"""Layer-assignment planning time: problem build, greedy and MILP, per network.

    python benchmarks/bench_plan.py [--time-limit 60]

South Austin (136 flights) and generated cities at traffic x10 (1,275 flights, 50 vertiports),
x10.667 (1,360 flights: 10 x South Austin's 136), x100 (12,750 flights, 200 vertiports) and
x106.67 (13,600 flights: 100 x South Austin's),
seed 0, default headway (2 x the LOS distance at cruise speed); the MILP with the given time
limit as its safety net. "plan, s" is what `quietsky plan` spends: build plus MILP. Then the
receding-horizon planner's seconds per re-plan: a whole South Austin episode, and the first
``--replan-s`` simulated seconds (default 1,200) of an episode of each generated city.
"""

import argparse
import tempfile
import time
from pathlib import Path

from quietsky.experiments.scaling import benchmark_networks
from quietsky.network import build_network
from quietsky.planning.problem import build_problem
from quietsky.planning.solve import solve_greedy, solve_milp
from quietsky.provenance import machine
from quietsky.scenario import load_scenario


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument(
        "--levels",
        default="10:50,10.667:50,100:200,106.67:200",
        help="generated TRAFFIC:VERTIPORTS",
    )
    ap.add_argument("--replan-s", type=float, default=1200.0)
    args = ap.parse_args()
    print(f"layer-assignment planning · MILP time limit {args.time_limit:g} s · {machine()}")
    print(
        "| network | flights | windows | build, s | greedy, s | greedy slack | MILP, s "
        "| plan, s | MILP status | MILP slack | MILP / greedy objective |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|")
    nets = []
    with tempfile.TemporaryDirectory() as tmp:
        levels = [level.split(":") for level in args.levels.split(",")]
        for name, path in benchmark_networks(levels, Path(tmp)):
            net = build_network(load_scenario(path))
            nets.append((name, net))
            t0 = time.perf_counter()
            p = build_problem(net)
            t1 = time.perf_counter()
            g = solve_greedy(p)
            t2 = time.perf_counter()
            m = solve_milp(p, args.time_limit)
            t3 = time.perf_counter()
            print(
                f"| {name} | {net.num_aircraft:,} | {len(p.windows):,} | {t1 - t0:.2f} "
                f"| {t2 - t1:.2f} | {g.slack:,} | {t3 - t2:.2f} | {t1 - t0 + t3 - t2:.2f} "
                f"| {m.status} | {m.slack:,} "
                f"| {m.objective / g.objective:.3f} |",
                flush=True,
            )
    replan_times(nets, args.time_limit, args.replan_s)
    return 0


def replan_times(nets, time_limit_s: float, replan_s: float) -> None:
    """Seconds per re-plan of the receding-horizon planner: a whole South Austin episode, the
    first ``replan_s`` simulated seconds of the others."""
    import numpy as np

    from quietsky.env.vector import EnvConfig, VectorEnv
    from quietsky.planning import solve
    from quietsky.planning.receding import RecedingHorizonPolicy

    sizes = []

    def counted(f):  # note each re-plan's number of flights
        def solver(problem, *a, **k):
            sizes.append(problem.num_flights)
            return f(problem, *a, **k)

        return solver

    solve.solve_milp, solve.solve_greedy = counted(solve.solve_milp), counted(solve.solve_greedy)

    print("\n| receding horizon (MILP; greedy) | flights | re-plans | flights per re-plan, mean "
          "/ max | MILP s per re-plan, mean / max | greedy s, mean / max |")  # fmt: skip
    print("|---|---:|---:|---:|---:|---:|")

    class Timed(RecedingHorizonPolicy):
        def _plan(self, e):
            t0 = time.perf_counter()
            super()._plan(e)
            self.times.append(time.perf_counter() - t0)

    for name, net in nets:
        limit = np.inf if name == "south-austin" else replan_s
        row = {}
        for method in ("milp", "greedy"):
            pol = Timed(net, method=method, time_limit_s=time_limit_s)
            pol.times = []
            sizes.clear()
            env = VectorEnv(EnvConfig(), 1, network=net, autoreset=False)
            pol.bind(env)
            obs, _ = env.reset(seed=0)
            pol.reset(np.ones(1, bool), [0])
            while not env.sim.state.finished.all() and env.sim.state.t_s[0] < limit:
                obs, *_ = env.step(pol.act(obs))
            env.close()
            row[method] = (np.array(pol.times), np.array(sizes))
        t, n = row["milp"]
        g = row["greedy"][0]
        print(
            f"| {name} | {net.num_aircraft:,} | {t.size} | {n.mean():.0f} / {n.max()} "
            f"| {t.mean():.3f} / {t.max():.3f} | {g.mean():.3f} / {g.max():.3f} |",
            flush=True,
        )


if __name__ == "__main__":
    raise SystemExit(main())

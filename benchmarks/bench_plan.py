"""Layer-assignment planning time: problem build, greedy and MILP, per network.

    python benchmarks/bench_plan.py [--time-limit 60]

South Austin (136 flights) and generated cities at traffic x10 (1,275 flights, 50 vertiports),
x100 (12,750 flights, 200 vertiports) and x106.67 (13,600 flights: 100 x South Austin's 136),
seed 0, default headway (2 x the LOS distance at cruise speed); the MILP with the given time
limit as its safety net. "plan, s" is what `quietsky plan` spends: build plus MILP.
"""

import argparse
import tempfile
import time
from pathlib import Path

from quietsky.bench import machine
from quietsky.experiments.scaling import benchmark_networks
from quietsky.network import build_network
from quietsky.planning.problem import build_problem
from quietsky.planning.solve import solve_greedy, solve_milp
from quietsky.scenario import load_scenario


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument(
        "--levels", default="10:50,100:200,106.67:200", help="generated TRAFFIC:VERTIPORTS"
    )
    args = ap.parse_args()
    print(f"layer-assignment planning · MILP time limit {args.time_limit:g} s · {machine()}")
    print(
        "| network | flights | windows | build, s | greedy, s | greedy slack | MILP, s "
        "| plan, s | MILP status | MILP slack | MILP / greedy objective |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        levels = [level.split(":") for level in args.levels.split(",")]
        for name, path in benchmark_networks(levels, Path(tmp)):
            net = build_network(load_scenario(path))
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
    replan_times(args.time_limit)
    return 0


def replan_times(time_limit_s: float) -> None:
    """Seconds per re-plan of the receding-horizon planner over one South Austin episode."""
    import numpy as np

    from quietsky.env.vector import EnvConfig
    from quietsky.experiments.simulate import run_episodes
    from quietsky.planning.receding import RecedingHorizonPolicy

    net = build_network(load_scenario("south-austin"))
    print("\n| receding horizon, South Austin | re-plans | mean, s | max, s |")
    print("|---|---:|---:|---:|")

    class Timed(RecedingHorizonPolicy):
        def _plan(self, e):
            t0 = time.perf_counter()
            super()._plan(e)
            self.times.append(time.perf_counter() - t0)

    for method in ("milp", "greedy"):
        pol = Timed(net, method=method, time_limit_s=time_limit_s)
        pol.times = []
        run_episodes(net, pol, 1, 0, 1, EnvConfig())
        t = pol.times
        print(f"| {method} | {len(t)} | {np.mean(t):.3f} | {np.max(t):.3f} |")


if __name__ == "__main__":
    raise SystemExit(main())

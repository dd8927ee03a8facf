"""Ground-delay DCB planning time: node passages and ration-by-schedule, per network.

    python benchmarks/bench_dcb.py [--headway 10]

South Austin and generated cities at traffic x10 (50 vertiports) and x100 (200 vertiports),
seed 0; one plan each at a 4 s delay quantum (the simulator's), timed with perf_counter.
"""

import argparse
import tempfile
import time
from pathlib import Path

from quietsky.bench import machine
from quietsky.dcb import delay_metrics, node_passages, ration_by_schedule
from quietsky.experiments.scaling import benchmark_networks
from quietsky.network import build_network
from quietsky.scenario import load_scenario


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--headway", type=float, default=10.0)
    args = ap.parse_args()
    print(f"DCB planning time, headway {args.headway:g} s · {machine()}")
    print(
        "| network | flights | node passages | passages, s | ration-by-schedule, s "
        "| flights delayed | max delay, s |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        for name, path in benchmark_networks(((10.0, 50), (100.0, 200)), Path(tmp)):
            net = build_network(load_scenario(path))
            t0 = time.perf_counter()
            ptr, node, off = node_passages(net)
            t1 = time.perf_counter()
            d = ration_by_schedule(net.ac_dep_time_s, ptr, node, off, args.headway, 4.0)
            t2 = time.perf_counter()
            m = delay_metrics(d)
            print(
                f"| {name} | {net.num_aircraft:,} | {node.size:,} | {t1 - t0:.3f} "
                f"| {t2 - t1:.3f} | {m['dcb_delayed_flights']:,} | {m['dcb_delay_max_s']:,.0f} |"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

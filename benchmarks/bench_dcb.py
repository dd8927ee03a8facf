"""Ground-delay DCB planning time: node passages and ration-by-schedule, per network.

    python benchmarks/bench_dcb.py [--headway 10]

South Austin and generated cities at traffic x10 (50 vertiports) and x100 (200 vertiports),
seed 0; one plan each at a 4 s delay quantum (the simulator's), timed with perf_counter, with
the Python reference and (when numba is installed) the compiled kernel, after one warm-up call
that compiles it or loads it from the cache (its time is printed too). Both give the same
delays (checked here as well as in the tests).
"""

import argparse
import tempfile
import time
from pathlib import Path

from quietsky.dcb import delay_metrics, node_passages, ration_by_schedule
from quietsky.experiments.scaling import benchmark_networks
from quietsky.network import build_network
from quietsky.provenance import machine
from quietsky.scenario import load_scenario


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--headway", type=float, default=10.0)
    args = ap.parse_args()
    print(f"DCB planning time, headway {args.headway:g} s · {machine()}")
    try:
        import numpy as np

        t0 = time.perf_counter()
        ration_by_schedule(np.zeros(1), np.array([0, 1]), np.zeros(1, int), np.zeros(1), 1.0,
                           kernel="numba")  # fmt: skip
        print(f"numba kernel ready in {time.perf_counter() - t0:.2f} s (compile or cache load)")
        kernels = ("python", "numba")
    except ImportError:
        print("numba not installed: the Python reference only")
        kernels = ("python",)
    print(
        "| network | flights | node passages | passages, s | RBS Python, s | RBS numba, s "
        "| speed-up | flights delayed | max delay, s |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        for name, path in benchmark_networks(((10.0, 50), (100.0, 200)), Path(tmp)):
            net = build_network(load_scenario(path))
            t0 = time.perf_counter()
            ptr, node, off = node_passages(net)
            t1 = time.perf_counter()
            secs, plans = {}, {}
            for k in kernels:
                t2 = time.perf_counter()
                plans[k] = ration_by_schedule(
                    net.ac_dep_time_s, ptr, node, off, args.headway, 4.0, kernel=k
                )
                secs[k] = time.perf_counter() - t2
            d = plans["python"]
            if "numba" in plans and not (plans["numba"] == d).all():
                raise SystemExit(f"{name}: the kernel's delays differ from the reference's")
            m = delay_metrics(d)
            fast = (
                f"{secs['numba']:.3f} | {secs['python'] / secs['numba']:.1f}x"
                if "numba" in secs
                else "- | -"
            )
            print(
                f"| {name} | {net.num_aircraft:,} | {node.size:,} | {t1 - t0:.3f} "
                f"| {secs['python']:.3f} | {fast} | {m['dcb_delayed_flights']:,} "
                f"| {m['dcb_delay_max_s']:,.0f} |"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

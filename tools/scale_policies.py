"""Shipped policies and the baselines on generated cities (README "Scaling" table).

    python tools/scale_policies.py [--out runs/scale-policies] [--levels 10:50,100:200]

For each ``TRAFFIC:VERTIPORTS`` level: ``quietsky scenario generate`` (seed 0), then one
episode of ``quietsky evaluate --greedy`` per shipped policy and of ``quietsky simulate`` per
baseline, one env; prints a markdown table of their metrics and the wall time of each run.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

LEARNED = ("pretrained:rho=0", "pretrained:rho=0.5")
BASELINES = ("hold-lowest", "always-climb", "layer-by-route", "climb-avoid", "random")
COLUMNS = (
    ("clean_los_events", "clean LOS", "{:,.0f}"),
    ("paper_los_events", "paper LOS", "{:,.0f}"),
    ("clean_median_noise_increase_db", "clean noise, dB", "{:.2f}"),
    ("paper_median_noise_increase_db", "paper noise, dB", "{:.2f}"),
    ("clean_top_layer_fraction", "top layer", "{:.3f}"),
    ("energy_per_flight_kwh", "kWh/flight", "{:.2f}"),
)


def run(cmd: list[str]) -> None:
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode:
        sys.exit(f"{' '.join(cmd)} failed:\n{res.stderr}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="runs/scale-policies")
    ap.add_argument("--levels", default="10:50,100:200")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    head = "| city | policy | " + " | ".join(c[1] for c in COLUMNS) + " | run, s |"
    lines = [head, "|" + "---|" * (len(COLUMNS) + 3)]
    for level in args.levels.split(","):
        traffic, vertiports = level.split(":")
        city = out / f"city-x{traffic}-n{vertiports}.toml"
        run(
            [
                "quietsky",
                "scenario",
                "generate",
                "--vertiports",
                vertiports,
                "--traffic",
                traffic,
                "--seed",
                "0",
                "--out",
                str(city),
                "--force",
            ]
        )
        for policy in LEARNED + BASELINES:
            d = out / f"x{traffic}-n{vertiports}" / policy.replace(":", "-").replace("=", "")
            cmd = [
                "quietsky",
                "evaluate" if policy in LEARNED else "simulate",
                "--policy",
                policy,
                "--scenario",
                str(city),
                "--episodes",
                "1",
                "--num-envs",
                "1",
                "--quiet",
                "--out",
                str(d),
            ]
            if policy in LEARNED:
                cmd.append("--greedy")
            t0 = time.perf_counter()
            run(cmd)
            wall = time.perf_counter() - t0
            m = json.loads((d / "summary.json").read_text())["metrics"]
            cells = " | ".join(f.format(m[k]["mean"]) for k, _, f in COLUMNS)
            flights = int(m["aircraft_done"]["mean"])
            lines.append(
                f"| x{traffic}, {vertiports} vertiports, {flights:,} flights "
                f"| {policy} | {cells} | {wall:.0f} |"
            )
            print(lines[-1], flush=True)
    text = "\n".join(lines) + "\n"
    (out / "table.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

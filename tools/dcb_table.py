"""Policies, planners and ground-delay DCB on South Austin (README "Planner" and "Capacity
balancing").

    python tools/dcb_table.py [--episodes 10] [--headways 0,5,10,20] [--out runs/dcb-table]

For each DCB headway (0 = none): ``quietsky plan`` (MILP and greedy, on the delayed schedule),
then ``quietsky simulate`` (baselines, plans, the receding-horizon planner with global and
with local information) and ``quietsky evaluate --greedy`` (shipped
policies) with ``--dcb H``; prints a markdown table of LOS, noise and delay (means over the
episodes, seed 0).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

POLICIES = (
    "always-climb",
    "layer-by-route",
    "climb-avoid",
    "pretrained:rho=0",
    "pretrained:rho=0.5",
    "plan-milp",
    "plan-greedy",
    "rh-plan",
    "rh-plan:info=local",
)
COLUMNS = (
    ("clean_los_events", "clean LOS", "{:.1f}"),
    ("paper_los_events", "paper LOS", "{:.1f}"),
    ("clean_median_noise_increase_db", "clean noise, dB", "{:.2f}"),
    ("paper_median_noise_increase_db", "paper noise, dB", "{:.2f}"),
    ("dcb_delay_total_s", "total delay, s", "{:,.0f}"),
    ("dcb_delay_max_s", "max delay, s", "{:,.0f}"),
)


def run(cmd: list[str]) -> None:
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode:
        sys.exit(f"{' '.join(cmd)} failed:\n{res.stderr}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--headways", default="0,5,10,20")
    ap.add_argument("--out", default="runs/dcb-table")
    args = ap.parse_args()
    out = Path(args.out)
    lines = [
        "| policy | DCB headway, s | " + " | ".join(c[1] for c in COLUMNS) + " |",
        "|" + "---|" * (len(COLUMNS) + 2),
    ]
    n = str(args.episodes)
    for policy in POLICIES:
        for h in args.headways.split(","):
            dcb = ["--dcb", h] if float(h) > 0 else []
            d = out / policy.replace(":", "-").replace("=", "") / f"dcb{h}"
            name = policy
            if policy.startswith("plan-"):
                plan = d / "plan.json"
                run(["quietsky", "plan", "--method", policy[5:], "--out", str(plan), *dcb])
                name = f"plan:{plan}"
            learned = policy.startswith("pretrained:")
            cmd = [
                "quietsky",
                "evaluate" if learned else "simulate",
                "--policy",
                name,
                "--episodes",
                n,
                "--num-envs",
                str(min(args.episodes, 8)),
                "--quiet",
                "--out",
                str(d),
                *dcb,
                *(["--greedy"] if learned else []),
            ]
            run(cmd)
            m = json.loads((d / "summary.json").read_text())["metrics"]
            cells = " | ".join(f.format(m[k]["mean"]) if k in m else "0" for k, _, f in COLUMNS)
            lines.append(f"| {policy} | {h} | {cells} |")
            print(lines[-1], flush=True)
    text = "\n".join(lines) + "\n"
    out.mkdir(parents=True, exist_ok=True)
    (out / "table.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Beyond the paper: planners and ground-delay DCB against the learned policies and the rules.

``quietsky reproduce --beyond`` runs, on one scenario (default South Austin), every policy of
:data:`POLICIES` at every DCB headway of :data:`HEADWAYS` (0 = no DCB) for the same episodes,
the static plans re-made per headway (they plan the delayed schedule), and writes
``beyond.csv`` (means and 95 % CIs), ``beyond.md`` (the table) and ``beyond.png`` (clean LOS
against clean noise, one marker per policy, its size the total delay). Learned policies run
greedily. ``rh-plan`` (global information) is meant as an upper bound for decentralised
policies; ``rh-plan:info=local`` is limited to what an aircraft can hear.
"""

from __future__ import annotations

import tempfile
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
HEADWAYS = (0.0, 5.0, 10.0, 20.0)
COLUMNS = (
    ("clean_los_events", "clean LOS", ".1f"),
    ("paper_los_events", "paper LOS", ".1f"),
    ("clean_median_noise_increase_db", "clean noise, dB", ".2f"),
    ("paper_median_noise_increase_db", "paper noise, dB", ".2f"),
    ("dcb_delay_total_s", "total delay, s", ",.0f"),
    ("dcb_delay_max_s", "max delay, s", ",.0f"),
)


def run_beyond(
    out: Path,
    scenario: str = "south-austin",
    episodes: int = 10,
    headways=HEADWAYS,
    policies=POLICIES,
    on_done=None,
) -> list[dict]:
    """Run the grid; returns one row per (policy, headway) with ``<metric>_mean`` /
    ``<metric>_ci95``; writes the files of the module doc into ``out``."""
    from quietsky.compose import load_network, resolve_run, run_episodes
    from quietsky.experiments.results import summary_of
    from quietsky.io import atomic_write_text
    from quietsky.planning.plan import make_plan, plan_text

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    net = load_network(scenario)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for policy in policies:
            for h in headways:
                name = policy
                if policy.startswith("plan-"):
                    plan, _ = make_plan(net, policy[5:], dcb_headway_s=float(h))
                    path = Path(tmp) / f"{policy}-{h:g}.json"
                    path.write_text(plan_text(plan))
                    name = f"plan:{path}"
                run = resolve_run(
                    name, scenario, greedy=True, dcb={"dcb_headway_s": float(h)} if h else None
                )
                env = run.env_config.with_(scenario=scenario)
                recs = run_episodes(run.net, run.policy, episodes, 0, min(episodes, 8), env)
                summary = summary_of(recs)
                row = {"policy": policy, "dcb_headway_s": float(h)}
                for key, _, _ in COLUMNS:
                    s = summary.get(key, {"mean": 0.0, "ci95": 0.0})
                    row[f"{key}_mean"], row[f"{key}_ci95"] = s["mean"], s["ci95"]
                rows.append(row)
                if on_done is not None:
                    on_done(row)
    cols = list(rows[0])
    csv = ",".join(cols) + "\n" + "".join(",".join(str(r[c]) for c in cols) + "\n" for r in rows)
    atomic_write_text(out / "beyond.csv", csv)
    atomic_write_text(out / "beyond.md", beyond_markdown(rows, net.scenario.name, episodes))
    plot_beyond(rows, out)
    return rows


def beyond_markdown(rows: list[dict], scenario: str, episodes: int) -> str:
    """The text of ``beyond.md``: one table row per row of :func:`run_beyond` (policy, DCB headway
    in s), each metric of :data:`COLUMNS` as mean ± 95 % CI."""
    head = "| policy | DCB headway, s | " + " | ".join(c[1] for c in COLUMNS) + " |"
    lines = [
        f"{scenario}, {episodes} episodes per row (seed 0; learned policies greedy); "
        "mean ± 95 % CI.",
        "",
        head,
        "|" + "---|" * (len(COLUMNS) + 2),
    ]
    for r in rows:
        cells = []
        for key, _, fmt in COLUMNS:
            m, c = r[f"{key}_mean"], r[f"{key}_ci95"]
            cells.append(format(m, fmt) + (f" ± {format(c, fmt)}" if c else ""))
        lines.append(f"| {r['policy']} | {r['dcb_headway_s']:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot_beyond(rows: list[dict], out: Path) -> list[Path]:
    """``beyond.png`` and ``beyond.svg`` in ``out``: clean LOS events against the clean median noise
    increase (dB) per policy, the marker size the total DCB delay; returns their paths."""
    from quietsky.experiments.plotting import pyplot, save_figure

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 4.8))
    names = list(dict.fromkeys(r["policy"] for r in rows))
    cmap = plt.get_cmap("tab10")
    for k, name in enumerate(names):
        mine = [r for r in rows if r["policy"] == name]
        x = [r["clean_median_noise_increase_db_mean"] for r in mine]
        y = [r["clean_los_events_mean"] for r in mine]
        size = [20 + r["dcb_delay_total_s_mean"] / 200.0 for r in mine]
        ax.plot(x, y, "-", color=cmap(k % 10), alpha=0.4)
        ax.scatter(x, y, s=size, color=cmap(k % 10), label=name, alpha=0.8)
        for r, xi, yi in zip(mine, x, y):
            if r["dcb_headway_s"]:
                ax.annotate(
                    f"{r['dcb_headway_s']:g}s",
                    (xi, yi),
                    fontsize=7,
                    textcoords="offset points",
                    xytext=(3, 3),
                )
    ax.set_xlabel("clean median zone noise increase, dB")
    ax.set_ylabel("clean LOS events per episode")
    ax.set_title("Policies and planners with ground-delay DCB (marker size: total delay)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    paths = save_figure(fig, Path(out), "beyond")
    plt.close(fig)
    return paths

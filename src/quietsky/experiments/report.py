"""The study end to end (``quietsky reproduce``): sweep, evaluation, figures, Markdown report.

The report states the trade-off checks of the paper's result: the top-layer fraction rises and
the median noise increase falls with ρ (Spearman correlation over the (ρ, seed) cells), and the
LOS events at ρ = 1 exceed those at ρ = 0 with non-overlapping 95 % confidence intervals.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from quietsky import __version__
from quietsky.experiments.figures import plot_all
from quietsky.experiments.stats import summarize
from quietsky.experiments.sweep import SweepConfig, SweepError, SweepResults, run_sweep
from quietsky.io import atomic_write_text
from quietsky.lock import DirLock
from quietsky.provenance import machine

QUICK = SweepConfig(rhos=(0.0, 0.5, 1.0), seeds=1, train_updates=60, eval_episodes=20)
FULL = SweepConfig(
    rhos=tuple(round(0.1 * k, 10) for k in range(11)), seeds=3, train_updates=250, eval_episodes=100
)

#: The study of the learned front (issue 14): the final model (env preset rich-route-risk: the
#: rich observations, the separation risk predicted along the routes), ρ where the
#: trade-off lives, 3 seeds, best.pt kept by the study's objectives (select_by="front"); one
#: ρ-conditioned policy per seed with four times the updates of a per-ρ cell, drawing half its
#: episodes at ρ = 0 (the safe end, the hardest to learn) and the rest spread over the live
#: range; snapshots every 20 updates for the learning curves, evaluated on 10 of the 100
#: episodes at FRONT_CURVE_UPDATES. The budgets come from those curves (docs/results.md,
#: "Results: the learned-front study"): the per-ρ front still gained from 120 to 240 updates,
#: the conditioned one up to 720 (within 2 % of its best from there) and 960.
FRONT = SweepConfig(
    rhos=(0.0, 0.05, 0.1, 0.15, 0.2, 0.3),
    seeds=3,
    env_preset="rich-route-risk",
    select_by="front",
    train_updates=240,
    eval_episodes=100,
    conditioned=True,
    conditioned_updates=960,
    conditioned_rhos=(0.0, 0.0, 0.0, 0.0, 0.02, 0.05, 0.1, 0.3),
    snapshot_every=20,
)
FRONT_CURVE_EPISODES = 10
FRONT_CURVE_UPDATES = (20, 40, 80, 120, 240, 480, 720, 960)


def pretrained_study(episodes: int | None = None) -> SweepConfig:
    """The shipped policies' own sweep (same ρ, env, evaluation seeds), evaluation only.

    With the recorded number of episodes it reproduces the seed-``recipe.seed`` rows of the
    study that produced them.
    """
    from quietsky.pretrained import index

    idx = index()
    if not idx["policies"]:
        raise SweepError("no pretrained policies in this installation")
    sweep = SweepConfig.from_dict(idx["recipe"]["sweep"])
    return dataclasses.replace(
        sweep,
        seeds=1,
        source="pretrained",
        eval_episodes=episodes or sweep.eval_episodes,
    )


def rankdata(x: np.ndarray) -> np.ndarray:
    """Ranks 1..n, ties given their average rank."""
    x = np.asarray(x, dtype=np.float64)
    order = np.argsort(x, kind="stable")
    ranks = np.empty(x.size)
    ranks[order] = np.arange(1, x.size + 1)
    for v in np.unique(x):
        tie = x == v
        if tie.sum() > 1:
            ranks[tie] = ranks[tie].mean()
    return ranks


def spearman(x, y) -> float:
    """Spearman rank correlation of ``x`` and ``y`` (nan when either is constant)."""
    rx, ry = rankdata(x), rankdata(y)
    if np.std(rx) == 0 or np.std(ry) == 0:
        return float("nan")
    return float(np.corrcoef(rx, ry)[0, 1])


@dataclass
class Check:
    name: str
    value: str
    passed: bool


def trend_checks(res: SweepResults, policy: str = "learned-sampled") -> list[Check]:
    """The report's trade-off checks over the cells of ``policy``, in both protocols: the
    top-layer fraction rises with rho and the median noise increase falls (Spearman over the
    cells), and LOS at the largest rho exceeds LOS at the smallest beyond both 95 % CIs (empty
    when the sweep has no such cells)."""
    cells: dict[tuple[float, float], list[dict]] = {}
    for r in res.rows:
        if r["policy"] == policy and r["rho"] != "":
            cells.setdefault((float(r["rho"]), float(r["seed"])), []).append(r)
    if not cells:
        return []
    keys = sorted(cells)
    rho = np.array([k[0] for k in keys])
    checks = []
    for protocol in ("clean", "paper"):
        top = [np.mean([r[f"{protocol}_top_layer_fraction"] for r in cells[k]]) for k in keys]
        noise = [
            np.mean([r[f"{protocol}_median_noise_increase_db"] for r in cells[k]]) for k in keys
        ]
        s_top, s_noise = spearman(rho, top), spearman(rho, noise)
        checks.append(
            Check(
                f"{protocol}: top-layer fraction rises with ρ (Spearman ≥ 0.8)",
                f"{s_top:.3f}",
                bool(s_top >= 0.8),
            )
        )
        checks.append(
            Check(
                f"{protocol}: median noise increase falls with ρ (Spearman ≤ -0.8)",
                f"{s_noise:.3f}",
                bool(s_noise <= -0.8),
            )
        )
        lo = [r[f"{protocol}_los_events"] for k in keys if k[0] == rho.min() for r in cells[k]]
        hi = [r[f"{protocol}_los_events"] for k in keys if k[0] == rho.max() for r in cells[k]]
        a, b = summarize(lo), summarize(hi)
        ok = b["lo"] > a["hi"]
        checks.append(
            Check(
                f"{protocol}: LOS events at ρ = {rho.max():g} exceed ρ = {rho.min():g}, "
                "non-overlapping 95 % CIs",
                f"{b['mean']:.1f} [{b['lo']:.1f}, {b['hi']:.1f}] vs {a['mean']:.1f} "
                f"[{a['lo']:.1f}, {a['hi']:.1f}]",
                bool(ok),
            )
        )
    return checks


def summary_table(res: SweepResults) -> str:
    """The report's Markdown summary table: per policy and rho, mean LOS, median noise,
    top-layer fraction and minimum separation in both protocols."""
    groups: dict[tuple[str, str | float], list[dict]] = {}
    for r in res.rows:
        groups.setdefault((r["policy"], r["rho"]), []).append(r)
    cols = [
        ("clean_los_events", "clean LOS", ".1f"),
        ("paper_los_events", "paper LOS", ".1f"),
        ("clean_median_noise_increase_db", "clean noise dB", ".2f"),
        ("paper_median_noise_increase_db", "paper noise dB", ".2f"),
        ("clean_top_layer_fraction", "clean top", ".3f"),
        ("paper_top_layer_fraction", "paper top", ".3f"),
        ("clean_min_separation_m", "min sep m", ".1f"),
    ]
    lines = [
        "| policy | ρ | n | " + " | ".join(c[1] for c in cols) + " |",
        "|---|---:|---:|" + "---:|" * len(cols),
    ]

    def order(k):
        pol, rho = k
        return (0 if pol.startswith("learned") else 1, pol, -1 if rho == "" else float(rho))

    for key in sorted(groups, key=order):
        rs = groups[key]
        cells = []
        for k, _, fmt in cols:
            s = summarize(float(r[k]) for r in rs)
            cells.append(f"{format(s['mean'], fmt)} ± {format(s['ci95'], fmt)}")
        rho = "" if key[1] == "" else f"{float(key[1]):g}"
        lines.append(f"| {key[0]} | {rho} | {len(rs)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def fronts_section(res: SweepResults) -> str:
    """The report's front metrics (:mod:`quietsky.experiments.front`), or why there are none."""
    from quietsky.experiments.front import front_markdown, front_report

    try:
        return front_markdown(front_report(res.rows))
    except ValueError as e:
        return f"(no front metrics: {e})"


def write_report(
    res: SweepResults,
    out: Path,
    figures: list[Path],
    wall_s: float,
    command: str,
    checks: list[Check] | None = None,
    curve: dict | None = None,
) -> Path:
    """Write ``out/report.md``; ``checks`` are :func:`trend_checks` of ``res`` if given;
    ``curve``: a :func:`quietsky.experiments.curve.run_curve` result for its section."""
    cfg = res.config
    checks = trend_checks(res) if checks is None else checks
    greedy = trend_checks(res, policy="learned-greedy")
    fig_md = "\n".join(f"![{p.stem}](figures/{p.name})" for p in figures if p.suffix == ".png")
    source = (
        "the pretrained policies shipped with quietsky (evaluated, not trained)"
        if cfg.get("source") == "pretrained"
        else "trained by this study"
    )

    def table(cs: list[Check]) -> str:
        rows = "\n".join(f"| {c.name} | {c.value} | {'yes' if c.passed else 'NO'} |" for c in cs)
        return "| check | value | passed |\n|---|---|---|\n" + rows

    greedy_md = (
        "\n\nThe same checks on the greedy (arg-max) evaluation of the same policies, for "
        "information:\n\n" + table(greedy)
        if greedy
        else ""
    )
    curve_md = ""
    if curve is not None:
        from quietsky.experiments.curve import curve_markdown

        curve_md = f"\n## Learning curves of the front\n\n{curve_markdown(curve)}\n"
    draws = cfg.get("conditioned_rhos")
    conditioned = (
        (
            "; one ρ-conditioned policy per seed, ρ drawn from "
            + ", ".join(f"{r:g}" for r in draws)
            if draws
            else f"; one ρ-conditioned policy per seed on [{min(cfg['rhos']):g}, "
            f"{max(cfg['rhos']):g}]"
        )
        + f" with {cfg.get('conditioned_updates') or cfg['train_updates']} updates"
        if cfg.get("conditioned")
        else ""
    )
    text = f"""# quietsky study report

* command: `{command}`
* quietsky {__version__}; machine: {machine()}
* policies: {source}
* scenario `{cfg["scenario"]}`; ρ = {", ".join(f"{r:g}" for r in cfg["rhos"])};
  {cfg["seeds"]} seed(s); preset `{cfg["preset"]}` (env preset `{cfg["env_preset"]}`);
  {cfg["train_updates"]} PPO updates per (ρ, seed){conditioned};
  {cfg["eval_episodes"]} evaluation episodes per policy on seeds from {cfg["eval_seed"]}
* wall time of this invocation: {wall_s / 60:.1f} min (a resumed run counts only its own part)

## Trade-off checks (learned, sampled)

{table(checks)}{greedy_md}

## Trade-off fronts

{fronts_section(res)}
{curve_md}
## Summary (mean ± 95 % CI over seeds × episodes)

{summary_table(res)}

## Figures

{fig_md}
"""
    path = out / "report.md"
    atomic_write_text(path, text)
    return path


def reproduce(
    out_dir: str | Path,
    quick: bool = False,
    backend: str = "local",
    workers: int | None = None,
    address: str | None = None,
    on_done=None,
    config: SweepConfig | None = None,
    command: str = "quietsky reproduce",
    allow_scenario_change: bool = False,
    curve: dict | None = None,
) -> dict:
    """Sweep, figures and report (the directory locked throughout); returns paths and the
    checks. ``curve`` (``episodes``, ``updates``): also the learning curves of a sweep with
    snapshots (:func:`quietsky.experiments.curve.run_curve`), in the report."""
    cfg = config or (QUICK if quick else FULL)
    out = Path(out_dir)
    t0 = time.perf_counter()
    with DirLock(out, "study"):
        run_sweep(
            cfg,
            out,
            backend=backend,
            workers=workers,
            address=address,
            on_done=on_done,
            allow_scenario_change=allow_scenario_change,
        )
        res = SweepResults.load(out)
        figures = plot_all(res, out / "figures")
        curve_res = None
        if curve is not None:
            from quietsky.experiments.curve import run_curve

            curve_res = run_curve(out, workers=workers, **curve)
        wall = time.perf_counter() - t0
        checks = trend_checks(res)
        report = write_report(res, out, figures, wall, command, checks, curve_res)
    return {"report": report, "figures": figures, "checks": checks, "wall_s": wall}

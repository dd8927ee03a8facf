"""Learning curves of the front: hypervolume against PPO updates, from a sweep's snapshots.

A sweep run with ``snapshot_every = K`` keeps each cell's ``best.pt`` as it stood after every K
updates (``cells/<cell>/snapshots/best-u<update>.pt``). Nothing in a training run depends on its
budget (no annealing to the budget's end, evaluations every ``eval_every`` updates), so that
snapshot *is* the policy a sweep with K, 2K, ... updates per cell would have evaluated. This
module evaluates the snapshots on the first ``episodes`` of the sweep's own evaluation episodes
and computes, per update count and protocol, the hypervolume of

* ``learned``: the per-ρ policies (one per ρ and mode, mean over seeds), and
* ``conditioned``: the ρ-conditioned policies evaluated at every ρ of the grid,

normalised with the anchors (``always-climb``, ``hold-lowest``) of the sweep's baseline rows on
the same episodes. Evaluations are written atomically under ``curve/`` and name the SHA-256 of the
snapshot they come from, so an interrupted curve resumes where it stopped.

Files: ``curve/evals/<cell>/u<update>-<mode>[-rho<R>].json``, ``curve.csv`` (one row per update,
family and protocol), ``curve.png`` / ``curve.svg``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

from quietsky.agent.checkpoint import snapshot_path
from quietsky.experiments.front import PROTOCOLS, front_of, points_from_rows
from quietsky.experiments.sweep import (
    Cell,
    SweepConfig,
    SweepError,
    cells_of,
    read_sweep_config,
    recorded_sha,
)
from quietsky.experiments.sweep.config import BASELINE_KEYS
from quietsky.io import (
    atomic_write_csv,
    atomic_write_json,
    file_sha256,
    read_json_file,
    read_number,
)

FAMILIES = ("learned", "conditioned")


def curve_tasks(cfg: SweepConfig, out: Path, updates: Sequence[int] | None = None) -> list:
    """(cell, update) of every snapshot to evaluate: each learned cell at each multiple of
    ``snapshot_every`` up to its budget (or only those in ``updates``)."""
    if not cfg.snapshot_every:
        raise SweepError(
            f"{out}: this sweep kept no snapshots; run it with --snapshot-every N to draw "
            "learning curves"
        )
    tasks = []
    for c in cells_of(cfg):
        if c.kind == "baseline":
            continue
        for k in range(cfg.snapshot_every, c.updates(cfg) + 1, cfg.snapshot_every):
            if updates is None or k in updates:
                tasks.append((c, k))
    return tasks


def _eval_files(cell: Cell, cfg: SweepConfig, modes: Sequence[str], update: int):
    return [
        (m, r, f"u{update:06d}-{name[len('eval-') :]}")
        for m, r, name in cell.evaluations(cfg)
        if m in modes
    ]


def evaluate_snapshot(
    task, cfg: SweepConfig, out_dir: str, threads: int = 1, episodes: int = 20, modes=()
) -> dict:
    """Evaluate one snapshot in ``modes`` (a conditioned one at every ρ); idempotent."""
    import torch

    from quietsky.agent.policy import load_policy
    from quietsky.compose import load_network, run_episodes
    from quietsky.experiments.sweep.cells import episode_rows

    cell, update = task
    torch.set_num_threads(threads)
    out = Path(out_dir)
    snap = snapshot_path(cell.path(out), update)
    if not snap.exists():
        raise SweepError(
            f"{snap} is missing: the cell {cell.name} has not reached update {update}; "
            "finish the sweep first (run it again with the same arguments)"
        )
    sha = file_sha256(snap)
    net = None
    dest = out / "curve" / "evals" / cell.name
    conditioned = cell.kind == "conditioned"
    for mode, rho, name in _eval_files(cell, cfg, modes, update):
        target = dest / name
        if target.exists() and recorded_sha(target) == sha:
            continue
        net = net or load_network(cfg.scenario)
        policy, ckpt_cfg = load_policy(snap, greedy=(mode == "greedy"), max_threads=threads)
        env = ckpt_cfg.env.with_(scenario=cfg.scenario)
        if conditioned:
            env = env.at_rho(rho)
        recs = run_episodes(net, policy, episodes, cfg.eval_seed, min(episodes, 20), env)
        atomic_write_json(
            target,
            {
                "policy": f"{'conditioned' if conditioned else 'learned'}-{mode}",
                "rho": rho,
                "seed": cell.seed,
                "update": update,
                "checkpoint_sha256": sha,
                "episodes": episode_rows(recs),
            },
        )
    return {"cell": f"{cell.name}@{update}", "status": "done"}


def _rows(blob: dict, episodes: int) -> list[dict]:
    rho = "" if blob["rho"] is None else blob["rho"]
    return [
        {
            "policy": blob["policy"],
            "rho": rho,
            "seed": blob["seed"],
            "episode": ep["episode"],
            **{k: read_number(v) for k, v in ep["scalars"].items()},
        }
        for ep in blob["episodes"]
        if ep["episode"] < episodes
    ]


def curve_rows(
    cfg: SweepConfig, out: Path, tasks: Sequence, episodes: int, modes: Sequence[str]
) -> list[dict]:
    """One row per (update, family, protocol): hypervolume, distinct front points, the ratio to
    the baselines' front; from the snapshot evaluations and the sweep's baseline rows."""
    baseline_rows = []
    for b in cfg.baselines:
        p = Cell("baseline", baseline=b).path(out)
        if not p.exists():
            raise SweepError(f"{p} is missing: finish the sweep first")
        baseline_rows += _rows(read_json_file(p, "baseline evaluation", BASELINE_KEYS), episodes)
    by_update: dict[tuple[int, str], list[dict]] = {}
    for cell, update in tasks:
        family = "conditioned" if cell.kind == "conditioned" else "learned"
        snap_sha = file_sha256(snapshot_path(cell.path(out), update))
        for _, _, name in _eval_files(cell, cfg, modes, update):
            path = out / "curve" / "evals" / cell.name / name
            blob = read_json_file(path, "snapshot evaluation", ("episodes",))
            if blob.get("checkpoint_sha256") != snap_sha:
                raise SweepError(f"{path} was computed from another snapshot; run the curve again")
            by_update.setdefault((update, family), []).extend(_rows(blob, episodes))
    rows = []
    for (update, family), learned in sorted(by_update.items()):
        for protocol in PROTOCOLS:
            f = front_of(points_from_rows(learned + baseline_rows, protocol), protocol)
            hv = f.hv_conditioned if family == "conditioned" else f.hv_learned
            assert hv is not None  # the conditioned family has a conditioned front
            rows.append(
                {
                    "update": update,
                    "family": family,
                    "protocol": protocol,
                    "hypervolume": hv,
                    "hv_baselines": f.hv_baselines,
                    "ratio_to_baselines": hv / f.hv_baselines if f.hv_baselines > 0 else "",
                    "distinct_front_points": f.distinct_learned if family == "learned" else "",
                    "episodes": episodes,
                }
            )
    return rows


def plateau(rows: Sequence[dict], family: str, protocol: str, tol: float = 0.02) -> int | None:
    """Where the front stops improving: the first update whose hypervolume is within ``tol``
    (relative) of the family's best over all snapshots (None without rows)."""
    pts = sorted(
        (r["update"], r["hypervolume"])
        for r in rows
        if r["family"] == family and r["protocol"] == protocol
    )
    if not pts:
        return None
    best = max(h for _, h in pts)
    return next(u for u, h in pts if h >= (1 - tol) * best)


def prepare_curve(
    out: Path, episodes: int, modes: Sequence[str], updates: Sequence[int] | None
) -> tuple[SweepConfig, list]:
    """The sweep's configuration and the snapshots to evaluate; every argument checked."""
    cfg = read_sweep_config(out)
    if not 1 <= episodes <= cfg.eval_episodes:
        raise SweepError(
            f"--episodes must be in [1, {cfg.eval_episodes}] (the sweep's evaluation episodes), "
            f"got {episodes}"
        )
    bad = [m for m in modes if m not in cfg.eval_modes]
    if bad or not modes:
        raise SweepError(f"modes must be some of {', '.join(cfg.eval_modes)}, got {list(modes)}")
    tasks = curve_tasks(cfg, out, updates)
    if not tasks:
        raise SweepError(f"{out}: no snapshot matches the requested updates {list(updates or [])}")
    return cfg, tasks


def run_curve(
    out_dir: str | Path,
    episodes: int = 20,
    modes: Sequence[str] = ("sampled", "greedy"),
    updates: Sequence[int] | None = None,
    workers: int | None = None,
    on_done: Callable[[dict], None] | None = None,
) -> dict:
    """Evaluate every snapshot of a sweep and write ``curve.csv`` and the figure."""
    from quietsky.experiments.sweep.executors import run_local

    out = Path(out_dir)
    cfg, tasks = prepare_curve(out, episodes, modes, updates)
    run_local(evaluate_snapshot, tasks, cfg, out, workers, on_done, episodes=episodes, modes=modes)
    rows = curve_rows(cfg, out, tasks, episodes, modes)
    atomic_write_csv(out / "curve.csv", rows, list(rows[0]))
    figures = plot_curve(rows, out, f"{cfg.scenario} · {cfg.env_preset} · {episodes} episodes")
    plateaus = {
        (fam, p): plateau(rows, fam, p)
        for fam in FAMILIES
        for p in PROTOCOLS
        if any(r["family"] == fam for r in rows)
    }
    return {"rows": rows, "figures": figures, "plateaus": plateaus}


def curve_markdown(res: dict) -> str:
    """The report's learning-curve section: hypervolume per update count and the plateaus."""
    rows = res["rows"]
    cols = [(f, p) for f in FAMILIES for p in PROTOCOLS if (f, p) in res["plateaus"]]
    hv = {(r["update"], r["family"], r["protocol"]): r["hypervolume"] for r in rows}
    base = {r["protocol"]: r["hv_baselines"] for r in rows}
    lines = [
        f"Hypervolume of each family's front after N PPO updates per policy (snapshots of "
        f"best.pt, {rows[0]['episodes']} of the evaluation episodes; the baselines' front on "
        f"the same episodes: "
        + ", ".join(f"{base[p]:.3f} {p}" for p in PROTOCOLS if p in base)
        + ").",
        "",
        "| updates | " + " | ".join(f"{f} {p}" for f, p in cols) + " |",
        "|---:|" + "---:|" * len(cols),
    ]
    for u in sorted({r["update"] for r in rows}):
        vals = [hv.get((u, f, p)) for f, p in cols]
        lines.append(f"| {u} | " + " | ".join("" if v is None else f"{v:.3f}" for v in vals) + " |")
    lines += [""] + [
        f"* {f} {p}: within 2 % of its best hypervolume from update {u}"
        for (f, p), u in res["plateaus"].items()
    ]
    lines += ["", "![learning curves of the front](curve.png)"]
    return "\n".join(lines)


def plot_curve(rows: Sequence[dict], out: Path, title: str) -> list[Path]:
    """Hypervolume against updates, one panel per protocol, one line per family; the PNG
    and SVG paths written under ``out``."""
    from quietsky.experiments.plotting import pyplot, save_figure

    plt = pyplot()
    fig, axes = plt.subplots(1, len(PROTOCOLS), figsize=(10, 4), sharey=True)
    for ax, protocol in zip(axes, PROTOCOLS, strict=True):
        for family, style in zip(FAMILIES, ("o-", "s--"), strict=True):
            pts = sorted(
                (r["update"], r["hypervolume"])
                for r in rows
                if r["family"] == family and r["protocol"] == protocol
            )
            if pts:
                ax.plot(*zip(*pts, strict=True), style, label=family)
        base = [r["hv_baselines"] for r in rows if r["protocol"] == protocol]
        if base:
            ax.axhline(base[0], color="grey", ls=":", label="baselines")
            ax.axhline(1.2 * base[0], color="grey", ls="-.", lw=0.8, label="1.2 × baselines")
        ax.set_title(f"{protocol} protocol")
        ax.set_xlabel("PPO updates per policy")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("hypervolume (normalised)")
    axes[0].legend(fontsize=8)
    fig.suptitle(f"Front hypervolume against training: {title}", fontsize=10)
    fig.tight_layout()
    paths = save_figure(fig, out, "curve")
    plt.close(fig)
    return paths


__all__ = [
    "FAMILIES",
    "curve_markdown",
    "curve_rows",
    "curve_tasks",
    "evaluate_snapshot",
    "plateau",
    "plot_curve",
    "prepare_curve",
    "run_curve",
]

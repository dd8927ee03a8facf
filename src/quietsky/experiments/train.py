"""Training runs: the trainer of :mod:`quietsky.agent.ppo` with evaluation, logs and files.

A run directory holds::

    manifest.json        command, configuration, seed, scenario hash, versions, git revision
    config.json          the TrainConfig (env + PPO + seed)
    progress.csv         one row per update (losses, speed, rewards), rewritten atomically
    eval.csv             one row per evaluation (held-out seeds, both metric protocols)
    tb/                  TensorBoard event files of the same scalars
    last.pt              resumable checkpoint (every ``checkpoint_every`` updates)
    best.pt              the policy with the best evaluation so far (return per aircraft, or
                         with select_by "front" the selection score, also in eval.csv)
    learning_curve.png   evaluation return, LOS and top-layer fraction against env steps
"""

from __future__ import annotations

import csv
import dataclasses
from pathlib import Path

import numpy as np

from quietsky.agent.checkpoint import CheckpointError
from quietsky.agent.policy import LearnedPolicy
from quietsky.agent.ppo import Budget, TrainConfig, TrainResult, train
from quietsky.agent.threads import torch_threads
from quietsky.compose import load_network, run_episodes
from quietsky.env.vector import check_horizon
from quietsky.experiments.front import NOISE_ANCHORS, selection_score
from quietsky.experiments.results import manifest
from quietsky.io import atomic_write_csv, atomic_write_json
from quietsky.lock import DirLock
from quietsky.policies import make_baseline

EVAL_SEED_OFFSET = 1_000_003  # evaluation episodes use seeds no training run uses
EVAL_KEYS = (
    "return_per_aircraft",
    "clean_los_events",
    "paper_los_events",
    "clean_median_noise_increase_db",
    "paper_median_noise_increase_db",
    "clean_top_layer_fraction",
    "paper_top_layer_fraction",
    "mean_noise_term",
    "mean_separation_term",
)


def evaluate_model(
    model, cfg: TrainConfig, episodes: int, greedy: bool, seed: int, net=None
) -> dict:
    """Mean metrics of ``episodes`` evaluation episodes of ``model`` in the run's env."""
    net = net or load_network(cfg.env.scenario)
    device = str(next(model.parameters()).device)
    # inference threads chosen per forward pass (small batches: one), at most the trainer's
    policy = LearnedPolicy(model, greedy=greedy, device=device, max_threads=cfg.ppo.num_threads)
    with torch_threads():  # the trainer's own thread count is back afterwards
        recs = run_episodes(net, policy, episodes, seed=seed, num_envs=episodes, env_config=cfg.env)
    model.train()
    return _mean_scalars(recs)


def _mean_scalars(recs) -> dict:
    """The evaluation keys' means over episode records."""
    return {k: float(np.mean([r.scalars[k] for r in recs])) for k in EVAL_KEYS}


def evaluation_config(cfg: TrainConfig) -> TrainConfig:
    """The configuration the periodic evaluation flies: the run's, with the evaluation
    episodes' departure jitter when ``eval_jitter_s`` asks for one."""
    jitter = cfg.ppo.eval_jitter_s
    if not jitter:
        return cfg
    return dataclasses.replace(cfg, env=cfg.env.with_(departure_jitter_s=jitter))


def selection_anchors(cfg: TrainConfig, net, seed: int) -> dict[str, dict]:
    """The front's anchor baselines (``always-climb``, ``hold-lowest``) on the evaluation
    episodes of a run (its env, ``eval_episodes`` episodes from ``seed``): the normalisation
    of ``select_by="front"``. Rules without randomness: the same numbers at every resume."""
    out = {}
    for name in NOISE_ANCHORS:
        recs = run_episodes(
            net, make_baseline(name, net), cfg.ppo.eval_episodes, seed=seed,
            num_envs=cfg.ppo.eval_episodes, env_config=cfg.env,
        )  # fmt: skip
        out[name] = _mean_scalars(recs)
    return out


class RunLogger:
    """progress.csv / eval.csv (rewritten atomically) and TensorBoard scalars."""

    def __init__(self, out: Path, resume_update: int = 0, resume_step: int = 0) -> None:
        self.out = out
        self.rows = _read_rows(out / "progress.csv", resume_update)
        self.eval_rows = _read_rows(out / "eval.csv", resume_update)
        self.tb = None
        try:
            from tensorboardX import SummaryWriter

            # a resumed run drops the events logged after its checkpoint
            self.tb = SummaryWriter(str(out / "tb"), purge_step=resume_step or None)
        except ImportError:  # pragma: no cover - tensorboardX is a dependency
            pass

    def log(self, row: dict, step: int) -> None:
        scalars = {k: v for k, v in row.items() if isinstance(v, (int, float)) and k != "eval"}
        if self.tb is not None:
            for k, v in scalars.items():
                self.tb.add_scalar(k, v, step)
        if any(k.startswith("eval/") for k in scalars):
            self.eval_rows.append(
                {
                    "env_steps": step,
                    **{(k[5:] if k.startswith("eval/") else k): v for k, v in scalars.items()},
                }
            )
            _write_rows(self.out / "eval.csv", self.eval_rows)
        else:
            self.rows.append(scalars)
            _write_rows(self.out / "progress.csv", self.rows)

    def close(self) -> None:
        if self.tb is not None:
            self.tb.close()


def _read_rows(path: Path, upto_update: int) -> list[dict]:
    """Rows of an existing log up to ``upto_update`` (what a resumed run keeps)."""
    if not path.exists() or upto_update <= 0:
        return []
    with path.open() as fh:
        rows = list(csv.DictReader(fh))
    keep = []
    for r in rows:
        if "update" in r and int(float(r["update"])) > upto_update:
            continue
        keep.append({k: _num(v) for k, v in r.items()})
    return keep


def _num(v: str):
    try:
        f = float(v)
    except (TypeError, ValueError):
        return v
    return int(f) if f.is_integer() and "." not in v and "e" not in v.lower() else f


def _write_rows(path: Path, rows: list[dict]) -> None:
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    atomic_write_csv(path, rows, keys)


def plot_learning_curve(
    out: Path, history: list[dict], evals: list[dict], title: str
) -> Path | None:
    """learning_curve.png: training reward and evaluation metrics against env steps."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:  # pragma: no cover - matplotlib is a dependency
        return None
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    steps = np.array([r["env_steps"] for r in history], dtype=float)
    reward = np.array([r["mean_reward"] for r in history], dtype=float)
    w = max(1, min(20, len(reward) // 10))  # rollouts see episode phases: smooth them
    smooth = np.convolve(reward, np.ones(w) / w, mode="valid")
    ax = axes[0]
    ax.plot(
        steps[w - 1 :],
        smooth,
        lw=1,
        color="tab:blue",
        label=f"training mean reward per step ({w}-update mean)",
    )
    ax.set_ylabel("reward per aircraft-step", color="tab:blue")
    if evals:
        es = [e["env_steps"] for e in evals]
        twin = ax.twinx()
        twin.plot(
            es,
            [e["return_per_aircraft"] for e in evals],
            "o-",
            ms=2.5,
            lw=1,
            color="tab:orange",
            label="evaluation return per aircraft",
        )
        twin.set_ylabel("return per aircraft (evaluation)", color="tab:orange")
        axes[1].plot(es, [e["clean_los_events"] for e in evals], "o-", ms=2.5, lw=1, label="clean")
        axes[1].plot(es, [e["paper_los_events"] for e in evals], "s-", ms=2.5, lw=1, label="paper")
        axes[2].plot(
            es, [e["clean_top_layer_fraction"] for e in evals], "o-", ms=2.5, lw=1, label="clean"
        )
        axes[2].plot(
            es, [e["paper_top_layer_fraction"] for e in evals], "s-", ms=2.5, lw=1, label="paper"
        )
        for a in axes[1:]:
            a.legend(fontsize=8)
    titles = ("reward", "evaluation: LOS events per episode", "evaluation: top-layer fraction")
    for a, name in zip(axes, titles):
        a.set_xlabel("env steps (4 s decisions x envs)")
        a.set_title(name, fontsize=10)
        a.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    path = out / "learning_curve.png"
    tmp = out / ".learning_curve.png.tmp"
    fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    tmp.replace(path)
    return path


def plot_run(out_dir: str | Path, title: str | None = None) -> Path | None:
    """(Re)draw a run directory's learning curve from its progress.csv and eval.csv."""
    out = Path(out_dir)
    history = _read_rows(out / "progress.csv", 10**12)
    evals = _read_rows(out / "eval.csv", 10**12)
    return plot_learning_curve(out, history, evals, title or out.name)


def run_training(
    cfg: TrainConfig,
    out_dir: str | Path,
    budget: Budget,
    resume: bool = False,
    device: str = "cpu",
    on_update=None,
    allow_scenario_change: bool = False,
    snapshot_every: int | None = None,
) -> TrainResult:
    """Train into ``out_dir`` (locked for the run's lifetime: a second run there fails at
    once, naming this one). A fresh run refuses a directory that already holds one; a resume
    checks configuration and scenario against ``last.pt`` before anything is written."""
    out = Path(out_dir)
    with DirLock(out, "training run"):
        return _run_training(
            cfg, out, budget, resume, device, on_update, allow_scenario_change, snapshot_every
        )


def _run_training(
    cfg, out, budget, resume, device, on_update, allow_scenario_change, snapshot_every=None
):
    net = load_network(cfg.env.scenario)
    check_horizon(net, cfg.env)  # before anything is written
    start_update = start_step = 0
    last = out / "last.pt"
    if resume and last.exists():
        from quietsky.agent.checkpoint import check_resume, load_checkpoint

        ck = load_checkpoint(last)
        check_resume(ck, cfg, last, net.scenario.content_hash(), allow_scenario_change)
        progress = ck["progress"]
        start_update, start_step = int(progress["update"]), int(progress["env_steps"])
    elif any((out / name).exists() for name in ("last.pt", "best.pt")):
        if resume:  # best.pt without last.pt: nothing to resume from
            raise CheckpointError(
                f"{out} holds best.pt but no last.pt to resume from; choose another --out, or "
                "remove the directory to start afresh"
            )
        raise CheckpointError(
            f"{out} already holds a run (last.pt or best.pt); pass --resume to continue it or "
            "choose another --out"
        )
    atomic_write_json(out / "config.json", cfg.to_dict())
    atomic_write_json(
        out / "manifest.json",
        {
            **manifest(
                net.scenario,
                {
                    "train": cfg.to_dict(),
                    "budget": budget.__dict__,
                    "device": device,
                    "resumed_from_update": start_update,
                },
            ),
        },
    )
    logger = RunLogger(out, start_update, start_step)
    ppo = cfg.ppo

    eval_seed = cfg.seed + EVAL_SEED_OFFSET
    eval_cfg = evaluation_config(cfg)
    anchors = selection_anchors(eval_cfg, net, eval_seed) if ppo.select_by == "front" else None

    def evaluate(model, cfg_, update):
        ev = evaluate_model(
            model, evaluation_config(cfg_), ppo.eval_episodes, ppo.eval_greedy, eval_seed, net
        )
        if anchors is not None:
            ev["selection_score"] = selection_score(ev, anchors, cfg_.env.rho)
        return ev

    try:
        result = train(
            cfg,
            out,
            budget,
            resume=resume,
            device=device,
            on_update=on_update,
            evaluate=evaluate,
            logger=logger,
            allow_scenario_change=allow_scenario_change,
            snapshot_every=snapshot_every,
        )
    finally:
        logger.close()
    plot_learning_curve(
        out,
        result.history,
        result.evals,
        f"{net.scenario.name} · rho = {cfg.env.rho:g} · seed {cfg.seed}",
    )
    return result

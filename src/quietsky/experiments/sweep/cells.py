"""A sweep's cells: what one is (a baseline, a per-ρ training run, a ρ-conditioned run), where
it lives, when it is finished, and how a worker runs it (train, then evaluate every mode)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

from quietsky.errors import DataError
from quietsky.experiments.sweep.config import BASELINE_KEYS, SweepConfig, rho_text
from quietsky.io import atomic_write_bytes, atomic_write_json, file_sha256, read_json_file
from quietsky.lock import DirLock

#: an evaluation episode's work in PPO updates, roughly (one update: 16 envs x 32 steps and
#: its learning phase; an episode: ~650 steps of one env batched with the others)
EPISODE_COST = 0.8


@dataclass(frozen=True)
class Cell:
    kind: str  # "train" | "baseline" | "conditioned"
    rho: float | None = None
    seed: int | None = None
    baseline: str | None = None
    energy: float = 0.0  # w_E of the reward's energy term (the 2-D weight grid)

    @property
    def name(self) -> str:
        if self.kind == "train":
            we = f"-we{rho_text(self.energy)}" if self.energy else ""
            return f"rho{rho_text(cast(float, self.rho))}{we}-seed{self.seed}"
        if self.kind == "conditioned":
            return f"conditioned-seed{self.seed}"
        return cast(str, self.baseline)

    def path(self, out: Path) -> Path:
        if self.kind in ("train", "conditioned"):
            return out / "cells" / self.name
        return out / "baselines" / f"{self.baseline}.json"

    def updates(self, cfg: SweepConfig) -> int:
        """This cell's training budget in PPO updates."""
        if self.kind == "conditioned" and cfg.conditioned_updates is not None:
            return cfg.conditioned_updates
        return cfg.train_updates

    def cost(self, cfg: SweepConfig) -> float:
        """This cell's expected work in PPO updates (an evaluation episode counted as
        ``EPISODE_COST`` updates): the sweep starts the longest cells first, so a long cell
        does not run alone at the end while the other workers idle."""
        if self.kind == "baseline":
            return cfg.eval_episodes * EPISODE_COST / 4  # no network to run
        updates = 0 if cfg.source == "pretrained" else self.updates(cfg)
        return updates + len(self.evaluations(cfg)) * cfg.eval_episodes * EPISODE_COST

    def evaluations(self, cfg: SweepConfig) -> list[tuple[str, float, str]]:
        """(mode, rho, file name) of each evaluation of a learned cell: one per mode, or for
        a conditioned cell one per mode and rho of the grid."""
        if self.kind == "conditioned":
            return [
                (m, r, f"eval-{m}-rho{rho_text(r)}.json") for r in cfg.rhos for m in cfg.eval_modes
            ]
        return [(m, cast(float, self.rho), f"eval-{m}.json") for m in cfg.eval_modes]

    def done(self, out: Path, cfg: SweepConfig | None = None) -> bool:
        """Finished: a baseline's file holds its evaluation; a training cell's ``done.json``
        names the SHA-256 of the ``best.pt`` and of each evaluation file that are there now,
        and (given the sweep's ``cfg``) a trained cell has had this budget's updates (a sweep
        re-run with more ``--updates`` resumes it). A damaged file means not finished: the
        sweep redoes the cell."""
        p = self.path(out)
        if self.kind == "baseline":
            try:
                read_json_file(p, "baseline evaluation", BASELINE_KEYS)
            except DataError:
                return False
            return True
        try:
            done = json.loads((p / "done.json").read_text())
            if not isinstance(done, dict):
                return False
            if done.get("checkpoint_sha256") != file_sha256(p / "best.pt"):
                return False
            if cfg is not None and cfg.source == "train" and not self._trained_enough(p, done, cfg):
                return False
            evals = done.get("evals") or {}
            return bool(evals) and all(
                # keys are file names (older sweeps: evaluation modes)
                file_sha256(p / (k if k.endswith(".json") else f"eval-{k}.json")) == sha
                for k, sha in evals.items()
            )
        except (OSError, ValueError):
            return False

    def _trained_enough(self, run_dir: Path, done: dict, cfg: SweepConfig) -> bool:
        """Whether the cell's training reached this sweep's budget: ``done.json``'s
        ``updates`` (cells finished before it recorded them: ``last.pt``'s progress)."""
        updates = done.get("updates")
        if not isinstance(updates, int):
            from quietsky.agent.checkpoint import CheckpointError, load_checkpoint

            try:
                updates = int(load_checkpoint(run_dir / "last.pt")["progress"]["update"])
            except (OSError, CheckpointError, KeyError, TypeError, ValueError):
                return False  # a missing or unreadable last.pt: train (resume) again
        return updates >= self.updates(cfg)


def recorded_sha(path: Path) -> str | None:
    """The ``checkpoint_sha256`` an evaluation file records (None if it is missing or
    damaged: the evaluation is then redone)."""
    try:
        blob = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None
    return blob.get("checkpoint_sha256") if isinstance(blob, dict) else None


def cells_of(cfg: SweepConfig) -> list[Cell]:
    """Every cell of the sweep: the baselines, one training run per (rho, energy weight, seed)
    (none when ``conditioned_only``), and one rho-conditioned run per seed when asked."""
    train = (
        []
        if cfg.conditioned_only
        else [
            Cell("train", rho, seed, energy=w) for seed in range(cfg.seeds) for rho, w in cfg.grid()
        ]
    )
    cond = [Cell("conditioned", None, seed) for seed in range(cfg.seeds)] if cfg.conditioned else []
    return [Cell("baseline", baseline=b) for b in cfg.baselines] + train + cond


def longest_first(cells, cfg: SweepConfig) -> list[Cell]:
    """``cells`` in the order a sweep starts them: by :meth:`Cell.cost`, longest first (equal
    cells keep their order). A cell's result does not depend on when it runs."""
    return sorted(cells, key=lambda c: -c.cost(cfg))


# -- one cell (runs in a worker process) ----------------------------------------------------------


def episode_rows(records) -> list[dict]:
    """Episode records as an evaluation file's rows: episode, seed, scalars and the zone
    columns the tables keep."""
    return [
        {
            "episode": r.episode,
            "seed": r.seed,
            "scalars": r.scalars,
            "zones": {
                k: r.zones[k]
                for k in ("clean_increase_energy_db", "paper_mean_increase_db", "clean_events")
            },
        }
        for r in records
    ]


def run_cell(
    cell: Cell,
    cfg: SweepConfig,
    out_dir: str,
    threads: int = 1,
    allow_scenario_change: bool = False,
) -> dict:
    """Train and/or evaluate one cell; idempotent (finished parts are not redone)."""
    import torch

    from quietsky.compose import load_network, resolve_policy, run_episodes
    from quietsky.env.vector import ENV_PRESETS

    torch.set_num_threads(threads)
    out = Path(out_dir)
    net = load_network(cfg.scenario)
    n_envs = min(cfg.eval_episodes, 20)
    if cell.kind == "baseline":
        env_cfg = ENV_PRESETS[cfg.env_preset].with_(scenario=cfg.scenario, **cfg.dcb_env())
        recs = run_episodes(
            net,
            resolve_policy(cast(str, cell.baseline), net),
            cfg.eval_episodes,
            cfg.eval_seed,
            n_envs,
            env_cfg,
        )
        atomic_write_json(
            cell.path(out),
            {"policy": cell.baseline, "rho": None, "seed": 0, "episodes": episode_rows(recs)},
        )
        return {"cell": cell.name, "status": "done"}
    run_dir = cell.path(out)
    with DirLock(run_dir, "sweep cell"):
        env_cfg = _train_cell(cell, cfg, run_dir, threads, allow_scenario_change)
        _evaluate_cell(cell, cfg, run_dir, net, n_envs, env_cfg, threads)
    return {"cell": cell.name, "status": "done"}


def _train_cell(cell, cfg, run_dir: Path, threads: int, allow_scenario_change: bool):
    """Train the cell's policy (or place the shipped one); returns the env to evaluate in
    (None: the checkpoint's own, on the sweep's scenario)."""
    if cfg.source == "pretrained":
        from quietsky.pretrained import resolve

        best = run_dir / "best.pt"
        if not best.exists():
            name = "conditioned" if cell.kind == "conditioned" else f"rho={cell.rho:g}"
            atomic_write_bytes(best, resolve(f"pretrained:{name}").read_bytes())
        return None
    from quietsky.agent.checkpoint import load_checkpoint
    from quietsky.agent.config import conditioned_env
    from quietsky.agent.ppo import Budget, TrainConfig, make_train_config
    from quietsky.experiments.train import run_training

    last = run_dir / "last.pt"
    if last.exists():  # resume with the run's own thread count: one configuration, one result
        ck = load_checkpoint(last)
        threads = TrainConfig.from_dict(ck["config"]).ppo.num_threads
        done = ck["progress"]["update"] >= cell.updates(cfg)
    else:
        done = False
    extra: dict[str, Any] = {}
    rho = cell.rho
    if cell.kind == "conditioned":
        if cfg.conditioned_rhos is not None:
            rho, extra = conditioned_env(rho_values=cfg.conditioned_rhos)
        else:
            rho, extra = conditioned_env(rho_range=(min(cfg.rhos), max(cfg.rhos)))
    if cfg.dcb_headway_s or cfg.dcb_nodes:
        extra.update(cfg.dcb_env())
    if cell.energy:
        extra.update(energy_weight=cell.energy, energy_term=cfg.energy_term)
    tcfg = make_train_config(
        rho, cfg.preset, cell.seed, cfg.env_preset, threads, scenario=cfg.scenario,
        imitate=cfg.imitate, imitate_updates=cfg.imitate_updates,
        imitate_smoothing=cfg.imitate_smoothing,
        select_by=cfg.select_by if cell.kind != "conditioned" else None,
        eval_jitter_s=cfg.eval_jitter_s, **extra,
    )  # fmt: skip
    if not done:
        run_training(
            tcfg,
            run_dir,
            Budget(updates=cell.updates(cfg)),
            resume=last.exists(),
            allow_scenario_change=allow_scenario_change,
            snapshot_every=cfg.snapshot_every,
        )
    return tcfg.env


def _evaluate_cell(
    cell: Cell, cfg: SweepConfig, run_dir: Path, net, n_envs: int, env_cfg, threads: int
) -> None:
    """Evaluate ``run_dir/best.pt`` in every mode (default env: the checkpoint's, on the sweep's
    scenario, with its preset's departure jitter, so on the baselines' episodes: the policy sees
    only local observations, so it flies any network), with ``auto``
    inference threads capped at the cell's share of the cores. An evaluation already on disk is
    kept only if it names this checkpoint's SHA-256."""
    from quietsky.agent.policy import load_policy
    from quietsky.compose import run_episodes
    from quietsky.env.vector import ENV_PRESETS

    best = run_dir / "best.pt"
    sha = file_sha256(best)
    conditioned = cell.kind == "conditioned"
    jitter = ENV_PRESETS[cfg.env_preset].departure_jitter_s  # the baselines' episodes
    for mode, rho, name in cell.evaluations(cfg):
        target = run_dir / name
        if target.exists() and recorded_sha(target) == sha:
            continue
        policy, ckpt_cfg = load_policy(best, greedy=(mode == "greedy"), max_threads=threads)
        if env_cfg is None:  # the checkpoint's env, on the sweep's scenario and episodes
            env = ckpt_cfg.env.with_(
                scenario=cfg.scenario, departure_jitter_s=jitter, **cfg.dcb_env()
            )
        else:
            env = env_cfg
        if conditioned:  # one rho at a time, on the same episodes as the per-rho policies
            env = env.at_rho(rho)
        recs = run_episodes(net, policy, cfg.eval_episodes, cfg.eval_seed, n_envs, env)
        atomic_write_json(
            target,
            {
                "policy": f"{'conditioned' if conditioned else 'learned'}-{mode}"
                + (f"-we{rho_text(cell.energy)}" if cell.energy else ""),
                "rho": rho,
                "seed": cell.seed,
                "checkpoint_sha256": sha,
                "episodes": episode_rows(recs),
            },
        )
    evals = {name: file_sha256(run_dir / name) for _, _, name in cell.evaluations(cfg)}
    record: dict[str, Any] = {"cell": cell.name, "checkpoint_sha256": sha, "evals": evals}
    if cfg.source == "train":
        record["updates"] = cell.updates(cfg)
    atomic_write_json(run_dir / "done.json", record)

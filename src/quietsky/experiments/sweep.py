"""ρ sweeps: train one policy per (ρ, seed), evaluate it and every baseline, collect tidy tables.

A sweep directory holds::

    .lock                      held by the running driver (a second sweep here fails at once)
    sweep.json                 the SweepConfig and the scenario's SHA-256 (a re-run must match)
    cells/rho<R>-seed<S>/      one training run (see quietsky.experiments.train) plus
        eval-sampled.json      per-episode metrics of the sampled policy on the evaluation seeds
        eval-greedy.json       ... of the greedy policy
        done.json              written last: the cell is complete
    baselines/<name>.json      per-episode metrics of each baseline on the same seeds
    results.csv, zones.csv.gz, summary.csv, summary.json   (quietsky.experiments.tables)

Every file is written atomically. Each evaluation and ``done.json`` record the SHA-256 of the
``best.pt`` they come from; a cell counts as finished only when that matches the file on disk,
and the tables refuse an evaluation of another checkpoint. So a sweep killed at any point
(driver only, or with its workers) and run again skips finished cells, resumes unfinished
training runs from their last checkpoint, re-evaluates what no longer matches, and produces
the same ``results.csv`` byte for byte as an uninterrupted run. Workers die with the driver
(:mod:`quietsky.experiments.backends`); the driver locks the directory and each worker the
cell it works on (:mod:`quietsky.lock`).

Every policy is evaluated on the same episode seeds (``eval_seed``), distinct from all training
and in-training evaluation seeds. Baselines do not depend on ρ; their rows have an empty ``rho``
and their return per aircraft can be recomputed for any ρ from the two reward-term columns.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from quietsky.errors import DataError
from quietsky.experiments.backends import BACKENDS, RAY_MISSING, run_local, run_ray
from quietsky.experiments.cells import (
    EVAL_MODES,
    SOURCES,
    Cell,
    SweepConfig,
    SweepError,
    cells_of,
    parse_rho_range,
    read_sweep_config,
    recorded_sha,
    rho_text,
)
from quietsky.experiments.tables import SweepResults, collect, summarize_rows
from quietsky.io import atomic_write_bytes, atomic_write_json, file_sha256, read_json_file
from quietsky.lock import DirLock

__all__ = [
    "BACKENDS",
    "EVAL_MODES",
    "SOURCES",
    "Cell",
    "SweepConfig",
    "SweepError",
    "SweepResults",
    "cells_of",
    "collect",
    "parse_rho_range",
    "rho_text",
    "run_cell",
    "run_sweep",
    "summarize_rows",
]


# -- one cell (runs in a worker process) ----------------------------------------------------------


def _episode_rows(records) -> list[dict]:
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

    from quietsky.env.vector import ENV_PRESETS
    from quietsky.experiments.simulate import run_episodes
    from quietsky.network import build_network
    from quietsky.policies import make_policy
    from quietsky.scenario import load_scenario

    torch.set_num_threads(threads)
    out = Path(out_dir)
    net = build_network(load_scenario(cfg.scenario))
    n_envs = min(cfg.eval_episodes, 20)
    if cell.kind == "baseline":
        env_cfg = ENV_PRESETS[cfg.env_preset].with_(scenario=cfg.scenario, **cfg.dcb_env())
        recs = run_episodes(
            net, make_policy(cell.baseline, net), cfg.eval_episodes, cfg.eval_seed, n_envs, env_cfg
        )
        atomic_write_json(
            cell.path(out),
            {"policy": cell.baseline, "rho": None, "seed": 0, "episodes": _episode_rows(recs)},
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
    extra = {}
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
        rho, cfg.preset, cell.seed, cfg.env_preset, threads, scenario=cfg.scenario, **extra
    )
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
    scenario: the policy sees only local observations, so it flies any network), with ``auto``
    inference threads capped at the cell's share of the cores. An evaluation already on disk is
    kept only if it names this checkpoint's SHA-256."""
    from quietsky.agent.policy import load_policy
    from quietsky.experiments.simulate import run_episodes

    best = run_dir / "best.pt"
    sha = file_sha256(best)
    conditioned = cell.kind == "conditioned"
    for mode, rho, name in cell.evaluations(cfg):
        target = run_dir / name
        if target.exists() and recorded_sha(target) == sha:
            continue
        policy, ckpt_cfg = load_policy(best, greedy=(mode == "greedy"), max_threads=threads)
        env = env_cfg or ckpt_cfg.env.with_(scenario=cfg.scenario, **cfg.dcb_env())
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
                "episodes": _episode_rows(recs),
            },
        )
    evals = {name: file_sha256(run_dir / name) for _, _, name in cell.evaluations(cfg)}
    atomic_write_json(
        run_dir / "done.json", {"cell": cell.name, "checkpoint_sha256": sha, "evals": evals}
    )


# -- the sweep ------------------------------------------------------------------------------------


def run_sweep(
    cfg: SweepConfig,
    out_dir: str | Path,
    backend: str = "local",
    workers: int | None = None,
    address: str | None = None,
    on_done: Callable[[dict], None] | None = None,
    allow_scenario_change: bool = False,
) -> dict:
    """Run (or finish) a sweep and write the tidy tables; returns the summary.

    Everything that can be checked is checked before any work or file: the backend, Ray, the
    scenario (loaded and validated here, in the driver) and the directory's earlier sweep.
    """
    from quietsky.network import build_network
    from quietsky.scenario import load_scenario

    if backend not in BACKENDS:
        raise SweepError(f"unknown backend {backend!r}; expected one of {', '.join(BACKENDS)}")
    if backend == "ray":
        try:
            import ray  # noqa: F401
        except ImportError:
            raise SweepError(RAY_MISSING) from None
    net = build_network(load_scenario(cfg.scenario))
    scenario_sha = net.scenario.content_hash()
    out = Path(out_dir)
    with DirLock(out, "sweep"):
        _claim_directory(cfg, out, scenario_sha, allow_scenario_change)
        todo = [c for c in cells_of(cfg) if not c.done(out)]
        if todo:
            kw = {"allow_scenario_change": allow_scenario_change}
            if backend == "ray":
                run_ray(run_cell, todo, cfg, out, address, on_done, **kw)
            else:
                run_local(run_cell, todo, cfg, out, workers, on_done, **kw)
        return collect(cfg, out, net.zone_names)


def _claim_directory(cfg: SweepConfig, out: Path, scenario_sha: str, allow_change: bool) -> None:
    """Write sweep.json, or check that the directory's sweep is this one."""
    marker = out / "sweep.json"
    record = {**cfg.to_dict(), "scenario_sha256": scenario_sha}
    if not marker.exists():
        atomic_write_json(marker, record)
        return
    started = any((out / d).exists() for d in ("cells", "baselines"))
    try:
        saved = read_sweep_config(out)
    except DataError:
        if started:
            raise DataError(
                f"{marker} is damaged but {out} holds a sweep's cells: restore the file, or "
                "choose another --out"
            ) from None
        atomic_write_json(marker, record)  # nothing ran yet: write it anew
        return
    if saved != cfg:
        if started:
            raise SweepError(
                f"{out} holds a different sweep ({marker}); re-run it with the same arguments "
                "or choose another --out"
            )
        atomic_write_json(marker, record)  # nothing ran yet: the new arguments replace it
        return
    old_sha = read_json_file(marker, "sweep record").get("scenario_sha256")
    if old_sha and old_sha != scenario_sha and started and not allow_change:
        raise SweepError(
            f"{out}: the scenario {cfg.scenario!r} changed since this sweep started (SHA-256 "
            f"{old_sha[:12]}... then, {scenario_sha[:12]}... now); its cells would mix two "
            "scenarios. Restore it, choose another --out, or pass --allow-scenario-change"
        )
    if old_sha != scenario_sha:
        atomic_write_json(marker, record)

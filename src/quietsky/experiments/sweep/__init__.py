"""ρ sweeps: train one policy per (ρ, seed), evaluate it and every baseline, collect tidy tables.

The package: :mod:`.config` (``SweepConfig``, the ρ grid), :mod:`.cells` (a cell and how one
runs, in a worker), :mod:`.executors` (local process pool, Ray), :mod:`.tables` (the tidy
tables); this module runs a sweep.

A sweep directory holds::

    .lock                      held by the running driver (a second sweep here fails at once)
    sweep.json                 the SweepConfig and the scenario's SHA-256 (a re-run must match)
    cells/rho<R>-seed<S>/      one training run (see quietsky.experiments.train) plus
        eval-sampled.json      per-episode metrics of the sampled policy on the evaluation seeds
        eval-greedy.json       ... of the greedy policy
        done.json              written last: the cell is complete
    baselines/<name>.json      per-episode metrics of each baseline on the same seeds
    results.csv, zones.csv.gz, summary.csv, summary.json   (quietsky.experiments.sweep.tables)

Every file is written atomically. Each evaluation and ``done.json`` record the SHA-256 of the
``best.pt`` they come from; a cell counts as finished only when that matches the file on disk,
and the tables refuse an evaluation of another checkpoint. So a sweep killed at any point
(driver only, or with its workers) and run again skips finished cells, resumes unfinished
training runs from their last checkpoint, re-evaluates what no longer matches, and produces
the same ``results.csv`` byte for byte as an uninterrupted run. Workers die with the driver
(:mod:`.executors`); the driver locks the directory and each worker the
cell it works on (:mod:`quietsky.lock`).

Every policy is evaluated on the same episode seeds (``eval_seed``), distinct from all training
and in-training evaluation seeds. Baselines do not depend on ρ; their rows have an empty ``rho``
and their return per aircraft can be recomputed for any ρ from the two reward-term columns.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

from quietsky.errors import DataError
from quietsky.experiments.sweep.cells import (
    Cell,
    cells_of,
    longest_first,
    recorded_sha,
    run_cell,
)
from quietsky.experiments.sweep.config import (
    EVAL_MODES,
    SOURCES,
    SweepConfig,
    SweepError,
    parse_rho_range,
    read_sweep_config,
    rho_text,
)
from quietsky.experiments.sweep.executors import BACKENDS, RAY_MISSING, run_local, run_ray
from quietsky.experiments.sweep.tables import SweepResults, collect, summarize_rows
from quietsky.io import atomic_write_json, read_json_file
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
    "read_sweep_config",
    "recorded_sha",
    "rho_text",
    "run_cell",
    "run_sweep",
    "summarize_rows",
]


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
    from quietsky.compose import load_network

    if backend not in BACKENDS:
        raise SweepError(f"unknown backend {backend!r}; expected one of {', '.join(BACKENDS)}")
    if backend == "ray":
        try:
            import ray  # noqa: F401
        except ImportError:
            raise SweepError(RAY_MISSING) from None
    net = load_network(cfg.scenario)
    scenario_sha = net.scenario.content_hash()
    out = Path(out_dir)
    with DirLock(out, "sweep"):
        _claim_directory(cfg, out, scenario_sha, allow_scenario_change)
        todo = longest_first([c for c in cells_of(cfg) if not c.done(out, cfg)], cfg)
        if todo:
            kw = {"allow_scenario_change": allow_scenario_change}
            if backend == "ray":
                run_ray(run_cell, todo, cfg, out, address, on_done, **kw)
            else:
                run_local(run_cell, todo, cfg, out, workers, on_done, **kw)
        return collect(cfg, out, net.zone_names)


def _more_updates(saved: SweepConfig, cfg: SweepConfig) -> bool:
    """Whether ``cfg`` is the sweep ``saved`` with a training budget at least as large (per-rho
    and conditioned updates): its cells resume from their ``last.pt`` to the new budget and
    are evaluated again (a smaller budget is a different sweep)."""
    if cfg.source != "train":
        return False
    same = dataclasses.replace(
        saved, train_updates=cfg.train_updates, conditioned_updates=cfg.conditioned_updates
    )
    old_c = saved.conditioned_updates or saved.train_updates
    new_c = cfg.conditioned_updates or cfg.train_updates
    return same == cfg and cfg.train_updates >= saved.train_updates and new_c >= old_c


def _extends(saved: SweepConfig, cfg: SweepConfig) -> bool:
    """Whether ``cfg`` grows the sweep ``saved``: a budget at least as large
    (:func:`_more_updates`), or ρ-conditioned cells added beside its per-ρ ones (those
    cells do not depend on the conditioned settings, so they stay done)."""
    if cfg.conditioned and not saved.conditioned and not cfg.conditioned_only:
        saved = dataclasses.replace(
            saved,
            conditioned=True,
            conditioned_rhos=cfg.conditioned_rhos,
            conditioned_updates=cfg.conditioned_updates,
        )
    return _more_updates(saved, cfg)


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
    if saved != cfg and _extends(saved, cfg):
        atomic_write_json(marker, record)  # a larger budget or added conditioned cells
    elif saved != cfg:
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

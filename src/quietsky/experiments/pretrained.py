"""Export a sweep's policies as the package's pretrained set (``quietsky pretrained export``)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from quietsky.errors import ConfigError
from quietsky.experiments.stats import summarize
from quietsky.experiments.sweep import Cell, SweepConfig, read_sweep_config, rho_text
from quietsky.experiments.train import EVAL_KEYS
from quietsky.io import (
    atomic_write_bytes,
    atomic_write_json,
    file_sha256,
    read_json_file,
    read_number,
)

PRETRAINED_DIR = Path(__file__).resolve().parents[1] / "pretrained"
RECORDED = EVAL_KEYS  # the headline metrics of a training run's evaluations


def export_pretrained(
    sweep_dir: str | Path, seed: int = 0, dest: str | Path = PRETRAINED_DIR, command: str = ""
) -> dict:
    """Copy ``best.pt`` of every (ρ, ``seed``) cell, and of the conditioned cell of ``seed`` if
    the sweep has one, to ``dest`` and write ``index.json`` with their recorded evaluations. A
    conditioned-only sweep ships its conditioned policy alone: the per-rho set at ``dest``
    stays. A sweep of the shipped policies (``--pretrained``) re-records their evaluations."""
    src = Path(sweep_dir)
    if not src.is_dir():
        raise ConfigError(f"{src}: not a directory (expected a finished sweep's --out)")
    cfg = read_sweep_config(src)
    if cfg.source == "pretrained":
        return rerecord_pretrained(src, cfg, Path(dest))
    if not 0 <= seed < cfg.seeds:
        raise ConfigError(f"seed {seed} is not in the sweep (seeds 0..{cfg.seeds - 1})")
    out = Path(dest)
    out.mkdir(parents=True, exist_ok=True)
    if cfg.conditioned_only:  # the conditioned policy joins the shipped per-rho set
        index = _existing_index(out, cfg, seed, command)
        index["conditioned"] = _ship_conditioned_cell(src, cfg, seed, out, command)
        atomic_write_json(out / "index.json", index)
        return index
    policies = {}
    for rho in cfg.rhos:
        cell = Cell("train", rho, seed)
        run = _finished_run(cell, src)
        name = f"rho{rho_text(rho)}.pt"
        data = (run / "best.pt").read_bytes()
        atomic_write_bytes(out / name, data)
        sha = hashlib.sha256(data).hexdigest()
        policies[f"{rho:g}"] = {
            "file": name,
            "sha256": sha,
            "cell": cell.name,
            "evaluation": _evaluations(run, cfg, sha),
        }
    index = {
        "recipe": _recipe(cfg, seed, command),
        "policies": policies,
    }
    if cfg.conditioned:
        index["conditioned"] = _ship_conditioned_cell(src, cfg, seed, out, command)
    else:  # a per-rho sweep: the shipped conditioned policy (its own recipe) stays
        kept = _existing_index(out, cfg, seed, command).get("conditioned")
        if kept is not None:
            index["conditioned"] = kept
    atomic_write_json(out / "index.json", index)
    return index


def _recipe(cfg: SweepConfig, seed: int, command: str) -> dict:
    """How a sweep's exported policies were made and evaluated (the index records it)."""
    return {
        "command": command,
        "sweep": cfg.to_dict(),
        "seed": seed,
        "selection": _selection(cfg),
        "evaluation": f"{cfg.eval_episodes} episodes from seed {cfg.eval_seed}",
    }


def _selection(cfg: SweepConfig) -> str:
    """How the sweep's cells kept their ``best.pt`` (``SweepConfig.select_by``)."""
    text = "best.pt: best periodic evaluation (greedy, held-out seeds) by "
    if cfg.select_by == "front" and not cfg.conditioned_only:
        per_rho = "the selection score (rho-weighted normalised noise and LOS, both protocols)"
        cond = "; conditioned cells by return per aircraft" if cfg.conditioned else ""
        return text + per_rho + cond
    return text + "return per aircraft"


def _existing_index(out: Path, cfg: SweepConfig, seed: int, command: str) -> dict:
    """The index at ``out`` (the shipped per-rho policies a conditioned-only export keeps), or a
    new one with none."""
    path = out / "index.json"
    if path.exists():
        return read_json_file(path, "pretrained index", ("recipe", "policies"))
    return {"recipe": _recipe(cfg, seed, command), "policies": {}}


def _ship_conditioned_cell(src: Path, cfg: SweepConfig, seed: int, out: Path, command: str):
    """Copy the ``best.pt`` of the sweep's conditioned cell of ``seed`` to ``out`` as
    ``conditioned.pt``; its index entry, with the cell's evaluations at every rho of the grid."""
    cell = Cell("conditioned", None, seed)
    run = _finished_run(cell, src)
    data = (run / "best.pt").read_bytes()
    sha = hashlib.sha256(data).hexdigest()
    run_cfg = read_json_file(run / "config.json", "run configuration", ("env",))
    evaluation = _conditioned_evaluations(run, cell, cfg, sha)
    atomic_write_bytes(out / "conditioned.pt", data)
    return {
        "file": "conditioned.pt",
        "sha256": sha,
        "cell": cell.name,
        "recipe": {
            **_recipe(cfg, seed, command),
            "rho_range": rho_span(run_cfg["env"]),
            "config": run_cfg,
        },
        "evaluation": evaluation,
    }


def _evaluations(run: Path, cfg: SweepConfig, sha: str) -> dict:
    """The recorded evaluation of a cell's ``best.pt`` (``sha``): summaries and first episodes."""
    evals = {}
    for mode in cfg.eval_modes:
        blob = read_json_file(run / f"eval-{mode}.json", "cell evaluation", ("episodes",))
        if blob.get("checkpoint_sha256") != sha:
            raise ConfigError(f"{run}: eval-{mode}.json is not the evaluation of best.pt")
        eps = blob["episodes"]
        evals[mode] = {
            "summary": _summary(eps),
            "first_episodes": [
                {k: read_number(e["scalars"][k]) for k in RECORDED} for e in eps[:5]
            ],
        }
    return evals


def _conditioned_evaluations(run: Path, cell: Cell, cfg: SweepConfig, sha: str) -> dict:
    """mode -> rho -> summary: the recorded evaluations of a conditioned cell's ``best.pt``
    (``sha``) at every rho of the grid."""
    evaluation: dict = {mode: {} for mode in cfg.eval_modes}
    for mode, rho, name in cell.evaluations(cfg):
        blob = read_json_file(run / name, "cell evaluation", ("episodes",))
        if blob.get("checkpoint_sha256") != sha:
            raise ConfigError(f"{run}: {name} is not the evaluation of best.pt")
        evaluation[mode][f"{rho:g}"] = _summary(blob["episodes"])
    return evaluation


def _summary(episodes: list[dict]) -> dict:
    """Summaries of the recorded metrics over evaluation episodes."""
    return {k: summarize(read_number(e["scalars"][k]) for e in episodes) for k in RECORDED}


def _finished_run(cell: Cell, src: Path, shipped: dict | None = None) -> Path:
    """The run directory of a finished cell of sweep ``src``; with ``shipped`` (an index
    entry) its ``best.pt`` must be that shipped file."""
    run = cell.path(src)
    if not cell.done(src):
        raise ConfigError(f"{run}: cell not finished (or its evaluation is stale)")
    if shipped is not None and file_sha256(run / "best.pt") != shipped["sha256"]:
        raise ConfigError(f"{run}/best.pt is not the shipped {shipped['file']}")
    return run


def rerecord_pretrained(src: Path, cfg: SweepConfig, dest: Path) -> dict:
    """Replace the recorded evaluations of the shipped policies with those of ``src``, a sweep
    of them (``quietsky sweep --pretrained``): after a change of the simulator the files and
    their recipe stay, only what they score is measured again. The sweep must have evaluated
    every shipped policy, with the recipe's episodes, seed and environment."""
    index_path = dest / "index.json"
    if not index_path.exists():
        raise ConfigError(f"{index_path}: no pretrained index to re-record")
    index = read_json_file(index_path, "pretrained index", ("recipe", "policies"))
    cond = index.get("conditioned")
    if cfg.conditioned_only and cond is None:
        raise ConfigError(f"{index_path}: no conditioned policy to re-record")
    own = cfg.conditioned_only and "sweep" in cond["recipe"]  # evaluated by its own recipe
    recipe = (cond if own else index)["recipe"]["sweep"]
    have = json.loads(json.dumps(cfg.to_dict()))  # the form the index stores (lists)
    for key in ("eval_episodes", "eval_seed", "env_preset", "scenario", "eval_modes"):
        want, got = recipe[key], have[key]
        if want != got:
            raise ConfigError(
                f"{src}/sweep.json: {key} is {got!r}, the recorded evaluations used {want!r}"
            )
    if not cfg.conditioned_only:  # else a sweep of the shipped conditioned policy alone
        for rho_key, entry in index["policies"].items():
            run = _finished_run(Cell("train", float(rho_key), 0), src, entry)
            entry["evaluation"] = _evaluations(run, cfg, entry["sha256"])
    if cond is not None and cfg.conditioned:  # the rho-conditioned policy, at every rho
        cell = Cell("conditioned", None, 0)
        run = _finished_run(cell, src, cond)
        cond["evaluation"] = _conditioned_evaluations(run, cell, cfg, cond["sha256"])
    from quietsky import __version__

    flags = " --conditioned --conditioned-only" if cfg.conditioned_only else ""
    (cond if own else index)["recipe"]["re_recorded"] = (
        f"quietsky {__version__}: quietsky sweep --pretrained{flags} --episodes "
        f"{cfg.eval_episodes} --out DIR, then quietsky pretrained export DIR"
    )
    atomic_write_json(index_path, index)
    return index


def rho_span(env: dict) -> list[float]:
    """[lo, hi] of the rho values a conditioned run's env (as in its config.json) trained on."""
    vals = env.get("rho_range") or env.get("rho_values")
    assert vals is not None  # a conditioned run trained on a range or a list
    return [min(vals), max(vals)]

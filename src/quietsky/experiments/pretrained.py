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
    """Copy ``best.pt`` of every (ρ, ``seed``) cell to ``dest`` and write ``index.json``."""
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
        "recipe": {
            "command": command,
            "sweep": cfg.to_dict(),
            "seed": seed,
            "selection": "best.pt: best periodic evaluation (greedy, held-out seeds) "
            "by return per aircraft",
            "evaluation": f"{cfg.eval_episodes} episodes from seed {cfg.eval_seed}",
        },
        "policies": policies,
    }
    atomic_write_json(out / "index.json", index)
    return index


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
    recipe = index["recipe"]["sweep"]
    have = json.loads(json.dumps(cfg.to_dict()))  # the form the index stores (lists)
    for key in ("eval_episodes", "eval_seed", "env_preset", "scenario", "eval_modes"):
        want, got = recipe[key], have[key]
        if want != got:
            raise ConfigError(
                f"{src}/sweep.json: {key} is {got!r}, the recorded evaluations used {want!r}"
            )
    for rho_key, entry in index["policies"].items():
        run = _finished_run(Cell("train", float(rho_key), 0), src, entry)
        entry["evaluation"] = _evaluations(run, cfg, entry["sha256"])
    cond = index.get("conditioned")
    if cond is not None and cfg.conditioned:  # the rho-conditioned policy, at every rho
        cell = Cell("conditioned", None, 0)
        run = _finished_run(cell, src, cond)
        cond["evaluation"] = {mode: {} for mode in cfg.eval_modes}
        for mode, rho, name in cell.evaluations(cfg):
            eps = read_json_file(run / name, "cell evaluation", ("episodes",))["episodes"]
            cond["evaluation"][mode][f"{rho:g}"] = _summary(eps)
    from quietsky import __version__

    index["recipe"]["re_recorded"] = (
        f"quietsky {__version__}: quietsky sweep --pretrained --episodes {cfg.eval_episodes} "
        "--out DIR, then quietsky pretrained export DIR"
    )
    atomic_write_json(index_path, index)
    return index


def rho_span(env: dict) -> list[float]:
    """[lo, hi] of the rho values a conditioned run's env (as in its config.json) trained on."""
    vals = env.get("rho_range") or env.get("rho_values")
    assert vals is not None  # a conditioned run trained on a range or a list
    return [min(vals), max(vals)]


def ship_conditioned(run_dir: str | Path, command: str, dest: str | Path = PRETRAINED_DIR) -> dict:
    """Make ``run_dir/best.pt`` (a rho-conditioned training run) the shipped
    ``pretrained:conditioned``; its evaluation is recorded by re-recording from a
    ``sweep --pretrained --conditioned`` (:func:`rerecord_pretrained`)."""
    run, out = Path(run_dir), Path(dest)
    cfg = read_json_file(run / "config.json", "run configuration", ("env",))
    if not cfg["env"].get("rho_input"):
        raise ConfigError(f"{run}: not a rho-conditioned run (train --rho LO:HI)")
    data = (run / "best.pt").read_bytes()
    atomic_write_bytes(out / "conditioned.pt", data)
    index = read_json_file(out / "index.json", "pretrained index", ("policies",))
    index["conditioned"] = {
        "file": "conditioned.pt",
        "sha256": hashlib.sha256(data).hexdigest(),
        "recipe": {"command": command, "rho_range": rho_span(cfg["env"]), "config": cfg},
    }
    atomic_write_json(out / "index.json", index)
    return index

"""ρ sweeps: train one policy per (ρ, seed), evaluate it and every baseline, collect tidy tables.

A sweep directory holds::

    sweep.json                 the SweepConfig (a re-run must match it)
    cells/rho<R>-seed<S>/      one training run (see quietsky.experiments.train) plus
        eval-sampled.json      per-episode metrics of the sampled policy on the evaluation seeds
        eval-greedy.json       ... of the greedy policy
        done.json              written last: the cell is complete
    baselines/<name>.json      per-episode metrics of each baseline on the same seeds
    results.csv                one row per (policy, rho, seed, episode): every metric
    zones.csv.gz               one row per (policy, rho, seed, episode, zone)
    summary.csv, summary.json  per (policy, rho): mean, std, 95 % CI over seeds x episodes

Every file is written atomically and a cell counts as finished only once its ``done.json``
exists, so a sweep killed at any point and run again skips finished cells, resumes unfinished
training runs from their last checkpoint and loses at most the work since that checkpoint.

Every policy is evaluated on the same episode seeds (``eval_seed``), distinct from all training
and in-training evaluation seeds. Baselines do not depend on ρ; their rows have an empty ``rho``
and their return per aircraft can be recomputed for any ρ from the two reward-term columns.

Backends: ``local`` runs cells in a process pool sized to the machine; ``ray`` submits the same
cell function as Ray tasks (``quietsky[ray]``; a local instance, or a cluster through
``--address``).
"""

from __future__ import annotations

import csv
import dataclasses
import gzip
import io
import json
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from quietsky.experiments.stats import summarize
from quietsky.io import atomic_write_bytes, atomic_write_csv, atomic_write_json
from quietsky.policies import BASELINES

BACKENDS = ("local", "ray")
EVAL_MODES = ("sampled", "greedy")
SOURCES = ("train", "pretrained")


class SweepError(ValueError):
    """Bad sweep arguments, or a directory holding a different sweep."""


def parse_rho_range(text: str) -> tuple[float, ...]:
    """``"0:1:0.1"`` (start:stop:step, stop included), ``"0,0.5,1"`` or ``"0.3"``."""
    text = text.strip()
    try:
        parts = [float(p) for p in text.split(":" if ":" in text else ",") if p.strip()]
    except ValueError:
        parts = None
    if parts is None or (":" in text and len(parts) != 3):
        raise SweepError(
            f"--rho {text!r}: expected start:stop:step (e.g. 0:1:0.1) or a comma list "
            "(e.g. 0,0.5,1)"
        )
    if ":" in text:
        start, stop, step = parts
        if step <= 0:
            raise SweepError(f"--rho {text!r}: the step must be > 0")
        n = int(np.floor((stop - start) / step + 1e-9)) + 1
        values = [round(start + k * step, 10) for k in range(max(n, 0))]
    else:
        values = parts
    if not values:
        raise SweepError(f"--rho {text!r} is an empty range; e.g. 0:1:0.1 gives 0, 0.1, ..., 1")
    bad = [v for v in values if not 0.0 <= v <= 1.0]
    if bad:
        raise SweepError(f"--rho {text!r}: every rho must be in [0, 1], got {bad[0]:g}")
    return tuple(dict.fromkeys(values))


@dataclass(frozen=True)
class SweepConfig:
    rhos: tuple[float, ...]
    seeds: int = 3
    preset: str = "fast"
    env_preset: str = "default"
    scenario: str = "south-austin"
    train_updates: int = 250  # PPO updates per cell (a deterministic budget)
    eval_episodes: int = 100
    eval_seed: int = 20250117
    baselines: tuple[str, ...] = BASELINES
    eval_modes: tuple[str, ...] = EVAL_MODES
    # "train": train every cell; "pretrained": evaluate the policies shipped with the package
    # (one per rho, the seed recorded in their index) instead of training.
    source: str = "train"

    def __post_init__(self) -> None:
        if not self.rhos:
            raise SweepError("the rho range is empty")
        for r in self.rhos:
            if not 0.0 <= r <= 1.0:
                raise SweepError(f"every rho must be in [0, 1], got {r:g}")
        for name in ("seeds", "train_updates", "eval_episodes"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise SweepError(f"{name} must be an integer >= 1, got {v!r}")
        unknown = [b for b in self.baselines if b not in BASELINES]
        if unknown:
            raise SweepError(f"unknown baseline {unknown[0]!r}; expected {', '.join(BASELINES)}")
        unknown = [m for m in self.eval_modes if m not in EVAL_MODES]
        if unknown:
            raise SweepError(f"unknown evaluation mode {unknown[0]!r}; expected sampled, greedy")
        if self.source not in SOURCES:
            raise SweepError(f"unknown source {self.source!r}; expected train or pretrained")
        if self.source == "pretrained":
            from quietsky.pretrained import available

            have = available()
            if self.seeds != 1:
                raise SweepError("a sweep of the pretrained policies has one seed (--seeds 1)")
            missing = [r for r in self.rhos if not any(abs(r - h) < 1e-9 for h in have)]
            if missing:
                raise SweepError(
                    f"no pretrained policy for rho = {missing[0]:g}; shipped: "
                    f"{', '.join(f'{h:g}' for h in have) or 'none'}"
                )

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> SweepConfig:
        d = dict(d)
        for k in ("rhos", "baselines", "eval_modes"):
            d[k] = tuple(d[k])
        return cls(**d)


@dataclass(frozen=True)
class Cell:
    kind: str  # "train" | "baseline"
    rho: float | None = None
    seed: int | None = None
    baseline: str | None = None

    @property
    def name(self) -> str:
        return f"rho{self.rho:g}-seed{self.seed}" if self.kind == "train" else self.baseline

    def path(self, out: Path) -> Path:
        if self.kind == "train":
            return out / "cells" / self.name
        return out / "baselines" / f"{self.baseline}.json"

    def done(self, out: Path) -> bool:
        p = self.path(out)
        return (p / "done.json").exists() if self.kind == "train" else p.exists()


def cells_of(cfg: SweepConfig) -> list[Cell]:
    train = [Cell("train", rho, seed) for seed in range(cfg.seeds) for rho in cfg.rhos]
    return [Cell("baseline", baseline=b) for b in cfg.baselines] + train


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


def run_cell(cell: Cell, cfg: SweepConfig, out_dir: str, threads: int = 1) -> dict:
    """Train and/or evaluate one cell; idempotent (finished parts are not redone)."""
    import torch

    from quietsky.agent.ppo import Budget, make_train_config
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
        env_cfg = ENV_PRESETS[cfg.env_preset].with_(scenario=cfg.scenario)
        recs = run_episodes(
            net, make_policy(cell.baseline, net), cfg.eval_episodes, cfg.eval_seed, n_envs, env_cfg
        )
        atomic_write_json(
            cell.path(out),
            {"policy": cell.baseline, "rho": None, "seed": 0, "episodes": _episode_rows(recs)},
        )
        return {"cell": cell.name, "status": "done"}

    from quietsky.experiments.train import run_training

    run_dir = cell.path(out)
    if cfg.source == "pretrained":
        from quietsky.pretrained import resolve

        best = run_dir / "best.pt"
        if not best.exists():
            run_dir.mkdir(parents=True, exist_ok=True)
            atomic_write_bytes(best, resolve(f"pretrained:rho={cell.rho:g}").read_bytes())
        _evaluate_cell(cell, cfg, run_dir, net, n_envs, None, threads)
        return {"cell": cell.name, "status": "done"}
    tcfg = make_train_config(
        cell.rho, cfg.preset, cell.seed, cfg.env_preset, threads, scenario=cfg.scenario
    )
    last = run_dir / "last.pt"
    finished_training = False
    if last.exists():
        from quietsky.agent.checkpoint import load_checkpoint

        finished_training = load_checkpoint(last)["progress"]["update"] >= cfg.train_updates
    if not finished_training:
        run_training(tcfg, run_dir, Budget(updates=cfg.train_updates), resume=last.exists())
    _evaluate_cell(cell, cfg, run_dir, net, n_envs, tcfg.env, threads)
    return {"cell": cell.name, "status": "done"}


def _evaluate_cell(
    cell: Cell, cfg: SweepConfig, run_dir: Path, net, n_envs: int, env_cfg, threads: int
) -> None:
    """Evaluate ``run_dir/best.pt`` in every mode (default env: the checkpoint's, on the sweep's
    scenario: the policy sees only local observations, so it flies any network), with ``auto``
    inference threads capped at the cell's share of the cores."""
    from quietsky.agent.policy import load_policy
    from quietsky.experiments.simulate import run_episodes

    for mode in cfg.eval_modes:
        target = run_dir / f"eval-{mode}.json"
        if target.exists():
            continue
        policy, ckpt_cfg = load_policy(
            run_dir / "best.pt", greedy=(mode == "greedy"), max_threads=threads
        )
        env = env_cfg or ckpt_cfg.env.with_(scenario=cfg.scenario)
        recs = run_episodes(net, policy, cfg.eval_episodes, cfg.eval_seed, n_envs, env)
        atomic_write_json(
            target,
            {
                "policy": f"learned-{mode}",
                "rho": cell.rho,
                "seed": cell.seed,
                "episodes": _episode_rows(recs),
            },
        )
    atomic_write_json(run_dir / "done.json", {"cell": cell.name})


# -- backends -------------------------------------------------------------------------------------


def _workers(requested: int | None, n_cells: int) -> int:
    cpus = os.cpu_count() or 1
    return max(1, min(requested or cpus, n_cells))


def run_local(
    cells: Sequence[Cell],
    cfg: SweepConfig,
    out: Path,
    workers: int | None,
    on_done: Callable[[dict], None] | None,
) -> None:
    n = _workers(workers, len(cells))
    threads = max(1, (os.cpu_count() or 1) // n)
    if n == 1:
        for c in cells:
            res = run_cell(c, cfg, str(out), threads)
            if on_done:
                on_done(res)
        return
    with ProcessPoolExecutor(max_workers=n, mp_context=get_context("spawn")) as pool:
        futures = [pool.submit(run_cell, c, cfg, str(out), threads) for c in cells]
        for f in as_completed(futures):
            res = f.result()
            if on_done:
                on_done(res)


def run_ray(
    cells: Sequence[Cell],
    cfg: SweepConfig,
    out: Path,
    address: str | None,
    on_done: Callable[[dict], None] | None,
) -> None:
    try:
        import ray
    except ImportError:
        raise SweepError(
            "--backend ray needs Ray: pip install 'quietsky[ray]' (or pip install ray), or use "
            "--backend local"
        ) from None
    started = False
    if not ray.is_initialized():
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
        started = True
    try:
        task = ray.remote(num_cpus=1)(run_cell)
        pending = [task.remote(c, cfg, str(out), 1) for c in cells]
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            res = ray.get(ready[0])
            if on_done:
                on_done(res)
    finally:
        if started:
            ray.shutdown()


def run_sweep(
    cfg: SweepConfig,
    out_dir: str | Path,
    backend: str = "local",
    workers: int | None = None,
    address: str | None = None,
    on_done: Callable[[dict], None] | None = None,
) -> dict:
    """Run (or finish) a sweep and write the tidy tables; returns the summary."""
    if backend not in BACKENDS:
        raise SweepError(f"unknown backend {backend!r}; expected one of {', '.join(BACKENDS)}")
    if backend == "ray":
        try:
            import ray  # noqa: F401
        except ImportError:
            raise SweepError(
                "--backend ray needs Ray: pip install 'quietsky[ray]' (or pip "
                "install ray), or use --backend local"
            ) from None
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    marker = out / "sweep.json"
    if marker.exists():
        old = SweepConfig.from_dict(json.loads(marker.read_text()))
        if old != cfg:
            raise SweepError(
                f"{out} holds a different sweep ({marker}); re-run it with the same arguments "
                "or choose another --out"
            )
    else:
        atomic_write_json(marker, cfg.to_dict())
    todo = [c for c in cells_of(cfg) if not c.done(out)]
    if todo:
        if backend == "ray":
            run_ray(todo, cfg, out, address, on_done)
        else:
            run_local(todo, cfg, out, workers, on_done)
    return collect(cfg, out)


# -- tidy tables ----------------------------------------------------------------------------------


def _load_evals(cfg: SweepConfig, out: Path) -> list[dict]:
    blobs = [json.loads(Cell("baseline", baseline=b).path(out).read_text()) for b in cfg.baselines]
    for c in cells_of(cfg):
        if c.kind == "train":
            blobs += [
                json.loads((c.path(out) / f"eval-{m}.json").read_text()) for m in cfg.eval_modes
            ]
    return blobs


def collect(cfg: SweepConfig, out: Path) -> dict:
    """results.csv, zones.csv.gz, summary.csv and summary.json from the cells' files."""
    rows, zone_buf = [], io.StringIO()
    zw = csv.writer(zone_buf, lineterminator="\n")
    zw.writerow(
        [
            "policy",
            "rho",
            "seed",
            "episode",
            "zone",
            "clean_events",
            "clean_increase_energy_db",
            "paper_mean_increase_db",
        ]
    )
    from quietsky.network import build_network
    from quietsky.scenario import load_scenario

    zone_names = build_network(load_scenario(cfg.scenario)).zone_names
    for blob in _load_evals(cfg, out):
        rho = "" if blob["rho"] is None else blob["rho"]
        for ep in blob["episodes"]:
            rows.append(
                {
                    "policy": blob["policy"],
                    "rho": rho,
                    "seed": blob["seed"],
                    "episode": ep["episode"],
                    "episode_seed": ep["seed"],
                    **ep["scalars"],
                }
            )
            z = ep["zones"]
            for k, name in enumerate(zone_names):
                zw.writerow(
                    [
                        blob["policy"],
                        rho,
                        blob["seed"],
                        ep["episode"],
                        name,
                        z["clean_events"][k],
                        repr(z["clean_increase_energy_db"][k]),
                        repr(z["paper_mean_increase_db"][k]),
                    ]
                )
    keys = list(rows[0])
    atomic_write_csv(out / "results.csv", rows, keys)
    atomic_write_bytes(out / "zones.csv.gz", gzip.compress(zone_buf.getvalue().encode(), mtime=0))
    summary = summarize_rows(rows)
    metric_keys = [
        k
        for k in keys
        if k not in ("policy", "rho", "seed", "episode", "episode_seed", "truncated")
    ]
    flat = []
    for (policy, rho), stats in summary.items():
        row = {"policy": policy, "rho": rho, "n": next(iter(stats.values()))["n"]}
        for k in metric_keys:
            s = stats[k]
            row[f"{k}_mean"], row[f"{k}_ci95"] = s["mean"], s["ci95"]
        flat.append(row)
    atomic_write_csv(out / "summary.csv", flat, list(flat[0]))
    atomic_write_json(
        out / "summary.json",
        {
            "config": cfg.to_dict(),
            "groups": [{"policy": p, "rho": r, "metrics": st} for (p, r), st in summary.items()],
        },
    )
    return summary


def summarize_rows(rows: list[dict]) -> dict[tuple[str, object], dict]:
    """Per (policy, rho): n, mean, std and 95 % CI of every numeric metric over the rows."""
    groups: dict[tuple[str, object], list[dict]] = {}
    for r in rows:
        groups.setdefault((r["policy"], r["rho"]), []).append(r)
    out = {}
    for key, rs in groups.items():
        metrics = [
            k
            for k, v in rs[0].items()
            if isinstance(v, (int, float))
            and not isinstance(v, bool)
            and k not in ("rho", "seed", "episode", "episode_seed")
        ]
        out[key] = {k: summarize(float(r[k]) for r in rs) for k in metrics}
    return dict(sorted(out.items(), key=lambda kv: (kv[0][0], _rho_key(kv[0][1]))))


def _rho_key(r) -> float:
    return -1.0 if r == "" or r is None else float(r)


@dataclass
class SweepResults:
    """The tidy tables of a finished sweep, read back for figures and reports."""

    rows: list[dict]
    zones: list[dict] = field(repr=False)
    config: dict

    @classmethod
    def load(cls, path: str | Path) -> SweepResults:
        p = Path(path)
        if p.is_file():
            p = p.parent
        need = [p / "results.csv", p / "zones.csv.gz", p / "sweep.json"]
        missing = [str(x) for x in need if not x.exists()]
        if missing:
            raise SweepError(f"{p}: not a finished sweep directory (missing {', '.join(missing)})")
        with (p / "results.csv").open() as fh:
            rows = [{k: _parse(v) for k, v in r.items()} for r in csv.DictReader(fh)]
        with gzip.open(p / "zones.csv.gz", "rt") as fh:
            zones = [{k: _parse(v) for k, v in r.items()} for r in csv.DictReader(fh)]
        return cls(rows, zones, json.loads((p / "sweep.json").read_text()))


def _parse(v: str):
    if v == "":
        return ""
    try:
        f = float(v)
    except ValueError:
        return {"True": True, "False": False}.get(v, v)
    return f

"""A sweep's tidy tables: assembled from its cells' files, and read back for figures.

``results.csv``   one row per (policy, rho, seed, episode): every metric
``zones.csv.gz``  one row per (policy, rho, seed, episode, zone)
``summary.csv``, ``summary.json``  per (policy, rho): n, mean, std, 95 % CI over seeds x episodes

Every learned cell's evaluation must name the SHA-256 of the ``best.pt`` it evaluated, and
:func:`collect` checks it against the file on disk: a table can never mix an evaluation with
a different checkpoint than the one it claims.
"""

from __future__ import annotations

import csv
import gzip
import io
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from quietsky.errors import DataError
from quietsky.experiments.stats import summarize
from quietsky.experiments.sweep.cells import Cell, cells_of
from quietsky.experiments.sweep.config import BASELINE_KEYS, SWEEP_KEYS, SweepConfig, SweepError
from quietsky.io import (
    atomic_write_bytes,
    atomic_write_csv,
    atomic_write_json,
    file_sha256,
    read_json_file,
    read_number,
)


def _load_evals(cfg: SweepConfig, out: Path) -> list[dict]:
    blobs = [
        read_json_file(Cell("baseline", baseline=b).path(out), "baseline evaluation", BASELINE_KEYS)
        for b in cfg.baselines
    ]
    for c in cells_of(cfg):
        if c.kind == "baseline":
            continue
        best = c.path(out) / "best.pt"
        sha = file_sha256(best)
        for _, _, name in c.evaluations(cfg):
            blob = read_json_file(c.path(out) / name, "cell evaluation", ("episodes",))
            if blob.get("checkpoint_sha256") != sha:
                raise SweepError(
                    f"{c.path(out)}: {name} was computed from another checkpoint than "
                    f"{best} holds now (recorded {str(blob.get('checkpoint_sha256'))[:12]}, "
                    f"file {sha[:12]}); run the sweep again to re-evaluate the cell"
                )
            blobs.append(blob)
    return blobs


def collect(cfg: SweepConfig, out: Path, zone_names: tuple[str, ...]) -> dict:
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
                    **{k: read_number(v) for k, v in ep["scalars"].items()},
                }
            )
            z = {k: [read_number(v) for v in vs] for k, vs in ep["zones"].items()}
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
        rows = _read_table(p / "results.csv", open, RESULT_COLUMNS)
        zones = _read_table(p / "zones.csv.gz", gzip.open, ZONE_COLUMNS)
        return cls(rows, zones, read_json_file(p / "sweep.json", "sweep record", SWEEP_KEYS))


#: columns every results.csv / zones.csv.gz of a sweep has (the figures read them)
RESULT_COLUMNS = ("policy", "rho", "seed", "episode")
ZONE_COLUMNS = ("policy", "rho", "seed", "episode", "zone")


def _read_table(path: Path, opener, columns: Sequence[str]) -> list[dict]:
    """Rows of a sweep's CSV table; a damaged or foreign file is a located error."""
    try:
        with opener(path, "rt") as fh:
            reader = csv.DictReader(fh)
            miss = [c for c in columns if c not in (reader.fieldnames or ())]
            if miss:
                raise DataError(
                    f"{path}: not a sweep table (no column {', '.join(miss)}); it was damaged "
                    "or edited: run the sweep again to rewrite it"
                )
            rows = [{k: _parse(v) for k, v in r.items()} for r in reader]
    except (OSError, EOFError, UnicodeDecodeError, csv.Error) as e:
        raise DataError(
            f"{path}: cannot read this sweep table ({e}); it was damaged: run the sweep again "
            "to rewrite it"
        ) from None
    if not rows:
        raise DataError(f"{path}: the sweep table has no rows; run the sweep again")
    return rows


def _parse(v: str):
    if v == "":
        return ""
    try:
        f = float(v)
    except ValueError:
        return {"True": True, "False": False}.get(v, v)
    return f

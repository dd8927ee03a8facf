"""Result files of a run, each written atomically.

``episodes.csv``  one row per episode: every scalar metric of both protocols
``zones.csv``     one row per (episode, zone): per-zone noise of both protocols
``summary.json``  per metric: n, mean, std, 95 % CI over the episodes
``manifest.json`` what produced the files: command, scenario hash, configuration, seed, versions
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from quietsky.compose import EpisodeRecord
from quietsky.experiments.stats import summarize
from quietsky.io import atomic_write_csv, atomic_write_json
from quietsky.provenance import git_revision, manifest

__all__ = ["ZONE_FIELDS", "git_revision", "manifest", "summary_of", "write_run"]

ZONE_FIELDS = (
    "ambient_db",
    "clean_events",
    "clean_leq_1h_db",
    "clean_increase_diff_db",
    "clean_increase_energy_db",
    "paper_sum_db",
    "paper_count",
    "paper_mean_increase_db",
)


def summary_of(records: Sequence[EpisodeRecord]) -> dict:
    """Per numeric scalar metric: n, mean, std and 95 % CI over the episodes ``records``
    (:func:`~quietsky.experiments.stats.summarize`)."""
    keys = [k for k, v in records[0].scalars.items() if not isinstance(v, str)]
    return {k: summarize(float(r.scalars[k]) for r in records) for k in keys}


def write_run(
    out_dir: str | Path, records: Sequence[EpisodeRecord], extra_columns: dict, man: dict
) -> dict:
    """Write the four files to ``out_dir``; returns the summary."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    scalar_keys = list(records[0].scalars)
    rows = [{**extra_columns, "episode": r.episode, "seed": r.seed, **r.scalars} for r in records]
    atomic_write_csv(out / "episodes.csv", rows, [*extra_columns, "episode", "seed", *scalar_keys])
    zrows = []
    for r in records:
        for z, name in enumerate(r.zones["zone"]):
            zrows.append(
                {
                    **extra_columns,
                    "episode": r.episode,
                    "zone": name,
                    **{f: r.zones[f][z] for f in ZONE_FIELDS},
                }
            )
    atomic_write_csv(out / "zones.csv", zrows, [*extra_columns, "episode", "zone", *ZONE_FIELDS])
    summary = summary_of(records)
    atomic_write_json(
        out / "summary.json", {**extra_columns, "episodes": len(records), "metrics": summary}
    )
    atomic_write_json(out / "manifest.json", man)
    return summary

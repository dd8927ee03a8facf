"""Run directories (quietsky.experiments.results)."""

import json

from quietsky.compose import resolve_policy, run_episodes
from quietsky.experiments.results import manifest, write_run


def test_write_run(tmp_path, sa_net, south_austin):
    recs = run_episodes(sa_net, resolve_policy("hold-lowest", sa_net), 2)
    summary = write_run(
        tmp_path,
        recs,
        {"scenario": "south-austin", "policy": "hold-lowest"},
        manifest(south_austin, {"seed": 0}),
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "episodes.csv",
        "manifest.json",
        "summary.json",
        "zones.csv",
    ]
    assert not list(tmp_path.glob(".*tmp"))
    lines = (tmp_path / "episodes.csv").read_text().splitlines()
    assert len(lines) == 3 and lines[0].startswith("scenario,policy,episode,seed,")
    assert len((tmp_path / "zones.csv").read_text().splitlines()) == 1 + 2 * sa_net.num_zones
    man = json.loads((tmp_path / "manifest.json").read_text())
    assert man["scenario"]["sha256"] == south_austin.content_hash()
    assert summary["clean_los_events"]["n"] == 2

import json

import numpy as np
import pytest

from quietsky.experiments.results import manifest, write_run
from quietsky.experiments.simulate import episode_seeds, run_episodes
from quietsky.experiments.stats import summarize, t975
from quietsky.policies import make_policy


@pytest.mark.slow
def test_episode_results_do_not_depend_on_num_envs(sa_net):
    a = run_episodes(sa_net, make_policy("random", sa_net), 3, seed=11, num_envs=1)
    b = run_episodes(sa_net, make_policy("random", sa_net), 3, seed=11, num_envs=2)
    assert [r.seed for r in a] == episode_seeds(11, 3)
    for ra, rb in zip(a, b):
        assert json.dumps(ra.scalars) == json.dumps(rb.scalars)
    assert a[0].scalars != a[1].scalars


def test_invalid_arguments(sa_net):
    p = make_policy("always-climb", sa_net)
    with pytest.raises(ValueError, match="episodes"):
        run_episodes(sa_net, p, 0)
    with pytest.raises(ValueError, match="num_envs"):
        run_episodes(sa_net, p, 1, num_envs=0)


def test_write_run(tmp_path, sa_net, south_austin):
    recs = run_episodes(sa_net, make_policy("hold-lowest", sa_net), 2)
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


def test_stats():
    assert t975(1) == 12.706 and t975(30) == 2.042
    assert t975(60) == pytest.approx(2.000, abs=2e-3) and t975(1000) == pytest.approx(
        1.962, abs=1e-3
    )
    s = summarize([1.0, 2.0, 3.0, np.nan])
    assert s["n"] == 3 and s["mean"] == 2.0 and s["ci95"] == pytest.approx(4.303 / np.sqrt(3))
    assert summarize([])["n"] == 0


def test_identical_values_have_exactly_no_spread():
    """0.1 seven times: numpy's mean is 1 ulp off and the std 1.5e-17; both print as 0."""
    s = summarize([0.1] * 7)
    assert s["mean"] == 0.1 and s["std"] == 0.0 and s["ci95"] == 0.0

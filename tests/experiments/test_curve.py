"""Learning curves of the front (issue 14 item 5): snapshots, their evaluation, the plateau."""

import json

import pytest
import torch

from quietsky.agent.checkpoint import load_checkpoint, snapshot_path
from quietsky.agent.ppo import Budget, make_train_config
from quietsky.errors import ConfigError
from quietsky.experiments.curve import plateau, run_curve
from quietsky.experiments.front import front_report
from quietsky.experiments.sweep import SweepConfig, SweepError, SweepResults, run_sweep
from quietsky.experiments.train import run_training


def _rows(*pts, family="learned", protocol="clean"):
    return [{"update": u, "family": family, "protocol": protocol, "hypervolume": h} for u, h in pts]


def test_plateau_is_the_first_update_within_tolerance_of_the_best():
    rows = _rows((20, 0.50), (40, 0.70), (60, 0.79), (80, 0.80), (100, 0.78))
    assert plateau(rows, "learned", "clean") == 60  # 0.79 >= 0.98 * 0.80 = 0.784
    assert plateau(rows, "learned", "clean", tol=0.0) == 80
    assert plateau(rows, "learned", "clean", tol=0.5) == 20
    assert plateau(rows, "conditioned", "clean") is None
    falling = _rows((10, 0.9), (20, 0.5), family="conditioned", protocol="paper")
    assert plateau(falling, "conditioned", "paper") == 10


def test_snapshot_interval_must_be_a_multiple_of_the_evaluation_interval(
    tmp_path, crossing_scenario
):
    with pytest.raises(SweepError, match="multiple"):
        SweepConfig(rhos=(0.0,), snapshot_every=15)
    with pytest.raises(SweepError, match="snapshot_every"):
        SweepConfig(rhos=(0.0,), snapshot_every=0)
    cfg = make_train_config(0.0, "fast", 0, scenario=str(crossing_scenario), threads=1)
    with pytest.raises(ConfigError, match="multiple"):
        run_training(cfg, tmp_path / "r", Budget(updates=1), snapshot_every=5)
    assert not (tmp_path / "r" / "last.pt").exists()


@pytest.mark.slow
def test_a_snapshot_is_the_best_policy_of_a_shorter_run(tmp_path, crossing_scenario):
    """The curve's premise: nothing in a run depends on its budget, so the snapshot after
    10 of 20 updates holds the weights that a 10-update run selects as best.pt."""
    cfg = make_train_config(0.0, "fast", 3, scenario=str(crossing_scenario), threads=1)
    long, short = tmp_path / "long", tmp_path / "short"
    run_training(cfg, long, Budget(updates=20), snapshot_every=10)
    run_training(cfg, short, Budget(updates=10))
    snaps = sorted(p.name for p in (long / "snapshots").iterdir())
    assert snaps == ["best-u000010.pt", "best-u000020.pt"]
    assert snapshot_path(long, 20).read_bytes() == (long / "best.pt").read_bytes()
    a = load_checkpoint(snapshot_path(long, 10))["model"]
    b = load_checkpoint(short / "best.pt")["model"]
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


@pytest.fixture(scope="module")
def swept(tmp_path_factory, crossing_scenario):
    cfg = SweepConfig(
        rhos=(0.0, 1.0), seeds=1, scenario=str(crossing_scenario), train_updates=10, eval_episodes=2,
        conditioned=True, conditioned_updates=20, snapshot_every=10,
        baselines=("always-climb", "hold-lowest"),
    )  # fmt: skip
    out = tmp_path_factory.mktemp("swept")
    run_sweep(cfg, out, backend="local", workers=1)
    return cfg, out


@pytest.mark.slow
def test_the_curve_at_the_final_update_is_the_sweeps_front(swept):
    cfg, tmp_path = swept
    res = run_curve(tmp_path, episodes=2, workers=1)
    got = {(r["update"], r["family"], r["protocol"]): r for r in res["rows"]}
    assert set(got) == {
        (u, f, p)
        for u, f in ((10, "learned"), (10, "conditioned"), (20, "conditioned"))
        for p in ("clean", "paper")
    }
    fronts = {f.protocol: f for f in front_report(SweepResults.load(tmp_path).rows)}
    for p, f in fronts.items():
        assert got[(10, "learned", p)]["hypervolume"] == pytest.approx(f.hv_learned, abs=1e-12)
        assert got[(20, "conditioned", p)]["hypervolume"] == pytest.approx(
            f.hv_conditioned, abs=1e-12
        )
        assert got[(10, "learned", p)]["hv_baselines"] == pytest.approx(f.hv_baselines)
    assert (tmp_path / "curve.csv").exists() and (tmp_path / "curve.png").stat().st_size > 5000
    # an evaluation names its snapshot; a re-run evaluates nothing again
    ev = tmp_path / "curve/evals/conditioned-seed0/u000010-greedy-rho1.json"
    assert json.loads(ev.read_text())["update"] == 10
    mtimes = {p: p.stat().st_mtime_ns for p in (tmp_path / "curve").rglob("*.json")}
    run_curve(tmp_path, episodes=2, workers=1)
    assert mtimes == {p: p.stat().st_mtime_ns for p in (tmp_path / "curve").rglob("*.json")}
    with pytest.raises(SweepError, match="episodes"):
        run_curve(tmp_path, episodes=3)
    with pytest.raises(SweepError, match="no snapshot"):
        run_curve(tmp_path, episodes=2, updates=[7])


def test_a_sweep_without_snapshots_has_no_curve(tmp_path, crossing_scenario):
    cfg = SweepConfig(
        rhos=(0.0,), seeds=1, scenario=str(crossing_scenario), train_updates=1, eval_episodes=1
    )
    (tmp_path / "sweep.json").write_text(json.dumps(cfg.to_dict()))
    with pytest.raises(SweepError, match="--snapshot-every"):
        run_curve(tmp_path, episodes=1)


@pytest.mark.slow
def test_the_front_study_reports_its_learning_curves(swept):
    from quietsky.experiments.report import FRONT, FRONT_CURVE_UPDATES, reproduce

    assert FRONT.snapshot_every and all(u % FRONT.snapshot_every == 0 for u in FRONT_CURVE_UPDATES)
    assert max(FRONT_CURVE_UPDATES) == FRONT.conditioned_updates
    cfg, out = swept
    res = reproduce(out, config=cfg, workers=1, curve={"episodes": 1, "updates": (10, 20)})
    text = res["report"].read_text()
    assert "## Learning curves of the front" in text and "| 20 |" in text
    assert "one ρ-conditioned policy per seed on [0, 1] with 20 updates" in text

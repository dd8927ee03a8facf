"""Sweeps: tiny end-to-end runs on both backends, resumability, figures, arguments (issue 5)."""

import dataclasses
import json

import numpy as np
import pytest

from quietsky.experiments.figures import pareto_front, plot_all
from quietsky.experiments.plotting import clusters, rho_label
from quietsky.experiments.report import rankdata, spearman, trend_checks, write_report
from quietsky.experiments.sweep import (
    SweepConfig,
    SweepError,
    SweepResults,
    cells_of,
    parse_rho_range,
    run_sweep,
)
from quietsky.experiments.sweep.cells import longest_first

FIGURES = {
    f"fig{i}_{name}_{p}"
    for i, name in ((1, "altitude"), (2, "noise_box"), (3, "top_vs_noise"), (4, "los_vs_noise"))
    for p in ("clean", "paper")
} | {"fig5_pareto"}


@pytest.fixture(scope="module")
def scenario(crossing_scenario):
    return str(crossing_scenario)


def tiny(scenario) -> SweepConfig:
    return SweepConfig(
        rhos=(0.0, 1.0), seeds=2, scenario=scenario, train_updates=2, eval_episodes=2
    )


def one_cell(scenario) -> SweepConfig:
    """One trained cell of one update and one baseline, one episode each."""
    return SweepConfig(
        rhos=(0.0,), seeds=1, scenario=scenario, train_updates=1, eval_episodes=1,
        baselines=("hold-lowest",),
    )  # fmt: skip


def check_outputs(out, cfg):
    res = SweepResults.load(out)
    policies = {(r["policy"], r["rho"], r["seed"]) for r in res.rows}
    for rho in cfg.rhos:
        for seed in range(cfg.seeds):
            for mode in ("sampled", "greedy"):
                assert (f"learned-{mode}", rho, seed) in policies
    assert {p for p, r, _ in policies if r == ""} == set(cfg.baselines)
    n_learned = len(cfg.rhos) * cfg.seeds * 2 * cfg.eval_episodes
    assert len(res.rows) == n_learned + len(cfg.baselines) * cfg.eval_episodes
    summary = json.loads((out / "summary.json").read_text())
    assert len(summary["groups"]) == len(cfg.rhos) * 2 + len(cfg.baselines)
    paths = plot_all(res, out / "figures")
    assert {p.stem for p in paths} == FIGURES
    assert {p.suffix for p in paths} == {".png", ".svg"}
    assert all(p.stat().st_size > 5000 for p in paths)
    return res


@pytest.mark.slow
def test_tiny_sweep_local(scenario, tmp_path):
    cfg = tiny(scenario)
    run_sweep(cfg, tmp_path, backend="local", workers=2)
    res = check_outputs(tmp_path, cfg)
    report = write_report(res, tmp_path, list((tmp_path / "figures").glob("*.png")), 1.0, "test")
    assert (
        "## Trade-off checks" in report.read_text()
        and "| learned-sampled | 0 |" in report.read_text()
    )
    # running it again does nothing new
    mtimes = {p: p.stat().st_mtime_ns for p in tmp_path.rglob("eval-*.json")}
    run_sweep(cfg, tmp_path, backend="local")
    assert mtimes == {p: p.stat().st_mtime_ns for p in tmp_path.rglob("eval-*.json")}


@pytest.mark.slow
def test_tiny_sweep_ray(scenario, tmp_path):
    pytest.importorskip("ray")
    cfg = tiny(scenario)
    run_sweep(cfg, tmp_path, backend="ray")
    check_outputs(tmp_path, cfg)


@pytest.mark.slow
def test_sweep_directory_must_match(scenario, tmp_path):
    cfg = one_cell(scenario)
    run_sweep(cfg, tmp_path)
    with pytest.raises(SweepError, match="holds a different sweep"):
        run_sweep(dataclasses.replace(cfg, rhos=(0.5,)), tmp_path)


@pytest.mark.parametrize(
    "text,values",
    [
        ("0:1:0.25", (0.0, 0.25, 0.5, 0.75, 1.0)),
        ("0:1:0.1", tuple(round(0.1 * k, 10) for k in range(11))),
        ("0,0.5,1", (0.0, 0.5, 1.0)),
        ("0.3", (0.3,)),
    ],
)
def test_parse_rho_range(text, values):
    assert parse_rho_range(text) == values


@pytest.mark.parametrize(
    "text,match",
    [
        ("1:0:0.1", "empty range"),
        ("0:2:0.5", r"must be in \[0, 1\], got 1.5"),
        ("-0.1", r"must be in \[0, 1\]"),
        ("0:1", "expected start:stop:step"),
        ("0:1:0", "step must be > 0"),
        ("a,b", "expected start:stop:step"),
    ],
)
def test_bad_rho_ranges(text, match):
    with pytest.raises(SweepError, match=match):
        parse_rho_range(text)


def test_bad_sweep_arguments(scenario, tmp_path, run_cli):
    with pytest.raises(SweepError, match=r"seeds must be an integer in \[1, "):
        SweepConfig(rhos=(0.0,), seeds=0)
    with pytest.raises(SweepError, match="unknown backend 'spark'"):
        run_sweep(tiny(scenario), tmp_path, backend="spark")
    for args, match in (
        (["--rho", "1:0:0.1"], "empty range"),
        (["--rho", "0:1.5:0.5"], r"must be in [0, 1]"),
        (["--seeds", "0"], "argument --seeds: expected an integer in [1, "),
        (["--executor", "dask"], "argument --executor: invalid choice: 'dask'"),
        # the hidden old spelling of --executor still works
        (["--backend", "dask"], "argument --backend: invalid choice: 'dask'"),
    ):
        p = run_cli("sweep", *args, "--out", tmp_path / "x", via="script")
        assert p.returncode == 2 and match in p.stderr, (args, p.stderr)


def test_ray_missing_message(monkeypatch, scenario, tmp_path):
    import builtins

    real_import = builtins.__import__

    def no_ray(name, *a, **k):
        if name == "ray":
            raise ImportError("no ray")
        return real_import(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_ray)
    with pytest.raises(SweepError, match=r"pip install 'quietsky\[ray\]'"):
        run_sweep(tiny(scenario), tmp_path, backend="ray")


def test_cells_and_statistics():
    cfg = SweepConfig(rhos=(0.0, 0.5), seeds=2)
    cells = cells_of(cfg)
    assert len(cells) == 5 + 4 and cells[0].kind == "baseline"
    # started longest first: the conditioned runs, then the per-rho ones, the baselines last
    cfg = SweepConfig(rhos=(0.0, 0.5), seeds=2, train_updates=240, conditioned=True,
                      conditioned_updates=960)  # fmt: skip
    order = [c.name for c in longest_first(cells_of(cfg), cfg)]
    assert order[:2] == ["conditioned-seed0", "conditioned-seed1"]
    assert order[2:6] == ["rho0-seed0", "rho0.5-seed0", "rho0-seed1", "rho0.5-seed1"]
    assert order[6:] == list(cfg.baselines)
    pre = SweepConfig(rhos=(0.0, 0.1), seeds=1, source="pretrained", conditioned=True)
    assert [c.kind for c in longest_first(cells_of(pre), pre)][:2] == ["conditioned", "train"]
    assert rankdata([3, 1, 2, 2]).tolist() == [4.0, 1.0, 2.5, 2.5]
    assert spearman([0, 1, 2, 3], [1, 3, 7, 20]) == pytest.approx(1.0)
    assert spearman([0, 1, 2, 3], [5, 4, 2, 1]) == pytest.approx(-1.0)
    assert pareto_front([(1, 5), (2, 2), (3, 3), (0.5, 9), (2, 2.5)]) == [3, 0, 1]
    # coinciding points are labelled once: "0.3–1"
    assert clusters([0.0, 0.001, 1.0, 0.5], [0.0, 0.0, 1.0, 0.0]) == [[0, 1], [2], [3]]
    assert rho_label([1.0, 0.3, 0.5]) == "0.3–1" and rho_label([0.1, 0.2]) == "0.1, 0.2"


def test_trend_checks_on_synthetic_rows():
    rows = []
    for rho in (0.0, 0.5, 1.0):
        for seed in (0, 1):
            for ep in range(5):
                rows.append(
                    {
                        "policy": "learned-sampled",
                        "rho": rho,
                        "seed": seed,
                        "episode": ep,
                        **{
                            f"{p}_top_layer_fraction": rho + 0.01 * seed for p in ("clean", "paper")
                        },
                        **{f"{p}_median_noise_increase_db": 3 - rho for p in ("clean", "paper")},
                        **{f"{p}_los_events": 100 + 100 * rho + ep for p in ("clean", "paper")},
                    }
                )
    checks = trend_checks(SweepResults(rows, [], {}))
    assert len(checks) == 6 and all(c.passed for c in checks)
    assert np.isfinite(float(checks[0].value))


def test_rho_values_never_share_a_cell():
    from quietsky.experiments.sweep import Cell, rho_text

    assert [rho_text(r) for r in (0.0, 1.0, 0.5, 0.3, 0.3000001, 1e-7)] == [
        "0",
        "1",
        "0.5",
        "0.3",
        "0.3000001",
        "1e-07",
    ]
    names = {Cell("train", r, 0).name for r in parse_rho_range("0.3,0.3000001")}
    assert names == {"rho0.3-seed0", "rho0.3000001-seed0"}
    assert len(parse_rho_range("0:1:0.1")) == 11 and Cell("train", 0.1, 2).name == "rho0.1-seed2"
    with pytest.raises(SweepError, match="more than the limit of 10,000 sweep cells"):
        parse_rho_range("0:1:1e-7")
    with pytest.raises(SweepError, match="cells, more than the limit"):
        SweepConfig(rhos=tuple(i / 200 for i in range(201)), seeds=60)


def test_an_evaluation_of_another_checkpoint_is_redone(scenario, tmp_path):
    cfg = one_cell(scenario)
    run_sweep(cfg, tmp_path, workers=1)
    cell = tmp_path / "cells" / "rho0-seed0"
    before = (tmp_path / "results.csv").read_bytes()
    sampled = json.loads((cell / "eval-sampled.json").read_text())
    assert len(sampled["checkpoint_sha256"]) == 64
    # an interrupted earlier run left an evaluation of an intermediate best.pt behind
    stale = {**sampled, "checkpoint_sha256": "0" * 64}
    stale["episodes"][0]["scalars"]["clean_los_events"] = 12345
    (cell / "eval-sampled.json").write_text(json.dumps(stale))
    from quietsky.experiments.sweep.tables import collect

    with pytest.raises(SweepError, match="computed from another checkpoint"):
        collect(cfg, tmp_path, ())
    assert not cells_of(cfg)[-1].done(tmp_path)  # its done.json no longer matches the files
    run_sweep(cfg, tmp_path, workers=1)  # so the re-run re-evaluates the cell
    assert (tmp_path / "results.csv").read_bytes() == before


def test_an_empty_sweep_directory_takes_corrected_arguments(scenario, tmp_path):
    from quietsky.experiments.sweep import _claim_directory

    cfg = tiny(scenario)
    _claim_directory(cfg, tmp_path, "a" * 64, False)
    fixed = dataclasses.replace(cfg, train_updates=3)
    _claim_directory(fixed, tmp_path, "a" * 64, False)  # nothing ran yet: accepted
    assert json.loads((tmp_path / "sweep.json").read_text())["train_updates"] == 3
    (tmp_path / "baselines").mkdir()
    with pytest.raises(SweepError, match="holds a different sweep"):
        _claim_directory(cfg, tmp_path, "a" * 64, False)
    with pytest.raises(SweepError, match="scenario .* changed since this sweep started"):
        _claim_directory(fixed, tmp_path, "b" * 64, False)
    _claim_directory(fixed, tmp_path, "b" * 64, True)


def test_re_recording_the_shipped_evaluations(scenario, tmp_path):
    """``sweep --pretrained`` then ``pretrained export`` of it: the recorded evaluations are
    replaced by the new ones; the files, their hashes and the recipe stay."""
    import shutil

    from quietsky.errors import ConfigError
    from quietsky.experiments.pretrained import PRETRAINED_DIR, export_pretrained

    index = json.loads((PRETRAINED_DIR / "index.json").read_text())
    cfg = SweepConfig(
        rhos=(0.5,), seeds=1, scenario=scenario, eval_episodes=2, source="pretrained",
        baselines=(), env_preset=index["recipe"]["sweep"]["env_preset"],
    )  # fmt: skip
    run_sweep(cfg, tmp_path / "sweep", backend="local", workers=1)
    dest = tmp_path / "shipped"
    dest.mkdir()
    index["policies"] = {"0.5": index["policies"]["0.5"]}
    index["recipe"]["sweep"].update(eval_episodes=2, scenario=scenario)
    index["recipe"].pop("re_recorded", None)
    old_recipe = json.loads(json.dumps(index["recipe"]))
    (dest / "index.json").write_text(json.dumps(index))
    shutil.copy(PRETRAINED_DIR / "rho0.5.pt", dest / "rho0.5.pt")
    out = export_pretrained(tmp_path / "sweep", dest=dest)
    entry = out["policies"]["0.5"]
    evals = json.loads((tmp_path / "sweep/cells/rho0.5-seed0/eval-greedy.json").read_text())
    first = entry["evaluation"]["greedy"]["first_episodes"][0]
    assert first["clean_los_events"] == evals["episodes"][0]["scalars"]["clean_los_events"]
    assert entry["sha256"] == index["policies"]["0.5"]["sha256"]
    assert {k: v for k, v in out["recipe"].items() if k != "re_recorded"} == old_recipe
    assert "--episodes 2 " in out["recipe"]["re_recorded"]
    assert json.loads((dest / "index.json").read_text()) == out
    # another evaluation protocol is refused, so is another file
    index["recipe"]["sweep"]["eval_seed"] += 1
    (dest / "index.json").write_text(json.dumps(index))
    with pytest.raises(ConfigError, match="eval_seed is"):
        export_pretrained(tmp_path / "sweep", dest=dest)
    index["recipe"]["sweep"]["eval_seed"] -= 1
    index["policies"]["0.5"]["sha256"] = "0" * 64
    (dest / "index.json").write_text(json.dumps(index))
    with pytest.raises(ConfigError, match="is not the shipped rho0.5.pt"):
        export_pretrained(tmp_path / "sweep", dest=dest)


def test_pretrained_sweep_flies_the_presets_jittered_episodes(tmp_path):
    """A ``--pretrained`` sweep evaluates the shipped policies on the episodes its baselines fly:
    with a jitter preset, the checkpoint's env gets the preset's departure jitter."""
    import csv

    from quietsky.compose import resolve_policy, run_episodes
    from quietsky.env.vector import ENV_PRESETS
    from quietsky.network import load_network

    cfg = SweepConfig(
        rhos=(0.0,), seeds=1, eval_episodes=2, source="pretrained", eval_modes=("greedy",),
        baselines=("layer-by-route",), env_preset="rich-risk-jitter",
    )  # fmt: skip
    run_sweep(cfg, tmp_path / "sweep", backend="local", workers=1)
    got = list(csv.DictReader((tmp_path / "sweep" / "results.csv").open()))
    learned = [r for r in got if r["policy"] == "learned-greedy"]
    rule = [r for r in got if r["policy"] == "layer-by-route"]
    # greedy on two different jittered schedules: two different episodes (LOS counts may tie)
    keys = ("clean_los_events", "clean_median_noise_increase_db", "return_per_aircraft")
    assert len(learned) == 2 and [learned[0][k] for k in keys] != [learned[1][k] for k in keys]
    net = load_network("south-austin")
    env = ENV_PRESETS["rich-risk-jitter"]
    want = run_episodes(net, resolve_policy("layer-by-route", net), 2, cfg.eval_seed, 2, env)
    assert [float(r["clean_los_events"]) for r in rule] == [
        w.scalars["clean_los_events"] for w in want
    ]


@pytest.mark.slow
def test_a_larger_budget_resumes_the_cells(scenario, tmp_path):
    """The same sweep with more --updates resumes every trained cell from its last.pt and
    evaluates it again; fewer updates is a different sweep."""
    import json

    from quietsky.agent.checkpoint import load_checkpoint

    cfg = one_cell(scenario)
    run_sweep(cfg, tmp_path)
    cell = tmp_path / "cells" / "rho0-seed0"
    assert json.loads((cell / "done.json").read_text())["updates"] == 1
    more = dataclasses.replace(cfg, train_updates=2)
    run_sweep(more, tmp_path)
    assert load_checkpoint(cell / "last.pt")["progress"]["update"] == 2
    done = json.loads((cell / "done.json").read_text())
    assert done["updates"] == 2
    assert json.loads((tmp_path / "sweep.json").read_text())["train_updates"] == 2
    with pytest.raises(SweepError, match="holds a different sweep"):
        run_sweep(cfg, tmp_path)
    # a cell finished before done.json recorded its updates: last.pt's progress decides
    del done["updates"]
    (cell / "done.json").write_text(json.dumps(done))
    from quietsky.experiments.sweep import cells_of

    (c,) = [c for c in cells_of(more) if c.kind == "train"]
    assert c.done(tmp_path, more)
    assert not c.done(tmp_path, dataclasses.replace(more, train_updates=3))


def test_imitation_settings_are_checked():
    with pytest.raises(SweepError, match="imitate and imitate_updates go together"):
        SweepConfig(rhos=(0.0,), imitate="layer-by-route")
    with pytest.raises(SweepError, match="imitate_smoothing must be a number in"):
        SweepConfig(rhos=(0.0,), imitate="layer-by-route", imitate_updates=2, imitate_smoothing=1.5)
    cfg = SweepConfig(rhos=(0.0,), imitate="layer-by-route", imitate_updates=2)
    assert SweepConfig.from_dict(cfg.to_dict()) == cfg


def test_conditioned_cells_join_a_finished_per_rho_sweep(scenario, tmp_path, monkeypatch):
    """``--conditioned`` on a finished per-rho sweep's directory adds the conditioned cells (the
    per-rho ones stay done, not re-run); dropping them again is a different sweep."""
    import quietsky.experiments.sweep as S

    cfg = one_cell(scenario)
    run_sweep(cfg, tmp_path)
    both = dataclasses.replace(cfg, conditioned=True, conditioned_updates=1)
    ran = []
    monkeypatch.setattr(S, "run_local", lambda fn, todo, *a, **k: ran.extend(todo))
    monkeypatch.setattr(S, "collect", lambda *a, **k: None)
    run_sweep(both, tmp_path)
    assert [c.kind for c in ran] == ["conditioned"]
    assert json.loads((tmp_path / "sweep.json").read_text())["conditioned"] is True
    with pytest.raises(SweepError, match="holds a different sweep"):
        run_sweep(cfg, tmp_path)

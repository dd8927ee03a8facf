"""Sweeps: tiny end-to-end runs on both backends, resumability, figures, arguments (issue 5)."""

import dataclasses
import json
import os
import signal
import subprocess
import time

import numpy as np
import pytest

from quietsky.experiments.figures import _clusters, _rho_label, pareto_front, plot_all
from quietsky.experiments.report import rankdata, spearman, trend_checks, write_report
from quietsky.experiments.sweep import (
    SweepConfig,
    SweepError,
    SweepResults,
    cells_of,
    parse_rho_range,
    run_sweep,
)
from tests.builders import crossing_toml, quietsky_cmd

FIGURES = {
    f"fig{i}_{name}_{p}"
    for i, name in ((1, "altitude"), (2, "noise_box"), (3, "top_vs_noise"), (4, "los_vs_noise"))
    for p in ("clean", "paper")
} | {"fig5_pareto"}


@pytest.fixture(scope="module")
def scenario(tmp_path_factory):
    p = tmp_path_factory.mktemp("scn") / "crossing.toml"
    p.write_text(crossing_toml())
    return str(p)


def tiny(scenario) -> SweepConfig:
    return SweepConfig(
        rhos=(0.0, 1.0), seeds=2, scenario=scenario, train_updates=2, eval_episodes=2
    )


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


def test_tiny_sweep_ray(scenario, tmp_path):
    pytest.importorskip("ray")
    cfg = tiny(scenario)
    run_sweep(cfg, tmp_path, backend="ray")
    check_outputs(tmp_path, cfg)


def test_killed_sweep_finishes_without_redoing_cells(scenario, tmp_path):
    out = tmp_path / "sw"
    args = [
        *quietsky_cmd(),
        "sweep",
        "--scenario",
        scenario,
        "--rho",
        "0,1",
        "--seeds",
        "2",
        "--updates",
        "6",
        "--episodes",
        "2",
        "--workers",
        "1",
        "--out",
        str(out),
        "--quiet",
    ]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 240
    while not list(out.glob("cells/*/done.json")):
        assert proc.poll() is None, "finished before it could be killed"
        assert time.time() < deadline
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    done_before = sorted(p.parent.name for p in out.glob("cells/*/done.json"))
    assert 1 <= len(done_before) < 4
    stamps = {
        p: p.stat().st_mtime_ns
        for d in done_before
        for p in (out / "cells" / d).rglob("*")
        if p.is_file()
    }
    p = subprocess.run(args, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    assert len(list(out.glob("cells/*/done.json"))) == 4
    assert stamps == {q: q.stat().st_mtime_ns for q in stamps}  # finished cells untouched
    assert (out / "results.csv").exists()


def test_sweep_directory_must_match(scenario, tmp_path):
    cfg = SweepConfig(
        rhos=(0.0,),
        seeds=1,
        scenario=scenario,
        train_updates=1,
        eval_episodes=1,
        baselines=("hold-lowest",),
    )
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


def test_bad_sweep_arguments(scenario, tmp_path):
    with pytest.raises(SweepError, match=r"seeds must be an integer in \[1, "):
        SweepConfig(rhos=(0.0,), seeds=0)
    with pytest.raises(SweepError, match="unknown backend 'spark'"):
        run_sweep(tiny(scenario), tmp_path, backend="spark")
    cli = quietsky_cmd()
    for args, match in (
        (["--rho", "1:0:0.1"], "empty range"),
        (["--rho", "0:1.5:0.5"], r"must be in [0, 1]"),
        (["--seeds", "0"], "argument --seeds: expected an integer in [1, "),
        (["--backend", "dask"], "argument --backend: invalid choice: 'dask'"),
    ):
        p = subprocess.run(
            [*cli, "sweep", *args, "--out", str(tmp_path / "x")], capture_output=True, text=True
        )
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
    assert rankdata([3, 1, 2, 2]).tolist() == [4.0, 1.0, 2.5, 2.5]
    assert spearman([0, 1, 2, 3], [1, 3, 7, 20]) == pytest.approx(1.0)
    assert spearman([0, 1, 2, 3], [5, 4, 2, 1]) == pytest.approx(-1.0)
    assert pareto_front([(1, 5), (2, 2), (3, 3), (0.5, 9), (2, 2.5)]) == [3, 0, 1]
    # coinciding points are labelled once: "0.3–1"
    assert _clusters([0.0, 0.001, 1.0, 0.5], [0.0, 0.0, 1.0, 0.0]) == [[0, 1], [2], [3]]
    assert _rho_label([1.0, 0.3, 0.5]) == "0.3–1" and _rho_label([0.1, 0.2]) == "0.1, 0.2"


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

import json

import numpy as np
import pytest

from quietsky.bench import bench_scale
from quietsky.experiments.scaling import (
    fit_exponent,
    physics_checks,
    plot_scale,
    scale_markdown,
)


def test_fit_exponent_recovers_a_power_law():
    x = np.array([10.0, 30.0, 100.0, 1000.0])
    assert fit_exponent(x, 3.0 * x**1.7) == pytest.approx(1.7)


def test_physics_checks_los_quadratic_and_three_db_per_doubling():
    """hold-lowest (no avoidance): LOS grows close to traffic^2; a zone's hourly level rises
    10 log10(2) dB per doubling of its passages."""
    res = physics_checks(vertiports=10, traffic=(1.0, 2.0, 4.0), seed=1)
    flights = [r["flights"] for r in res["rows"]]
    assert flights[1] == pytest.approx(2 * flights[0], rel=0.05)
    los = [r["clean_los_events"] for r in res["rows"]]
    assert los[0] < los[1] < los[2]
    assert 1.5 <= res["los_exponent"] <= 2.5
    for rise in res["doubling_db"]:
        assert rise == pytest.approx(10 * np.log10(2), abs=0.3)
    levels = [r["median_leq_1h_db"] for r in res["rows"]]
    assert 2.0 < levels[1] - levels[0] < 4.0


def test_bench_scale_reports_one_episode_per_level(tmp_path):
    (row,) = bench_scale([(0.5, 6)], seed=2)
    assert row["vertiports"] == 6 and row["flights"] > 0
    assert row["steps"] > 0 and row["peak_airborne"] >= row["mean_airborne"] > 0
    assert row["rate"] > 0 and row["peak_rss_mb"] > 0
    rows = [row, {**row, "traffic": 2.0, "mean_airborne": 2 * row["mean_airborne"]}]
    text = scale_markdown(rows, 1.0)
    assert "| x0.5 | 6 |" in text and "k = 1.00" in text
    paths = plot_scale(rows, 1.0, tmp_path)
    assert all(p.stat().st_size > 0 for p in paths)


def test_cli_bench_scale_writes_its_files(tmp_path, run_cli):
    out = tmp_path / "s"
    code, text, _ = run_cli("bench", "scale", "--levels", "0.5:5", "--no-physics", "--out", out)
    assert code == 0
    assert "aircraft-steps/s" in text and "| x0.5 | 5 |" in text
    data = json.loads((out / "scale.json").read_text())
    assert data["rows"][0]["vertiports"] == 5
    assert {p.name for p in out.iterdir()} >= {"scale.csv", "scale.md", "scale.png"}


@pytest.mark.parametrize("bad", ["10", "x:10", "1:1", "0:10", "1:10,3"])
def test_cli_bench_scale_rejects_bad_levels(bad, run_cli):
    code, _, err = run_cli("bench", "scale", "--levels", bad)
    assert code == 2
    assert "--levels" in err

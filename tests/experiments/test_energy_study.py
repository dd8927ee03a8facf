"""The 2-D weight study: its grid, fronts in three objectives, hypervolume, interior optima."""

import numpy as np
import pytest

from quietsky.experiments.energy_study import (
    energy_markdown,
    energy_points,
    fig_energy_fronts,
    hypervolume_3d,
    interior_optima,
    non_dominated_nd,
)
from quietsky.experiments.plotting import pyplot
from quietsky.experiments.sweep import SweepConfig, SweepError, SweepResults, cells_of, run_sweep


def test_grid_keeps_the_simplex_and_names_the_energy_cells():
    cfg = SweepConfig(rhos=(0.0, 0.5, 1.0), seeds=2, energy_weights=(0.0, 0.5))
    train = [c for c in cells_of(cfg) if c.kind == "train"]
    assert cfg.grid() == [(0.0, 0.0), (0.5, 0.0), (1.0, 0.0), (0.0, 0.5), (0.5, 0.5)]
    assert len(train) == 2 * 5
    assert {c.name for c in train if c.seed == 0} == {
        "rho0-seed0", "rho0.5-seed0", "rho1-seed0", "rho0-we0.5-seed0", "rho0.5-we0.5-seed0",
    }  # fmt: skip
    # without energy weights the cells are the 1-D sweep's, in its order
    plain = SweepConfig(rhos=(0.0, 0.5), seeds=2)
    assert [c.name for c in cells_of(plain) if c.kind == "train"] == [
        "rho0-seed0", "rho0.5-seed0", "rho0-seed1", "rho0.5-seed1",
    ]  # fmt: skip
    climb = SweepConfig(rhos=(0.0, 1.0), seeds=1, energy_weights=(0.05,), energy_term="per-climb")
    assert climb.grid() == [(0.0, 0.05), (1.0, 0.05)]  # a penalty per climb: every rho


@pytest.mark.parametrize(
    "kw, msg",
    [
        ({"energy_weights": (1.5,)}, "in \\[0, 1\\]"),
        ({"energy_weights": (0.2,), "energy_term": "per-climb"}, "fixed penalty"),
        ({"energy_weights": (0.5,), "rhos": (0.8,)}, "on the simplex"),
        ({"energy_weights": (0.2,), "conditioned": True}, "trained per-rho cells"),
        ({"energy_term": "joules"}, "energy_term must be"),
    ],
)
def test_bad_energy_grids_are_errors(kw, msg):
    with pytest.raises(SweepError, match=msg):
        SweepConfig(**{"rhos": (0.0, 0.5), **kw})


def test_non_dominated_in_three_objectives():
    x = np.array([[1, 1, 1], [0, 2, 2], [2, 0, 2], [2, 2, 0], [1, 1, 2], [1, 1, 1]], float)
    assert non_dominated_nd(x).tolist() == [True, True, True, True, False, True]


def test_hypervolume_3d_by_hand():
    assert hypervolume_3d(np.array([[0.5, 0.5, 0.5]])) == pytest.approx(0.125)
    assert hypervolume_3d(np.array([[0.0, 0.0, 0.0]])) == pytest.approx(1.0)
    # two boxes 0.5 x 1 x 1 and 1 x 0.5 x 1 overlapping in 0.5 x 0.5 x 1: 0.75
    x = np.array([[0.5, 0.0, 0.0], [0.0, 0.5, 0.0]])
    assert hypervolume_3d(x) == pytest.approx(0.75)
    # a point beyond the reference adds nothing; a dominated one neither
    more = np.vstack([x, [[1.2, 0.0, 0.0], [0.6, 0.6, 0.1]]])
    assert hypervolume_3d(more) == pytest.approx(0.75)
    # stacked in z: (0,0,0.5) and (0.5,0.5,0): 0.5 + 0.25 * 0.5
    assert hypervolume_3d(np.array([[0, 0, 0.5], [0.5, 0.5, 0]])) == pytest.approx(0.625)


def _rows(policy, rho, noise, energy, los, top, n=4, spread=0.0):
    return [
        {
            "policy": policy,
            "rho": rho,
            "clean_median_noise_increase_db": noise + spread * k,
            "paper_median_noise_increase_db": noise + spread * k,
            "energy_per_flight_kwh": energy,
            "clean_los_events": los,
            "paper_los_events": los,
            "clean_top_layer_fraction": top + spread * k,
            "paper_top_layer_fraction": top + spread * k,
        }
        for k in range(n)
    ]


def synthetic_rows():
    return (
        _rows("always-climb", "", 1.0, 40.0, 30.0, 0.8)
        + _rows("hold-lowest", "", 3.0, 36.0, 40.0, 0.0)
        + _rows("learned-greedy", 0.5, 1.2, 40.5, 25.0, 0.7)
        + _rows("learned-greedy-we0.25", 0.5, 2.0, 37.0, 28.0, 0.4, spread=0.01)
        + _rows("learned-greedy-we0.5", 0.25, 3.5, 39.0, 45.0, 0.3)  # dominated
    )


def test_points_fronts_and_interior_optima():
    pts = energy_points(synthetic_rows(), "clean")
    by = {p.policy: p for p in pts}
    assert by["learned-greedy-we0.25"].energy_weight == 0.25
    assert by["learned-greedy"].energy_weight == 0.0 and by["always-climb"].energy_weight is None
    assert by["learned-greedy-we0.25"].ci["noise"] > 0
    found = interior_optima(pts)
    # w_E 0.5 sits between on the top layer but is dominated by hold-lowest: not an optimum
    assert [p.policy for p in found] == ["learned-greedy-we0.25"]
    text = energy_markdown(synthetic_rows(), synthetic_rows()[:8] + _rows("learned-greedy", 0.0,
                           0.9, 36.5, 20.0, 0.5), "per-climb")  # fmt: skip
    assert "interior optima" in text and "greedy rho=0.5, w_E=0.25" in text
    assert "per-climb: learned hypervolume" in text


def test_energy_front_figure(tmp_path):
    paths = fig_energy_fronts(synthetic_rows(), tmp_path, pyplot())
    assert {p.name for p in paths} == {"energy-fronts.png", "energy-fronts.svg"}
    assert all(p.stat().st_size > 5000 for p in paths)


@pytest.mark.slow
def test_a_tiny_two_dimensional_sweep_end_to_end(tmp_path, crossing_scenario):
    cfg = SweepConfig(
        rhos=(0.0, 0.5), seeds=1, scenario=str(crossing_scenario), train_updates=2, eval_episodes=2,
        energy_weights=(0.0, 0.5), baselines=("always-climb", "hold-lowest"),
    )  # fmt: skip
    run_sweep(cfg, tmp_path / "sw", workers=1)
    res = SweepResults.load(tmp_path / "sw")
    labels = {(r["policy"], r["rho"]) for r in res.rows}
    assert ("learned-greedy-we0.5", 0.5) in labels and ("learned-sampled", 0.0) in labels
    assert len(energy_points(res.rows, "paper")) == 2 * 4 + 2
    from quietsky.experiments.figures import plot_all

    assert "energy-fronts" in {p.stem for p in plot_all(res, tmp_path / "fig")}


def test_a_sweep_of_energy_cells_only_gets_the_energy_figures(tmp_path):
    from quietsky.experiments.figures import plot_all

    rows = [r for r in synthetic_rows() if r["policy"] != "learned-greedy"]
    res = SweepResults(rows, [], {"energy_weights": [0.25, 0.5], "energy_term": "power"})
    assert {p.name for p in plot_all(res, tmp_path)} == {"energy-fronts.png", "energy-fronts.svg"}

import pytest

from quietsky.experiments.beyond import run_beyond


@pytest.mark.slow
def test_beyond_grid_writes_table_and_figure(tmp_path):
    rows = run_beyond(
        tmp_path, episodes=1, headways=(0.0, 10.0), policies=("always-climb", "plan-greedy")
    )
    assert [(r["policy"], r["dcb_headway_s"]) for r in rows] == [
        ("always-climb", 0.0),
        ("always-climb", 10.0),
        ("plan-greedy", 0.0),
        ("plan-greedy", 10.0),
    ]
    by = {(r["policy"], r["dcb_headway_s"]): r for r in rows}
    assert by[("always-climb", 0.0)]["dcb_delay_total_s_mean"] == 0.0
    assert by[("always-climb", 10.0)]["dcb_delay_total_s_mean"] > 0
    # the plan separates node passages: fewer LOS than always-climb without DCB
    assert (
        by[("plan-greedy", 0.0)]["clean_los_events_mean"]
        < by[("always-climb", 0.0)]["clean_los_events_mean"]
    )
    names = {p.name for p in tmp_path.iterdir()}
    assert {"beyond.csv", "beyond.md", "beyond.png"} <= names
    assert "| plan-greedy | 10 |" in (tmp_path / "beyond.md").read_text()


def test_reproduce_studies_are_exclusive(run_cli):
    code, _, err = run_cli("reproduce", "--beyond", "--quick")
    assert code == 2
    assert "choose one" in err

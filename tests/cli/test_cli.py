"""CLI smoke tests through the installed console script."""

import json

import pytest


@pytest.fixture
def cli(run_cli):
    """The installed console script; ``ok=True`` asserts exit status 0."""

    def run(*args, ok=True):
        return run_cli(*args, via="script", check=ok)

    return run


def test_scenario_show(cli):
    out = cli("scenario", "show", "south-austin").stdout
    for line in (
        "vertiports       10",
        "links            38 directional",
        "layers           5: 1000, 1500, 2000, 2500, 3000 ft",
        "OD pairs         26",
        "aircraft         136",
        "departure times  16 from 0 to 1800 s",
    ):
        assert line in out


def test_scenario_validate(cli, tmp_path):
    from importlib import resources

    text = (resources.files("quietsky.scenario") / "data" / "south-austin.toml").read_text()
    good = tmp_path / "good.toml"
    good.write_text(text)
    assert "OK:" in cli("scenario", "validate", str(good)).stdout
    bad = tmp_path / "bad.toml"
    bad.write_text(
        text.replace('"DTAA", "DTHL"', '"DTAA"').replace('links = ["AASA"', 'links = ["AASX"')
    )
    p = cli("scenario", "validate", str(bad), ok=False)
    assert p.returncode == 2
    assert "bad.toml" in p.stderr and "unknown link 'AASX'" in p.stderr and "line" in p.stderr


def _simulate_writes_results(cli, tmp_path, *scenario):
    out = tmp_path / "run"
    p = cli(
        "simulate",
        *scenario,
        "--policy",
        "hold-lowest",
        "--episodes",
        "2",
        "--num-envs",
        "2",
        "--out",
        str(out),
        "--quiet",
    )
    assert "LOS events / episode" in p.stdout and "median zone noise increase" in p.stdout
    assert (out / "episodes.csv").exists() and (out / "manifest.json").exists()
    man = json.loads((out / "manifest.json").read_text())
    assert man["config"]["policy"] == "hold-lowest" and man["config"]["seed"] == 0


def test_simulate_writes_results(cli, tmp_path, city):
    _simulate_writes_results(cli, tmp_path, "--scenario", str(city))


@pytest.mark.slow
def test_simulate_writes_results_on_south_austin(cli, tmp_path):
    _simulate_writes_results(cli, tmp_path)


def test_simulate_flies_a_learned_policy_with_chosen_threads(cli, city):
    for threads in ("1", "auto"):
        p = cli(
            "simulate",
            "--scenario",
            str(city),
            "--policy",
            "pretrained:rho=0",
            "--greedy",
            "--episodes",
            "1",
            "--threads",
            threads,
            "--quiet",
        )
        assert "pretrained:rho=0 (greedy)" in p.stdout
    p = cli("simulate", "--policy", "pretrained:rho=0", "--threads", "0", ok=False)
    assert p.returncode == 2 and "argument --threads" in p.stderr


def test_simulate_bad_arguments(cli):
    p = cli("simulate", "--policy", "nonsense", "--episodes", "1", ok=False)
    assert p.returncode == 2 and "unknown policy 'nonsense'" in p.stderr
    p = cli("simulate", "--episodes", "0", ok=False)
    assert p.returncode == 2 and "argument --episodes: expected an integer in [1, " in p.stderr
    p = cli("simulate", "--scenario", "nowhere", ok=False)
    assert p.returncode == 2 and "no such built-in scenario" in p.stderr
    p = cli("simulate", "--departure-jitter", "-5", ok=False)
    assert p.returncode == 2 and "argument --departure-jitter: expected a finite number" in p.stderr


@pytest.mark.slow
def test_bench_sim_runs(cli):
    p = cli("bench", "sim", "--envs", "1,2", "--min-seconds", "0.5")
    assert "aircraft-steps/s" in p.stdout


@pytest.mark.slow
def test_bench_eval_runs(cli):
    p = cli("bench", "eval", "--envs", "1", "--presets", "fast", "--min-seconds", "0.3")
    assert "auto / all cores" in p.stdout and "fast" in p.stdout


def test_an_episode_cut_at_the_time_limit_is_flagged(cli, tmp_path):
    from tests.builders import scenario_toml

    text = scenario_toml(
        {"A": (0.0, 0.0), "B": (10000.0, 0.0)},
        {"AB": ("A", "B", (0.0, 0.0), (10000.0, 0.0))},
        {"AB": ["AB"]},
        [("AB", 0.0), ("AB", 14390.0)],  # the second cannot arrive within the 4 h limit
    )
    scn = tmp_path / "late.toml"
    scn.write_text(text)
    out = tmp_path / "run"
    p = cli("simulate", "--scenario", str(scn), "--episodes", "1", "--out", str(out), "--quiet")
    assert "WARNING: 1 of 1 episode(s) were cut at the time limit of 14400 s" in p.stdout
    assert "truncated" in (out / "episodes.csv").read_text().splitlines()[0]
    summary = json.loads((out / "summary.json").read_text())  # strict JSON throughout
    json.dumps(summary, allow_nan=False)


def test_every_option_has_help_text():
    import argparse

    from quietsky.cli.parser import build_parser

    missing = []

    def walk(parser, path):
        for a in parser._actions:
            if isinstance(a, argparse._SubParsersAction):
                for name, sub in a.choices.items():
                    walk(sub, [*path, name])
            elif a.option_strings and not a.help:
                missing.append(f"{' '.join(path)} {a.option_strings[0]}")

    walk(build_parser(), [])
    assert missing == []

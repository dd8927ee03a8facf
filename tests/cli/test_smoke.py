"""Smoke tests: each main command on the small crossing scenario (tests/builders.crossing_toml)
exits 0 and writes the files it names, in a few seconds (in-process, through ``run_cli``)."""

import pytest
import torch

RUN = "--scenario {scn} --episodes 1 --num-envs 1 --quiet --out {out}"
RESULTS = ["episodes.csv", "zones.csv", "summary.json", "manifest.json"]

#: id -> (arguments, files under {out}); {scn} is the scenario file, {out} the output path
CASES = {
    "scenario-validate": ("scenario validate {scn}", []),
    "simulate": (f"simulate --policy hold-lowest {RUN}", RESULTS),
    "evaluate-baseline": (f"evaluate --policy always-climb {RUN}", RESULTS),
    "replay": (
        "replay --scenario {scn} --policy layer-by-route --no-gif --quiet --out {out}/episode",
        ["episode.traj.npz", "episode.html"],
    ),
    "train-one-update": (
        "train --rho 0.5 --scenario {scn} --updates 1 --threads 1 --quiet --out {out}",
        ["config.json", "manifest.json", "last.pt", "best.pt", "progress.csv", "eval.csv"],
    ),
}


@pytest.fixture(autouse=True)
def keep_torch_threads():
    """In-process training sets torch's thread count: give the next test the one it had."""
    n = torch.get_num_threads()
    yield
    torch.set_num_threads(n)


@pytest.mark.parametrize("case", CASES)
def test_command_exits_0_and_writes_its_files(case, run_cli, crossing_scenario, tmp_path):
    args, files = CASES[case]
    out = tmp_path / "out"
    argv = [a.format(scn=crossing_scenario, out=out) for a in args.split()]
    code, stdout, stderr = run_cli(*argv)
    assert code == 0, stdout + stderr
    for name in files:
        assert (out / name).is_file(), name


def test_a_recorded_trajectory_exports_and_a_trained_policy_evaluates(
    run_cli, crossing_scenario, tmp_path
):
    scn = crossing_scenario
    run_cli("replay", "--scenario", scn, "--policy", "always-climb", "--no-gif", "--quiet",
            "--out", tmp_path / "ep", check=True)  # fmt: skip
    run_cli("export", "trajectory", tmp_path / "ep.traj.npz", "--out", tmp_path / "ep.csv",
            check=True)  # fmt: skip
    assert (tmp_path / "ep.csv").read_text().startswith("aircraft,")
    run_cli("train", "--rho", "0", "--scenario", scn, "--updates", "1", "--threads", "1",
            "--quiet", "--out", tmp_path / "run", check=True)  # fmt: skip
    run_cli("evaluate", "--policy", tmp_path / "run" / "best.pt", "--episodes", "1",
            "--threads", "1", "--quiet", "--out", tmp_path / "ev", check=True)  # fmt: skip
    for name in RESULTS:
        assert (tmp_path / "ev" / name).is_file(), name

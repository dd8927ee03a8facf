"""Every subcommand, hostile arguments: exit 2 and a one-line message naming what is wrong,
never a traceback and never work done first (issue 11).

The cases run in-process through ``quietsky.cli.main`` (the console script's own entry point)
so the table stays fast; a few also run through the installed console script.
"""

import re

import pytest


@pytest.fixture(scope="module")
def files(tmp_path_factory, crossing_scenario):
    d = tmp_path_factory.mktemp("hostile")
    (d / "a-file").write_text("not a directory")
    (d / "bad.traj.npz").write_bytes(b"PK\x03\x04 truncated")
    (d / "bad.pt").write_bytes(b"\x00" * 100)
    late = re.sub(r"time_s = [0-9.]+", "time_s = 999999.0", crossing_scenario.read_text())
    (d / "late.toml").write_text(late)
    # damaged sweep directories (what a crash, a disk or an editor can leave)
    for name, files in {
        "sw-garbage": {"sweep.json": "garbage{"},
        "sw-started": {"sweep.json": "{}", "cells/x": ""},
        "sw-junk-results": {"sweep.json": "{}", "results.csv": "x,y\n", "zones.csv.gz": ""},
        "sw-cut-zones": {
            "sweep.json": "{}",
            "results.csv": "policy,rho,seed,episode\nrandom,,0,0\n",
            "zones.csv.gz": "\x1f\x8b\x08\x00",
        },
    }.items():
        for rel, text in files.items():
            (d / name / rel).parent.mkdir(parents=True, exist_ok=True)
            (d / name / rel).write_text(text)
    (d / "best-only").mkdir()
    (d / "best-only" / "best.pt").write_bytes(b"\x00")
    return d


def cases(d, crossing):
    f = str(d / "a-file")
    s = str(crossing)
    return [
        # simulate / evaluate
        (["simulate", "--episodes", "-1"], "argument --episodes"),
        (["simulate", "--episodes", "99999999999999999999"], "argument --episodes"),
        (["simulate", "--episodes", "1.5"], "argument --episodes"),
        (["simulate", "--seed", "-4"], "argument --seed"),
        (["simulate", "--seed", str(2**70)], "argument --seed"),
        (["simulate", "--num-envs", "0"], "argument --num-envs"),
        (["simulate", "--num-envs", "100000"], "argument --num-envs"),
        (["simulate", "--rho", "nan"], "argument --rho"),
        (["simulate", "--rho", "1.5"], "argument --rho"),
        (["simulate", "--policy", "nonsense"], "unknown policy 'nonsense'"),
        (["simulate", "--scenario", "nowhere"], "no such built-in scenario"),
        (["simulate", "--scenario", s, "--out", f], "--out"),
        (["simulate", "--scenario", s, "--out", "/proc/1/quietsky-out"], "--out"),
        (["simulate", "--scenario", str(d / "late.toml")], "no flight departs within"),
        (["simulate", "--threads", "0"], "argument --threads"),
        (["evaluate", "--policy", str(d / "bad.pt")], "not a readable quietsky checkpoint"),
        (["evaluate", "--policy", str(d / "missing.pt")], "no such checkpoint"),
        (["evaluate", "--policy", "pretrained:rho=0.33"], "no pretrained policy for rho = 0.33"),
        (["evaluate", "--policy", "pretrained:beta=1"], "expected pretrained:rho=R"),
        (["evaluate", "--policy", "pretrained:rho=0", "--device", "quantum"], "--device"),
        (["evaluate", "--policy", "pretrained:rho=0", "--device", "cuda:3"], "--device"),
        (["evaluate", "--policy", "always-climb", "--timing", "slow"], "argument --timing"),
        # train
        (["train", "--rho", "0", "--minutes", "inf", "--scenario", s], "argument --minutes"),
        (["train", "--rho", "0", "--minutes", "-1", "--scenario", s], "argument --minutes"),
        (["train", "--rho", "0", "--updates", "0", "--scenario", s], "argument --updates"),
        (["train", "--rho", "0", "--steps", "-5", "--scenario", s], "argument --steps"),
        (["train", "--rho", "2", "--updates", "1"], "argument --rho"),
        (["train", "--rho", "0", "--preset", "turbo", "--updates", "1"], "unknown preset"),
        (["train", "--rho", "0", "--env-preset", "x", "--updates", "1"], "unknown env preset"),
        (["train", "--rho", "0", "--updates", "1", "--device", "cuda"], "--device 'cuda'"),
        (["train", "--rho", "0", "--updates", "1", "--out", f, "--scenario", s], "--out"),
        (["train", "--rho", "0", "--updates", "1", "--threads", "-2"], "argument --threads"),
        (["train", "--rho", "0", "--updates", "1", "--scenario", "nowhere.toml"], "file not found"),
        (
            ["train", "--rho", "0", "--updates", "1", "--scenario", s, "--resume"]
            + ["--out", str(d / "best-only")],
            "no last.pt to resume from",
        ),
        (
            ["train", "--rho", "0", "--updates", "1", "--scenario", str(d / "late.toml")]
            + ["--out", str(d / "tr-late")],
            "no flight departs within",
        ),
        # sweep / reproduce / plot / pretrained
        (["sweep", "--rho", "0:1:1e-7"], "more than the limit"),
        (["sweep", "--rho", "0:1"], "expected start:stop:step"),
        (["sweep", "--rho", "0,nan"], "--rho"),
        (["sweep", "--seeds", "-1"], "argument --seeds"),
        (["sweep", "--seeds", "100000"], "argument --seeds"),
        (["sweep", "--episodes", "0"], "argument --episodes"),
        (["sweep", "--preset", "turbo", "--out", str(d / "sw1")], "unknown preset 'turbo'"),
        (["sweep", "--env-preset", "x", "--out", str(d / "sw2")], "unknown env preset 'x'"),
        (["sweep", "--workers", "0"], "argument --workers"),
        (["sweep", "--executor", "spark"], "argument --executor"),
        (["simulate", "--sim-backend", "x"], "argument --sim-backend"),
        (["sweep", "--out", f, "--rho", "0", "--seeds", "1"], "--out"),
        (["sweep", "--scenario", "nowhere", "--out", str(d / "sw3")], "no such built-in"),
        (["reproduce", "--quick", "--pretrained"], "choose one"),
        (["reproduce", "--episodes", "-3"], "argument --episodes"),
        (["plot", str(d / "no-sweep")], "not a finished sweep directory"),
        (["plot", str(d / "sw-junk-results")], "not a sweep table (no column policy"),
        (["plot", str(d / "sw-cut-zones")], "cannot read this sweep table"),
        (["curve", str(d / "sw-garbage")], "not valid JSON"),
        (["sweep", "--rho", "0", "--seeds", "1", "--out", str(d / "sw-started")], "is damaged"),
        (["pretrained", "export", str(d / "no-sweep"), "--seed", "-1"], "argument --seed"),
        (["pretrained", "export", str(d / "no-sweep")], "not a directory"),
        (["pretrained", "export", f], "not a directory"),
        (["pretrained", "export", str(d / "sw-garbage")], "not valid JSON"),
        # replay / noise-map / export / validate-sim / scenario
        (["replay", "--out", str(d / "r")], "give --policy"),
        (["replay", "--trajectory", str(d / "bad.traj.npz"), "--out", str(d / "r")], "trajectory"),
        (["replay", "--trajectory", str(d / "none.npz"), "--out", str(d / "r")], "no such"),
        (["replay", "--policy", "always-climb", "--seed", "-1", "--out", "x"], "argument --seed"),
        (["replay", "--policy", "always-climb", "--out", f + "/x/y"], "--out"),
        (["noise-map", "--out", str(d / "nm")], "give --policy"),
        (["noise-map", "--policy", "hold-lowest", "--grid-m", "nan", "--out", "x"], "--grid-m"),
        (["noise-map", "--policy", "hold-lowest", "--grid-m", "-5", "--out", "x"], "--grid-m"),
        (
            ["noise-map", "--policy", "hold-lowest", "--grid-m", "0.001", "--out", str(d / "nm")],
            "budget",
        ),
        (["noise-map", "--policy", "hold-lowest", "--out", f], "--out"),
        (["noise-map", "--policy", "nosuch", "--out", str(d / "nm2")], "unknown policy"),
        (["export", "bluesky", "south-austin", "--out", str(d)], "is a directory"),
        (
            [
                "export",
                "bluesky",
                "south-austin",
                "--trajectory",
                str(d / "bad.traj.npz"),
                "--out",
                str(d / "x.scn"),
            ],
            "trajectory",
        ),
        (["validate-sim", "--episodes", "0"], "argument --episodes"),
        (["scenario", "validate", str(d / "missing.toml")], "file not found"),
        (["scenario", "show", "nowhere"], "no such built-in scenario"),
        (["bench", "sim", "--envs", "0"], "argument --envs"),
        (["bench", "sim", "--envs", "a,b"], "argument --envs"),
        (["bench", "env", "--min-seconds", "inf"], "argument --min-seconds"),
        (["bench", "eval", "--presets", "turbo"], "--presets"),
        (["bench", "eval", "--load", "-1"], "argument --load"),
        (["bench", "train", "--updates", "0"], "argument --updates"),
        (["bench", "soak", "--simulate", "1", "--policy", "nosuch"], "unknown policy"),
        (["bench", "soak", "--simulate", "1", "--policy", str(d / "missing.pt")], "no such"),
    ]


def test_hostile_arguments_exit_2_with_a_message(files, crossing_scenario, run_cli):
    table = cases(files, crossing_scenario)
    assert len(table) >= 40
    for argv, fragment in table:
        code, _, err = run_cli(*argv)
        assert code == 2, (argv, code, err)
        assert "Traceback" not in err, (argv, err)
        assert fragment in err, (argv, fragment, err)
        last = err.strip().splitlines()[-1]
        assert last.startswith(("error: ", "usage: ")) or ": error: " in last, (argv, err)
    assert not (files / "sw1").exists() and not (files / "sw2").exists()  # nothing half-made
    assert not (files / "nm" / "episode.traj.npz").exists()  # refused before recording
    for name in ("sw3", "nm2", "tr-late"):  # a refused run leaves no directory behind
        assert not (files / name).exists(), name


def test_the_console_script_gives_the_same_exit_status(files, run_cli):
    for argv, fragment in (
        (["simulate", "--episodes", "-1"], "argument --episodes"),
        (["train", "--rho", "0", "--minutes", "1e-400x"], "argument --minutes"),
        (["evaluate", "--policy", str(files / "bad.pt")], "not a readable quietsky checkpoint"),
    ):
        p = run_cli(*argv, via="script", timeout=120)
        assert p.returncode == 2 and fragment in p.stderr and "Traceback" not in p.stderr
    p = run_cli("scenario", "show", "nowhere", via="module", timeout=120)
    assert p.returncode == 2 and p.stderr.startswith("error: ")


def test_a_huge_offending_value_is_cut_in_the_message(tmp_path, run_cli, crossing_scenario):
    bad = tmp_path / "huge.toml"
    huge = 'altitudes_ft = ["' + "x" * 100_000 + '"]'
    bad.write_text(re.sub(r"altitudes_ft = \[[^\]]*\]", huge, crossing_scenario.read_text()))
    code, _, err = run_cli("scenario", "validate", bad)
    assert code == 2 and "characters in all" in err
    assert len(err.strip().splitlines()[-1]) <= 2000

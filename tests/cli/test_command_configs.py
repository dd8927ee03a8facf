"""The typed configurations the episode and study commands build at the command line's boundary
(quietsky.commands.episodes, quietsky.commands.study)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from quietsky.commands.episodes import DEFAULTS, EpisodesConfig
from quietsky.commands.study import (
    CurveConfig,
    ExecutorConfig,
    PlotConfig,
    ReproduceConfig,
    sweep_from_args,
)
from quietsky.errors import ConfigError
from tests.cli import parse_cli


@pytest.mark.parametrize("command", ["simulate", "evaluate"])
def test_episodes_config_keeps_each_commands_defaults(command):
    ns, before = parse_cli(command, "--policy", "hold-lowest")
    cfg = EpisodesConfig.from_args(ns, command)
    assert vars(ns) == before  # the namespace is left as it is
    assert (cfg.command, cfg.episodes, cfg.num_envs) == (
        command,
        DEFAULTS[command]["episodes"],
        DEFAULTS[command]["num_envs"],
    )
    assert cfg.out is None and cfg.dcb_env == {} and cfg.backend == "builtin"
    assert cfg.departure_jitter_s is None and cfg.env_changes == {}  # the policy's env decides


def test_episodes_config_reads_every_option():
    ns, _ = parse_cli(
        "simulate", "--episodes", "3", "--seed", "7", "--num-envs", "2", "--rho", "0.2",
        "--timing", "paper", "--greedy", "--threads", "2", "--dcb", "5", "--dcb-node",
        "vertiports=8", "--dcb-replan", "60", "--out", "x", "--sim-backend", "builtin",
        "--departure-jitter", "45",
    )  # fmt: skip
    cfg = EpisodesConfig.from_args(ns, "simulate")
    assert cfg.policy == DEFAULTS["simulate"]["policy"]
    assert (cfg.episodes, cfg.seed, cfg.num_envs, cfg.rho, cfg.timing) == (3, 7, 2, 0.2, "paper")
    assert cfg.greedy and cfg.threads == 2 and cfg.out == Path("x")
    assert cfg.dcb_env == {
        "dcb_headway_s": 5.0,
        "dcb_nodes": (("vertiports", 8.0),),
        "dcb_replan_s": 60.0,
    }
    assert cfg.env_changes == {**cfg.dcb_env, "departure_jitter_s": 45.0}
    with pytest.raises(ConfigError):
        dataclasses.replace(cfg, command="train")


def test_sweep_configs_from_one_function():
    ns, before = parse_cli("sweep", "--rho", "0,1", "--seeds", "1", "--workers", "2")
    cfg, ex = sweep_from_args(ns)
    assert vars(ns) == before
    assert cfg.rhos == (0.0, 1.0) and cfg.seeds == 1 and cfg.source == "train"
    assert ex == ExecutorConfig(out=Path("runs/sweep-fast"), workers=2)
    cfg, ex = sweep_from_args(parse_cli("sweep", "--rho", "0.2", "--pretrained")[0])
    assert cfg.seeds == 1 and cfg.source == "pretrained" and ex.out == Path("runs/sweep-pretrained")
    ns, _ = parse_cli(
        "sweep", "--rho", "0", "--imitate", "layer-by-route", "--imitate-updates", "10",
        "--imitate-smoothing", "0.2",
    )  # fmt: skip
    cfg, _ = sweep_from_args(ns)
    assert (cfg.imitate, cfg.imitate_updates, cfg.imitate_smoothing) == ("layer-by-route", 10, 0.2)


def test_reproduce_config():
    ns, before = parse_cli("reproduce", "--quick", "--episodes", "5")
    cfg = ReproduceConfig.from_args(ns, ["reproduce", "--quick", "--episodes", "5"])
    assert vars(ns) == before
    assert cfg.study == "quick" and cfg.sweep is not None and cfg.sweep.eval_episodes == 5
    assert cfg.executor.out == Path("runs/reproduce-quick") and cfg.curve is None
    assert cfg.command == "quietsky reproduce --quick --episodes 5"
    front = ReproduceConfig.from_args(parse_cli("reproduce", "--front")[0], [])
    assert front.command == "quietsky reproduce --front" and front.curve is not None
    beyond = ReproduceConfig.from_args(parse_cli("reproduce", "--beyond")[0], [])
    assert beyond.sweep is None and beyond.beyond_episodes == 10
    with pytest.raises(ConfigError, match="different studies"):
        ReproduceConfig.from_args(parse_cli("reproduce", "--quick", "--front")[0], [])


def test_curve_and_plot_configs():
    cfg = CurveConfig.from_args(
        parse_cli("curve", "s", "--updates", "40,80", "--modes", "greedy")[0]
    )
    assert cfg == CurveConfig(Path("s"), modes=("greedy",), updates=(40, 80))
    with pytest.raises(ConfigError, match="update counts"):
        CurveConfig.from_args(parse_cli("curve", "s", "--updates", "0")[0])
    plot = PlotConfig.from_args(parse_cli("plot", "runs/sw")[0])
    assert plot == PlotConfig(Path("runs/sw"), Path("runs/sw/figures"))

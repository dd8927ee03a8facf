"""Options generated from the config dataclasses (quietsky.cli.fields) and quietsky train's
RunConfig."""

from __future__ import annotations

import argparse
import copy
import dataclasses
from typing import Literal

import pytest

import quietsky.commands as C
from quietsky.agent.config import Budget, ModelConfig, PPOConfig, TrainConfig, make_train_config
from quietsky.cli.fields import add_alias, add_fields, field_docs
from quietsky.cli.parser import build_parser
from quietsky.commands.train import DEFAULT_MINUTES, RunConfig
from quietsky.env.config import EnvConfig
from quietsky.experiments.sweep.config import SweepConfig
from quietsky.sim.config import SimConfig

CONFIGS = (EnvConfig, SimConfig, ModelConfig, PPOConfig, SweepConfig, TrainConfig, Budget)
#: every typed command config (quietsky.commands.*), RunConfig among them
COMMAND_CONFIGS = [
    cls
    for mod in (C.train, C.episodes, C.study, C.tools, C.kit)
    for cls in vars(mod).values()
    if dataclasses.is_dataclass(cls) and cls.__module__ == mod.__name__
]


@pytest.mark.parametrize("cls", [*CONFIGS, *COMMAND_CONFIGS], ids=lambda c: c.__name__)
def test_every_config_field_has_a_docstring(cls):
    docs = field_docs(cls)
    assert [f.name for f in dataclasses.fields(cls)] == list(docs)
    assert all(docs.values())


def _action(parser, *path_and_flag):
    *path, flag = path_and_flag
    for name in path:
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        parser = sub.choices[name]
    return next(a for a in parser._actions if flag in a.option_strings)


def test_help_and_default_come_from_the_field():
    p = build_parser()
    lam = _action(p, "train", "--adv-norm")
    assert lam.help.startswith(field_docs(PPOConfig)["norm_adv_by"])
    assert lam.choices == ["minibatch", "env"] and lam.default is None
    ups = _action(p, "sweep", "--updates")
    assert ups.help.startswith(field_docs(SweepConfig)["train_updates"])
    assert ups.default == SweepConfig(rhos=(0.0,)).train_updates and ups.dest == "updates"
    backend = _action(p, "simulate", "--sim-backend")
    assert backend.default == EnvConfig().backend and backend.choices == ["builtin", "bluesky"]


def test_add_fields_types_flags_and_literals():
    @dataclasses.dataclass(frozen=True)
    class Cfg:
        n: int = 3
        """how many"""
        x: float | None = None
        """a number %"""
        on: bool = False
        """switch it on"""
        off: bool = True
        """switch it off"""
        mode: Literal["a", "b"] = "a"
        """the mode"""

    p = argparse.ArgumentParser()
    add_fields(p, Cfg, ["n", "x", "on", "off", "mode"])
    ns = p.parse_args(["--n", "4", "--x", "0.5", "--on", "--no-off", "--mode", "b"])
    assert (ns.n, ns.x, ns.on, ns.off, ns.mode) == (4, 0.5, True, False, "b")
    ns = p.parse_args([])
    assert (ns.n, ns.x, ns.on, ns.off, ns.mode) == (3, None, False, True, "a")
    text = p.format_help()
    assert "how many (default: 3)" in text and "a number %" in " ".join(text.split())
    with pytest.raises(SystemExit):
        p.parse_args(["--mode", "c"])
    add_alias(p, "--mode", "--old-mode")
    assert p.parse_args(["--old-mode", "b"]).mode == "b"
    assert "--old-mode" not in p.format_help()


def test_an_unset_default_is_told_by_the_docstrings_none_clause():
    @dataclasses.dataclass(frozen=True)
    class Cfg:
        a: int | None = None
        """first; None: all of them"""
        b: str | None = None
        """second (None: the checkpoint's)"""
        c: int | None = None
        """third; None: never"""
        d: int | None = None
        """fourth, None: not a closing clause"""

    p = argparse.ArgumentParser()
    add_fields(p, Cfg, ["a", "b", "c", "d"], c=dict(default_text="--other"))
    helps = {a.dest: a.help for a in p._actions if a.dest in "abcd"}
    assert helps == {
        "a": "first (default: all of them)",
        "b": "second (default: the checkpoint's)",
        "c": "third (default: --other)",
        "d": "fourth, None: not a closing clause",
    }


def _parsers(parser, name="quietsky"):
    yield name, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub_name, sub in action.choices.items():
                yield from _parsers(sub, f"{name} {sub_name}")


def test_no_help_text_says_none():
    """An unset default is told in words ("default: the checkpoint's"), never as None."""
    said = [name for name, p in _parsers(build_parser()) if "None" in p.format_help()]
    assert said == []


@pytest.mark.parametrize(
    "argv, dest, value",
    [
        (["simulate", "--backend", "bluesky"], "sim_backend", "bluesky"),
        (["simulate", "--sim-backend", "bluesky"], "sim_backend", "bluesky"),
        (["sweep", "--backend", "ray"], "executor", "ray"),
        (["reproduce", "--executor", "ray"], "executor", "ray"),
        (["sweep"], "executor", "local"),
        (["evaluate", "--policy", "random"], "sim_backend", "builtin"),
    ],
)
def test_backend_options_and_their_old_spelling(argv, dest, value):
    ns = build_parser().parse_args(argv)
    assert getattr(ns, dest) == value and not hasattr(ns, "backend")


def _train_ns(*argv):
    return build_parser().parse_args(["train", *argv])


def test_run_config_from_args_is_make_train_config_and_leaves_the_namespace():
    ns = _train_ns("--rho", "0.3", "--seed", "2", "--threads", "1", "--dcb", "5")
    before = copy.deepcopy(vars(ns))
    run = RunConfig.from_args(ns)
    assert vars(ns) == before  # the namespace is not mutated
    cfg = make_train_config(0.3, "fast", 2, "default", 1, dcb_headway_s=5.0)
    assert run.train_config == cfg
    assert run.budget == Budget(minutes=DEFAULT_MINUTES)
    assert str(run.out) == "runs/rho0.3-fast-seed2"
    assert (run.model.hidden, run.model.trunk) == (cfg.ppo.hidden, cfg.ppo.trunk)
    assert not run.ppo.anneal_lr
    run = RunConfig.from_args(_train_ns("--rho", "0", "--updates", "8", "--anneal-lr"))
    assert run.ppo.anneal_lr and run.train_config == make_train_config(0.0, anneal_lr=True)
    run = RunConfig.from_args(
        _train_ns("--rho", "0", "--imitate", "layer-by-route", "--imitate-updates", "5")
    )
    assert (run.ppo.imitate, run.ppo.imitate_updates, run.ppo.imitate_smoothing) == (
        "layer-by-route", 5, 0.1,
    )  # fmt: skip
    run = RunConfig.from_args(
        _train_ns("--rho", "0", "--imitate", "climb-avoid", "--imitate-updates", "2",
                  "--imitate-smoothing", "0.3")
    )  # fmt: skip
    assert run.train_config == make_train_config(
        0.0, imitate="climb-avoid", imitate_updates=2, imitate_smoothing=0.3
    )
    with pytest.raises(SystemExit):
        _train_ns("--rho", "0", "--imitate", "random", "--imitate-updates", "2")


def test_run_config_of_a_conditioned_run():
    run = RunConfig.from_args(_train_ns("--rho", "0.1:0.3", "--updates", "4"))
    assert run.env.rho_range == (0.1, 0.3) and run.env.rho_input and run.ppo.norm_adv_by == "env"
    assert run.model.own_features == 6 and run.model.rho_knots == run.ppo.rho_knots
    assert run.budget == Budget(updates=4) and run.rho_label == "0.1:0.3"
    assert str(run.out) == "runs/rho0.1-0.3-conditioned-fast-seed0"
    run = RunConfig.from_args(_train_ns("--rho", "0,0.2,0.2", "--energy-weight", "0.1"))
    assert run.env.rho_values == (0.0, 0.2, 0.2) and run.rho_label == "0,0.2,0.2"
    assert str(run.out) == "runs/rho0-0.2-conditioned-energy0.1-fast-seed0"


def test_run_config_checks_itself():
    from quietsky.errors import ConfigError

    run = RunConfig.from_args(_train_ns("--rho", "0.5", "--updates", "1"))
    with pytest.raises(ConfigError, match="snapshot_every"):
        dataclasses.replace(run, snapshot_every=3)
    with pytest.raises(ConfigError, match="model configuration"):
        dataclasses.replace(run, model=ModelConfig())
    with pytest.raises(ConfigError, match="scenario"):
        dataclasses.replace(run, scenario="lakeside")

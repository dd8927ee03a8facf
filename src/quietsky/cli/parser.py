"""The ``quietsky`` argument parser: every subcommand, its options and their types."""

from __future__ import annotations

import argparse

from quietsky import __version__
from quietsky.cli import args as A
from quietsky.cli import scenario
from quietsky.cli.parser_runs import add_run_commands, add_train_command
from quietsky.cli.parser_study import add_study_commands
from quietsky.cli.parser_tools import add_bench_commands, add_viz_commands


def build_parser() -> argparse.ArgumentParser:
    from quietsky.policies import BASELINES

    p = argparse.ArgumentParser(
        prog="quietsky",
        description="Quiet and safe UAM traffic management: simulate, train and evaluate "
        "altitude-control policies.",
    )
    p.add_argument("--version", action="version", version=f"quietsky {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    _scenario(sub)
    add_run_commands(sub, BASELINES)
    add_train_command(sub)
    add_study_commands(sub)
    add_viz_commands(sub)
    add_bench_commands(sub)
    _verbosity(p)
    _fill_help(p)
    return p


def _verbosity(parser: argparse.ArgumentParser) -> None:
    """``--quiet`` and ``--verbose`` on every command (through :mod:`quietsky.logs`)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                _verbosity(sub)
    if "func" not in parser._defaults:
        return
    have = {o for a in parser._actions for o in a.option_strings}
    if "--quiet" not in have:
        parser.add_argument("--quiet", action="store_true")
    if "--verbose" not in have:
        parser.add_argument(
            "--verbose",
            action="store_true",
            help="debug detail on stderr, third-party output (BlueSky's) included",
        )


#: help of options that many commands share, where a command gives none of its own
COMMON_HELP = {
    "scenario": "built-in name (south-austin, lakeside) or path to a scenario .toml "
    "(default: %(default)s)",
    "seed": "random seed: one seed gives one result (default: %(default)s)",
    "quiet": "results only: no progress bar, no notes (warnings and errors still show)",
    "greedy": "learned policies: the most likely valid command instead of a sample",
    "env_preset": "env preset: default, paper, rich, risk or rich-risk (default: %(default)s)",
    "episodes": "number of episodes (default: %(default)s)",
    "timing": "default: 4 s decisions with 4 x 1 s substeps; paper: one 4 s step "
    "(default: %(default)s)",
    "min_seconds": "timed seconds per configuration (default: %(default)s)",
    "num_envs": "episodes simulated side by side (default: %(default)s)",
    "grid_m": "receiver grid spacing, m (default: %(default)s)",
    "updates": "PPO updates (default: %(default)s)",
}


def _fill_help(parser: argparse.ArgumentParser) -> None:
    """Give every option without help text its common one (a test checks none is left)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                _fill_help(sub)
        elif action.option_strings:
            if action.help is None and action.dest in COMMON_HELP:
                action.help = COMMON_HELP[action.dest]
            shown = action.default not in (None, False, argparse.SUPPRESS)
            if shown and action.help and "default" not in action.help:
                action.help += " (default: %(default)s)"  # every default on show


def _scenario(sub) -> None:
    sc = sub.add_parser("scenario", help="inspect or check scenario files")
    scs = sc.add_subparsers(dest="scenario_command", required=True)
    show = scs.add_parser("show", help="summarise a built-in scenario or a scenario file")
    show.add_argument("scenario", help="built-in name (south-austin) or path to a .toml file")
    show.set_defaults(func=scenario.cmd_scenario_show)
    val = scs.add_parser("validate", help="check a scenario file and report the first problem")
    val.add_argument("path", help="path to a .toml scenario file")
    val.add_argument(
        "--strict",
        action="store_true",
        help="treat warnings (legal but suspicious input) as errors: exit 2 if there are any",
    )
    val.set_defaults(func=scenario.cmd_scenario_validate)
    new = scs.add_parser("new", help="write a commented template scenario to start from")
    new.add_argument("name", help="the scenario's name (letters, digits, '_' and '-')")
    new.add_argument("--out", help="file to write (default: NAME.toml in this directory)")
    new.add_argument("--force", action="store_true", help="overwrite an existing file")
    new.set_defaults(func=scenario.cmd_scenario_new)
    gen = scs.add_parser(
        "generate", help="write a synthetic city: population, vertiports, corridors, demand"
    )
    gen.add_argument("--vertiports", type=A.int_in(3, 500), default=10, help="(default 10)")
    gen.add_argument(
        "--traffic",
        type=A.float_in(0.0, 1000.0),
        default=1.0,
        help="flights per hour as a multiple of South Austin's 255 (default 1)",
    )
    gen.add_argument("--seed", type=A.seed, default=0)
    gen.add_argument("--name", help="the scenario's name (default city-n<N>-x<X>-s<S>)")
    gen.add_argument("--out", required=True, help="file to write")
    gen.add_argument("--force", action="store_true", help="overwrite an existing file")
    gen.set_defaults(func=scenario.cmd_scenario_generate)
    sch = scs.add_parser("schema", help="print the JSON Schema of scenario files (for editors)")
    sch.add_argument("--out", help="write it to this file instead of printing it")
    sch.set_defaults(func=scenario.cmd_scenario_schema)

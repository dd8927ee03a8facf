"""The ``quietsky`` argument parser: every subcommand, its options and their types."""

from __future__ import annotations

import argparse

from quietsky import __version__
from quietsky.cli import args as A
from quietsky.cli import run, scenario
from quietsky.cli.options import UPDATES, allow_change, dcb_options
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
    _runs(sub, BASELINES)
    _train(sub)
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


def _policy_run_args(p, episodes: int, num_envs: int) -> None:
    """Shared by simulate and evaluate (the same run, different defaults)."""
    p.add_argument(
        "--episodes",
        type=A.episodes,
        default=episodes,
        help=f"number of episodes (default: {episodes})",
    )
    p.add_argument("--seed", type=A.seed, default=0, help="run seed (default: 0)")
    p.add_argument(
        "--num-envs",
        type=A.num_envs,
        default=num_envs,
        help=f"episodes simulated side by side (default: {num_envs})",
    )
    p.add_argument(
        "--scenario",
        help="built-in name or path (default: the checkpoint's; south-austin for baselines)",
    )
    p.add_argument(
        "--rho",
        type=A.rho,
        help="rho of the reported return per aircraft (default: the checkpoint's, "
        "0.5 for baselines)",
    )
    p.add_argument(
        "--timing",
        choices=["default", "paper"],
        help="default: 4 s decisions with 4 x 1 s substeps; paper: one 4 s step "
        "(the reference timing); default: the checkpoint's (default for baselines)",
    )
    p.add_argument(
        "--greedy", action="store_true", help="learned policies: most likely valid command"
    )
    dcb_options(p)
    p.add_argument("--device", default="cpu", help="learned policies: torch device")
    A.add_threads(p)
    p.add_argument(
        "--out", help="directory for episodes.csv, zones.csv, summary.json, manifest.json"
    )
    p.add_argument("--quiet", action="store_true")
    p.add_argument(
        "--backend",
        choices=["builtin", "bluesky"],
        default="builtin",
        help="who flies the aircraft: the built-in simulator or BlueSky (quietsky[bluesky]; "
        "one process per env)",
    )


def _runs(sub, baselines) -> None:
    sim = sub.add_parser(
        "simulate", help="run episodes of a policy and summarise both metric protocols"
    )
    sim.add_argument(
        "--policy",
        default="always-climb",
        help=f"baseline ({', '.join(baselines)}; default always-climb), checkpoint path, "
        "pretrained:rho=R or plan:PLAN.json (quietsky plan)",
    )
    _policy_run_args(sim, episodes=8, num_envs=8)
    sim.set_defaults(func=run.cmd_simulate)
    pl = sub.add_parser(
        "plan", help="a static layer assignment with global information (MILP or greedy)"
    )
    pl.add_argument("--scenario", default="south-austin", help="built-in name or path")
    pl.add_argument(
        "--method", choices=["milp", "greedy"], default="milp", help="solver (default milp)"
    )
    pl.add_argument(
        "--headway",
        type=A.float_in(0.0, 3600.0),
        default=None,
        help="separation window at every node, s (default: 2 x the LOS distance at cruise "
        "speed, 9.7 s on South Austin)",
    )
    pl.add_argument(
        "--weights",
        choices=["ones", "ambient", "population"],
        default="ones",
        help="zone weights of the noise cost: 1 everywhere, 1 where the level exceeds the "
        "zone's ambient, or the people living in the zone (the scenario's population keys; "
        "generated cities have them) (default ones)",
    )
    pl.add_argument(
        "--time-limit",
        type=A.float_in(0.0, 86_400.0),
        default=60.0,
        help="MILP time limit, s (default 60; a plan stopped by it says so)",
    )
    pl.add_argument(
        "--energy-weight",
        type=A.float_in(0.0, 1e6, lo_open=False),
        default=0.0,
        help="weight of the climb energy (kWh) against the noise cost (default 0)",
    )
    dcb_options(pl, rolling=False)
    pl.add_argument("--out", required=True, help="plan file to write (JSON)")
    pl.set_defaults(func=run.cmd_plan)
    ev = sub.add_parser("evaluate", help="evaluate a checkpoint or a baseline over episodes")
    ev.add_argument(
        "--policy",
        required=True,
        help="checkpoint path (runs/NAME/best.pt), pretrained:rho=R or a baseline name",
    )
    _policy_run_args(ev, episodes=100, num_envs=8)
    ev.set_defaults(func=run.cmd_evaluate)


def _train(sub) -> None:
    tr = sub.add_parser("train", help="train a D2MAV-A policy with PPO for one rho")
    tr.add_argument(
        "--rho",
        type=A.rho_or_range,
        required=True,
        help="noise weight in [0, 1]: 0 separation only, 1 noise only; LO:HI trains one "
        "rho-conditioned policy, each env drawing its rho uniformly on [LO, HI] per episode; "
        "A,B,... one drawing it from the list (a value given twice is drawn twice as often)",
    )
    tr.add_argument("--preset", default="fast", help="PPO preset: fast (default) or paper")
    tr.add_argument(
        "--adv-norm",
        choices=("minibatch", "env"),
        default=None,
        help="normalise advantages per minibatch or per env and update (default: env for a "
        "rho-conditioned policy, each env having its own rho; else the preset's, minibatch)",
    )
    tr.add_argument(
        "--rho-knots",
        type=A.knot_list,
        default=None,
        help="a rho-conditioned policy's per-rho heads: increasing comma list of rho values, or "
        "none for one head (default: a list's own values, 5 even knots on a range)",
    )
    tr.add_argument(
        "--env-preset",
        default="default",
        help="env preset: default (corrected MDP), paper (the reference's), rich, risk, rich-risk",
    )
    tr.add_argument(
        "--energy-weight",
        type=A.float_in(0.0, 1.0, lo_open=False),
        default=0.0,
        help="weight of the energy reward term (default 0; rho + weight <= 1, the rest is "
        "separation; 0.05 with --energy-term per-climb)",
    )
    tr.add_argument(
        "--energy-term",
        choices=["power", "per-climb"],
        default="power",
        help="power: battery energy above level flight; per-climb: a fixed 0.05 per climb",
    )
    tr.add_argument("--scenario", default="south-austin")
    tr.add_argument("--seed", type=A.seed, default=0)
    g = tr.add_argument_group("budget (the first reached stops; default --minutes 5)")
    g.add_argument("--steps", type=A.int_in(1, 10**15), help="total env steps (4 s x envs)")
    g.add_argument(
        "--minutes",
        type=A.float_in(0.0, 525_600.0),
        help="training wall-clock minutes (at least one update always runs)",
    )
    g.add_argument("--updates", type=UPDATES, help="total PPO updates")
    tr.add_argument("--out", help="run directory (default runs/rho<R>-<preset>-seed<S>)")
    tr.add_argument(
        "--resume", action="store_true", help="continue the run in --out from its last checkpoint"
    )
    tr.add_argument(
        "--snapshot-every",
        type=UPDATES,
        metavar="K",
        help="keep best.pt as it stands every K updates in snapshots/ (a multiple of the "
        "preset's evaluation interval; for learning curves)",
    )
    allow_change(tr)
    tr.add_argument("--device", default="cpu", help="torch device (cpu, cuda, cuda:1, ...)")
    tr.add_argument(
        "--threads",
        type=A.int_in(1, 4096),
        help="torch threads of the optimisation (default: the preset's, 2; part of the run's "
        "configuration: one thread count gives one result)",
    )
    dcb_options(tr)
    tr.add_argument("--quiet", action="store_true")
    tr.set_defaults(func=run.cmd_train)

"""Argument types and checks shared by the subcommands.

Every numeric option is parsed by a bounded type, so a negative, astronomically large or
non-finite value is an argparse error naming the option (exit 2) before anything runs. The
output-path checks and progress bars (:mod:`quietsky.cli.outputs`) are re-exported here.
"""

from __future__ import annotations

import argparse
import math

from quietsky.cli.outputs import (  # noqa: F401 (re-exported: the commands use A.out_dir ...)
    CliError,
    existing_file,
    forget_outputs,
    out_dir,
    out_file,
    progress,
    remove_unused_outputs,
)
from quietsky.env.config import dcb_overrides
from quietsky.limits import MAX_EPISODES, MAX_NUM_ENVS, MAX_SEED


def int_in(lo: int, hi: int):
    """An argparse type: an integer in [lo, hi]."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"expected an integer in [{lo:,}, {hi:,}], got {v:,}")
        return v

    return parse


def float_in(lo: float, hi: float, lo_open: bool = True):
    """An argparse type: a finite number in (lo, hi] (or [lo, hi] with ``lo_open=False``)."""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        ok = math.isfinite(v) and (lo < v if lo_open else lo <= v) and v <= hi
        if not ok:
            left = "(" if lo_open else "["
            raise argparse.ArgumentTypeError(
                f"expected a finite number in {left}{lo:g}, {hi:g}], got {text!r}"
            )
        return v

    return parse


seed = int_in(0, MAX_SEED)
episodes = int_in(1, MAX_EPISODES)
num_envs = int_in(1, MAX_NUM_ENVS)
rho = float_in(0.0, 1.0, lo_open=False)


def rho_or_range(text: str) -> float | tuple[float, float] | list[float]:
    """An argparse type: one rho; ``LO:HI`` (a rho-conditioned policy's training range, a
    tuple); or ``A,B,...`` (the list a rho-conditioned policy draws from, a list: a value given
    twice is drawn twice as often)."""
    if "," in text:
        return list(rho_list(text))
    if ":" not in text:
        return rho(text)
    parts = text.split(":")
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"expected R or LO:HI, got {text!r}")
    lo, hi = rho(parts[0]), rho(parts[1])
    if not lo < hi:
        raise argparse.ArgumentTypeError(f"expected LO < HI in LO:HI, got {text!r}")
    return (lo, hi)


def rho_list(text: str) -> tuple[float, ...]:
    """An argparse type: a comma list of rho values in [0, 1], repeats kept (they weight a
    draw)."""
    items = [x.strip() for x in text.split(",")]
    if not all(items):
        raise argparse.ArgumentTypeError(f"expected a comma list of rho values, got {text!r}")
    return tuple(rho(x) for x in items)


def knot_list(text: str) -> tuple[float, ...]:
    """An argparse type: ``none`` (one head) or an increasing comma list of rho values."""
    if text.strip().lower() == "none":
        return ()
    knots = rho_list(text)
    if len(knots) < 2 or any(b <= a for a, b in zip(knots, knots[1:])):
        raise argparse.ArgumentTypeError(
            f"expected 'none' or two or more increasing rho values, got {text!r}"
        )
    return knots


def weight_list(text: str) -> tuple[float, ...]:
    """An argparse type: a comma list of weights in [0, 1] (duplicates dropped)."""
    parse = float_in(0.0, 1.0, lo_open=False)
    items = [x.strip() for x in text.split(",") if x.strip()]
    if not items:
        raise argparse.ArgumentTypeError(f"expected a comma list of weights, got {text!r}")
    return tuple(dict.fromkeys(parse(x) for x in items))


def dcb_node(text: str) -> tuple[str, float]:
    """An argparse type: ``NAME=SECONDS``, a DCB headway for one node or group of nodes."""
    name, sep, value = text.partition("=")
    if not sep or not name.strip():
        raise argparse.ArgumentTypeError(
            f"expected NAME=SECONDS (NAME: vertiports, crossings or a vertiport id), got {text!r}"
        )
    return name.strip(), float_in(0.0, 3600.0, lo_open=False)(value)


def dcb_env(args) -> dict:
    """The EnvConfig DCB fields the command line gives (``--dcb``, ``--dcb-node``,
    ``--dcb-replan``); empty when it gives none (the policy's own env decides)."""
    get = lambda name: getattr(args, name, None)  # noqa: E731
    return dcb_overrides(get("dcb"), get("dcb_node"), get("dcb_replan"))


def dcb_text(env) -> str:
    """`` · DCB ...`` for a run header, empty without DCB."""
    if not env.sim.dcb:
        return ""
    nodes = "".join(f", {n} {h:g} s" for n, h in env.dcb_nodes)
    rolling = f", re-planned every {env.dcb_replan_s:g} s" if env.dcb_replan_s else ""
    return f" · DCB headway {env.dcb_headway_s:g} s{nodes}{rolling}"


def threads(text: str):
    from quietsky.agent.threads import parse_threads

    try:
        return parse_threads(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e).removeprefix("--threads must be ")) from None


def add_threads(p) -> None:
    p.add_argument(
        "--threads",
        type=threads,
        default=None,
        metavar="N|auto",
        help="learned policies: torch threads for inference (default auto: one thread unless a "
        "forward pass is large; see quietsky bench eval)",
    )

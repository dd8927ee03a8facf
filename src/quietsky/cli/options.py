"""Options and argument types that several ``quietsky`` commands share."""

from __future__ import annotations

import argparse

from quietsky.cli import args as A
from quietsky.cli.fields import add_fields
from quietsky.env.config import EnvConfig

UPDATES = A.int_in(1, 10**9)

WORKERS = A.int_in(1, 1024)

MIN_SECONDS = A.float_in(0.0, 3600.0)

GRID_M = A.float_in(0.0, 1e6)


def int_list(text: str) -> tuple[int, ...]:
    try:
        values = tuple(int(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated integers, got {text!r}"
        ) from None
    if not values or any(not 1 <= n <= 4096 for n in values):
        raise argparse.ArgumentTypeError(f"expected values in [1, 4096], got {text!r}")
    return values


def scale_levels(text: str) -> tuple[tuple[float, int], ...]:
    """``TRAFFIC:VERTIPORTS,...`` (``bench scale --levels``)."""
    out = []
    for item in text.split(","):
        t, _, v = item.strip().partition(":")
        try:
            traffic, vertiports = float(t), int(v)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected TRAFFIC:VERTIPORTS pairs such as 1:10,10:50, got {item!r}"
            ) from None
        if not (0.0 < traffic <= 1000.0 and 2 <= vertiports <= 500):
            raise argparse.ArgumentTypeError(
                f"{item!r}: traffic must be in (0, 1000] and vertiports in [2, 500]"
            )
        out.append((traffic, vertiports))
    return tuple(out)


def dcb_options(p, rolling: bool = True) -> None:
    """``--dcb``, ``--dcb-node`` and (``rolling``) ``--dcb-replan``: the env's DCB fields
    (:func:`quietsky.cli.args.dcb_env`); not given, the policy's own env decides."""
    flags = {"dcb_headway_s": "--dcb", "dcb_nodes": "--dcb-node"}
    overrides = {
        "dcb_headway_s": dict(
            type=A.float_in(0.0, 3600.0, lo_open=False),
            default=None,
            metavar="HEADWAY_S",
            default_text="off",
        ),
        "dcb_nodes": dict(
            type=A.dcb_node,
            action="append",
            default=None,
            metavar="NAME=S",
            more="; repeatable",
            default_text="--dcb everywhere",
        ),
    }
    if rolling:
        flags["dcb_replan_s"] = "--dcb-replan"
        overrides["dcb_replan_s"] = dict(
            type=A.float_in(0.0, 86_400.0),
            default=None,
            metavar="S",
            default_text="0",
        )
    add_fields(p, EnvConfig, flags, **overrides)


def allow_change(p) -> None:
    p.add_argument(
        "--allow-scenario-change",
        action="store_true",
        help="resume although the scenario file changed since the run started",
    )

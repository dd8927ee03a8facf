"""Options and argument types that several ``quietsky`` commands share."""

from __future__ import annotations

import argparse

from quietsky.cli import args as A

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
    p.add_argument(
        "--dcb",
        type=A.float_in(0.0, 3600.0, lo_open=False),
        default=None,
        metavar="HEADWAY_S",
        help="ground-delay demand-capacity balancing before the episode: minimum headway in "
        "seconds between planned passages at every node (vertiports and link crossings; "
        "default: off)",
    )
    p.add_argument(
        "--dcb-node",
        type=A.dcb_node,
        action="append",
        metavar="NAME=S",
        help="DCB headway of some nodes instead: NAME is vertiports, crossings or a vertiport "
        "id; repeatable (default: --dcb everywhere)",
    )
    if not rolling:
        return
    p.add_argument(
        "--dcb-replan",
        type=A.float_in(0.0, 86_400.0),
        default=None,
        metavar="S",
        help="rolling DCB: every S seconds, re-plan the flights not yet created around where "
        "the traffic is (default: the static plan only)",
    )


def allow_change(p) -> None:
    p.add_argument(
        "--allow-scenario-change",
        action="store_true",
        help="resume although the scenario file changed since the run started",
    )

"""Argument types and checks shared by the subcommands.

Every numeric option is parsed by a bounded type, so a negative, astronomically large or
non-finite value is an argparse error naming the option (exit 2) before anything runs, and
every output path is checked (creatable, writable, not a file where a directory is meant)
before any work starts, so no run finishes its episodes only to fail on writing them.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import sys
from pathlib import Path

from quietsky.errors import QuietskyError
from quietsky.limits import MAX_EPISODES, MAX_NUM_ENVS, MAX_SEED


class CliError(QuietskyError):
    """A user-facing error of the command line: printed as ``error: ...`` with exit status 2."""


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
    out = {}
    if getattr(args, "dcb", None) is not None:
        out["dcb_headway_s"] = float(args.dcb)
    if getattr(args, "dcb_node", None):
        out["dcb_nodes"] = tuple(args.dcb_node)
    if getattr(args, "dcb_replan", None):
        out["dcb_replan_s"] = float(args.dcb_replan)
    return out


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


# -- output paths ---------------------------------------------------------------------------------


#: directories this process created for its outputs (the top-most new one of each)
_created: list[Path] = []


def out_dir(path: str | os.PathLike, option: str = "--out") -> Path:
    """A directory results will be written to: created now (with its parents) and checked
    writable, so a bad ``--out`` fails before the work, not after it. Directories created
    here that the command leaves empty are removed again if it fails
    (:func:`remove_unused_outputs`)."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise CliError(f"{option} {p}: exists and is not a directory")
    new = [q for q in (p, *p.parents) if not q.exists()]
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise CliError(f"{option} {p}: cannot create the directory ({e.strerror})") from None
    if new:
        _created.append(new[-1])
    _writable(p, option)
    return p


def forget_outputs() -> None:
    """Start a command: the directories earlier commands of this process created stay."""
    _created.clear()


def remove_unused_outputs() -> None:
    """After a failed command: remove the output directories it created that hold nothing but
    released lock files (so a refused run leaves nothing behind); anything else stays."""
    while _created:
        top = _created.pop()
        if not top.is_dir():
            continue
        for d, dirs, files in os.walk(top, topdown=False):
            if any(f != ".lock" for f in files) or any((Path(d) / x).exists() for x in dirs):
                continue
            lock = Path(d) / ".lock"
            with contextlib.suppress(OSError):
                if lock.exists() and lock.stat().st_size == 0:
                    lock.unlink()
                Path(d).rmdir()


def out_file(path: str | os.PathLike, option: str = "--out") -> Path:
    """A file to be written: its directory is created and checked writable, and the path is
    not a directory."""
    p = Path(path)
    if p.is_dir():
        raise CliError(f"{option} {p}: is a directory; give a file name")
    out_dir(p.parent if str(p.parent) else ".", option)
    if p.exists() and not os.access(p, os.W_OK):
        raise CliError(f"{option} {p}: the file exists and is not writable")
    return p


def _writable(p: Path, option: str) -> None:
    probe = p / f".quietsky-write-test-{os.getpid()}"
    try:
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as e:
        raise CliError(f"{option} {p}: the directory is not writable ({e.strerror})") from None


def existing_file(path: str | os.PathLike, option: str) -> Path:
    p = Path(path)
    if not p.is_file():
        raise CliError(f"{option} {p}: no such file")
    return p


def progress(total: int, unit: str, desc: str, quiet: bool):
    """A progress bar on stderr (none with ``--quiet``); ``bar.update(1, what)`` after each
    step names the step just done."""
    from tqdm import tqdm

    return _Bar(tqdm(total=total, unit=unit, desc=desc, disable=quiet, file=sys.stderr))


class _Bar:
    def __init__(self, bar) -> None:
        self.bar = bar

    def update(self, n: int = 1, what: str = "") -> None:
        if what:
            self.bar.set_postfix_str(what, refresh=False)
        self.bar.update(n)

    def close(self) -> None:
        self.bar.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

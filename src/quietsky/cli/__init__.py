"""``quietsky`` command line: thin shells over the library.

One error path (:func:`main`): every user error (a :class:`~quietsky.errors.QuietskyError`,
which every error a user can cause derives from, or an argparse error) is one line ``error:
...`` on stderr and exit status 2; Ctrl-C is exit 130 and SIGTERM exit 143, both after the
same clean-up (worker processes stopped, locks released); only bugs show a traceback.

Modules: ``parser`` (every subcommand's options and types; ``parser_runs``, ``parser_study``,
``parser_tools`` hold the groups'), ``fields`` (options generated from the config dataclasses'
fields, help text from their docstrings), ``args`` (bounded types), ``outputs`` (output path
checks, progress bars), ``tables`` (printed tables), and one module per group of commands:
``run`` (simulate, evaluate, plan), ``train`` (train, from a
:class:`quietsky.commands.train.RunConfig`), ``study`` (sweep, curve, plot, pretrained),
``reproduce``, ``viz`` (replay, noise-map, export, validate-sim), ``bench`` (``bench_scale``:
bench scale), ``scenario``.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence

from quietsky.cli.args import CliError, forget_outputs, remove_unused_outputs
from quietsky.errors import QuietskyError
from quietsky.logs import configure, level_of

__all__ = ["CliError", "main"]


def main(argv: Sequence[str] | None = None) -> int:
    from quietsky.cli.parser import build_parser
    from quietsky.procs import Terminated, terminate_on_sigterm

    args = build_parser().parse_args(argv)
    configure(level_of(getattr(args, "quiet", False), getattr(args, "verbose", False)))
    terminate_on_sigterm()
    forget_outputs()  # only this command's directories are removed if it fails
    try:
        return args.func(args)
    except QuietskyError as e:
        remove_unused_outputs()
        print(f"error: {_one_line(e)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        remove_unused_outputs()
        print("interrupted", file=sys.stderr)
        return 130
    except Terminated:
        remove_unused_outputs()
        print("terminated", file=sys.stderr)
        return 143
    except BrokenPipeError:  # e.g. piped into head: stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


def _one_line(e: BaseException) -> str:
    text = str(e)
    if isinstance(e, KeyError) and len(e.args) == 1 and isinstance(e.args[0], str):
        text = e.args[0]  # KeyError's str() quotes its message
    line = " ".join(text.split())
    if len(line) > MAX_MESSAGE:  # a huge offending value must not flood the terminal
        line = f"{line[: MAX_MESSAGE - 40]} … ({len(line):,} characters in all)"
    return line


MAX_MESSAGE = 2000

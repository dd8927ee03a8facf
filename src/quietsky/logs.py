"""The ``quietsky`` log: what the CLI says besides its results, at one verbosity for all commands.

Commands print their results (tables, file lists) on stdout; everything else goes through the
``quietsky`` logger to stderr: warnings always, progress and notes unless ``--quiet``, debug
detail (third-party output among it) with ``--verbose``. Libraries that write to stdout on their
own (BlueSky prints its start-up and directory chatter) run inside :func:`captured`, which turns
their output and warnings into debug records, so stdout carries only quietsky's results.
"""

from __future__ import annotations

import contextlib
import io
import logging
import sys
import warnings
from collections.abc import Iterator

LOG = logging.getLogger("quietsky")

QUIET, NORMAL, VERBOSE = logging.WARNING, logging.INFO, logging.DEBUG


def level_of(quiet: bool = False, verbose: bool = False) -> int:
    """``--quiet``: warnings and errors; ``--verbose``: debug; otherwise progress and notes."""
    return VERBOSE if verbose else QUIET if quiet else NORMAL


def configure(level: int = NORMAL, stream=None) -> None:
    """One stderr handler on the ``quietsky`` logger (replacing an earlier one), at ``level``."""
    for h in list(LOG.handlers):
        if getattr(h, "_quietsky", False):
            LOG.removeHandler(h)
    handler = logging.StreamHandler(stream if stream is not None else sys.stderr)
    handler._quietsky = True  # type: ignore[attr-defined]
    fmt = "%(levelname)s %(name)s: %(message)s" if level <= VERBOSE else "%(message)s"
    handler.setFormatter(_Formatter(fmt))
    LOG.addHandler(handler)
    LOG.setLevel(level)
    LOG.propagate = False


class _Formatter(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        text = super().format(record)
        if record.levelno >= logging.WARNING and LOG.level > VERBOSE:
            text = f"{record.levelname.lower()}: {text}"
        return text


def quiet() -> bool:
    """True when progress output should stay off (``--quiet``)."""
    return not LOG.isEnabledFor(NORMAL)


@contextlib.contextmanager
def captured(source: str) -> Iterator[None]:
    """Run a block whose library writes to stdout/stderr or warns: its output becomes debug
    records of the ``quietsky`` log, one per line, prefixed with ``source``."""
    out, err = io.StringIO(), io.StringIO()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                yield
        finally:
            for line in (out.getvalue() + err.getvalue()).splitlines():
                if line.strip():
                    LOG.debug("%s: %s", source, line.rstrip())
            for w in caught:
                LOG.debug("%s: %s: %s", source, w.category.__name__, w.message)

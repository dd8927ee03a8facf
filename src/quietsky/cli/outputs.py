"""Output paths and progress bars of the subcommands.

Every output path is checked (creatable, writable, not a file where a directory is meant)
before any work starts, so no run finishes its episodes only to fail on writing them; the
directories a failed command created for nothing are removed again.
"""

from __future__ import annotations

import contextlib
import os
import sys
from pathlib import Path

from quietsky.errors import QuietskyError


class CliError(QuietskyError):
    """A user-facing error of the command line: printed as ``error: ...`` with exit status 2."""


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

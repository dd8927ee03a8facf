"""Exclusive locks on run directories (train, sweep, reproduce) and on sweep cells.

Two runs writing into one directory corrupt each other silently (a ``config.json`` saying
rho = 1 beside weights trained for rho = 0). :class:`DirLock` holds an advisory ``flock`` on
``DIR/.lock`` for as long as the run lives and writes its holder (pid, host, command, start
time) into the file, so a second run fails at once with a message naming the holder. The
kernel drops an ``flock`` when its process dies, however it dies, so a lock left by a killed
run is simply taken over (and reported as stale). Where ``flock`` is not supported (some
network file systems) the lock falls back to the holder record: a record of a process that
no longer runs on this host is stale and taken over; one of a live process, or of another
host, is respected.

Locks are re-entrant within a process (reproduce locks its directory, then runs a sweep in
it), and the lock file's descriptor is not inherited by child processes.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import socket
import sys
import time
from pathlib import Path

from quietsky.errors import LockError

LOCK_NAME = ".lock"
_held: dict[str, list] = {}  # resolved lock path -> [fd or None, depth]


def _holder_record() -> dict:
    return {
        "pid": os.getpid(),
        "host": socket.gethostname(),
        "command": " ".join(os.path.basename(a) if i == 0 else a for i, a in enumerate(sys.argv)),
        "started": time.strftime("%Y-%m-%d %H:%M:%S"),
    }


def describe(record: dict | None) -> str:
    """The holder named by a lock's ``record``, for messages: ``pid P on HOST (command, started
    T)``, or ``another process`` without a record."""
    if not record:
        return "another process"
    return (
        f"pid {record.get('pid')} on {record.get('host')} "
        f"({record.get('command') or '?'}, started {record.get('started') or '?'})"
    )


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _read(fd: int) -> dict | None:
    try:
        os.lseek(fd, 0, os.SEEK_SET)
        data = os.read(fd, 65536)
        rec = json.loads(data.decode()) if data.strip() else None
        return rec if isinstance(rec, dict) else None
    except (OSError, ValueError):
        return None


def _write(fd: int, record: dict | None) -> None:
    os.ftruncate(fd, 0)
    os.lseek(fd, 0, os.SEEK_SET)
    if record:
        os.write(fd, (json.dumps(record) + "\n").encode())


class DirLock:
    """``with DirLock(path, "sweep"):`` holds ``path/.lock`` exclusively; see the module doc.

    ``stale`` is the record of a dead holder whose lock this one took over (else None).
    """

    def __init__(self, directory: str | os.PathLike, what: str = "run") -> None:
        self.directory = Path(directory)
        self.what = what
        self.path = self.directory / LOCK_NAME
        self.stale: dict | None = None

    def __enter__(self) -> DirLock:
        self.acquire()
        return self

    def __exit__(self, *exc) -> None:
        self.release()

    def acquire(self) -> None:
        self.directory.mkdir(parents=True, exist_ok=True)
        key = str(self.path.resolve())
        if key in _held:
            _held[key][1] += 1
            return
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            record = self._lock(fd)
        except BaseException:
            os.close(fd)
            raise
        if record and record.get("pid") != os.getpid():
            self.stale = record
        _write(fd, _holder_record())
        _held[key] = [fd, 1]

    def _lock(self, fd: int) -> dict | None:
        import fcntl

        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise LockError(self._busy(_read(fd))) from None
        except OSError as e:
            if e.errno not in (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS, errno.EINVAL):
                raise
            record = _read(fd)  # no flock here: trust a live holder's record
            if record and (
                record.get("host") != socket.gethostname() or _pid_alive(int(record["pid"]))
            ):
                raise LockError(self._busy(record)) from None
            return record
        return _read(fd)

    def _busy(self, record: dict | None) -> str:
        return (
            f"{self.directory} is in use by {describe(record)}: another {self.what} is "
            f"writing there; wait for it to finish or stop it, or choose another directory "
            f"(lock file {self.path})"
        )

    def release(self) -> None:
        key = str(self.path.resolve())
        entry = _held.get(key)
        if entry is None:
            return
        entry[1] -= 1
        if entry[1] > 0:
            return
        del _held[key]
        fd = entry[0]
        with contextlib.suppress(OSError):
            _write(fd, None)
        os.close(fd)  # drops the flock

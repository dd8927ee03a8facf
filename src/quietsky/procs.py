"""Worker processes that die with their driver, and pools that clean up after themselves.

A killed driver must not leave its workers training and writing into the run directory (they
did: re-parented to PID 1, still writing, then idling forever). Every worker process calls
:func:`worker_init`: on Linux the kernel sends it SIGKILL when its parent dies
(``PR_SET_PDEATHSIG``), and on every platform a watchdog thread exits it within half a second
of noticing it was re-parented. Workers ignore SIGINT, so a Ctrl-C reaches the driver alone,
which then stops them (:func:`process_pool`). The CLI turns SIGTERM into the same orderly stop
(:func:`terminate_on_sigterm`).
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

_PR_SET_PDEATHSIG = 1


class Terminated(BaseException):
    """The process received SIGTERM (raised in the main thread, like KeyboardInterrupt)."""


def die_with_parent(parent: int | None = None, poll_s: float = 0.5) -> None:
    """Make this process exit when its parent process (``parent``: the pid the parent passed
    down; default: the current parent) dies, however the parent died. A worker that starts
    after its parent already died (a start-up of seconds is a real window) exits at once."""
    parent = parent if parent is not None else os.getppid()
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent:  # the parent died before the death signal was armed
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(poll_s)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="quietsky-parent-watch", daemon=True).start()


def worker_init(parent: int | None = None) -> None:
    """Initializer of every quietsky worker process (``parent``: the driver's pid)."""
    die_with_parent(parent)
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextlib.contextmanager
def process_pool(workers: int) -> Iterator[ProcessPoolExecutor]:
    """A spawn-context pool of :func:`worker_init` workers; on any exit from the block other
    than normal completion (an error, Ctrl-C, SIGTERM) the workers are killed at once."""
    # a killed worker leaves the pool's semaphores to the resource tracker, which would warn
    os.environ.setdefault("PYTHONWARNINGS", "ignore::UserWarning:multiprocessing.resource_tracker")
    pool = ProcessPoolExecutor(
        max_workers=workers,
        mp_context=get_context("spawn"),
        initializer=worker_init,
        initargs=(os.getpid(),),
    )
    try:
        yield pool
    except BaseException:
        kill_pool(pool)
        raise
    pool.shutdown(wait=True)


def kill_pool(pool: ProcessPoolExecutor) -> None:
    """Stop a pool now: cancel what has not started, SIGKILL the workers (also one that was
    being started when the interruption came), reap them."""
    import multiprocessing

    procs = list(getattr(pool, "_processes", {}).values())  # no public API for the workers
    procs += [p for p in multiprocessing.active_children() if p not in procs]
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        with contextlib.suppress(Exception):
            p.kill()
    for p in procs:
        with contextlib.suppress(Exception):
            p.join(5)


def terminate_on_sigterm() -> None:
    """In the main thread: SIGTERM raises :class:`Terminated`, so ``finally`` blocks and pool
    clean-up run as they do for Ctrl-C."""

    def handler(signum, frame):
        raise Terminated()

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, handler)

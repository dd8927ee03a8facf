"""Where a sweep's cells run: a local process pool or Ray tasks.

Both backends run the same cell function and never outlive their driver: local workers die
with it (SIGKILL included, :mod:`quietsky.procs`) and are killed when it is interrupted; Ray
tasks are cancelled (``force=True``) when the driver is interrupted or fails, and Ray ends a
dead driver's tasks itself.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Sequence
from concurrent.futures import as_completed
from pathlib import Path

from quietsky.experiments.sweep.cells import Cell
from quietsky.experiments.sweep.config import SweepConfig, SweepError
from quietsky.procs import process_pool

BACKENDS = ("local", "ray")
RAY_MISSING = (
    "--executor ray needs Ray: pip install 'quietsky[ray]' (or pip install ray), or use "
    "--executor local"
)

CellFn = Callable[..., dict]


def workers_for(requested: int | None, n_cells: int) -> int:
    """Worker processes for ``n_cells`` cells: ``requested`` (default: the CPU count), at
    most one per cell, at least one."""
    cpus = os.cpu_count() or 1
    return max(1, min(requested or cpus, n_cells))


def run_local(
    fn: CellFn,
    cells: Sequence[Cell],
    cfg: SweepConfig,
    out: Path,
    workers: int | None,
    on_done: Callable[[dict], None] | None,
    **kw,
) -> None:
    """Run ``fn(cell, cfg, out, threads, **kw)`` for every cell; ``threads`` is each worker's
    share of the cores (so cells never oversubscribe them)."""
    n = workers_for(workers, len(cells))
    threads = max(1, (os.cpu_count() or 1) // n)
    if n == 1:
        for c in cells:
            res = fn(c, cfg, str(out), threads, **kw)
            if on_done:
                on_done(res)
        return
    with process_pool(n) as pool:
        futures = [pool.submit(fn, c, cfg, str(out), threads, **kw) for c in cells]
        for f in as_completed(futures):
            res = f.result()
            if on_done:
                on_done(res)


def run_ray(
    fn: CellFn,
    cells: Sequence[Cell],
    cfg: SweepConfig,
    out: Path,
    address: str | None,
    on_done: Callable[[dict], None] | None,
    **kw,
) -> None:
    """Run ``fn(cell, cfg, out, 1, **kw)`` for every cell as Ray tasks (one CPU each) on the
    cluster at ``address`` (None: a local one); ``on_done`` as each finishes."""
    try:
        import ray
    except ImportError:
        raise SweepError(RAY_MISSING) from None
    started = False
    if not ray.is_initialized():
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
        started = True
    pending: list = []
    try:
        task = ray.remote(num_cpus=1)(fn)
        pending = [task.remote(c, cfg, str(out), 1, **kw) for c in cells]
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            res = ray.get(ready[0])
            if on_done:
                on_done(res)
    except BaseException:
        for ref in pending:  # interrupted or failed: stop every cell still running
            with contextlib.suppress(Exception):  # already finished or gone
                ray.cancel(ref, force=True)
        raise
    finally:
        if started:
            ray.shutdown()

"""Torch intra-op threads for learned-policy inference, chosen on purpose.

Why: a policy step is a forward pass over the airborne aircraft (tens to a few thousand rows)
between numpy env steps. With torch's default (one thread per core) every parallel region of a
small pass waits for all its threads; when another process holds a core that wait is a
scheduler time slice, and inference ran 1.7-4.4x slower than single-threaded (``quietsky bench
eval --load 1``, README), 14x in a user's report.

The ``auto`` rule, applied to each forward pass: one thread unless the pass costs at least
:data:`AUTO_MIN_MACS` multiply-adds, and then at most the threads the caller allows (this
process's share of the cores, so a sweep with several cells per machine never
oversubscribes). Thread counts can change the last bits of a forward pass, so the choice
depends only on the batch, never on the machine's load: one configuration gives one result on
one machine.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager

from quietsky.errors import ConfigError

#: Multiply-adds per forward pass from which ``auto`` uses more than one thread. Measured on a
#: 2-core Xeon (``quietsky bench eval``, both presets, 1-32 envs, README): a second thread
#: gained at most 1.75x on an idle machine (the paper model at 8 envs, ~200 M multiply-adds a
#: pass) and lost 1.7-4.4x with one other busy process. The threshold (~1,400 aircraft of the
#: paper model, ~21,000 of the fast one per pass) leaves nearly every measured case
#: single-threaded.
AUTO_MIN_MACS = 1e9
THREADS_AUTO = "auto"


def parse_threads(text: str | int) -> int | None:
    """``"auto"`` -> None, ``"N"`` -> N >= 1; anything else raises ValueError."""
    if isinstance(text, int) and not isinstance(text, bool):
        n = text
    elif str(text).strip().lower() == THREADS_AUTO:
        return None
    else:
        try:
            n = int(str(text).strip())
        except ValueError:
            raise ConfigError(
                f"--threads must be 'auto' or an integer >= 1, got {text!r}"
            ) from None
    if n < 1 or n > 4096:
        raise ConfigError(f"--threads must be 'auto' or an integer in [1, 4096], got {text!r}")
    return n


def macs_per_row(hidden: int, trunk: int, num_intruders: int, own: int = 5, intr: int = 3) -> int:
    """Multiply-adds of one aircraft's D2MAV-A forward pass (:mod:`quietsky.agent.model`)."""
    k, h, t = num_intruders, hidden, trunk
    encoders = own * h + k * intr * h
    attention = h * h + 2 * k * h + h * h  # query, scores, context, W_a
    return encoders + attention + 2 * h * t + t * t + 4 * t


def cores(processes: int = 1) -> int:
    """This process's share of the CPUs it may run on."""
    try:
        n = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        n = os.cpu_count() or 1
    return max(1, n // max(1, processes))


def auto_threads(rows: float, row_macs: float, limit: int | None = None) -> int:
    """Threads for a forward pass of ``rows`` rows of ``row_macs`` multiply-adds each, at most
    ``limit`` (default: every core this process may use)."""
    if rows * row_macs < AUTO_MIN_MACS:
        return 1
    return max(1, limit if limit is not None else cores())


@contextmanager
def torch_threads(n: int | None = None) -> Iterator[None]:
    """Run the block with ``n`` torch intra-op threads (None: leave the count to the block,
    e.g. an ``auto`` policy), then restore the count it had before."""
    import torch

    before = torch.get_num_threads()
    if n is not None and n != before:
        torch.set_num_threads(n)
    try:
        yield
    finally:
        if torch.get_num_threads() != before:
            torch.set_num_threads(before)

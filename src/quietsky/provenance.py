"""What produced a result: the run manifest (``manifest.json``) and the machine line that every
benchmark and report prints.

One module so that every output names the same facts the same way: the quietsky version and git
revision, the command, the time, Python, numpy and numba versions (numba: whether the compiled
kernels could run; results are the same either way), the platform, the scenario and its content
hash, and the configuration.
"""

from __future__ import annotations

import dataclasses
import os
import platform
import subprocess
import sys
import time
from importlib import metadata
from pathlib import Path

import numpy as np

import quietsky


def git_revision() -> str | None:
    """The checkout's commit, or None outside a git checkout (an installed wheel)."""
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5
        )
    except (OSError, subprocess.SubprocessError):
        return None
    if out.returncode != 0:
        return None
    return out.stdout.strip() or None


def numba_version() -> str | None:
    """numba's version without importing it (None when it is not installed)."""
    try:
        return metadata.version("numba")
    except metadata.PackageNotFoundError:
        return None


def machine() -> str:
    """One line: CPU model, cores, Python, numpy and numba versions."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    nb = numba_version()
    return (
        f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, numpy {np.__version__}"
        + (f", numba {nb}" if nb else ", no numba")
    )


def manifest(scenario, config: dict) -> dict:
    """The ``manifest.json`` of a run on ``scenario`` with configuration ``config``."""
    return {
        "quietsky_version": quietsky.__version__,
        "git_revision": git_revision(),
        "command": sys.argv,
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": numba_version(),
        "platform": platform.platform(),
        "scenario": {
            "name": scenario.name,
            "source": scenario.source,
            "sha256": scenario.content_hash(),
        },
        "config": plain(config),
    }


def plain(obj):
    """Dataclasses, dicts and sequences as JSON-ready dicts and lists."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {k: plain(v) for k, v in dataclasses.asdict(obj).items()}
    if isinstance(obj, dict):
        return {k: plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [plain(v) for v in obj]
    return obj

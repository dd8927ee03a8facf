"""Run-directory locks: a second run is refused naming the holder; stale locks are taken over
(issue 11)."""

import json
import os
import subprocess
import sys
import time

import pytest

from quietsky.errors import LockError
from quietsky.lock import LOCK_NAME, DirLock
from tests.builders import quietsky_cmd, train_args


def test_lock_is_exclusive_across_processes_and_reentrant_within_one(tmp_path):
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import time; from quietsky.lock import DirLock; "
            f"DirLock({str(tmp_path)!r}, 'run').acquire(); print('held', flush=True); "
            "time.sleep(60)",
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        record = json.loads((tmp_path / LOCK_NAME).read_text())
        assert record["pid"] == holder.pid and record["host"]
        with pytest.raises(LockError, match=rf"in use by pid {holder.pid} on \S+ \(.*started"):
            DirLock(tmp_path, "training run").acquire()
    finally:
        holder.kill()
        holder.wait()
    with DirLock(tmp_path, "run") as a:  # the dead holder's lock is stale: taken over
        assert a.stale["pid"] == holder.pid
        with DirLock(tmp_path, "run") as b:  # re-entrant in one process
            assert b.stale is None
        assert json.loads((tmp_path / LOCK_NAME).read_text())["pid"] == os.getpid()
    assert (tmp_path / LOCK_NAME).read_text() == ""  # released: no holder recorded


@pytest.mark.slow
def test_two_trainings_into_one_directory(crossing_scenario, tmp_path, run_cli):
    out = tmp_path / "S"
    first = subprocess.Popen(
        [*quietsky_cmd(), *train_args(crossing_scenario, out, updates=40, rho=0)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.time() + 120
        while True:  # until the first run holds the directory
            lock = out / LOCK_NAME
            if lock.exists() and lock.read_text().strip() and (out / "config.json").exists():
                break
            assert first.poll() is None and time.time() < deadline
            time.sleep(0.05)
        p = run_cli(
            *train_args(crossing_scenario, out, updates=7, rho=1), via="script", timeout=120
        )
        assert p.returncode == 2, p.stderr
        assert f"in use by pid {first.pid}" in p.stderr and "another training run" in p.stderr
    finally:
        first.kill()
        first.wait()
    config = json.loads((out / "config.json").read_text())
    assert config["env"]["rho"] == 0  # the refused run wrote nothing

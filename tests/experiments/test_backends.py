"""Sweep workers never outlive their driver, and interrupted sweeps store the right results.

The driver alone is killed (SIGTERM, Ctrl-C's SIGINT, SIGKILL), its workers must be gone
within seconds, and after the re-runs ``results.csv`` equals an uninterrupted sweep's byte for
byte (issue 11).
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.builders import quietsky_cmd


def _children(pid: int) -> set[int]:
    kids = set()
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            status = (d / "status").read_text()
        except OSError:
            continue
        for line in status.splitlines():
            if line.startswith("PPid:") and int(line.split()[1]) == pid:
                kids.add(int(d.name))
    return kids


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    return "State:\tZ" not in state  # a zombie has exited


def _sweep_args(scenario, out) -> list[str]:
    return [
        *quietsky_cmd(),
        "sweep",
        "--scenario",
        str(scenario),
        "--rho",
        "0,1",
        "--seeds",
        "1",
        "--updates",
        "12",
        "--episodes",
        "2",
        "--workers",
        "2",
        "--out",
        str(out),
        "--quiet",
    ]


@pytest.fixture(scope="module")
def uninterrupted(crossing_scenario, tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "straight"
    p = subprocess.run(
        _sweep_args(crossing_scenario, out), capture_output=True, text=True, timeout=600
    )
    assert p.returncode == 0, p.stderr
    return out


#: how the driver reports each signal: exit status and the last line of its stderr
KILLS = {
    "SIGTERM": (143, ["terminated"]),
    "SIGINT": (130, ["interrupted"]),
    "SIGKILL": (-signal.SIGKILL, None),
}


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs /proc (Linux)")
@pytest.mark.slow
@pytest.mark.parametrize("sig", list(KILLS))
def test_killed_driver_leaves_no_workers_and_the_rerun_stores_the_same_results(
    crossing_scenario, uninterrupted, tmp_path, sig
):
    """Each signal kills its own sweep (in a fresh directory) while both workers train; no
    worker outlives the driver, and the re-run stores what an uninterrupted sweep stored."""
    out = tmp_path / "killed"
    args = _sweep_args(crossing_scenario, out)
    err = tmp_path / "stderr.txt"
    # a background job (CI under nohup or `&`) starts with SIGINT ignored, and a child inherits
    # that: give the driver the default disposition, so that SIGINT is Ctrl-C as in a terminal
    proc = subprocess.Popen(
        args,
        stdout=subprocess.DEVNULL,
        stderr=err.open("w"),
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.time() + 180
    workers: set[int] = set()
    # kill while the workers are training: a training log exists and two workers run
    while not (list(out.glob("cells/*/progress.csv")) and len(workers) >= 2):
        if proc.poll() is not None:
            tail = err.read_text().strip().splitlines()[-3:]
            done = sorted(d.parent.name for d in out.glob("cells/*/done.json"))
            pytest.fail(
                f"the sweep finished before it could be killed ({sig}): rc {proc.returncode}, "
                f"finished cells {done}, stderr {tail}"
            )
        assert time.time() < deadline, "the workers never started"
        workers = {k for k in _children(proc.pid) if "spawn_main" in _cmdline(k)}
        time.sleep(0.05)
    os.kill(proc.pid, getattr(signal, sig))  # the driver only, never its process group
    rc = proc.wait(timeout=60)
    gone_by = time.time() + 10
    while any(_alive(w) for w in workers) and time.time() < gone_by:
        time.sleep(0.1)
    left = [w for w in workers if _alive(w)]
    assert not left, f"workers {left} outlived the driver killed by {sig}"
    want_rc, want_line = KILLS[sig]
    assert rc == want_rc, (sig, rc, err.read_text()[-500:])
    if want_line is not None:
        assert err.read_text().strip().splitlines()[-1:] == want_line
    done = [d.parent for d in out.glob("cells/*/done.json")] + [out / "baselines"]
    stamps = {f: f.stat().st_mtime_ns for d in done for f in d.rglob("*") if f.is_file()}
    p = subprocess.run(args, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    assert stamps == {f: f.stat().st_mtime_ns for f in stamps}  # finished cells untouched
    assert len(list(out.glob("cells/*/done.json"))) == 2
    a = (uninterrupted / "results.csv").read_bytes()
    b = (out / "results.csv").read_bytes()
    assert a == b, "an interrupted sweep stored other results than an uninterrupted one"
    assert (uninterrupted / "zones.csv.gz").read_bytes() == (out / "zones.csv.gz").read_bytes()


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


@pytest.mark.slow
def test_a_second_sweep_into_a_running_ones_directory_is_refused(crossing_scenario, tmp_path):
    from quietsky.errors import LockError
    from quietsky.experiments.sweep import SweepConfig, run_sweep
    from quietsky.lock import DirLock

    out = tmp_path / "sw"
    cfg = SweepConfig(
        rhos=(0.0,),
        seeds=1,
        scenario=str(crossing_scenario),
        train_updates=1,
        eval_episodes=1,
        baselines=("hold-lowest",),
    )
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import time; from quietsky.lock import DirLock; "
            f"lock = DirLock({str(out)!r}, 'sweep'); lock.acquire(); print('held', flush=True); "
            "time.sleep(60)",
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(LockError, match=rf"in use by pid {holder.pid} on .*another sweep"):
            run_sweep(cfg, out, workers=1)
    finally:
        holder.kill()
        holder.wait()
    # the holder died: its lock is stale and taken over
    lock = DirLock(out, "sweep")
    with lock:
        assert lock.stale is not None and lock.stale["pid"] == holder.pid
    run_sweep(cfg, out, workers=1)
    assert (out / "results.csv").exists()

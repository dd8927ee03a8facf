"""The maintainers' tools under tools/ that read a policy's episodes."""

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_paper_conflicts_lists_each_event_with_each_terms_lead_time():
    p = subprocess.run(
        [sys.executable, str(ROOT / "tools/paper_conflicts.py"), "hold-lowest"],
        capture_output=True, text=True, timeout=300, check=True,
    )  # fmt: skip
    head, *rows = p.stdout.strip().splitlines()
    m = re.search(r"(\d+) paper and (\d+) clean LOS events in episode 0; (\d+) pairs", head)
    assert m and int(m[1]) == 34 and int(m[3]) > 0  # hold-lowest: the sweeps' 34 paper LOS
    events = [r for r in rows[1:] if r.strip()]
    assert len(events) == int(m[3])
    for r in events:  # each term counted the pair some seconds before, or not at all
        assert len(re.findall(r"\d+ s before, +\d+ m|not counted", r)) == 2, r

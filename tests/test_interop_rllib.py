"""The RLlib recipe (examples/rllib_ppo.py); skipped only where the `[rllib]` extra is not
installed. RLlib pins its own Gymnasium, so it lives in its own environment
(constraints-rllib.txt)."""

import math
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LINE = re.compile(
    r"^iteration (\d+): (\d+) env steps, policy loss (\S+) vf loss (\S+) entropy (\S+), "
    r"mean episode return (\S+)$"
)


def test_rllib_ppo_recipe_trains():
    pytest.importorskip("ray.rllib")
    res = subprocess.run(
        [
            sys.executable,
            str(ROOT / "examples" / "rllib_ppo.py"),
            "--iterations",
            "2",
            "--frames",
            "128",
            "--masked-actions",
            "error",  # the env raises if the module ever samples a masked command
        ],
        capture_output=True,
        text=True,
        timeout=600,
        env={**os.environ, "PYTHONHASHSEED": "0"},
    )
    assert res.returncode == 0, res.stderr[-4000:]
    rows = [LINE.match(x) for x in res.stdout.splitlines() if x.startswith("iteration ")]
    assert len(rows) == 2 and all(rows), res.stdout
    for k, m in enumerate(rows, start=1):
        assert int(m[1]) == k and int(m[2]) == 128
        losses = [float(m[i]) for i in (3, 4, 5)]
        assert all(math.isfinite(x) for x in losses), m[0]
        assert losses[1] >= 0 and losses[2] >= 0  # vf loss, entropy
    # 256 env steps cover lakeside's first episode (about 230): a finite team return
    assert math.isfinite(float(rows[1][6])), rows[1][0]

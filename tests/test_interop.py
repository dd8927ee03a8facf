"""Recipes with other toolchains; skipped only where the extra is not installed."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_torchrl_ppo_recipe_trains():
    pytest.importorskip("torchrl")
    res = subprocess.run(
        [
            sys.executable,
            str(ROOT / "examples" / "torchrl_ppo.py"),
            "--updates",
            "2",
            "--frames",
            "64",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert res.returncode == 0, res.stderr
    lines = [x for x in res.stdout.splitlines() if x.startswith("update ")]
    assert len(lines) == 2 and all("loss objective" in x and "critic" in x for x in lines)


def test_supersuit_black_death_on_the_flat_fixed_roster():
    ss = pytest.importorskip("supersuit")
    from quietsky.env import parallel_env
    from quietsky.env.wrappers import FixedRoster, FlatObservation

    env = ss.black_death_v3(FlatObservation(FixedRoster(parallel_env(scenario="lakeside"))))
    obs, _ = env.reset(seed=0)
    for _ in range(30):
        obs, *_ = env.step({a: env.action_space(a).sample() for a in env.agents})
    assert len(obs) == len(env.possible_agents)

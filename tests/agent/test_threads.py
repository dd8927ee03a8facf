"""Inference threads: the auto rule, explicit counts, and callers' counts restored (issue 10)."""

import numpy as np
import pytest
import torch

from quietsky.agent.policy import LearnedPolicy
from quietsky.agent.ppo import make_train_config, new_model
from quietsky.agent.threads import (
    AUTO_MIN_MACS,
    auto_threads,
    macs_per_row,
    parse_threads,
    torch_threads,
)
from quietsky.env.vector import VectorEnv
from quietsky.experiments.train import evaluate_model


@pytest.fixture(autouse=True)
def keep_threads():
    n = torch.get_num_threads()
    yield
    torch.set_num_threads(n)


def test_parse_threads():
    assert parse_threads("auto") is None and parse_threads("AUTO") is None
    assert parse_threads("3") == 3 and parse_threads(2) == 2
    for bad in ("0", "-1", "x", "1.5", "100000"):
        with pytest.raises(ValueError, match="'auto' or an integer"):
            parse_threads(bad)


def test_macs_per_row_counts_the_model():
    # fast preset: 64-unit encoders, 128-unit trunk, 16 intruders
    encoders = 5 * 64 + 16 * 3 * 64
    attention = 64 * 64 + 2 * 16 * 64 + 64 * 64
    trunk = 2 * 64 * 128 + 128 * 128 + 4 * 128
    assert macs_per_row(64, 128, 16) == encoders + attention + trunk == 46_912


def test_auto_rule_small_batches_single_threaded():
    row = macs_per_row(256, 512, 50)
    assert auto_threads(60, row) == 1  # a paper-preset evaluation on 2 envs
    assert auto_threads(32 * 46, macs_per_row(64, 128, 16), limit=2) == 1  # fast, 32 envs
    big = int(AUTO_MIN_MACS / row) + 1
    assert auto_threads(big, row, limit=3) == 3  # large passes: the caller's share
    assert auto_threads(big, row, limit=1) == 1  # a sweep cell's share of one core


def test_policy_sets_the_threads_it_was_given(crossing_scenario):
    cfg = make_train_config(0.5, "fast", 0, threads=1, scenario=str(crossing_scenario))
    env = VectorEnv(cfg.env, 2)
    obs, _ = env.reset()
    for _ in range(30):  # until someone is airborne
        if obs.active.any():
            break
        obs, *_ = env.step(np.ones((2, env.max_aircraft), dtype=np.int64))
    assert obs.active.any()
    model = new_model(cfg, "cpu")
    for threads, want in ((None, 1), (1, 1), (2, 2)):
        torch.set_num_threads(3)
        policy = LearnedPolicy(model, threads=threads)
        policy.reset(np.ones(2, dtype=bool), [1, 2])
        policy.act(obs)
        assert torch.get_num_threads() == want, threads


def test_trainer_evaluation_restores_the_trainer_threads(crossing_scenario):
    cfg = make_train_config(0.5, "fast", 0, threads=1, scenario=str(crossing_scenario))
    model = new_model(cfg, "cpu")
    torch.set_num_threads(2)
    ev = evaluate_model(model, cfg, episodes=1, greedy=True, seed=5)
    assert torch.get_num_threads() == 2
    assert np.isfinite(ev["return_per_aircraft"])


def test_torch_threads_context():
    torch.set_num_threads(2)
    with torch_threads(1):
        assert torch.get_num_threads() == 1
    assert torch.get_num_threads() == 2
    with torch_threads():
        torch.set_num_threads(1)
    assert torch.get_num_threads() == 2

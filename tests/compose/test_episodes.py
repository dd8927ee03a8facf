"""The episode loop of the composition root (quietsky.compose.episodes)."""

import json

import pytest

from quietsky.compose import episode_seeds, resolve_policy, run_episodes


@pytest.mark.slow
def test_episode_results_do_not_depend_on_num_envs(sa_net):
    a = run_episodes(sa_net, resolve_policy("random", sa_net), 3, seed=11, num_envs=1)
    b = run_episodes(sa_net, resolve_policy("random", sa_net), 3, seed=11, num_envs=2)
    assert [r.seed for r in a] == episode_seeds(11, 3)
    for ra, rb in zip(a, b):
        assert json.dumps(ra.scalars) == json.dumps(rb.scalars)
    assert a[0].scalars != a[1].scalars


def test_invalid_arguments(sa_net):
    p = resolve_policy("always-climb", sa_net)
    with pytest.raises(ValueError, match="episodes"):
        run_episodes(sa_net, p, 0)
    with pytest.raises(ValueError, match="num_envs"):
        run_episodes(sa_net, p, 1, num_envs=0)

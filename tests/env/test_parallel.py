"""The PettingZoo adapter: API and seed tests, and agreement with the batched runner."""

import json

import numpy as np
import pettingzoo
import pytest
from pettingzoo.test import parallel_api_test, parallel_seed_test

from quietsky.compose import resolve_policy, run_episodes
from quietsky.env import parallel_env
from quietsky.env.parallel import agent_space_seed


@pytest.fixture(scope="module", params=["south-austin", "crossing"])
def scenario(request):
    """South Austin and a hand-built scenario whose aircraft take off over 3 minutes."""
    if request.param == "south-austin":
        return "south-austin"
    return str(request.getfixturevalue("crossing_scenario"))


def test_parallel_api_test_full_episode(scenario):
    parallel_api_test(parallel_env(rho=0.4, scenario=scenario), num_cycles=2000)


def test_parallel_seed_test(scenario):
    print(f"pettingzoo {pettingzoo.__version__}")
    parallel_seed_test(lambda: parallel_env(rho=0.4, scenario=scenario), num_cycles=200)


def test_agents_that_appear_later_have_seeded_spaces(scenario):
    """Every possible agent's spaces are seeded from the reset seed and its index."""
    a, b, c = (parallel_env(scenario=scenario) for _ in range(3))
    a.reset(seed=7)
    b.reset(seed=7)
    c.reset(seed=8)
    late = [x for x in a.possible_agents if x not in a.agents]
    assert late, "the scenario must have aircraft that take off after reset"
    for agent in late:
        draws = [[env.action_space(agent).sample() for _ in range(16)] for env in (a, b, c)]
        assert draws[0] == draws[1], agent
        oa = a.observation_space(agent).sample()
        ob = b.observation_space(agent).sample()
        assert all(np.array_equal(oa[k], ob[k]) for k in oa), agent
    assert any(
        [a.action_space(x).sample() for _ in range(16)]
        != [c.action_space(x).sample() for _ in range(16)]
        for x in late
    )
    # a second reset with the same seed starts the same streams again
    first = a.action_space(late[-1]).sample()
    a.reset(seed=7)
    b.reset(seed=7)
    assert a.action_space(late[-1]).sample() == b.action_space(late[-1]).sample()
    assert first in (0, 1, 2)
    assert agent_space_seed(7, 0, 0) != agent_space_seed(7, 1, 0) != agent_space_seed(7, 1, 1)
    with pytest.raises(ValueError, match="non-negative integer"):
        a.reset(seed=-1)


def test_always_climb_through_pettingzoo_equals_simulate(sa_net):
    env = parallel_env()
    obs, infos = env.reset(seed=0)
    assert env.agents == [
        "PAABC0",
        "PAAHP1",
        "PSAHL4",
        "PSAWL6",
        "PPPHP8",
        "PMKBC11",
        "PBCHL13",
        "PHPAA15",
        "PPPAA16",
        "PWLAA17",
        "PHLSA18",
        "PWLSA20",
        "PBCSA21",
        "PHPPP22",
        "PHLBC25",
    ]
    seen = set(env.agents)
    while env.agents:
        obs, rew, term, trunc, info = env.step({a: 2 for a in env.agents})
        seen |= set(env.agents)
        for a, o in obs.items():
            assert env.observation_space(a).contains(o), a
    assert seen == set(env.possible_agents)
    (rec,) = run_episodes(sa_net, resolve_policy("always-climb", sa_net), 1, seed=0)
    ref = {k: v for k, v in rec.scalars.items() if k in env.last_episode["scalars"]}
    assert json.dumps(env.last_episode["scalars"]) == json.dumps(ref)


def test_unknown_agent_action():
    env = parallel_env()
    env.reset()
    with pytest.raises(ValueError, match="not an active agent"):
        env.step({"PXXXX0": 1})
    with pytest.raises(KeyError, match="unknown agent"):
        env.action_space("nobody")
    assert env.action_space("PAABC0") is env.action_space("PAABC0")
    assert np.array_equal(env.observation_space("PAABC0")["action_mask"].sample() * 0, np.zeros(3))


def test_names_follow_the_scenario(scenario):
    from quietsky.env import ENV_ID, make

    pz = parallel_env(scenario=scenario)
    name = "south-austin" if scenario == "south-austin" else "test"
    assert pz.metadata["name"] == f"quietsky_{name}_v2"
    env = make(ENV_ID, scenario=scenario)
    assert ENV_ID == "quietsky/Network-v2" and env.net.scenario.name == name

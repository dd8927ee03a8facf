import numpy as np
import pytest
from pettingzoo.test import parallel_api_test, parallel_seed_test

from quietsky.env import parallel_env
from quietsky.env.wrappers import INFO_KEYS, FixedRoster, FlatObservation


def lakeside():
    return parallel_env(scenario="lakeside")


@pytest.mark.parametrize("wrap", [FixedRoster, lambda e: FlatObservation(FixedRoster(e))])
@pytest.mark.slow
def test_wrappers_pass_pettingzoos_api_and_seed_tests(wrap):
    parallel_api_test(wrap(lakeside()), num_cycles=300)
    parallel_seed_test(lambda: wrap(lakeside()))


def test_fixed_roster_keeps_every_agent_until_the_end():
    env = FixedRoster(lakeside())
    obs, infos = env.reset(seed=0)
    everyone = set(env.possible_agents)
    assert set(obs) == everyone and set(infos) == everyone
    keys = set(next(iter(infos.values())))
    assert keys == {"active", "arrived", *INFO_KEYS}
    arrived = set()
    steps = 0
    while env.agents:
        assert set(env.agents) == everyone
        acts = {a: 2 for a in env.agents}  # climb, for absent aircraft too (ignored)
        obs, rew, term, trunc, infos = env.step(acts)
        steps += 1
        assert set(obs) == everyone
        for a in everyone:
            assert set(infos[a]) == keys
            if not infos[a]["active"]:
                assert (obs[a]["active"][0] == 0 and rew[a] == 0.0) or infos[a]["arrived"]
                assert (obs[a]["own"] == 0).all()
                assert obs[a]["action_mask"].tolist() == [0, 1, 0]
            if infos[a]["arrived"]:
                arrived.add(a)
        over = not env.agents
        assert all(v == over for v in term.values()) and not any(trunc.values())
    assert arrived == everyone
    assert env.last_episode["scalars"]["aircraft_done"] == len(everyone)
    assert steps > 10


def test_flat_observation_is_the_dict_flattened():
    env = FlatObservation(FixedRoster(lakeside()))
    obs, _ = env.reset(seed=1)
    a = env.possible_agents[0]
    space = env.observation_space(a)
    assert space.dtype == np.float32 and space.shape == (5 + 16 * 3 + 16 + 3 + 1,)
    for _ in range(40):
        obs, *_ = env.step({x: 1 for x in env.agents})
    flying = [x for x in env.agents if obs[x][env.slices["active"]][0] == 1]
    assert flying
    row = obs[flying[0]]
    assert space.contains(row)
    assert row[env.slices["action_mask"]][1] == 1  # hold is always valid
    assert 0 < row[env.slices["own"]][0] <= 1  # altitude feature of an airborne aircraft

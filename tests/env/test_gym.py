import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import quietsky  # noqa: F401  (registers the ids)
from quietsky.env.gym import GymEnv, GymVectorEnv
from quietsky.registry import ALIASES, REGISTRY


def test_ids_are_registered_with_gymnasium():
    for env_id in list(REGISTRY) + list(ALIASES):
        spec = gymnasium.spec(env_id)
        assert spec.entry_point == "quietsky.env.gym:GymEnv"
        assert spec.vector_entry_point == "quietsky.env.gym:GymVectorEnv"


def test_make_passes_gymnasiums_env_checker():
    env = gymnasium.make("quietsky/Network-v2", scenario="lakeside")
    assert isinstance(env.unwrapped, GymEnv)
    check_env(env.unwrapped, skip_render_check=True)


def test_single_env_episode_team_reward_and_end():
    env = gymnasium.make("quietsky/Network-v2", scenario="lakeside")
    obs, _ = env.reset(seed=3)
    slots = env.unwrapped.env.max_aircraft
    assert obs["own"].shape == (slots, 5) and obs["active"].shape == (slots,)
    total, steps = 0.0, 0
    while True:
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        assert r == pytest.approx(float(info["agent_rewards"].sum()))
        # not airborne and not just arrived (an arrival keeps its final observation)
        idle = (obs["active"] == 0) & ~info["acted"]
        assert (obs["own"][idle] == 0).all() and (obs["intruder_mask"][idle] == 0).all()
        assert (obs["action_mask"][obs["active"] == 0] == [0, 1, 0]).all()
        total += r
        steps += 1
        if term or trunc:
            break
    assert term and not trunc
    assert info["episode"]["scalars"]["aircraft_done"] == env.unwrapped.env.net.num_aircraft
    assert total < 0


def test_make_vec_is_a_gymnasium_vector_env_with_same_step_autoreset():
    venv = gymnasium.make_vec("quietsky/Network-v2", num_envs=3, scenario="lakeside")
    assert isinstance(venv, GymVectorEnv) and isinstance(venv, gymnasium.vector.VectorEnv)
    assert venv.metadata["autoreset_mode"] == gymnasium.vector.AutoresetMode.SAME_STEP
    obs, _ = venv.reset(seed=0)
    assert venv.observation_space.contains(obs)
    ended = False
    for _ in range(2000):
        obs, r, term, trunc, info = venv.step(venv.action_space.sample())
        assert r.shape == (3,) and term.shape == (3,) and trunc.shape == (3,)
        np.testing.assert_allclose(r, info["agent_rewards"].sum(axis=1))
        if term.any():
            ended = True
            e = int(np.flatnonzero(term)[0])
            final = info["final_obs"][e]
            assert final is not None and info["final_info"][e]["env"] == e
            assert venv.single_observation_space.contains(final)
            assert final["active"].sum() == 0  # every aircraft arrived
            assert info["episode_index"][e] == 3  # the env's new episode (0-2 were the first)
            break
    assert ended


def test_vector_env_is_deterministic_for_a_seed():
    def run():
        venv = gymnasium.make_vec("quietsky/Network-v2", num_envs=2, scenario="lakeside")
        venv.reset(seed=11)
        out = []
        for _ in range(50):
            _, r, _, _, _ = venv.step(venv.action_space.sample())
            out.append(r)
        return np.array(out)

    np.testing.assert_array_equal(run(), run())


def test_old_id_still_resolves_with_a_warning():
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        env = gymnasium.make("quietsky/SouthAustin-v0")
    assert env.unwrapped.env.net.scenario.name == "south-austin"
    assert any("out of date" in str(x.message) for x in w)


def test_module_prefix_form_imports_quietsky():
    env = gymnasium.make("quietsky:quietsky/Network-v2", scenario="lakeside")
    assert env.unwrapped.env.net.scenario.name == "lakeside"

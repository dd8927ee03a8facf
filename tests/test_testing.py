"""The shipped batched-env checker (quietsky.testing) passes good envs and catches broken ones."""

import numpy as np
import pytest

from quietsky.env import ENV_PRESETS, make
from quietsky.testing import EnvCheckError, check_vector_env


@pytest.mark.parametrize("preset", ["default", "paper", "rich-risk"])
def test_the_envs_pass(preset):
    res = check_vector_env(lambda: make(num_envs=2, preset=preset), steps=700)
    assert res.steps == 700 and res.aircraft_steps > 20_000 and res.episodes >= 2


def test_a_generated_city_passes(city):
    res = check_vector_env(lambda: make(scenario=str(city), num_envs=2), steps=200)
    assert res.aircraft_steps > 0


class _Broken:
    """A South Austin env with one defect switched on."""

    def __init__(self, defect):
        self.env, self.defect = make(num_envs=1), defect
        self.num_envs, self.max_aircraft = self.env.num_envs, self.env.max_aircraft

    def reset(self, seed=None):
        return self.env.reset(seed=seed)

    def step(self, actions):
        obs, rew, term, trunc, info = self.env.step(np.clip(actions, 0, 2))
        if self.defect == "range" and obs.active.any():
            obs.own[obs.active] = 1.5
        if self.defect == "inactive-reward":
            rew = rew + np.float32(0.1) * ~info["acted"]
        if self.defect == "leak":
            rew = (rew + 1e-3 * (actions.sum() % 7) * info["acted"]).astype(np.float32)
        return obs, rew, term, trunc, info


@pytest.mark.parametrize(
    "defect, match",
    [
        ("range", "own outside"),
        ("inactive-reward", "did not act has a non-zero reward"),
        ("leak", "depend on the values given to inactive slots"),
    ],
)
def test_broken_envs_are_caught(defect, match):
    with pytest.raises(EnvCheckError, match=match):
        check_vector_env(lambda: _Broken(defect), steps=60)


def test_the_presets_named_exist():
    assert {"default", "paper", "rich-risk"} <= set(ENV_PRESETS)

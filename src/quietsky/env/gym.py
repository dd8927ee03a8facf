"""Gymnasium views of the batched env: ``gymnasium.make`` and ``gymnasium.make_vec``.

Both are a **fixed roster**: every aircraft slot of the scenario is always in the arrays, with
``active`` telling which are airborne (the others observe zeros, except an aircraft that
arrived in this step, which keeps its final observation; only hold is valid for them).
Observations are a ``Dict`` of per-slot arrays:

* ``own`` ``[A, F]``, ``intruders`` ``[A, K, G]`` (float32 in [0, 1]);
* ``intruder_mask`` ``[A, K]``, ``action_mask`` ``[A, 3]``, ``active`` ``[A]`` (int8 0/1);

with ``A`` the aircraft slots, ``F`` / ``G`` the feature counts of the config's feature set and
``K`` its intruder rows. The action is ``MultiDiscrete([3] * A)`` (0 descend, 1 hold, 2 climb;
ignored for inactive slots). The **reward** is the team's: the sum over aircraft of their
rewards this step (``infos["agent_rewards"]`` keeps the ``[A]`` per-aircraft values, with
``infos["acted"]``, ``infos["reward_noise"]``, ``infos["reward_separation"]``). An episode
terminates when every aircraft has arrived and is truncated at the time limit.

* :class:`GymVectorEnv` (``make_vec``): a ``gymnasium.vector.VectorEnv`` over
  :class:`~quietsky.env.vector.VectorEnv`, same-step autoreset (``metadata["autoreset_mode"]``),
  the ended episodes' last observations in ``infos["final_obs"]`` and their metrics in
  ``infos["final_info"]`` (object arrays, ``None`` for envs that did not end), as Gymnasium's
  same-step convention has it.
* :class:`GymEnv` (``make``): one env, a ``gymnasium.Env`` with the same spaces without the
  batch axis; ``info["episode"]`` holds the finished episode's metrics.

Keyword arguments of ``make`` / ``make_vec`` are :class:`~quietsky.env.vector.EnvConfig` fields
(and ``preset``), as for :func:`quietsky.env.make`.
"""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from quietsky.env.observation import feature_counts
from quietsky.env.vector import ENV_PRESETS, EnvConfig, VectorEnv


def roster_space(config: EnvConfig, slots: int) -> spaces.Dict:
    """The observation space of one env's fixed roster of ``slots`` aircraft."""
    f, g = feature_counts(config.obs_features, config.rho_input)
    k = config.num_intruders
    return spaces.Dict(
        {
            "own": spaces.Box(0.0, 1.0, (slots, f), np.float32),
            "intruders": spaces.Box(0.0, 1.0, (slots, k, g), np.float32),
            "intruder_mask": spaces.MultiBinary((slots, k)),
            "action_mask": spaces.MultiBinary((slots, 3)),
            "active": spaces.MultiBinary(slots),
        }
    )


def roster_obs(obs) -> dict:
    """The batched :class:`~quietsky.env.observation.Observation` as the roster ``Dict``
    (arrays keep the env axis)."""
    return {
        "own": obs.own,
        "intruders": obs.intr,
        "intruder_mask": obs.intr_mask.astype(np.int8),
        "action_mask": obs.action_mask.astype(np.int8),
        "active": obs.active.astype(np.int8),
    }


def _config(preset: str, kwargs: dict) -> EnvConfig:
    if preset not in ENV_PRESETS:
        raise gymnasium.error.Error(
            f"unknown preset {preset!r}; expected one of {', '.join(ENV_PRESETS)}"
        )
    return ENV_PRESETS[preset].with_(**kwargs)


def _env_flags(infos: dict, num_envs: int) -> tuple[np.ndarray, np.ndarray, list]:
    """(terminated, truncated, metrics) per env from the episodes that ended this step."""
    terminated = np.zeros(num_envs, dtype=bool)
    truncated = np.zeros(num_envs, dtype=bool)
    ended = [None] * num_envs
    for ep in infos["episodes"]:
        e = ep["env"]
        cut = bool(ep["scalars"]["truncated"])
        truncated[e], terminated[e] = cut, not cut
        ended[e] = ep
    return terminated, truncated, ended


def _agent_infos(rew, infos, e=slice(None)) -> dict:
    return {
        "agent_rewards": rew[e],
        "acted": infos["acted"][e],
        "reward_noise": infos["reward_noise"][e],
        "reward_separation": infos["reward_separation"][e],
        "reward_energy": infos["reward_energy"][e],
    }


class GymVectorEnv(gymnasium.vector.VectorEnv):
    """``gymnasium.make_vec("quietsky/SouthAustin-v2", num_envs=8)`` (module doc)."""

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(self, num_envs: int = 1, preset: str = "default", **kwargs) -> None:
        self.env = VectorEnv(_config(preset, kwargs), num_envs)
        self.num_envs = num_envs
        slots = self.env.max_aircraft
        self.single_observation_space = roster_space(self.env.config, slots)
        self.single_action_space = spaces.MultiDiscrete(np.full(slots, 3))
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self.action_space.seed(seed)
            self.observation_space.seed(seed)
        obs, info = self.env.reset(seed)
        return roster_obs(obs), info

    def step(self, actions):
        obs, rew, _, _, infos = self.env.step(np.asarray(actions, dtype=np.int64))
        terminated, truncated, ended = _env_flags(infos, self.num_envs)
        info = {**_agent_infos(rew, infos), "episode_index": infos["episode_index"]}
        if infos["episodes"]:
            final = roster_obs(infos["final_observation"])
            info["final_obs"] = np.array(
                [
                    None if ep is None else {k: v[e] for k, v in final.items()}
                    for e, ep in enumerate(ended)
                ],
                dtype=object,
            )
            info["final_info"] = np.array(ended, dtype=object)
        return roster_obs(obs), rew.sum(axis=1), terminated, truncated, info

    def close(self, **kwargs) -> None:
        self.env.close()


class GymEnv(gymnasium.Env):
    """``gymnasium.make("quietsky/SouthAustin-v2")``: one env, fixed roster (module doc)."""

    metadata = {"render_modes": []}

    def __init__(self, preset: str = "default", **kwargs) -> None:
        self.env = VectorEnv(_config(preset, kwargs), 1, autoreset=False)
        slots = self.env.max_aircraft
        self.observation_space = roster_space(self.env.config, slots)
        self.action_space = spaces.MultiDiscrete(np.full(slots, 3))

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self.action_space.seed(seed)
            self.observation_space.seed(seed)
        obs, info = self.env.reset(seed)
        return self._one(obs), {"episode_index": int(info["episode_index"][0])}

    def step(self, action):
        a = np.asarray(action, dtype=np.int64).reshape(1, -1)
        obs, rew, _, _, infos = self.env.step(a)
        terminated, truncated, ended = _env_flags(infos, 1)
        info = _agent_infos(rew, infos, 0)
        if ended[0] is not None:
            info["episode"] = ended[0]
        return self._one(obs), float(rew[0].sum()), bool(terminated[0]), bool(truncated[0]), info

    def close(self) -> None:
        self.env.close()

    @staticmethod
    def _one(obs) -> dict:
        return {k: v[0] for k, v in roster_obs(obs).items()}

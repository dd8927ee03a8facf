"""Interop wrappers for the PettingZoo env: a fixed roster and flat (Box) observations.

Libraries built around a fixed set of agents (TorchRL's ``PettingZooWrapper``, RLlib's
``ParallelPettingZooEnv``, SuperSuit's ``black_death_v3``) assume every possible agent is
present from ``reset`` on and that observations are arrays. quietsky's aircraft take off and
land during an episode and observe a ``Dict``. Two wrappers bridge that:

* :class:`FixedRoster`: every possible agent is in ``agents`` from ``reset`` until the episode
  ends. An aircraft not airborne (not departed yet, held, arrived) observes zeros with
  ``active = 0`` and a hold-only ``action_mask`` (``[0, 1, 0]``); its actions are ignored and
  its reward is 0. ``terminations`` / ``truncations`` are False for everyone until the episode
  ends, then all True together (``truncations`` if the time limit cut it). ``infos`` has the
  same keys for every agent at every step, ``reset`` included (libraries build their specs
  from the first one): ``active``, ``arrived`` (this step), ``reward_noise``,
  ``reward_separation``, ``reward_energy``, ``n_same``; the finished episode's metrics are
  :attr:`FixedRoster.last_episode`.
* :class:`FlatObservation`: each agent's observation space is the Gymnasium flattening of the
  ``Dict`` (a ``Box``, float32, keys in sorted order), with :attr:`FlatObservation.slices`
  naming each key's columns (``action_mask`` for action masking).

``FlatObservation(FixedRoster(parallel_env()))`` is the composition the recipes in the README
use; spaces of both are seeded from the reset seed like the base env's.
"""

from __future__ import annotations

from typing import cast

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from quietsky.env.parallel import agent_space_seed

HOLD_ONLY = np.array([0, 1, 0], dtype=np.int8)
INFO_KEYS = ("reward_noise", "reward_separation", "reward_energy", "n_same")


class _SeededSpaces:
    """A wrapper's observation spaces, made on first use and seeded from the last reset seed
    like the base env's (:func:`~quietsky.env.parallel.agent_space_seed`)."""

    def __init__(self, possible_agents: list[str]) -> None:
        self._index = {a: k for k, a in enumerate(possible_agents)}
        self._spaces: dict[str, spaces.Space] = {}
        self._seed: int | None = None

    def get(self, agent: str, make) -> spaces.Space:
        if agent not in self._spaces:
            self._spaces[agent] = make()
            self._seed_one(agent)
        return self._spaces[agent]

    def reseed(self, seed: int | None) -> None:
        if seed is not None:
            self._seed = int(seed)
            for agent in self._spaces:
                self._seed_one(agent)

    def _seed_one(self, agent: str) -> None:
        if self._seed is not None:
            self._spaces[agent].seed(agent_space_seed(self._seed, self._index[agent], 1))


class FixedRoster(ParallelEnv):
    """Every possible agent present from ``reset`` to the end of the episode (module doc)."""

    def __init__(self, env: ParallelEnv) -> None:
        self.env = env
        self.possible_agents = list(env.possible_agents)
        self.metadata = {**env.metadata, "name": f"{env.metadata['name']}_fixed_roster"}
        self.render_mode = None
        self.agents: list[str] = []
        self._spaces = _SeededSpaces(self.possible_agents)

    def observation_space(self, agent: str) -> spaces.Space:
        def make():
            inner = self.env.observation_space(agent)
            return spaces.Dict({**inner.spaces, "active": spaces.MultiBinary(1)})

        return self._spaces.get(agent, make)

    def action_space(self, agent: str) -> spaces.Space:
        return self.env.action_space(agent)

    def reset(self, seed: int | None = None, options: dict | None = None):
        obs, _ = self.env.reset(seed=seed, options=options)
        self._spaces.reseed(seed)
        self.agents = list(self.possible_agents)
        return self._full(obs), {a: self._info(a in obs, False, {}) for a in self.agents}

    @property
    def last_episode(self) -> dict | None:
        """The last finished episode's record (both metric protocols), else None."""
        return self.env.last_episode

    @staticmethod
    def _info(active: bool, arrived: bool, inner: dict) -> dict:
        out: dict[str, bool | int | float] = {"active": bool(active), "arrived": bool(arrived)}
        for key in INFO_KEYS:
            out[key] = inner.get(key, 0)
        out["n_same"] = int(out["n_same"])
        for key in INFO_KEYS[:3]:
            out[key] = float(out[key])
        return out

    def step(self, actions: dict):
        live = set(self.env.agents)
        inner = {a: act for a, act in actions.items() if a in live}
        obs, rew, term, trunc, info = self.env.step(inner)
        over = not self.env.agents
        cut = over and any(trunc.values())
        now = set(self.env.agents)
        full_obs = self._full({a: o for a, o in obs.items() if a in now})
        rewards = {a: float(rew.get(a, 0.0)) for a in self.agents}
        terms = {a: over and not cut for a in self.agents}
        truncs = {a: cut for a in self.agents}
        infos = {a: self._info(a in now, term.get(a, False), info.get(a, {})) for a in self.agents}
        if over:
            self.agents = []
        return full_obs, rewards, terms, truncs, infos

    def close(self) -> None:
        self.env.close()

    def _full(self, present: dict) -> dict:
        out = {}
        for agent in self.possible_agents:
            if agent in present:
                out[agent] = {**present[agent], "active": np.ones(1, dtype=np.int8)}
            else:
                out[agent] = self._absent(agent)
        return out

    def _absent(self, agent: str) -> dict:
        space = self.observation_space(agent)
        assert isinstance(space, spaces.Dict)
        out: dict[str, np.ndarray] = {}
        for key, sub in space.spaces.items():
            assert sub.shape is not None  # Box, Discrete or MultiBinary
            out[key] = np.zeros(sub.shape, dtype=sub.dtype)
        out["action_mask"] = HOLD_ONLY.copy()
        return out


class FlatObservation(ParallelEnv):
    """Each agent's ``Dict`` observation flattened into one float32 ``Box`` (module doc)."""

    def __init__(self, env: ParallelEnv) -> None:
        self.env = env
        self.possible_agents = list(env.possible_agents)
        self.metadata = {**env.metadata, "name": f"{env.metadata['name']}_flat"}
        self.render_mode = None
        self._spaces = _SeededSpaces(self.possible_agents)
        first = env.observation_space(self.possible_agents[0])
        self.slices: dict[str, slice] = {}
        at = 0
        for key in sorted(first.spaces):  # flatten's order: a Dict's keys, sorted
            n = spaces.flatdim(first.spaces[key])
            self.slices[key] = slice(at, at + n)
            at += n

    @property
    def agents(self) -> list[str]:
        return self.env.agents

    def observation_space(self, agent: str) -> spaces.Space:
        def make():
            flat = spaces.flatten_space(self.env.observation_space(agent))
            assert isinstance(flat, spaces.Box)  # a Dict of Box/Discrete/MultiBinary spaces
            low, high = flat.low.astype(np.float32), flat.high.astype(np.float32)
            return spaces.Box(low, high, dtype=np.float32)

        return self._spaces.get(agent, make)

    def action_space(self, agent: str) -> spaces.Space:
        return self.env.action_space(agent)

    def reset(self, seed: int | None = None, options: dict | None = None):
        obs, infos = self.env.reset(seed=seed, options=options)
        self._spaces.reseed(seed)
        return self._flat(obs), infos

    def step(self, actions: dict):
        obs, rew, term, trunc, info = self.env.step(actions)
        return self._flat(obs), rew, term, trunc, info

    def close(self) -> None:
        self.env.close()

    def _flat(self, obs: dict) -> dict:
        return {
            a: cast(np.ndarray, spaces.flatten(self.env.observation_space(a), o)).astype(np.float32)
            for a, o in obs.items()
        }

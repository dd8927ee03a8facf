"""The policy interface shared by rule-based baselines and learned policies.

A policy maps batched observations to batched actions::

    policy.reset(envs, seeds)   # a new episode starts in the envs of the boolean mask
    actions = policy.act(obs)   # obs: quietsky.env.observation.Observation -> int [E, A]

Actions are 0 (descend one layer), 1 (hold), 2 (climb one layer). Values for inactive slots are
ignored. ``needs_intruders`` tells the runner whether intruder rows must be built. A policy
with global information (the receding-horizon planner) also has ``bind(env)``, which the
episode runner calls once with the env before the first reset.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np

from quietsky.env.observation import Observation

DESCEND, HOLD, CLIMB = 0, 1, 2


@runtime_checkable
class Policy(Protocol):
    name: str
    needs_intruders: bool

    def reset(self, envs: np.ndarray, seeds: Sequence[int]) -> None: ...

    def act(self, obs: Observation) -> np.ndarray: ...


class EpisodeRNGs:
    """One generator per env, re-seeded at every episode start, so an episode's random draws
    depend only on its own seed (not on the other envs or on ``num_envs``)."""

    def __init__(self) -> None:
        self._rngs: list[np.random.Generator] = []

    def reset(self, envs: np.ndarray, seeds: Sequence[int]) -> None:
        envs = np.asarray(envs, dtype=bool)
        while len(self._rngs) < envs.size:
            self._rngs.append(np.random.default_rng(0))
        for e, seed in zip(np.flatnonzero(envs), seeds):
            self._rngs[e] = np.random.default_rng(seed)

    def uniforms(self, num_envs: int, num_slots: int) -> np.ndarray:
        """[E, A] uniforms in [0, 1), one row from each env's generator."""
        if len(self._rngs) < num_envs:
            raise RuntimeError("reset() must be called before drawing")
        return np.stack([self._rngs[e].random(num_slots) for e in range(num_envs)])

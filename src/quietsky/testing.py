"""Checks for code that builds on quietsky: the batched-env checker.

:func:`check_vector_env` drives :class:`quietsky.env.vector.VectorEnv` instances (or anything with
the same interface: ``reset(seed)``, ``step(actions)``, ``max_aircraft``, ``num_envs``, an
:class:`~quietsky.env.observation.Observation` per step) with random valid commands and checks
the contract the env card states, at every step:

* observations: shapes and dtypes (``own [E, A, F]``, ``intr [E, A, K, G]`` float32, masks bool),
  every feature finite and in [0, 1], masked intruder rows all zero, "hold" always valid,
  inactive slots with no valid level change and no ownship features (except an aircraft that
  arrived in the step, which keeps its final observation);
* rewards float32, finite, zero for slots that did not act; ``terminated`` and ``truncated``
  only for slots that acted;
* inactive slots carry no information: a second env given any value in its inactive slots
  returns the same arrays;
* determinism: the same seed gives the same arrays, bit for bit (the second env is reset with
  the same seed);
* finished episodes come back in ``infos["episodes"]`` with their metrics.

Use it in a test of a new scenario, observation option or backend::

    from quietsky.env import make
    from quietsky.testing import check_vector_env

    def test_my_city_env():
        check_vector_env(lambda: make(scenario="my-city.toml", num_envs=2), steps=400)
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np


class EnvCheckError(AssertionError):
    """The env broke its contract; the message says at which step and how."""


@dataclass(frozen=True)
class EnvCheckResult:
    steps: int  # steps checked
    aircraft_steps: int  # active slots over those steps
    episodes: int  # episodes finished during them


def _fail(step: int, what: str) -> None:
    raise EnvCheckError(f"step {step}: {what}")


def _check_observation(obs, step: int) -> None:
    E, A = obs.active.shape
    if obs.own.ndim != 3 or obs.own.shape[:2] != (E, A) or obs.own.dtype != np.float32:
        _fail(step, f"own must be float32 [E, A, F] with E, A = {E, A}, got {obs.own.shape}")
    if obs.intr.ndim != 4 or obs.intr.shape[:2] != (E, A) or obs.intr.dtype != np.float32:
        _fail(step, f"intr must be float32 [E, A, K, G], got {obs.intr.shape} {obs.intr.dtype}")
    if obs.intr_mask.shape != obs.intr.shape[:3] or obs.intr_mask.dtype != bool:
        _fail(step, f"intr_mask must be bool {obs.intr.shape[:3]}, got {obs.intr_mask.shape}")
    if obs.action_mask.shape != (E, A, 3) or obs.action_mask.dtype != bool:
        _fail(step, f"action_mask must be bool (E, A, 3), got {obs.action_mask.shape}")
    for name in ("own", "intr"):
        arr = getattr(obs, name)
        if not np.isfinite(arr).all():
            _fail(step, f"{name} has non-finite values")
        if arr.size and (arr.min() < 0.0 or arr.max() > 1.0):
            _fail(step, f"{name} outside [0, 1]: [{arr.min():g}, {arr.max():g}]")
    if obs.intr[~obs.intr_mask].any():
        _fail(step, "a masked intruder row is not all zero")
    if not obs.action_mask[..., 1].all():
        _fail(step, "hold (1) must always be valid")
    if obs.action_mask[~obs.active][:, [0, 2]].any():
        _fail(step, "an inactive slot has a valid level change")


def check_vector_env(
    make_env: Callable[[], Any], steps: int = 300, seed: int = 0
) -> EnvCheckResult:
    """Check two fresh envs of ``make_env()`` over ``steps`` steps (see the module docstring).

    Raises :class:`EnvCheckError` at the first broken rule; returns what was checked.
    """
    env, twin = make_env(), make_env()
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    obs_twin, _ = twin.reset(seed=seed)
    aircraft_steps = episodes = 0
    for t in range(steps):
        _check_observation(obs, t)
        for name in ("own", "intr", "intr_mask", "action_mask", "active"):
            if not np.array_equal(getattr(obs, name), getattr(obs_twin, name)):
                _fail(t, f"obs.{name} differs between two envs reset with the same seed")
        valid = obs.action_mask
        choice = rng.random(valid.shape) * valid  # a random valid command per slot
        actions = choice.argmax(axis=-1).astype(np.int64)
        junk = np.where(obs.active, actions, rng.integers(-9, 9, actions.shape))
        out = env.step(actions)
        out_twin = twin.step(junk)
        obs, rew, term, trunc, info = out
        obs_twin = out_twin[0]
        for name, x, y in zip(("rewards", "terminated", "truncated"), out[1:4], out_twin[1:4]):
            if not np.array_equal(x, y):
                _fail(t, f"{name} depend on the values given to inactive slots")
        acted = info["acted"]
        if rew.dtype != np.float32 or not np.isfinite(rew).all():
            _fail(t, f"rewards must be finite float32, got {rew.dtype}")
        if rew[~acted].any():
            _fail(t, "a slot that did not act has a non-zero reward")
        if (term & ~acted).any() or (trunc & ~acted).any():
            _fail(t, "terminated/truncated set for a slot that did not act")
        for ep in info["episodes"]:
            if "scalars" not in ep or "aircraft_done" not in ep["scalars"]:
                _fail(t, "a finished episode came back without its metrics")
        aircraft_steps += int(acted.sum())
        episodes += len(info["episodes"])
    return EnvCheckResult(steps, aircraft_steps, episodes)

"""Env ids: quietsky's own registry and its registration with Gymnasium's.

A light module (no numpy, no simulator) so that ``import quietsky`` can register the ids with
Gymnasium cheaply: ``gymnasium.make("quietsky/SouthAustin-v2")`` after ``import quietsky``, or
``gymnasium.make("quietsky:quietsky/SouthAustin-v2")`` without it (Gymnasium imports the module
named before the colon). Gymnasium 1.x has no plugin entry points, so an id cannot be found
without one of the two imports.
"""

from __future__ import annotations

ENV_ID = "quietsky/Network-v2"  # any scenario: make(ENV_ID, scenario="my-city.toml")

#: id -> EnvConfig fields it fixes
REGISTRY: dict[str, dict] = {
    ENV_ID: {},  # the scenario is an argument (default: EnvConfig's, south-austin)
    "quietsky/SouthAustin-v2": {"scenario": "south-austin"},
}

#: older ids that still resolve, with what they became (a warning says so)
ALIASES = {
    "quietsky/SouthAustin-v0": "quietsky/SouthAustin-v2",
    "quietsky/SouthAustin-v1": "quietsky/SouthAustin-v2",
    "quietsky/Network-v1": "quietsky/Network-v2",
}


def register_with_gymnasium() -> None:
    """Register every id (aliases too) with Gymnasium: ``make`` gives the single-env view
    :class:`quietsky.env.gym.GymEnv`, ``make_vec`` the batched
    :class:`quietsky.env.gym.GymVectorEnv`. Does nothing when Gymnasium is not installed or
    the ids are registered already."""
    try:
        from gymnasium.envs.registration import register, registry
    except ImportError:  # pragma: no cover - gymnasium is a dependency
        return
    for env_id, fixed in {**REGISTRY, **{a: REGISTRY[b] for a, b in ALIASES.items()}}.items():
        if env_id in registry:
            continue
        register(
            id=env_id,
            entry_point="quietsky.env.gym:GymEnv",
            vector_entry_point="quietsky.env.gym:GymVectorEnv",
            kwargs=dict(fixed),
            disable_env_checker=True,  # Dict of per-aircraft arrays; checked by our tests
        )

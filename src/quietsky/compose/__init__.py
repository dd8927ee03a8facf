"""The composition root: where a scenario, an env, a policy and the episode loop are put
together. Everything that runs episodes (``simulate``, ``evaluate``, ``replay`` and trajectory
recording, the sweep's cells, the benchmarks, the library) goes through here:

* :func:`load_network`: a scenario name or file -> its :class:`~quietsky.network.Network`,
  built once per process;
* :func:`make_env`: an :class:`~quietsky.env.vector.EnvConfig` -> a ready
  :class:`~quietsky.env.vector.VectorEnv` (the network from the cache, the motion model of its
  backend);
* :func:`resolve_policy` / :func:`resolve_run`: a policy name -> the policy (and the env, network
  and label a run of it needs);
* :func:`run_episodes` / :func:`record_episode`: the one episode loop, with ``on_episode`` and
  ``on_step`` hooks.

The layers below (``env``, ``sim``, ``policies``, ``agent``, ...) never import this package or
each other upwards; ``pyproject.toml``'s import-linter contracts check it.
"""

from __future__ import annotations

from quietsky.compose.episodes import (
    EpisodeRecord,
    OnStep,
    episode_seeds,
    record_episode,
    run_episodes,
)
from quietsky.compose.policies import ResolvedRun, learned_policy_path, resolve_policy, resolve_run
from quietsky.env.vector import EnvConfig, VectorEnv
from quietsky.network import Network, load_network

__all__ = [
    "EpisodeRecord",
    "OnStep",
    "ResolvedRun",
    "episode_seeds",
    "learned_policy_path",
    "load_network",
    "make_env",
    "record_episode",
    "resolve_policy",
    "resolve_run",
    "run_episodes",
]


def make_env(
    config: EnvConfig | None = None,
    num_envs: int = 1,
    network: Network | None = None,
    autoreset: bool = True,
) -> VectorEnv:
    """A batched env of ``config`` (default :class:`EnvConfig`): ``network`` or the cached one of
    ``config.scenario``, the motion model of ``config.backend``."""
    config = config or EnvConfig()
    net = network if network is not None else load_network(config.scenario)
    return VectorEnv(config, num_envs, network=net, autoreset=autoreset)

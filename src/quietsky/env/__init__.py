"""The environment: the paper's MDP over the simulator, batched and as a PettingZoo env.

* :class:`VectorEnv` / :func:`make` (``quietsky/Network-v2``, ``quietsky/SouthAustin-v2``): the
  batched env training uses; its env card is the docstring of :mod:`quietsky.env.vector`.
* :func:`parallel_env`: the PettingZoo ``ParallelEnv`` adapter (imports pettingzoo lazily).
"""

from __future__ import annotations

from quietsky.env.vector import ENV_ID, ENV_PRESETS, REGISTRY, EnvConfig, VectorEnv, make

__all__ = ["ENV_ID", "ENV_PRESETS", "REGISTRY", "EnvConfig", "VectorEnv", "make", "parallel_env"]


def parallel_env(config: EnvConfig | None = None, **kwargs):
    """PettingZoo ``ParallelEnv`` over one env; keyword arguments override EnvConfig fields."""
    from quietsky.env.parallel import parallel_env as _parallel_env

    return _parallel_env(config, **kwargs)

"""A trained D2MAV-A behind the policy interface of :mod:`quietsky.policies.base`."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch

from quietsky.agent.checkpoint import CheckpointError, check_weights, load_checkpoint
from quietsky.agent.config import TrainConfig
from quietsky.agent.model import D2MAVA, ModelConfig
from quietsky.agent.rollout import observation_tensors
from quietsky.agent.threads import auto_threads, macs_per_row
from quietsky.env.observation import Observation
from quietsky.policies.base import EpisodeRNGs


class LearnedPolicy:
    """Acts with a model: greedy (most likely valid command) or sampled from a generator per
    env, seeded per episode, so an episode's actions do not depend on the other envs.

    ``threads``: torch intra-op threads for the forward passes on the CPU; ``None`` (auto)
    chooses per pass with :func:`quietsky.agent.threads.auto_threads`, at most
    ``max_threads`` (default: every core). The choice changes speed, never actions.
    """

    needs_intruders = True

    def __init__(
        self,
        model: D2MAVA,
        greedy: bool = False,
        device: str = "cpu",
        name: str = "learned",
        threads: int | None = None,
        max_threads: int | None = None,
    ) -> None:
        self.model = model.eval()
        self.greedy = greedy
        self.device = torch.device(device)
        self.name = name
        self.threads = threads
        self.max_threads = max_threads
        self._rngs = EpisodeRNGs()

    def threads_for(self, rows: int, num_intruders: int) -> int:
        """The thread count of a forward pass over ``rows`` aircraft."""
        if self.threads is not None:
            return self.threads
        c = self.model.config
        return auto_threads(rows, macs_per_row(c.hidden, c.trunk, num_intruders), self.max_threads)

    def reset(self, envs: np.ndarray, seeds: Sequence[int]) -> None:
        self._rngs.reset(envs, seeds)

    def act(self, obs: Observation) -> np.ndarray:
        E, A = obs.active.shape
        actions = np.ones(E * A, dtype=np.int64)
        idx = np.flatnonzero(obs.active.reshape(-1))
        if idx.size == 0:
            return actions.reshape(E, A)
        if self.device.type == "cpu":
            n = self.threads_for(idx.size, obs.intr.shape[2])
            if torch.get_num_threads() != n:  # set, not restored: callers scope it
                torch.set_num_threads(n)
        with torch.no_grad():
            logits, _ = self.model(*observation_tensors(obs, idx, self.device))
        if self.greedy:
            actions[idx] = logits.argmax(dim=1).cpu().numpy()
        else:
            u = self._rngs.uniforms(E, A).reshape(-1)[idx]
            cdf = np.cumsum(torch.softmax(logits, dim=1).double().cpu().numpy(), axis=1)
            cdf /= cdf[:, -1:]
            actions[idx] = np.argmax(cdf > u[:, None], axis=1)
        return actions.reshape(E, A)


def load_policy(
    path: str | Path,
    greedy: bool = False,
    device: str = "cpu",
    threads: int | None = None,
    max_threads: int | None = None,
):
    """``(LearnedPolicy, TrainConfig)`` from a ``best.pt`` or ``last.pt`` checkpoint."""
    ck = load_checkpoint(path)
    try:
        mcfg = ModelConfig(**ck["model_config"])
        cfg = TrainConfig.from_dict(ck["config"])
    except (KeyError, TypeError, ValueError) as e:
        raise CheckpointError(f"{path}: checkpoint configuration is invalid: {e}") from None
    model = D2MAVA(mcfg)
    if not isinstance(ck.get("model"), dict):
        raise CheckpointError(f"{path}: checkpoint holds no model weights")
    check_weights(ck["model"], str(path))
    try:
        model.load_state_dict(ck["model"])
    except (RuntimeError, KeyError) as e:
        first = str(e).splitlines()[0]
        raise CheckpointError(
            f"{path}: weights do not match the model configuration {mcfg}: {first}"
        ) from None
    model.to(device)
    policy = LearnedPolicy(
        model, greedy, device, str(path), threads=threads, max_threads=max_threads
    )
    return policy, cfg

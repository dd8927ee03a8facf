"""One PPO iteration's two halves: :func:`collect_rollout` runs ``rollout_steps`` steps of every
env with the sampled policy into a :class:`Rollout`, and :func:`optimise` runs the epochs of
shuffled minibatches over its samples; :func:`observation_tensors` maps a batched observation to
the model's inputs (also used by :class:`quietsky.agent.policy.LearnedPolicy`)."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import torch

from quietsky.agent.config import PPOConfig, TrainConfig
from quietsky.agent.losses import imitation_loss, ppo_loss
from quietsky.agent.threads import auto_threads, macs_per_row
from quietsky.env.observation import Observation
from quietsky.policies.base import HOLD


def observation_tensors(obs: Observation, idx: np.ndarray, device) -> tuple[torch.Tensor, ...]:
    """Model inputs for the flat slots ``idx`` of a batched observation."""
    K = obs.intr.shape[2]
    own = torch.from_numpy(obs.own.reshape(-1, obs.own.shape[-1])[idx])
    intr = torch.from_numpy(obs.intr.reshape(-1, K, obs.intr.shape[-1])[idx])
    imask = torch.from_numpy(obs.intr_mask.reshape(-1, K)[idx])
    amask = torch.from_numpy(obs.action_mask.reshape(-1, 3)[idx])
    return own.to(device), intr.to(device), imask.to(device), amask.to(device)


def sample_actions(logits: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
    """One action per row of ``logits`` [N, actions], drawn from their softmax with ``generator``;
    [N] int64."""
    probs = torch.softmax(logits, dim=-1)
    return torch.multinomial(probs, 1, generator=generator).squeeze(1)


@dataclass
class Rollout:
    """``T`` decision steps of every env: dense ``[T, E * A]`` arrays for rewards, values and
    flags, the model inputs and sampled actions of the active slots only (in step order)."""

    reward: np.ndarray  # [T, E*A]
    value: np.ndarray  # [T, E*A] value estimate of each active slot
    trunc_value: np.ndarray  # [T, E*A] value of the kept final observation (truncations)
    active: np.ndarray  # [T, E*A] bool
    term: np.ndarray  # [T, E*A] bool
    trunc: np.ndarray  # [T, E*A] bool
    stored: dict[str, list]  # own, intr, imask, amask, action, logp: a tensor per step
    next_values: np.ndarray  # [E*A] value of the observation after the last step
    finished: list[dict]  # episodes that ended during the rollout
    seconds: float


def collect_rollout(
    env, model, obs, generator, cfg: TrainConfig, dev, teacher=None
) -> tuple[Rollout, Observation]:
    """Run ``rollout_steps`` steps of ``env`` from ``obs`` with the sampled policy; returns the
    rollout and the observation it ends on. With a ``teacher`` policy (imitation) the stored
    actions are the teacher's commands in the states the policy flies into (DAgger: the policy
    learns the rule where its own mistakes take it; a masked-out command becomes hold, what the
    env does with it)."""
    ppo = cfg.ppo
    t0 = time.perf_counter()
    E, A = env.num_envs, env.max_aircraft
    T = ppo.rollout_steps
    dense = {k: np.zeros((T, E * A)) for k in ("reward", "value", "trunc_value")}
    flags = {k: np.zeros((T, E * A), dtype=bool) for k in ("active", "term", "trunc")}
    stored: dict[str, list] = {k: [] for k in ("own", "intr", "imask", "amask", "action", "logp")}
    finished = []
    model.eval()
    row_macs = macs_per_row(ppo.hidden, ppo.trunk, cfg.env.num_intruders)
    for t in range(T):
        idx = np.flatnonzero(obs.active.reshape(-1))
        inputs = observation_tensors(obs, idx, dev)
        if dev.type == "cpu":  # small passes single-threaded (auto rule)
            torch.set_num_threads(auto_threads(idx.size, row_macs, ppo.num_threads))
        with torch.no_grad():
            logits, value = model(*inputs)
            action = sample_actions(logits, generator)
            label = action
            if teacher is not None:  # the teacher's command where the policy flies (DAgger)
                taught = torch.from_numpy(teacher.act(obs).reshape(-1)[idx]).to(dev)
                valid = inputs[3].gather(1, taught[:, None]).squeeze(1)
                label = torch.where(valid, taught, torch.full_like(taught, HOLD))
            logp = torch.log_softmax(logits, -1).gather(1, label[:, None]).squeeze(1)
        actions = np.ones(E * A, dtype=np.int64)
        actions[idx] = action.cpu().numpy()
        obs, reward, term, trunc, info = env.step(actions.reshape(E, A))
        flags["active"][t, idx] = True
        dense["value"][t, idx] = value.cpu().numpy()
        dense["reward"][t] = reward.reshape(-1)
        flags["term"][t] = term.reshape(-1)
        flags["trunc"][t] = trunc.reshape(-1)
        if trunc.any():  # bootstrap from the kept final observation
            tidx = np.flatnonzero(trunc.reshape(-1))
            with torch.no_grad():
                _, tv = model(*observation_tensors(info["final_observation"], tidx, dev))
            dense["trunc_value"][t, tidx] = tv.cpu().numpy()
        for name, x in zip(("own", "intr", "imask", "amask"), inputs):
            stored[name].append(x)
        stored["action"].append(label)
        stored["logp"].append(logp)
        finished += info["episodes"]
    idx = np.flatnonzero(obs.active.reshape(-1))
    next_values = np.zeros(E * A)
    with torch.no_grad():
        next_values[idx] = model(*observation_tensors(obs, idx, dev))[1].cpu().numpy()
    rollout = Rollout(
        dense["reward"], dense["value"], dense["trunc_value"], flags["active"], flags["term"],
        flags["trunc"], stored, next_values, finished, time.perf_counter() - t0,
    )  # fmt: skip
    return rollout, obs


def optimise(
    model, optimizer, batch: dict, rng, ppo: PPOConfig, dev, imitate: bool = False
) -> tuple[dict, float]:
    """``epochs`` passes of shuffled minibatches over ``batch`` (the rollout's active samples
    with their advantages ``adv`` and returns ``ret``): the PPO loss, or with ``imitate`` the
    behaviour-cloning loss of a teacher's rollout; returns the mean loss statistics and the
    seconds it took."""
    t1 = time.perf_counter()
    torch.set_num_threads(ppo.num_threads)
    model.train()
    b = batch
    n = int(b["adv"].shape[0])
    stats_sum: dict[str, float] = {}
    n_mb = 0
    for _ in range(ppo.epochs):
        perm = torch.as_tensor(rng.permutation(n), device=dev)
        for start in range(0, n, ppo.minibatch_size):
            mb = perm[start : start + ppo.minibatch_size]
            logits, values = model(b["own"][mb], b["intr"][mb], b["imask"][mb], b["amask"][mb])
            if imitate:
                loss, st = imitation_loss(
                    logits, values, b["action"][mb], b["ret"][mb], ppo.vf_coef, ppo.value_loss,
                    ppo.imitate_smoothing,
                )  # fmt: skip
            else:
                a_mb = b["adv"][mb]
                if ppo.norm_adv and ppo.norm_adv_by == "minibatch" and mb.numel() > 1:
                    a_mb = (a_mb - a_mb.mean()) / (a_mb.std() + 1e-8)
                loss, st = ppo_loss(
                    logits, values, b["action"][mb], b["logp"][mb], a_mb, b["ret"][mb],
                    ppo.clip_coef, ppo.vf_coef, ppo.ent_coef, ppo.value_loss,
                )  # fmt: skip
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            if ppo.max_grad_norm is not None:
                torch.nn.utils.clip_grad_norm_(model.parameters(), ppo.max_grad_norm)
            optimizer.step()
            for k, v in st.items():
                stats_sum[k] = stats_sum.get(k, 0.0) + v
            n_mb += 1
    return {k: v / max(n_mb, 1) for k, v in stats_sum.items()}, time.perf_counter() - t1

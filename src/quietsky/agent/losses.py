"""The pure pieces of PPO: generalised advantage estimation with separate terminated and
truncated flags (:func:`gae`), the clipped surrogate, value and entropy losses
(:func:`ppo_loss`), and per-env advantage normalisation (:func:`normalise_per_env`)."""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F


def gae(
    rewards: np.ndarray,
    values: np.ndarray,
    terminated: np.ndarray,
    truncated: np.ndarray,
    active: np.ndarray,
    next_values: np.ndarray,
    truncation_values: np.ndarray,
    gamma: float,
    lam: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Generalised advantage estimation over slots that agents enter and leave.

    All arrays are ``[T, N]`` (steps x slots) except ``next_values [N]``, the value of the
    observation after the last step. At step t an active slot continues into t + 1 unless it
    terminated (no bootstrap) or was truncated (bootstrap from ``truncation_values[t]``, the
    value of its final observation); at the last step it bootstraps from ``next_values``. A
    continuing slot that is inactive at t + 1 contributes value 0 (the env never does this).
    Returns ``(advantages, returns)``, zero where inactive.
    """
    T, N = rewards.shape
    adv = np.zeros((T, N))
    last = np.zeros(N)  # advantage of the slot at t + 1 (none after the last step)
    for t in range(T - 1, -1, -1):
        if t == T - 1:
            v_next, cont = next_values, np.ones(N, dtype=bool)
        else:
            v_next, cont = values[t + 1], active[t + 1]
        done = terminated[t] | truncated[t]
        boot = np.where(
            terminated[t], 0.0, np.where(truncated[t], truncation_values[t], v_next * cont)
        )
        delta = rewards[t] + gamma * boot - values[t]
        carry = np.where(done | ~cont, 0.0, last)
        adv[t] = np.where(active[t], delta + gamma * lam * carry, 0.0)
        last = adv[t]
    returns = np.where(active, adv + values, 0.0)
    return adv, returns


def mean_entropy(logp_all: torch.Tensor) -> torch.Tensor:
    """Per-sample mean of the full categorical entropy (log-probabilities [B, n], -inf at
    masked commands: they add nothing)."""
    probs = logp_all.exp()
    return -(probs * torch.where(probs > 0, logp_all, torch.zeros_like(logp_all))).sum(-1).mean()


def value_term(values: torch.Tensor, returns: torch.Tensor, value_loss: str) -> torch.Tensor:
    """The value loss: MSE (0.5 (V - R)^2) or Huber (delta 1), a per-sample mean."""
    if value_loss == "huber":
        return F.huber_loss(values, returns, delta=1.0)
    return 0.5 * ((values - returns) ** 2).mean()


def ppo_loss(
    logits: torch.Tensor,
    values: torch.Tensor,
    actions: torch.Tensor,
    old_logp: torch.Tensor,
    advantages: torch.Tensor,
    returns: torch.Tensor,
    clip_coef: float,
    vf_coef: float,
    ent_coef: float,
    value_loss: str = "mse",
) -> tuple[torch.Tensor, dict[str, float]]:
    """PPO loss on a minibatch of B samples (logits [B, 3] with -inf at masked commands).

    ``loss = policy + vf_coef * value - ent_coef * entropy``, every term a per-sample mean:
    clipped surrogate of the chosen action's ratio, MSE (0.5 (V - R)^2) or Huber (delta 1)
    value loss, and the full categorical entropy over the valid commands.
    """
    logp_all = torch.log_softmax(logits, dim=-1)
    logp = logp_all.gather(1, actions[:, None]).squeeze(1)
    log_ratio = logp - old_logp
    ratio = log_ratio.exp()
    pg = -torch.minimum(
        ratio * advantages, ratio.clamp(1.0 - clip_coef, 1.0 + clip_coef) * advantages
    ).mean()
    entropy = mean_entropy(logp_all)
    v = value_term(values, returns, value_loss)
    loss = pg + vf_coef * v - ent_coef * entropy
    with torch.no_grad():
        stats = {
            "policy_loss": float(pg),
            "value_loss": float(v),
            "entropy": float(entropy),
            "approx_kl": float(((ratio - 1.0) - log_ratio).mean()),
            "clip_fraction": float(((ratio - 1.0).abs() > clip_coef).float().mean()),
        }
    return loss, stats


def imitation_loss(
    logits: torch.Tensor,
    values: torch.Tensor,
    actions: torch.Tensor,
    returns: torch.Tensor,
    vf_coef: float,
    value_loss: str = "mse",
    smoothing: float = 0.0,
) -> tuple[torch.Tensor, dict[str, float]]:
    """Behaviour-cloning loss on a minibatch of B samples whose ``actions`` a teacher chose
    (valid commands: their logits are finite): ``loss = cross-entropy + vf_coef * value``, the
    cross-entropy of the policy to the teacher's commands (a mean over the samples with more
    than one valid command, the others have nothing to learn; with ``smoothing`` = e the target
    puts 1 - e on the teacher's command and e spread evenly over the other valid ones, so the
    policy keeps some entropy for the PPO that follows) and the value loss of
    :func:`ppo_loss` on the teacher's returns, per-sample means. The statistics have
    :func:`ppo_loss`'s keys (``policy_loss`` is the cross-entropy; no ratio: KL and clip
    fraction 0)."""
    logp_all = torch.log_softmax(logits, dim=-1)
    # the mean over the samples with a choice: one valid command costs 0 and would dilute it
    valid = torch.isfinite(logits)
    n_valid = valid.sum(-1)
    free = (n_valid > 1).to(logits.dtype)
    taken = logp_all.gather(1, actions[:, None]).squeeze(1)
    if smoothing > 0:
        others = torch.where(valid, logp_all, torch.zeros_like(logp_all)).sum(-1) - taken
        share = smoothing / (n_valid - 1).clamp(min=1).to(logits.dtype)
        taken = (1.0 - smoothing) * taken + share * others
    ce = -(taken * free).sum() / free.sum().clamp(min=1.0)
    entropy = mean_entropy(logp_all)
    v = value_term(values, returns, value_loss)
    loss = ce + vf_coef * v
    with torch.no_grad():
        stats = {
            "policy_loss": float(ce),
            "value_loss": float(v),
            "entropy": float(entropy),
            "approx_kl": 0.0,
            "clip_fraction": 0.0,
        }
    return loss, stats


def normalise_per_env(adv: np.ndarray, active: np.ndarray, num_envs: int) -> np.ndarray:
    """Advantages ``[T, E * A]`` with each env's active samples scaled to mean 0, std 1 (an env
    with one sample keeps it centred only); inactive entries stay 0."""
    T, n = adv.shape
    a = adv.reshape(T, num_envs, n // num_envs)
    m = active.reshape(a.shape)
    out = np.zeros_like(a)
    for e in range(num_envs):
        x = a[:, e][m[:, e]]
        if x.size:
            sd = x.std(ddof=1) if x.size > 1 else 0.0
            out[:, e][m[:, e]] = (x - x.mean()) / (sd + 1e-8)
    return out.reshape(T, n)

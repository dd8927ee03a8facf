"""D2MAV-A: the shared attention actor-critic of the paper (spec 7.1), in PyTorch.

Contract::

    forward(own[B, F], intr[B, K, G], intr_mask[B, K], action_mask[B, 3] | None)
        -> (logits[B, 3], value[B])

Architecture (``hidden`` = 256, ``trunk`` = 512 in the paper preset)::

    e_own = LeakyReLU_0.2(Dense_hidden(own))                    [B, H]
    E_n   = LeakyReLU_0.2(Dense_hidden(intr_n))  (shared over n) [B, K, H]
    score_n = (W_s E_n) . e_own,  alpha = softmax_n(score)       (W_s: H x H, no bias)
    c = sum_n alpha_n E_n,  a = tanh(W_a c)                       (W_a: H x H, no bias)
    h = LeakyReLU(Dense_trunk(LeakyReLU(Dense_trunk([e_own, a]))))
    logits = Dense_3(h), value = Dense_1(h)

With ``rho_knots`` (a rho-conditioned policy: the last ownship feature is the env's rho) the
rho enters twice more: its hat-function weights over the knots, ``phi(rho)`` [B, n] (piecewise
linear, 1 at its own knot, summing to 1, flat beyond the ends), are appended to the trunk's
input, and there is one policy and value head per knot, mixed by ``phi``::

    h = ... Dense_trunk([e_own, a, phi]) ...
    logits = sum_k phi_k Dense_3^k(h),  value = sum_k phi_k Dense_1^k(h)

so at a knot's rho the policy is that knot's head on the shared trunk, and rho values with
different reward scales do not share one output layer.

One set of parameters serves every aircraft. Unlike the reference, padded intruder rows are
masked out of the softmax (score -inf), and an aircraft with no intruder gets a zero context
(``a = tanh(0) = 0``). Commands ``action_mask`` rules out get logit -inf. The score is computed as
``E_n . (W_s^T e_own)``, the same number with K times fewer multiplications.
"""

from __future__ import annotations

import torch
from torch import nn

from quietsky.agent.config import ModelConfig, check_knots  # noqa: F401 (re-exported)


def hat_weights(rho: torch.Tensor, knots: torch.Tensor) -> torch.Tensor:
    """Piecewise-linear interpolation weights ``[B, n]`` of ``rho [B]`` over ``knots [n]``
    (increasing): two neighbouring knots share the weight, the ends hold beyond the range."""
    r = rho.clamp(float(knots[0]), float(knots[-1]))[:, None]
    left = torch.cat([knots[:1], knots[:-1]])  # the knot before each (itself at the start)
    right = torch.cat([knots[1:], knots[-1:]])
    up = (r - left) / torch.where(knots > left, knots - left, torch.ones_like(knots))
    down = (right - r) / torch.where(right > knots, right - knots, torch.ones_like(knots))
    w = torch.where(r <= knots, up, down)
    w = torch.where(r == knots, torch.ones_like(w), w)
    return w.clamp(0.0, 1.0)


class D2MAVA(nn.Module):
    knots: torch.Tensor  # a buffer, registered when config.rho_knots is not empty

    def __init__(self, config: ModelConfig | None = None) -> None:
        super().__init__()
        c = self.config = config or ModelConfig()
        self.own_encoder = nn.Linear(c.own_features, c.hidden)
        self.intruder_encoder = nn.Linear(c.intruder_features, c.hidden)
        self.w_score = nn.Linear(c.hidden, c.hidden, bias=False)
        self.w_context = nn.Linear(c.hidden, c.hidden, bias=False)
        n = len(c.rho_knots)
        self.trunk1 = nn.Linear(2 * c.hidden + n, c.trunk)
        self.trunk2 = nn.Linear(c.trunk, c.trunk)
        self.policy_head = nn.Linear(c.trunk, c.num_actions * max(n, 1))
        self.value_head = nn.Linear(c.trunk, max(n, 1))
        self.act = nn.LeakyReLU(c.leaky_slope)
        if n:
            self.register_buffer("knots", torch.tensor(c.rho_knots), persistent=False)

    def forward(
        self,
        own: torch.Tensor,
        intr: torch.Tensor,
        intr_mask: torch.Tensor,
        action_mask: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        e_own = self.act(self.own_encoder(own))  # [B, H]
        if intr.shape[1]:
            e_int = self.act(self.intruder_encoder(intr))  # [B, K, H]
            # score_n = (W_s E_n) . e_own = E_n . (W_s^T e_own)
            query = e_own @ self.w_score.weight  # [B, H]
            score = torch.einsum("bkh,bh->bk", e_int, query)
            score = score.masked_fill(~intr_mask, float("-inf"))
            any_intr = intr_mask.any(dim=1, keepdim=True)
            alpha = torch.softmax(torch.where(any_intr, score, torch.zeros_like(score)), dim=1)
            alpha = alpha * any_intr  # no intruder: zero context
            context = torch.einsum("bk,bkh->bh", alpha, e_int)
        else:
            context = torch.zeros_like(e_own)
        a = torch.tanh(self.w_context(context))
        if not self.config.rho_knots:
            h = self.act(self.trunk1(torch.cat([e_own, a], dim=1)))
            h = self.act(self.trunk2(h))
            logits, value = self.policy_head(h), self.value_head(h).squeeze(-1)
        else:
            phi = hat_weights(own[:, -1], self.knots)  # [B, n]
            h = self.act(self.trunk1(torch.cat([e_own, a, phi], dim=1)))
            h = self.act(self.trunk2(h))
            n, m = phi.shape[1], self.config.num_actions
            logits = torch.einsum("bn,bnm->bm", phi, self.policy_head(h).view(-1, n, m))
            value = (phi * self.value_head(h)).sum(1)
        if action_mask is not None:
            logits = logits.masked_fill(~action_mask, float("-inf"))
        return logits, value


def count_parameters(model: nn.Module) -> int:
    """Number of scalar weights of ``model`` (all parameters, trainable or not)."""
    return sum(p.numel() for p in model.parameters())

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

One set of parameters serves every aircraft. Unlike the reference, padded intruder rows are
masked out of the softmax (score -inf), and an aircraft with no intruder gets a zero context
(``a = tanh(0) = 0``). Commands ``action_mask`` rules out get logit -inf. The score is computed as
``E_n . (W_s^T e_own)``, the same number with K times fewer multiplications.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from quietsky.errors import ConfigError


@dataclass(frozen=True)
class ModelConfig:
    own_features: int = 5
    intruder_features: int = 3
    hidden: int = 256  # encoder and attention width
    trunk: int = 512  # width of the two shared trunk layers
    leaky_slope: float = 0.2
    num_actions: int = 3

    def __post_init__(self) -> None:
        for name in ("own_features", "intruder_features", "hidden", "trunk", "num_actions"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigError(f"{name} must be an integer >= 1, got {v!r}")


class D2MAVA(nn.Module):
    def __init__(self, config: ModelConfig | None = None) -> None:
        super().__init__()
        c = self.config = config or ModelConfig()
        self.own_encoder = nn.Linear(c.own_features, c.hidden)
        self.intruder_encoder = nn.Linear(c.intruder_features, c.hidden)
        self.w_score = nn.Linear(c.hidden, c.hidden, bias=False)
        self.w_context = nn.Linear(c.hidden, c.hidden, bias=False)
        self.trunk1 = nn.Linear(2 * c.hidden, c.trunk)
        self.trunk2 = nn.Linear(c.trunk, c.trunk)
        self.policy_head = nn.Linear(c.trunk, c.num_actions)
        self.value_head = nn.Linear(c.trunk, 1)
        self.act = nn.LeakyReLU(c.leaky_slope)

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
        h = self.act(self.trunk1(torch.cat([e_own, a], dim=1)))
        h = self.act(self.trunk2(h))
        logits = self.policy_head(h)
        if action_mask is not None:
            logits = logits.masked_fill(~action_mask, float("-inf"))
        return logits, self.value_head(h).squeeze(-1)


def count_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())

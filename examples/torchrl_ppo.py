"""PPO on quietsky with TorchRL: a fixed roster of aircraft, one shared policy, action masks.

    pip install -c constraints.txt -e ".[torchrl]"
    python examples/torchrl_ppo.py [--scenario lakeside] [--updates 3] [--frames 128]

Every aircraft of the scenario is an agent of one TorchRL group (``FixedRoster`` keeps them all
present; aircraft not airborne observe zeros with a hold-only mask). The actor is a small MLP
over each aircraft's own features and its flattened intruder rows, sampled through a
``MaskedCategorical`` with the env's action mask; the critic is a per-aircraft MLP. Each update
collects ``--frames`` env steps with ``Collector`` and runs TorchRL's ``ClipPPOLoss``
with GAE. Prints one line per update: steps, mean reward per aircraft-step, the three losses.
"""

from __future__ import annotations

import argparse
import warnings

import torch
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.collectors import Collector
from torchrl.envs.libs.pettingzoo import PettingZooWrapper
from torchrl.envs.utils import MarlGroupMapType
from torchrl.modules import MaskedCategorical, ProbabilisticActor
from torchrl.objectives import ClipPPOLoss, ValueEstimators

from quietsky.env import parallel_env
from quietsky.env.wrappers import FixedRoster

OBS = ("agents", "observation")
IN_KEYS = [OBS + ("own",), OBS + ("intruders",), OBS + ("intruder_mask",), OBS + ("active",)]


class Features(nn.Module):
    """Each aircraft's observation as one vector: own, intruder rows, their mask, active."""

    def __init__(self, out: int, hidden: int = 64, own: int = 5, k: int = 16, g: int = 3):
        super().__init__()
        self.net = nn.Sequential(
            nn.Linear(own + k * g + k + 1, hidden), nn.Tanh(), nn.Linear(hidden, out)
        )

    def forward(self, own, intr, imask, active):
        x = torch.cat([own, intr.flatten(-2), imask.to(own.dtype), active.to(own.dtype)], dim=-1)
        return self.net(x)


def make_env(scenario: str, seed: int):
    # TorchRL names the PettingZoo version it was tested with (1.24.3); quietsky uses 1.28
    warnings.filterwarnings("ignore", message="PettingZoo in TorchRL is tested")
    return PettingZooWrapper(
        env=FixedRoster(parallel_env(scenario=scenario)),
        group_map=MarlGroupMapType.ALL_IN_ONE_GROUP,
        categorical_actions=True,
        seed=seed,
    )


def train(scenario: str = "lakeside", updates: int = 3, frames: int = 128, seed: int = 0):
    torch.manual_seed(seed)
    env = make_env(scenario, seed)
    actor = ProbabilisticActor(
        TensorDictModule(Features(3), in_keys=IN_KEYS, out_keys=[("agents", "logits")]),
        in_keys={"logits": ("agents", "logits"), "mask": ("agents", "action_mask")},
        out_keys=[("agents", "action")],
        distribution_class=MaskedCategorical,
        return_log_prob=True,
        log_prob_key=("agents", "sample_log_prob"),
    )
    critic = TensorDictModule(Features(1), in_keys=IN_KEYS, out_keys=[("agents", "state_value")])
    loss = ClipPPOLoss(actor, critic, entropy_coeff=0.01, normalize_advantage=False)
    loss.set_keys(
        reward=("agents", "reward"),
        action=("agents", "action"),
        sample_log_prob=("agents", "sample_log_prob"),
        value=("agents", "state_value"),
        done=("agents", "done"),
        terminated=("agents", "terminated"),
    )
    loss.make_value_estimator(ValueEstimators.GAE, gamma=0.99, lmbda=0.95)
    opt = torch.optim.Adam(loss.parameters(), lr=3e-4)
    collector = Collector(
        env,
        actor,
        frames_per_batch=frames,
        total_frames=frames * updates,
        device="cpu",
        auto_register_policy_transforms=False,
    )
    rows = []
    for k, batch in enumerate(collector):
        with torch.no_grad():
            loss.value_estimator(
                batch,
                params=loss.critic_network_params,
                target_params=loss.target_critic_network_params,
            )
        active = batch[("agents", "observation", "active")].squeeze(-1).bool()
        reward = batch[("next", "agents", "reward")].squeeze(-1)
        for _ in range(4):  # epochs over the batch
            out = loss(batch)
            total = out["loss_objective"] + out["loss_critic"] + out["loss_entropy"]
            opt.zero_grad()
            total.backward()
            nn.utils.clip_grad_norm_(loss.parameters(), 1.0)
            opt.step()
        row = {
            "update": k + 1,
            "steps": int(batch.numel()),
            "reward": float(reward[active].mean()) if active.any() else 0.0,
            "loss_objective": float(out["loss_objective"].detach()),
            "loss_critic": float(out["loss_critic"].detach()),
            "loss_entropy": float(out["loss_entropy"].detach()),
        }
        rows.append(row)
        print(
            f"update {row['update']}: {row['steps']} env steps, mean reward per aircraft-step "
            f"{row['reward']:.4f}, loss objective {row['loss_objective']:.4f} "
            f"critic {row['loss_critic']:.4f} entropy {row['loss_entropy']:.4f}",
            flush=True,
        )
    collector.shutdown()
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description="PPO on quietsky with TorchRL")
    ap.add_argument("--scenario", default="lakeside")
    ap.add_argument("--updates", type=int, default=3)
    ap.add_argument("--frames", type=int, default=128, help="env steps per update")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    train(a.scenario, a.updates, a.frames, a.seed)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""PPO on quietsky with RLlib: a fixed roster of aircraft, one shared policy, action masks.

    pip install -c constraints-rllib.txt -e ".[rllib]"
    python examples/rllib_ppo.py [--scenario lakeside] [--iterations 3] [--frames 128]

RLlib 2.61 pins ``gymnasium==1.2.2``, so this recipe has its own lock (``constraints-rllib.txt``)
and its own environment; the rest of quietsky is tested on the Gymnasium of ``constraints.txt``.

Every aircraft of the scenario is an agent of RLlib's ``ParallelPettingZooEnv`` over
``FlatObservation(FixedRoster(parallel_env(...)))`` (``FixedRoster`` keeps them all present;
aircraft not airborne observe zeros with a hold-only mask, and their actions are ignored), all
mapped to one shared RLModule. The module is RLlib's default PPO MLP (separate actor and
critic, new API stack) with the env's action mask, read from the flat observation's
``action_mask`` columns, added to the logits as ``log(mask)``, so only commands that take effect
are sampled (the env would treat the others as hold, but the policy would be trained on the
command it sent, and by default ``previous_action`` observes the sent command). Sampling runs in the
driver (``num_env_runners=0``) on a two-CPU local Ray. Each iteration collects ``--frames`` env
steps (each of them one agent step per aircraft, absent ones included) and runs PPO on them
(2 epochs, minibatches of 2048 aircraft-steps). Prints one line per iteration: env steps, the
shared module's three losses (averaged over all aircraft rows, so the hold-only rows of absent
aircraft pull the entropy down), and RLlib's mean team return (summed over aircraft) of the
episodes that ended during the iteration (``n/a`` where none did; a lakeside episode is about
230 env steps, so with 128 per iteration one ends in every second iteration or so). With
``--masked-actions error`` the env raises on any masked command, which checks the masking.

Runs with the same ``--seed`` print the same numbers only under a fixed ``PYTHONHASHSEED``:
RLlib's sampling path orders the agent ids through Python sets, so the string hash seed changes
which aircraft gets which random draw.
"""

from __future__ import annotations

import argparse
import logging
import math

import ray
from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.algorithms.ppo.torch.default_ppo_torch_rl_module import DefaultPPOTorchRLModule
from ray.rllib.core.columns import Columns
from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
from ray.rllib.core.rl_module.rl_module import RLModuleSpec
from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv
from ray.rllib.utils.framework import try_import_torch
from ray.rllib.utils.torch_utils import FLOAT_MIN
from ray.tune.registry import register_env

from quietsky.env import parallel_env
from quietsky.env.wrappers import FixedRoster, FlatObservation

torch, _ = try_import_torch()

ENV_NAME = "quietsky_fixed_roster_flat"
MODULE_ID = "shared"  # every aircraft maps to this one RLModule


class MaskedPPOModule(DefaultPPOTorchRLModule):
    """RLlib's default PPO module with the action mask (columns ``model_config["mask"]`` of
    the flat observation) applied to the logits; the critic sees the whole observation."""

    def _mask(self, batch: dict, out: dict) -> dict:
        lo, hi = self.model_config["mask"]
        mask = batch[Columns.OBS][..., lo:hi]
        out[Columns.ACTION_DIST_INPUTS] = out[Columns.ACTION_DIST_INPUTS] + torch.clamp(
            torch.log(mask), min=FLOAT_MIN
        )
        return out

    def _forward(self, batch: dict, **kwargs) -> dict:
        return self._mask(batch, super()._forward(batch, **kwargs))

    def _forward_train(self, batch: dict, **kwargs) -> dict:
        return self._mask(batch, super()._forward_train(batch, **kwargs))


def make_env(config: dict) -> ParallelPettingZooEnv:
    """RLlib's env creator; ``config`` (``env_config``) holds :class:`EnvConfig` fields."""
    flat = FlatObservation(FixedRoster(parallel_env(**config)))
    env = ParallelPettingZooEnv(flat)
    # schedule order, not the order of a set (RLlib's wrapper builds them from one)
    env.possible_agents = list(flat.possible_agents)
    env.agents = list(flat.possible_agents)
    return env


def build(scenario: str, frames: int, seed: int, masked_actions: str = "hold"):
    register_env(ENV_NAME, make_env)
    env_config = {"scenario": scenario, "masked_actions": masked_actions}
    flat = FlatObservation(FixedRoster(parallel_env(**env_config)))
    mask = flat.slices["action_mask"]
    # every aircraft acts at every env step: a batch of `frames` env steps is this many rows
    rows = frames * len(flat.possible_agents)
    module = RLModuleSpec(
        module_class=MaskedPPOModule,
        model_config={"fcnet_hiddens": [64, 64], "mask": (mask.start, mask.stop)},
    )
    config = (
        PPOConfig()
        # RLlib's env check steps the env with unmasked random actions, which "error" rejects
        .environment(
            ENV_NAME, env_config=env_config, disable_env_checking=masked_actions == "error"
        )
        .framework("torch")
        .env_runners(num_env_runners=0, num_envs_per_env_runner=1)
        .learners(num_learners=0)
        .multi_agent(
            policies={MODULE_ID},
            policy_mapping_fn=lambda agent_id, episode, **kwargs: MODULE_ID,
            count_steps_by="agent_steps",  # batch and minibatch sizes count module rows
        )
        .rl_module(rl_module_spec=MultiRLModuleSpec(rl_module_specs={MODULE_ID: module}))
        .training(
            train_batch_size_per_learner=rows,
            minibatch_size=min(2048, rows),
            num_epochs=2,
            lr=3e-4,
            gamma=0.99,
            lambda_=0.95,
            entropy_coeff=0.01,
            vf_clip_param=10.0,
            grad_clip=1.0,
        )
        .debugging(seed=seed, log_level="ERROR")
    )
    return config.build_algo()


def _get(d: dict, *keys, default=float("nan")):
    for k in keys:
        if not isinstance(d, dict) or k not in d:
            return default
        d = d[k]
    return d


def train(
    scenario: str = "lakeside",
    iterations: int = 3,
    frames: int = 128,
    seed: int = 0,
    masked_actions: str = "hold",
):
    ray.init(
        num_cpus=2,
        include_dashboard=False,
        log_to_driver=False,
        logging_level=logging.ERROR,
        configure_logging=True,
    )
    logging.getLogger("ray.rllib").setLevel(logging.ERROR)  # "running PPO on the new API stack"
    try:
        algo = build(scenario, frames, seed, masked_actions)
        rows = []
        for k in range(iterations):
            res = algo.train()
            learner = _get(res, "learners", MODULE_ID, default={})
            ret = _get(res, "env_runners", "episode_return_mean")
            row = {
                "iteration": k + 1,
                "steps": int(_get(res, "env_runners", "num_env_steps_sampled", default=0)),
                "policy_loss": float(_get(learner, "policy_loss")),
                "vf_loss": float(_get(learner, "vf_loss")),
                "entropy": float(_get(learner, "entropy")),
                "episode_return": float(ret),
            }
            rows.append(row)
            ep = "n/a" if math.isnan(row["episode_return"]) else f"{row['episode_return']:.2f}"
            print(
                f"iteration {row['iteration']}: {row['steps']} env steps, "
                f"policy loss {row['policy_loss']:.4f} vf loss {row['vf_loss']:.4f} "
                f"entropy {row['entropy']:.4f}, mean episode return {ep}",
                flush=True,
            )
        algo.stop()
        return rows
    finally:
        ray.shutdown()


def main() -> int:
    ap = argparse.ArgumentParser(description="PPO on quietsky with RLlib")
    ap.add_argument("--scenario", default="lakeside")
    ap.add_argument("--iterations", type=int, default=3)
    ap.add_argument("--frames", type=int, default=128, help="env steps per iteration")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--masked-actions",
        choices=("hold", "error"),
        default="hold",
        help="what the env does with a masked command: treat it as hold, or raise (a check that "
        "the module's masking works)",
    )
    a = ap.parse_args()
    train(a.scenario, a.iterations, a.frames, a.seed, a.masked_actions)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

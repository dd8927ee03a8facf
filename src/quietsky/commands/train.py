"""One training run's typed configuration (``quietsky train``): :class:`RunConfig`.

:meth:`RunConfig.from_args` is the one place the command line's namespace becomes a
configuration; the command then reads only the :class:`RunConfig`. The env and PPO settings
come from :func:`quietsky.agent.config.make_train_config` (presets, overrides, rho-conditioned
runs), as in a sweep's cells, so the same options give the same run.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

from quietsky.agent.config import (
    Budget,
    ModelConfig,
    PPOConfig,
    TrainConfig,
    conditioned_env,
    make_train_config,
)
from quietsky.env.config import EnvConfig, dcb_overrides
from quietsky.errors import ConfigError

#: the training budget when the command line gives none, minutes
DEFAULT_MINUTES = 5.0


@dataclass(frozen=True)
class RunConfig:
    """Everything ``quietsky train`` needs: what is trained, for how long, and where."""

    scenario: str
    """built-in name or path of the scenario trained on (the env's)"""
    env: EnvConfig
    """the training env"""
    model: ModelConfig
    """the policy network (its feature counts are those of the env's observation)"""
    ppo: PPOConfig
    """PPO hyper-parameters (the preset's, with the run's overrides)"""
    budget: Budget
    """when training stops: the first of its updates, env steps and minutes reached"""
    out: Path
    """the run directory"""
    preset: str = "fast"
    """PPO preset: fast or paper"""
    env_preset: str = "default"
    """env preset: default (corrected MDP), paper (the reference's), rich, risk, rich-risk,
    rich-route-risk, rich-risk-priority, rich-route-risk-priority, rich-risk-plan,
    rich-route-risk-plan, rich-risk-los-plan, rich-risk-jitter"""
    seed: int = 0
    """random seed: one seed gives one result"""
    snapshot_every: int | None = None
    """keep best.pt as it stands every this many updates in snapshots/ (a multiple of the
    preset's evaluation interval; for learning curves)"""
    resume: bool = False
    """continue the run in the run directory from its last checkpoint"""
    device: str = "cpu"
    """torch device (cpu, cuda, cuda:1, ...)"""
    allow_scenario_change: bool = False
    """resume although the scenario file changed since the run started"""

    def __post_init__(self) -> None:
        from quietsky.agent.ppo import check_snapshot_every

        if self.env.scenario != self.scenario:
            raise ConfigError(
                f"the env's scenario {self.env.scenario!r} is not the run's {self.scenario!r}"
            )
        if self.model != model_config(self.env, self.ppo):
            raise ConfigError("the model configuration does not match the env and PPO settings")
        check_snapshot_every(self.snapshot_every, self.ppo.eval_every)

    @property
    def train_config(self) -> TrainConfig:
        """What :func:`quietsky.experiments.train.run_training` trains."""
        return TrainConfig(self.env, self.ppo, self.seed)

    @property
    def rho_label(self) -> str:
        """The training rho as the command line gave it: ``R``, ``LO:HI`` or ``A,B,...``."""
        env = self.env
        if env.rho_range is not None:
            return f"{env.rho_range[0]:g}:{env.rho_range[1]:g}"
        if env.rho_values is not None:
            return ",".join(f"{r:g}" for r in env.rho_values)
        return f"{env.rho:g}"

    @classmethod
    def from_args(cls, ns) -> RunConfig:
        """The run ``quietsky train`` was asked for, from its parsed arguments (left as they
        are)."""
        rho, extra = ns.rho, cast(dict[str, Any], {})
        if isinstance(ns.rho, tuple):
            rho, extra = conditioned_env(rho_range=ns.rho)
        elif isinstance(ns.rho, list):
            rho, extra = conditioned_env(rho_values=ns.rho)
        if ns.energy_weight:
            extra.update(energy_weight=ns.energy_weight, energy_term=ns.energy_term)
        extra.update(dcb_overrides(ns.dcb, ns.dcb_node, ns.dcb_replan))
        cfg = make_train_config(
            rho, ns.preset, ns.seed, ns.env_preset, ns.threads, scenario=ns.scenario,
            norm_adv_by=ns.adv_norm, rho_knots=ns.rho_knots, anneal_lr=ns.anneal_lr,
            imitate=ns.imitate, imitate_updates=ns.imitate_updates or 0,
            imitate_smoothing=ns.imitate_smoothing, select_by=ns.select_by,
            eval_jitter_s=ns.eval_jitter, **extra,
        )  # fmt: skip
        given = ns.updates is not None or ns.steps is not None or ns.minutes is not None
        budget = Budget(
            updates=ns.updates,
            env_steps=ns.steps,
            minutes=ns.minutes if given else DEFAULT_MINUTES,
        )
        out = Path(ns.out or default_out(cfg.env, ns.preset, ns.seed))
        return cls(
            scenario=ns.scenario,
            env=cfg.env,
            model=model_config(cfg.env, cfg.ppo),
            ppo=cfg.ppo,
            budget=budget,
            out=out,
            preset=ns.preset,
            env_preset=ns.env_preset,
            seed=ns.seed,
            snapshot_every=ns.snapshot_every,
            resume=ns.resume,
            device=ns.device,
            allow_scenario_change=ns.allow_scenario_change,
        )


def model_config(env: EnvConfig, ppo: PPOConfig) -> ModelConfig:
    """The network a run of ``env`` and ``ppo`` trains (as :func:`quietsky.agent.ppo.new_model`
    builds it)."""
    from quietsky.env.observation import feature_counts

    n_own, n_intr = feature_counts(env.obs_features, env.rho_input)
    return dataclasses.replace(ppo.model, own_features=n_own, intruder_features=n_intr)


def default_out(env: EnvConfig, preset: str, seed: int) -> str:
    """``runs/rho<R>[-energy<W>]-<preset>-seed<S>``; a conditioned run's ``<R>`` is
    ``<LO>-<HI>-conditioned``."""
    from quietsky.experiments.sweep.config import rho_text

    choices = env.rho_choices
    if choices:
        name = f"{rho_text(min(choices))}-{rho_text(max(choices))}-conditioned"
    else:
        name = rho_text(env.rho)
    energy = f"-energy{rho_text(env.energy_weight)}" if env.energy_weight else ""
    return f"runs/rho{name}{energy}-{preset}-seed{seed}"

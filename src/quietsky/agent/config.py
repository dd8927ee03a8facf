"""Training configuration: the model's sizes, PPO hyper-parameters and presets, the run
configuration (env, PPO, seed, threads) and the training budget."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import ClassVar

from quietsky.env.vector import ENV_PRESETS, EnvConfig
from quietsky.errors import ConfigError
from quietsky.limits import MAX_MINUTES

NORM_ADV_SCOPES = ("minibatch", "env")
VALUE_LOSSES = ("mse", "huber")
#: rules a run can imitate first (PPOConfig.imitate): the baselines without randomness
IMITATION_RULES = ("layer-by-route", "climb-avoid", "always-climb", "hold-lowest")
#: what picks best.pt among the periodic evaluations, and the evaluation key it compares
SELECTIONS = {"return": "return_per_aircraft", "front": "selection_score"}


@dataclass(frozen=True)
class ModelConfig:
    """The D2MAV-A network's sizes (quietsky.agent.model)."""

    own_features: int = 5
    """ownship features per aircraft (F; a rho-conditioned policy's last one is its rho)"""
    intruder_features: int = 3
    """features per intruder row (G)"""
    hidden: int = 256
    """encoder and attention width"""
    trunk: int = 512
    """width of the two shared trunk layers"""
    leaky_slope: float = 0.2
    """negative slope of the LeakyReLU activations"""
    num_actions: int = 3
    """commands per aircraft: descend, hold, climb"""
    rho_knots: tuple[float, ...] = ()
    """per-rho heads of a rho-conditioned policy: their rho knots, increasing; (): one head"""

    def __post_init__(self) -> None:
        for name in ("own_features", "intruder_features", "hidden", "trunk", "num_actions"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigError(f"{name} must be an integer >= 1, got {v!r}")
        object.__setattr__(self, "rho_knots", check_knots(self.rho_knots))


def check_knots(knots) -> tuple[float, ...]:
    """``knots`` as a tuple of floats, strictly increasing (a ConfigError otherwise); ``()``
    or two or more values."""
    k = tuple(float(v) for v in knots)
    if len(k) == 1 or any(b <= a for a, b in zip(k, k[1:])):
        raise ConfigError(f"rho_knots must be two or more increasing values, got {knots!r}")
    return k


@dataclass(frozen=True)
class PPOConfig:
    """PPO hyper-parameters, the model's widths, evaluation and checkpoint intervals."""

    #: the allowed values of the fields that have a fixed set
    CHOICES: ClassVar[dict[str, tuple[str, ...]]] = {
        "value_loss": VALUE_LOSSES,
        "norm_adv_by": NORM_ADV_SCOPES,
        "imitate": IMITATION_RULES,
        "select_by": tuple(SELECTIONS),
    }

    hidden: int = 64
    """model encoder and attention width"""
    trunk: int = 128
    """model trunk width"""
    num_envs: int = 16
    """envs simulated side by side in each rollout"""
    rollout_steps: int = 32
    """decision steps per env per update"""
    learning_rate: float = 5e-4
    """Adam learning rate"""
    adam_eps: float = 1e-5
    """Adam epsilon"""
    anneal_lr: bool = False
    """decay the learning rate linearly to 0 over the budget's updates (with an updates
    budget)"""
    gamma: float = 0.99
    """discount factor per decision step"""
    gae_lambda: float = 0.95
    """GAE lambda"""
    epochs: int = 4
    """passes over each rollout"""
    minibatch_size: int = 4096
    """samples (aircraft transitions) per gradient step"""
    clip_coef: float = 0.2
    """PPO clipping of the probability ratio"""
    vf_coef: float = 0.5
    """weight of the value loss"""
    value_loss: str = "mse"
    """value loss: mse or huber (delta 1)"""
    ent_coef: float = 0.01
    """weight of the entropy bonus"""
    max_grad_norm: float | None = 0.5
    """gradient-norm clipping; None: none"""
    norm_adv: bool = True
    """normalise advantages"""
    norm_adv_by: str = "minibatch"
    """where advantages are normalised: minibatch (each minibatch) or env (each env's samples
    of the rollout, once per update: in a rho-conditioned run every env has its own rho, so each
    rho's advantages get the same scale instead of the noisiest rho's)"""
    rho_knots: tuple[float, ...] = ()
    """a rho-conditioned policy's per-rho heads (model.py): their rho knots, increasing; () (none
    on the command line): one head"""
    imitate: str = ""
    """a rule (a baseline without randomness) whose commands the first imitate_updates
    updates copy before PPO: the rule flies the rollouts and the model learns its commands
    (cross-entropy) and their values; empty: none"""
    imitate_updates: int = 0
    """updates of imitation (with imitate)"""
    imitate_smoothing: float = 0.1
    """label smoothing of the imitation: the share of the target spread over the other valid
    commands, so the policy PPO starts from still explores (0: plain cross-entropy)"""
    select_by: str = "return"
    """what picks best.pt among the evaluations: return (mean return per aircraft) or front
    (the rho-weighted sum of the front's normalised noise and LOS, both protocols averaged:
    quietsky.experiments.front.selection_score; one rho per run)"""
    eval_every: int = 10
    """updates between evaluations"""
    eval_episodes: int = 4
    """episodes of each evaluation"""
    eval_greedy: bool = True
    """evaluations fly the most likely valid command instead of a sample"""
    eval_jitter_s: float = 0.0
    """departure jitter (s) of the evaluation episodes (EnvConfig.departure_jitter_s), so
    best.pt is chosen on schedules the study does not report; 0: the run's own env"""
    checkpoint_every: int = 5
    """updates between last.pt checkpoints"""
    num_threads: int = 2
    """torch CPU threads of the optimisation (fixed: part of the run's configuration, one
    thread count gives one result)"""

    def __post_init__(self) -> None:
        ints = (
            "hidden",
            "trunk",
            "num_envs",
            "rollout_steps",
            "epochs",
            "minibatch_size",
            "eval_every",
            "eval_episodes",
            "checkpoint_every",
            "num_threads",
        )
        for name in ints:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigError(f"{name} must be an integer >= 1, got {v!r}")
        if self.imitate not in ("",) + IMITATION_RULES:
            raise ConfigError(
                f"imitate must be one of {', '.join(IMITATION_RULES)} (or empty: none), "
                f"got {self.imitate!r}"
            )
        n = self.imitate_updates
        if isinstance(n, bool) or not isinstance(n, int) or n < 0:
            raise ConfigError(f"imitate_updates must be an integer >= 0, got {n!r}")
        jt = self.eval_jitter_s
        if isinstance(jt, bool) or not isinstance(jt, (int, float)) or not 0.0 <= jt <= 3600.0:
            raise ConfigError(f"eval_jitter_s must be a number in [0, 3600] s, got {jt!r}")
        sm = self.imitate_smoothing
        if isinstance(sm, bool) or not isinstance(sm, (int, float)) or not 0.0 <= sm < 1.0:
            raise ConfigError(f"imitate_smoothing must be a number in [0, 1), got {sm!r}")
        if bool(self.imitate) != (n > 0):
            raise ConfigError(
                "imitate and imitate_updates go together: a rule and a number of updates > 0"
            )
        if self.select_by not in SELECTIONS:
            raise ConfigError(
                f"select_by must be one of {', '.join(SELECTIONS)}, got {self.select_by!r}"
            )
        if self.norm_adv_by not in NORM_ADV_SCOPES:
            raise ConfigError(
                f"norm_adv_by must be one of {', '.join(NORM_ADV_SCOPES)}, got {self.norm_adv_by!r}"
            )
        object.__setattr__(self, "rho_knots", check_knots(self.rho_knots))
        if self.value_loss not in VALUE_LOSSES:
            raise ConfigError(f"value_loss must be 'mse' or 'huber', got {self.value_loss!r}")
        for name in ("gamma", "gae_lambda"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ConfigError(f"{name} must be in [0, 1], got {getattr(self, name)!r}")
        if not self.learning_rate > 0:
            raise ConfigError(f"learning_rate must be > 0, got {self.learning_rate!r}")

    @property
    def model(self) -> ModelConfig:
        return ModelConfig(hidden=self.hidden, trunk=self.trunk, rho_knots=self.rho_knots)


#: Named presets (data). ``paper``: the reference hyperparameters of spec 7.2 on the 256-unit
#: model. ``fast``: our default for a 2-core CPU: a 64/128-unit model (16x fewer multiply-adds,
#: which is what bounds a CPU), 16 envs x 32 steps (~16k samples per update), standard PPO
#: settings (lr 5e-4, clip 0.2, 4 epochs, advantage normalisation, entropy 0.01, gradient
#: clipping) and gamma 0.99 so that a climb's benefit, spread over the rest of a ~10-minute
#: flight, is seen.
PPO_PRESETS: dict[str, PPOConfig] = {
    "fast": PPOConfig(),
    "paper": PPOConfig(
        hidden=256,
        trunk=512,
        num_envs=5,
        rollout_steps=32,
        learning_rate=1e-5,
        adam_eps=1e-7,
        gamma=0.95,
        gae_lambda=0.95,
        epochs=6,
        minibatch_size=512,
        clip_coef=0.4,
        vf_coef=0.01,
        value_loss="huber",
        ent_coef=1e-3,
        max_grad_norm=None,
        norm_adv=False,
        eval_every=50,
        eval_episodes=2,
        checkpoint_every=25,
    ),
}


@dataclass(frozen=True)
class TrainConfig:
    env: EnvConfig = field(default_factory=EnvConfig)
    """the training env"""
    ppo: PPOConfig = field(default_factory=PPOConfig)
    """PPO hyper-parameters"""
    seed: int = 0
    """random seed: one seed gives one result"""

    def to_dict(self) -> dict:
        return {
            "env": dataclasses.asdict(self.env),
            "ppo": dataclasses.asdict(self.ppo),
            "seed": self.seed,
        }

    @classmethod
    def from_dict(cls, d: dict) -> TrainConfig:
        env = dict(d["env"])
        for name in ("rho_range", "rho_values"):  # JSON has lists
            if env.get(name) is not None:
                env[name] = tuple(env[name])
        return cls(EnvConfig(**env), PPOConfig(**d["ppo"]), int(d["seed"]))


def make_train_config(
    rho: float,
    preset: str = "fast",
    seed: int = 0,
    env_preset: str = "default",
    threads: int | None = None,
    norm_adv_by: str | None = None,
    rho_knots: tuple[float, ...] | None = None,
    anneal_lr: bool = False,
    imitate: str = "",
    imitate_updates: int = 0,
    imitate_smoothing: float | None = None,
    select_by: str | None = None,
    eval_jitter_s: float | None = None,
    **env_overrides,
) -> TrainConfig:
    """A preset's configuration for ``rho``; ``threads`` overrides its ``num_threads``,
    ``norm_adv_by`` its advantage normalisation (None: ``env`` for a rho-conditioned env, whose
    envs each have their own rho, else the preset's), ``rho_knots`` the per-rho heads of a
    conditioned policy (None: :func:`default_knots`; ``()``: one head); ``anneal_lr`` decays the
    learning rate linearly to 0 over an updates budget; ``imitate`` a rule the first
    ``imitate_updates`` updates copy, with label smoothing ``imitate_smoothing`` (None: the
    preset's); ``select_by`` what picks ``best.pt`` (None: the preset's; ``front`` needs one
    rho, not a conditioned env); ``eval_jitter_s`` the evaluation episodes' departure jitter
    (None: the preset's, 0)."""
    if preset not in PPO_PRESETS:
        raise ConfigError(f"unknown preset {preset!r}; expected one of {', '.join(PPO_PRESETS)}")
    if env_preset not in ENV_PRESETS:
        raise ConfigError(
            f"unknown env preset {env_preset!r}; expected one of {', '.join(ENV_PRESETS)}"
        )
    env = ENV_PRESETS[env_preset].with_(rho=rho, **env_overrides)
    ppo = PPO_PRESETS[preset]
    if threads is not None:
        ppo = dataclasses.replace(ppo, num_threads=threads)
    if env.rho_choices is not None:
        norm_adv_by = norm_adv_by or "env"
        rho_knots = default_knots(env) if rho_knots is None else rho_knots
    elif rho_knots:
        raise ConfigError("rho_knots needs a rho-conditioned env (rho_range or rho_values)")
    if norm_adv_by is not None:
        ppo = dataclasses.replace(ppo, norm_adv_by=norm_adv_by)
    if rho_knots is not None:
        ppo = dataclasses.replace(ppo, rho_knots=tuple(rho_knots))
    if anneal_lr:
        ppo = dataclasses.replace(ppo, anneal_lr=True)
    if imitate or imitate_updates:
        ppo = dataclasses.replace(ppo, imitate=imitate, imitate_updates=imitate_updates)
    if imitate_smoothing is not None:
        ppo = dataclasses.replace(ppo, imitate_smoothing=float(imitate_smoothing))
    if select_by is not None:
        ppo = dataclasses.replace(ppo, select_by=select_by)
    if eval_jitter_s is not None:
        ppo = dataclasses.replace(ppo, eval_jitter_s=float(eval_jitter_s))
    if ppo.select_by == "front" and env.rho_choices is not None:
        raise ConfigError(
            "select_by 'front' keeps the best point of one rho; a rho-conditioned policy is "
            "selected by return"
        )
    return TrainConfig(env, ppo, seed)


def conditioned_env(
    rho_range: tuple[float, float] | None = None, rho_values=None
) -> tuple[float, dict]:
    """``(rho, env overrides)`` of a rho-conditioned run drawing from ``rho_range`` or from the
    list ``rho_values``: rho is the middle of the span (the env's own, used by evaluation when
    no rho is given)."""
    if rho_values is not None:
        vals = tuple(float(v) for v in rho_values)
        extra = {"rho_input": True, "rho_values": vals}
    else:
        assert rho_range is not None
        vals = tuple(float(v) for v in rho_range)
        extra = {"rho_input": True, "rho_range": vals}
    return 0.5 * (min(vals) + max(vals)), extra


#: knots of a rho range's per-rho heads (a list's are its own values)
RANGE_KNOTS = 5


def default_knots(env: EnvConfig) -> tuple[float, ...]:
    """The per-rho heads of a conditioned env: a list's distinct values, or ``RANGE_KNOTS``
    evenly spaced over a range; ``()`` (one head) when it has a single value."""
    if env.rho_values is not None:
        knots = tuple(sorted(set(env.rho_values)))
    else:
        assert env.rho_range is not None
        lo, hi = env.rho_range
        knots = tuple(lo + (hi - lo) * k / (RANGE_KNOTS - 1) for k in range(RANGE_KNOTS))
    return knots if len(set(knots)) > 1 else ()


@dataclass(frozen=True)
class Budget:
    """When to stop: the first of total updates, total env steps, or training minutes."""

    updates: int | None = None
    """total PPO updates"""
    env_steps: int | None = None
    """total env steps (4 s x envs)"""
    minutes: float | None = None
    """training wall-clock minutes (at least one update always runs)"""

    def __post_init__(self) -> None:
        if self.updates is None and self.env_steps is None and self.minutes is None:
            raise ConfigError("give a budget: updates, env_steps or minutes")
        limits = {"updates": 10**9, "env_steps": 10**15, "minutes": MAX_MINUTES}
        for name, limit in limits.items():
            v = getattr(self, name)
            if v is None:
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(f"budget {name} must be a finite number, got {v!r}")
            if not 0 < v <= limit:
                raise ConfigError(f"budget {name} must be in (0, {limit:g}], got {v!r}")

    def spent(self, update: int, env_steps: int, seconds: float) -> bool:
        return (
            (self.updates is not None and update >= self.updates)
            or (self.env_steps is not None and env_steps >= self.env_steps)
            or (self.minutes is not None and seconds >= 60.0 * self.minutes)
        )

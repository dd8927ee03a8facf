"""The env's configuration: :class:`EnvConfig` (every argument of ``quietsky/Network-v1``, the
env card in :mod:`quietsky.env.vector` describes them), the named presets and the horizon
check."""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

from quietsky.dcb import check_dcb_nodes
from quietsky.env.observation import (
    FEATURE_SETS,
    INTRUDER_MODES,
    PREVIOUS_ACTION_MODES,
    ObservationConfig,
)
from quietsky.env.reward import REWARD_VARIANTS, SEPARATION_TERMS, check_energy_weights
from quietsky.errors import ConfigError, UnknownArgumentError
from quietsky.sim.config import SIM_PRESETS, SimConfig

MASKED_ACTION_MODES = ("hold", "error")
BACKENDS = ("builtin", "bluesky")


@dataclass(frozen=True)
class EnvConfig:
    scenario: str = "south-austin"  # built-in name or path
    rho: float = 0.5  # noise weight in [0, 1]: 0 separation only, 1 noise only
    num_intruders: int = 16  # K intruder rows
    intruder_mode: str = "all"  # "all" | "paper"
    reward: str = "default"  # "default" | "paper"
    previous_action: str = "sent"  # "sent" | "effective"
    masked_actions: str = "hold"  # "hold" | "error"
    timing: str = "default"  # "default" | "paper"
    # |dz| below which another aircraft counts in n_same; None: the scenario's LOS distance,
    # capped at its layer spacing (South Austin: 150 m)
    vertical_threshold_m: float | None = None
    lambda_sep: float = 0.1  # weight per same-layer neighbour in the separation term
    max_episode_s: float = 4 * 3600.0  # truncation limit
    backend: str = "builtin"  # "builtin" | "bluesky" (quietsky[bluesky], one env per process)
    obs_features: str = "base"  # "base" (the reference's information) | "rich" (observation.py)
    separation_term: str = "count"  # "count" (n_same, spec 5.3) | "risk" (reward.py)
    # rho-conditioned policies: the env's rho is an ownship feature; with rho_range each env
    # draws its rho uniformly from [lo, hi] at every episode start (training), with rho_values
    # uniformly from the list (a value given twice is drawn twice as often), else uses rho
    rho_input: bool = False
    rho_range: tuple[float, float] | None = None
    rho_values: tuple[float, ...] | None = None
    # energy (reward.py): the weight of the energy term (0: the two-weight reward) and its kind
    energy_weight: float = 0.0
    energy_term: str = "power"  # "power" (battery energy above level flight) | "per-climb"
    # ground-delay DCB before the episode (quietsky.dcb): node headway in s, 0 = off; per-node
    # overrides ((name, s) pairs: "vertiports", "crossings" or a vertiport id); the rolling
    # re-plan interval in s (0 = static plan). See SimConfig.
    dcb_headway_s: float = 0.0
    dcb_nodes: tuple[tuple[str, float], ...] = ()
    dcb_replan_s: float = 0.0

    def __post_init__(self) -> None:
        rho = self.rho
        if isinstance(rho, bool) or not isinstance(rho, (int, float)) or not 0.0 <= rho <= 1.0:
            raise ConfigError(f"rho must be a number in [0, 1], got {rho!r}")
        choices = {
            "reward": REWARD_VARIANTS,
            "masked_actions": MASKED_ACTION_MODES,
            "timing": tuple(SIM_PRESETS),
            "intruder_mode": INTRUDER_MODES,
            "obs_features": tuple(FEATURE_SETS),
            "separation_term": SEPARATION_TERMS,
            "previous_action": PREVIOUS_ACTION_MODES,
            "backend": BACKENDS,
        }
        for name, allowed in choices.items():
            if getattr(self, name) not in allowed:
                raise ConfigError(
                    f"{name} must be one of {', '.join(allowed)}, got {getattr(self, name)!r}"
                )
        self.observation  # validates num_intruders  # noqa: B018
        if self.rho_range is not None:
            rr = self.rho_range
            ok = (
                isinstance(rr, (tuple, list))
                and len(rr) == 2
                and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in rr)
                and 0.0 <= rr[0] <= rr[1] <= 1.0
            )
            if not ok:
                raise ConfigError(f"rho_range must be (lo, hi) with 0 <= lo <= hi <= 1, got {rr!r}")
            if not self.rho_input:
                raise ConfigError("rho_range needs rho_input (the policy must see its rho)")
            object.__setattr__(self, "rho_range", (float(rr[0]), float(rr[1])))
        if self.rho_values is not None:
            rv = self.rho_values
            ok = (
                isinstance(rv, (tuple, list))
                and len(rv) >= 1
                and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in rv)
                and all(0.0 <= v <= 1.0 for v in rv)
            )
            if not ok:
                raise ConfigError(
                    f"rho_values must be a non-empty list of numbers in [0, 1], got {rv!r}"
                )
            if self.rho_range is not None:
                raise ConfigError("give rho_range or rho_values, not both")
            if not self.rho_input:
                raise ConfigError("rho_values needs rho_input (the policy must see its rho)")
            object.__setattr__(self, "rho_values", tuple(float(v) for v in rv))
        if self.reward == "paper" and self.separation_term != "count":
            raise ConfigError(
                "separation_term 'risk' needs reward 'default' (the paper reward is the "
                "reference's count term)"
            )
        if self.reward == "paper" and self.energy_weight:
            raise ConfigError("energy_weight needs reward 'default' (the paper reward has none)")
        hi_rho = max(self.rho_choices) if self.rho_choices else rho
        check_energy_weights(hi_rho, self.energy_weight, self.energy_term)
        if self.vertical_threshold_m is not None and not self.vertical_threshold_m > 0:
            raise ConfigError(
                f"vertical_threshold_m must be > 0, got {self.vertical_threshold_m!r}"
            )
        if not self.lambda_sep >= 0:
            raise ConfigError(f"lambda_sep must be >= 0, got {self.lambda_sep!r}")
        if isinstance(self.dcb_headway_s, bool) or not isinstance(self.dcb_headway_s, (int, float)):
            raise ConfigError(f"dcb_headway_s must be a number, got {self.dcb_headway_s!r}")
        for name in ("dcb_replan_s",):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ConfigError(f"{name} must be a number, got {v!r}")
        object.__setattr__(self, "dcb_nodes", check_dcb_nodes(self.dcb_nodes))
        self.sim  # validates the DCB fields (SimConfig)  # noqa: B018

    @property
    def rho_choices(self) -> tuple[float, ...] | None:
        """The rho values a training env draws from (``rho_range``: its two ends), or None
        when every episode uses ``rho``."""
        return self.rho_range or self.rho_values

    def at_rho(self, rho: float) -> EnvConfig:
        """This env with every episode at ``rho`` (how a conditioned policy is evaluated)."""
        return replace(self, rho=rho, rho_range=None, rho_values=None)

    @property
    def observation(self) -> ObservationConfig:
        return ObservationConfig(
            self.num_intruders,
            self.intruder_mode,
            self.previous_action,
            self.obs_features,
            self.rho_input,
        )

    @property
    def sim(self) -> SimConfig:
        return replace(
            SIM_PRESETS[self.timing],
            max_episode_s=self.max_episode_s,
            dcb_headway_s=float(self.dcb_headway_s),
            dcb_nodes=self.dcb_nodes,
            dcb_replan_s=float(self.dcb_replan_s),
        )

    def with_(self, **changes) -> EnvConfig:
        unknown = set(changes) - {f.name for f in fields(self)}
        if unknown:
            raise UnknownArgumentError(f"unknown env argument(s): {', '.join(sorted(unknown))}")
        return replace(self, **changes)


ENV_PRESETS = {
    "default": EnvConfig(),
    "paper": EnvConfig(num_intruders=50, intruder_mode="paper", reward="paper", timing="paper"),
    "rich": EnvConfig(obs_features="rich"),
    "risk": EnvConfig(separation_term="risk"),
    "rich-risk": EnvConfig(obs_features="rich", separation_term="risk"),
}


def check_horizon(net, config: EnvConfig) -> None:
    """A :class:`ConfigError` unless some flight departs within the episode time limit (an
    episode without flights would report zeros as if they were results)."""
    deps = net.ac_dep_time_s
    if deps.size == 0:
        raise ConfigError(f"scenario {net.scenario.name!r}: the schedule has no flights")
    if deps.min() >= config.max_episode_s:
        raise ConfigError(
            f"scenario {net.scenario.name!r}: no flight departs within the episode limit of "
            f"{config.max_episode_s:g} s (the first departs at {deps.min():g} s); an episode "
            "would hold no flights"
        )

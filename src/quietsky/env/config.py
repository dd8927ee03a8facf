"""The env's configuration: :class:`EnvConfig` (every argument of ``quietsky/Network-v2``, the
env card in :mod:`quietsky.env.vector` describes them), the named presets and the horizon
check."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import ClassVar

from quietsky.dcb import check_dcb_nodes
from quietsky.env.observation import (
    FEATURE_SETS,
    INTRUDER_MODES,
    PREVIOUS_ACTION_MODES,
    ObservationConfig,
)
from quietsky.env.reward import (
    ENERGY_TERMS,
    REWARD_VARIANTS,
    SEPARATION_TERMS,
    check_energy_weights,
)
from quietsky.errors import ConfigError, UnknownArgumentError
from quietsky.sim.config import SIM_PRESETS, SimConfig

MASKED_ACTION_MODES = ("hold", "error")
BACKENDS = ("builtin", "bluesky")

#: the fields of EnvConfig with a fixed set of values (checked in ``__post_init__``)
ENV_CHOICES: dict[str, tuple[str, ...]] = {
    "reward": REWARD_VARIANTS,
    "masked_actions": MASKED_ACTION_MODES,
    "timing": tuple(SIM_PRESETS),
    "intruder_mode": INTRUDER_MODES,
    "obs_features": tuple(FEATURE_SETS),
    "separation_term": SEPARATION_TERMS,
    "previous_action": PREVIOUS_ACTION_MODES,
    "backend": BACKENDS,
}


@dataclass(frozen=True)
class EnvConfig:
    """Every argument of the env; each field's docstring is its one description (the command
    line's help text comes from it, :mod:`quietsky.cli.fields`)."""

    #: the allowed values of the fields that have a fixed set
    CHOICES: ClassVar[dict[str, tuple[str, ...]]] = {**ENV_CHOICES, "energy_term": ENERGY_TERMS}

    scenario: str = "south-austin"
    """built-in name (south-austin, lakeside) or path to a scenario .toml"""
    rho: float = 0.5
    """noise weight in [0, 1]: 0 separation only, 1 noise only"""
    num_intruders: int = 16
    """K, the intruder rows of each observation (the nearest aircraft within 2.5 km)"""
    intruder_mode: str = "all"
    """which aircraft are intruders: all (every one in range) or paper (the reference's
    filter)"""
    reward: str = "default"
    """reward variant: default, or paper (the reference's reward exactly)"""
    previous_action: str = "sent"
    """the previous action an observation shows: sent (the command) or effective (what took
    effect)"""
    masked_actions: str = "hold"
    """a masked (ineffective) command: hold (treated as hold, the paper's MDP) or error (a
    ValueError)"""
    timing: str = "default"
    """default: 4 s decisions with 4 x 1 s substeps; paper: one 4 s step (the reference
    timing)"""
    vertical_threshold_m: float | None = None
    """|dz| below which another aircraft counts in n_same, m; None: the scenario's LOS distance,
    capped at its layer spacing (South Austin: 150 m)"""
    lambda_sep: float = 0.1
    """weight per same-layer neighbour in the separation term"""
    max_episode_s: float = 4 * 3600.0
    """episode time limit, s: the aircraft still flying then are truncated"""
    backend: str = "builtin"
    """who flies the aircraft: builtin (the built-in simulator) or bluesky (BlueSky,
    quietsky[bluesky]; one env per process)"""
    obs_features: str = "base"
    """observation features: base (the reference's information) or rich (heading, remaining
    route, hubs, intruder bearing and closure; observation.py)"""
    separation_term: str = "count"
    """separation term of the reward: count (n_same, spec 5.3), risk (straight-line predicted
    closest approach within 60 s below d_LOS), route-risk (the same along the routes) or
    risk-los (risk, and an aircraft in LOS reads the full penalty; reward.py)"""
    rho_input: bool = False
    """rho-conditioned policies: the env's rho is an ownship feature"""
    rho_range: tuple[float, float] | None = None
    """(lo, hi): each env draws its rho uniformly from [lo, hi] at every episode start
    (training a rho-conditioned policy; needs rho_input); None: every episode uses rho"""
    rho_values: tuple[float, ...] | None = None
    """each env draws its rho uniformly from this list at every episode start, a value given
    twice drawn twice as often (needs rho_input); None: every episode uses rho"""
    energy_weight: float = 0.0
    """weight of the energy reward term (0: the two-weight reward; rho + weight <= 1, the rest
    is separation; 0.05 with energy term per-climb)"""
    energy_term: str = "power"
    """the energy term (reward.py): power (battery energy above level flight) or per-climb (a
    fixed 0.05 per climb)"""
    dcb_headway_s: float = 0.0
    """ground-delay demand-capacity balancing before the episode (quietsky.dcb): minimum
    headway in seconds between planned passages at every node (vertiports and link crossings);
    0: off"""
    dcb_nodes: tuple[tuple[str, float], ...] = ()
    """DCB headways of some nodes instead: (NAME, s) pairs, NAME vertiports, crossings or a
    vertiport id"""
    dcb_replan_s: float = 0.0
    """rolling DCB: every this many seconds, re-plan the flights not yet created around where
    the traffic is; 0: the static plan only"""
    departure_jitter_s: float = 0.0
    """each episode's schedule perturbed: every departure moved by a uniform draw in [-J, +J]
    seconds, drawn from the episode's seed (never before the first departure time; the
    ground-hold rule spaces what comes too close); 0: the scenario's schedule every episode"""

    def __post_init__(self) -> None:
        rho = self.rho
        if isinstance(rho, bool) or not isinstance(rho, (int, float)) or not 0.0 <= rho <= 1.0:
            raise ConfigError(f"rho must be a number in [0, 1], got {rho!r}")
        for name, allowed in ENV_CHOICES.items():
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
                f"separation_term {self.separation_term!r} needs reward 'default' (the paper "
                "reward is the reference's count term)"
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
        j = self.departure_jitter_s
        finite = isinstance(j, (int, float)) and not isinstance(j, bool) and math.isfinite(j)
        if not (finite and j >= 0.0):
            raise ConfigError(f"departure_jitter_s must be a number >= 0, got {j!r}")
        if j and (self.dcb_headway_s or self.dcb_nodes or self.dcb_replan_s):
            raise ConfigError(
                "departure_jitter_s needs DCB off (the DCB plan is made for the scenario's "
                "schedule)"
            )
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


JITTER_PRESET_S = 60.0  # departure jitter of the *-jitter presets, s

ENV_PRESETS = {
    "default": EnvConfig(),
    "paper": EnvConfig(num_intruders=50, intruder_mode="paper", reward="paper", timing="paper"),
    "rich": EnvConfig(obs_features="rich"),
    "risk": EnvConfig(separation_term="risk"),
    "rich-risk": EnvConfig(obs_features="rich", separation_term="risk"),
    "rich-route-risk": EnvConfig(obs_features="rich", separation_term="route-risk"),
    "rich-risk-priority": EnvConfig(obs_features="rich-priority", separation_term="risk"),
    "rich-route-risk-priority": EnvConfig(
        obs_features="rich-priority", separation_term="route-risk"
    ),
    "rich-risk-plan": EnvConfig(obs_features="rich-plan", separation_term="risk"),
    "rich-route-risk-plan": EnvConfig(obs_features="rich-plan", separation_term="route-risk"),
    "rich-risk-los-plan": EnvConfig(obs_features="rich-plan", separation_term="risk-los"),
    "rich-risk-jitter": EnvConfig(
        obs_features="rich", separation_term="risk", departure_jitter_s=JITTER_PRESET_S
    ),
}


def dcb_overrides(headway_s=None, nodes=None, replan_s=None) -> dict:
    """The EnvConfig DCB fields of a headway (s), per-node headways and a re-plan interval (s)
    as options give them; empty when none is given (the policy's own env decides)."""
    out: dict[str, float | tuple] = {}
    if headway_s is not None:
        out["dcb_headway_s"] = float(headway_s)
    if nodes:
        out["dcb_nodes"] = tuple(nodes)
    if replan_s:
        out["dcb_replan_s"] = float(replan_s)
    return out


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

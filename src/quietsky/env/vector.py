"""``quietsky/Network-v1``: the paper's MDP on any scenario, as a batched multi-agent environment
(``quietsky/SouthAustin-v1``: on the built-in South Austin network).

Env card
--------
**Agents.** Every airborne aircraft is an agent. It appears when it takes off (departures held
on the ground are not agents) and disappears when less than ``goal_distance_m`` (500 m) of its
route is left (``terminated``) or the episode hits its time limit (``truncated``). Agents share
one policy (centralised training, decentralised execution). South Austin: 136 aircraft per
episode, ~30 airborne on average, up to ~65 at once.

**Batched layout.** ``E`` envs x ``A`` slots (``A`` = the scenario's aircraft count, so a slot
never runs out). An aircraft keeps its slot from take-off to arrival; a slot is reused by a
later departure from the next step on.

**Observation** (:mod:`quietsky.env.observation`): ``own [E, A, 5]`` float32 in [0, 1] (altitude,
level-change flag, target altitude, previous action, ambient dB of the zone below);
``intr [E, A, K, 3]`` float32 in [0, 1] (distance / 2500 m, relative altitude over the layer
span, intruder's previous action) for the ``K`` nearest aircraft within 2.5 km (default K = 16,
the paper preset 50); ``intr_mask [E, A, K]`` bool; ``action_mask [E, A, 3]`` bool; ``active
[E, A]`` bool, the agents that must act.

**Action.** Discrete(3) per agent: 0 descend one layer, 1 hold, 2 climb one layer (the
reference's order). While a level change (or the take-off climb) is in progress nothing takes
effect; ``action_mask`` marks the commands that would. ``masked_actions="hold"`` (default, the
paper's MDP) accepts any command and treats the ineffective ones as hold; ``"error"`` raises
``ValueError`` when an agent sends a masked command. Values for inactive slots are ignored.

**Reward** (:mod:`quietsky.env.reward`): ``-rho * R_noise - (1 - rho) * min(0.1 * n_same, 1)``
per agent per step, with ``rho`` in [0, 1]; ``reward="paper"`` reproduces the reference
exactly. ``infos["reward_noise"]``, ``infos["reward_separation"]`` and ``infos["n_same"]``
give the terms.

**Termination and truncation.** ``terminated[e, a]``: the agent reached its goal this step.
``truncated[e, a]``: the episode reached ``max_episode_s`` with the agent still flying; its
final observation is in ``infos["final_observation"]`` so its value can be bootstrapped. An
episode ends when every scheduled aircraft has arrived (no 1,800 s empty tail) or at the limit.

**Autoreset** (``autoreset_mode = "same-step"``): an env whose episode ends in ``step`` is reset
inside that same call; the returned observation is the first of its new episode, the returned
rewards / terminated / truncated belong to the episode that ended, and
``infos["episodes"]`` lists ``{"env", "episode", "scalars", "zones"}`` for every episode that
ended (both metric protocols, :mod:`quietsky.metrics`), and ``infos["final_observation"]``
holds the observation of the step before the reset replaced it.

**Gymnasium** (:mod:`quietsky.env.gym`): the ids are registered with Gymnasium on
``import quietsky``; ``gymnasium.make(id)`` gives a single-env, fixed-roster view and
``gymnasium.make_vec(id, num_envs=N)`` a ``gymnasium.vector.VectorEnv`` over this class (one
team reward per env, per-aircraft rewards in ``infos``).

**Arguments** (:class:`EnvConfig`): scenario, rho, num_intruders, intruder_mode (``all`` |
``paper``), reward (``default`` | ``paper``), previous_action (``sent`` | ``effective``),
masked_actions (``hold`` | ``error``), timing (``default`` 4 x 1 s substeps | ``paper`` one 4 s
step), vertical_threshold_m, lambda_sep, max_episode_s, backend (``builtin`` | ``bluesky``: the
aircraft flown by a headless BlueSky, one env per process, :mod:`quietsky.bluesky`).
rho_input / rho_range (rho-conditioned policies: each env's rho is the last ownship feature;
with a range each env draws its rho, uniform, at every episode start, and the reward uses it;
``infos["episodes"]`` records it), obs_features (``base`` | ``rich``: heading, remaining route,
distance to the next hub; per
intruder bearing, closure rate, time to closest approach, crossing routes), separation_term
(``count`` | ``risk``: predicted closest approach within 60 s below d_LOS).
Presets: ``ENV_PRESETS["default"]``, ``ENV_PRESETS["paper"]`` (K = 50, paper intruder filter,
paper reward, paper timing: exactly the reference, never changed by the options beyond it),
``"rich"`` (rich observations), ``"risk"`` (risk separation term), ``"rich-risk"`` (both).

**Determinism.** The scenario is deterministic; given the same actions the env produces the
same outputs bit for bit. ``reset(seed)`` only numbers episodes (policies own their randomness).

**Version history.** v1 (quietsky 0.2): the aircraft fly bank-limited turns through fly-by
waypoints (spec 2.6) in both timings, and the paper timing flies the reference's take-off
(one 4 s north step, t = 0 departures created at 4 s), its vertical-speed rule after a capture,
altitude keys and ownship-only LOS flags; episodes differ from v0's. v0 (quietsky 0.1): first
release (aircraft on the route polyline with instant heading changes); retired.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

from quietsky.dcb import check_dcb_nodes
from quietsky.env.observation import (
    FEATURE_SETS,
    INTRUDER_MODES,
    PREVIOUS_ACTION_MODES,
    Observation,
    ObservationConfig,
    build_observation,
    pair_table,
)
from quietsky.env.reward import (
    REWARD_VARIANTS,
    SEPARATION_TERMS,
    Reward,
    RewardTerms,
    check_energy_weights,
)
from quietsky.errors import ConfigError, UnknownArgumentError
from quietsky.metrics import LATER_METRICS, empty_metric_fields
from quietsky.network import build_network
from quietsky.noise import npd_curve
from quietsky.registry import ALIASES, ENV_ID, REGISTRY
from quietsky.scenario import load_scenario
from quietsky.sim.core import SIM_PRESETS, SimConfig, Simulator
from quietsky.sim.state import LATER_STATE_FIELDS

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


class VectorEnv:
    """``num_envs`` episodes of the scenario in lockstep; arrays in, arrays out."""

    metadata = {"env_id": ENV_ID, "autoreset_mode": "same-step"}

    def __init__(
        self,
        config: EnvConfig | None = None,
        num_envs: int = 1,
        network=None,
        autoreset: bool = True,
    ) -> None:
        """``autoreset=False`` leaves a finished env finished (its steps do nothing) until
        :meth:`reset`; the PettingZoo adapter uses that."""
        self.config = config or EnvConfig()
        self.autoreset = autoreset
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        self.net = (
            network if network is not None else build_network(load_scenario(self.config.scenario))
        )
        check_horizon(self.net, self.config)
        sep = self.net.scenario.separation
        sim_cls = Simulator
        if self.config.backend == "bluesky":
            from quietsky.bluesky.backend import BlueSkySimulator as sim_cls
        self.sim = sim_cls(
            self.net, num_envs, self.config.sim, neighbour_radius_m=sep.communication_distance_m
        )
        self.num_envs = num_envs
        self.max_aircraft = self.sim.max_aircraft
        self.curve = npd_curve("L-centreline", self.net.scenario.npd)
        c = self.config
        self.reward = Reward(
            self.net,
            c.rho,
            self.curve,
            c.reward,
            c.lambda_sep,
            c.vertical_threshold_m,
            separation=c.separation_term,
            energy_weight=c.energy_weight,
            energy_term=c.energy_term,
        )
        self.episode = np.zeros(num_envs, dtype=np.int64)
        self._next_episode = num_envs
        self.rho = np.full(num_envs, float(c.rho))  # each env's noise weight
        self.seed: int | None = None
        self.obs: Observation | None = None

    # -- API ------------------------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> tuple[Observation, dict]:
        """Start every env afresh; episodes are numbered from 0 (``seed`` is only recorded)."""
        self.seed = seed
        self.sim.reset()
        self.episode = np.arange(self.num_envs)
        self._next_episode = self.num_envs
        self._draw_rho(np.ones(self.num_envs, dtype=bool))
        self.obs = self._observe()
        return self.obs, {"episode_index": self.episode.copy()}

    def step(self, actions: np.ndarray):
        """One decision step. Returns ``obs, rewards, terminated, truncated, infos``."""
        if self.obs is None:
            raise RuntimeError("call reset() before step()")
        actions = np.asarray(actions)
        if actions.shape != (self.num_envs, self.max_aircraft):
            raise ValueError(
                f"actions must have shape (num_envs, max_aircraft) = "
                f"{(self.num_envs, self.max_aircraft)}, got {actions.shape}"
            )
        if not np.issubdtype(actions.dtype, np.integer):
            raise ValueError(f"actions must be integers 0, 1, 2, got dtype {actions.dtype}")
        active = self.obs.active
        if self.config.masked_actions == "error":
            ok = np.take_along_axis(self.obs.action_mask, np.clip(actions, 0, 2)[..., None], -1)
            bad = active & ~ok[..., 0]
            if bad.any():
                e, a = np.argwhere(bad)[0]
                raise ValueError(
                    f"masked action {int(actions[e, a])} for env {e} slot {a} "
                    f"(masked_actions='error')"
                )
        act = np.where(active, actions, 1)
        sim, st = self.sim, self.sim.state
        was_finished = st.finished.copy()
        sim.step(act)

        pairs = pair_table(sim, self.net.scenario.separation.communication_distance_m)
        terms = self._rewards(pairs)
        terminated = st.done_now.copy()
        truncated = st.acted & ~st.done_now & st.truncated[:, None]
        obs = self._observe(pairs)
        infos = {
            "acted": st.acted.copy(),
            "reward_noise": terms.noise,
            "reward_separation": terms.separation,
            "reward_energy": terms.energy,
            "n_same": terms.n_same,
            "episodes": [],
        }
        ended = np.flatnonzero(st.finished & ~was_finished)
        if ended.size:
            infos["final_observation"] = obs  # before the autoreset replaces it
            for e in ended:
                res = sim.episode_result(int(e))
                infos["episodes"].append(
                    {
                        "env": int(e),
                        "episode": int(self.episode[e]),
                        "rho": float(self.rho[e]),
                        **res,
                    }
                )
                self.episode[e] = self._next_episode
                self._next_episode += 1
            if self.autoreset:
                mask = np.zeros(self.num_envs, dtype=bool)
                mask[ended] = True
                sim.reset(mask)
                self._draw_rho(mask)
                obs = self._observe()
        infos["episode_index"] = self.episode.copy()
        self.obs = obs
        return obs, terms.total, terminated, truncated, infos

    def reset_envs(self, envs: np.ndarray) -> Observation:
        """Start new episodes in the envs of the boolean mask ``envs`` (for ``autoreset=False``)."""
        envs = np.asarray(envs, dtype=bool)
        for e in np.flatnonzero(envs):
            self.episode[e] = self._next_episode
            self._next_episode += 1
        self.sim.reset(envs)
        self._draw_rho(envs)
        self.obs = self._observe()
        return self.obs

    def get_state(self) -> dict[str, np.ndarray]:
        """Everything needed to continue exactly where this env is (numpy arrays)."""
        st = {
            f"state.{f.name}": np.asarray(getattr(self.sim.state, f.name))
            for f in fields(self.sim.state)
        }
        ms = {
            f"metrics.{f.name}": getattr(self.sim.metrics, f.name) for f in fields(self.sim.metrics)
        }
        return {
            **st,
            **ms,
            "episode": self.episode.copy(),
            "next_episode": np.asarray(self._next_episode),
            "rho": self.rho.copy(),
            "seed": np.asarray(-1 if self.seed is None else self.seed),
        }

    def set_state(self, state: dict[str, np.ndarray]) -> Observation:
        """Restore :meth:`get_state` output; returns the current observation."""
        # checkpoints written before the per-env schedule keep this env's (the static plan)
        state_fields = [
            f
            for f in fields(self.sim.state)
            if f"state.{f.name}" in state or f.name not in LATER_STATE_FIELDS
        ]
        for f in state_fields:  # per-slot arrays must fit this env's allocation
            cur, v = getattr(self.sim.state, f.name), np.asarray(state[f"state.{f.name}"])
            if isinstance(cur, np.ndarray) and cur.ndim == 2 and v.shape != cur.shape:
                raise ValueError(
                    f"state.{f.name} has shape {v.shape}, this env {cur.shape} (envs x aircraft "
                    "slots): the scenario or the number of envs differs"
                )
        later = [k for k in LATER_METRICS if f"metrics.{k}" not in state]
        for f in fields(self.sim.metrics):
            if f.name in later:
                continue
            cur, v = getattr(self.sim.metrics, f.name), np.asarray(state[f"metrics.{f.name}"])
            if v.shape != cur.shape:
                raise ValueError(
                    f"metrics.{f.name} has shape {v.shape}, this env {cur.shape}: the scenario "
                    "or the number of envs differs"
                )
        for f in state_fields:
            v = np.asarray(state[f"state.{f.name}"])
            setattr(
                self.sim.state, f.name, int(v.reshape(())) if f.name == "cand_age" else v.copy()
            )
        for f in fields(self.sim.metrics):
            if f.name not in later:
                setattr(self.sim.metrics, f.name, np.asarray(state[f"metrics.{f.name}"]).copy())
        empty_metric_fields(self.sim.metrics, later)
        self.sim.state_replaced()
        self.episode = np.asarray(state["episode"]).copy()
        self._next_episode = int(state["next_episode"])
        if "rho" in state:  # checkpoints before rho-conditioned policies have none
            self.rho = np.asarray(state["rho"], dtype=np.float64).copy()
            seed = int(np.asarray(state["seed"]))
            self.seed = None if seed < 0 else seed
        self.obs = self._observe()
        return self.obs

    def close(self) -> None:
        """Release the simulator (frees the process's BlueSky for the BlueSky backend)."""
        close = getattr(self.sim, "close", None)
        if close is not None:
            close()

    # -- pieces ---------------------------------------------------------------------------------
    def _draw_rho(self, envs: np.ndarray) -> None:
        """With ``rho_range`` (``rho_values``), give the envs of the mask a new rho, uniform on
        the range (the list), drawn from (reset seed, episode number): the same episode gets
        the same rho however many envs run."""
        rr, rv = self.config.rho_range, self.config.rho_values
        if rr is None and rv is None:
            return
        for e in np.flatnonzero(envs):
            u = np.random.default_rng([self.seed or 0, int(self.episode[e])]).random()
            self.rho[e] = rr[0] + (rr[1] - rr[0]) * u if rr is not None else rv[int(u * len(rv))]

    def _observe(self, pairs=None) -> Observation:
        rho = self.rho if self.config.rho_input else None
        return build_observation(self.sim, self.config.observation, pairs=pairs, rho=rho)

    def _rewards(self, pairs) -> RewardTerms:
        varying = self.config.rho_choices is not None
        return self.reward(self.sim, pairs, rho=self.rho if varying else None)


def make(env_id: str = ENV_ID, num_envs: int = 1, preset: str = "default", **kwargs) -> VectorEnv:
    """Create a registered env: ``make("quietsky/Network-v1", scenario="my-city.toml",
    num_envs=8, rho=0.3)``; ``quietsky/SouthAustin-v1`` fixes the scenario."""
    if env_id in ALIASES:
        import warnings

        warnings.warn(
            f"{env_id} is an alias of {ALIASES[env_id]}: quietsky 0.2 changed the aircraft "
            "motion (the env card's version history), so its episodes differ from v0's",
            UserWarning,
            stacklevel=2,
        )
        env_id = ALIASES[env_id]
    if env_id not in REGISTRY:
        raise ConfigError(f"unknown env id {env_id!r}; registered: {', '.join(REGISTRY)}")
    if preset not in ENV_PRESETS:
        raise ConfigError(f"unknown preset {preset!r}; expected one of {', '.join(ENV_PRESETS)}")
    config = ENV_PRESETS[preset].with_(**{**REGISTRY[env_id], **kwargs})
    return VectorEnv(config, num_envs)

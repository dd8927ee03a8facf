"""``quietsky/Network-v2``: the paper's MDP on any scenario, as a batched multi-agent environment
(``quietsky/SouthAustin-v2``: on the built-in South Austin network).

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
rho_input / rho_range / rho_values (rho-conditioned policies: each env's rho is the last
ownship feature; with a range (a list) each env draws its rho, uniformly from it, at every
episode start, and the reward uses it; ``infos["episodes"]`` records it), obs_features
(``base`` | ``rich``: heading, remaining route, distance to the next hub; per intruder bearing,
closure rate, time to closest approach, crossing routes | ``rich-priority``: plus the
intruder's right of way | ``rich-plan``: plus the network's route-layer plan), separation_term
(``count`` | ``risk``: straight-line predicted closest approach within 60 s below d_LOS |
``route-risk``: the same predicted along the routes), departure_jitter_s (each episode's
departures moved by a uniform draw in [-J, J] s from its seed; 0: the scenario's schedule).
Presets (``ENV_PRESETS``, :mod:`quietsky.env.config`): ``default``, ``paper`` (K = 50, paper
intruder filter, paper reward, paper timing: exactly the reference, never changed by the
options beyond it), and combinations of the options above named after them (``rich-risk``:
rich observations and the risk term; ``-jitter``: 60 s of departure jitter).

**Determinism.** The scenario is deterministic; given the same actions the env produces the
same outputs bit for bit. ``reset(seed)`` numbers episodes; with a rho range (list) or a
departure jitter, the seed and the episode number seed each episode's draw (policies own their
randomness).

**Version history.** The ids carry the version of their episodes: v2 (quietsky 0.3, the
default timing's residual level capture), v1 (0.2, bank-limited turns and the reference's
take-off), v0 (0.1); what each changed is in ``CHANGELOG.md`` ("Env ids"); older ids resolve
to the newest with a warning.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import fields
from typing import Any, cast

import numpy as np

from quietsky.env.config import (
    ENV_PRESETS,
    EnvConfig,
    check_horizon,
)
from quietsky.env.observation import (
    Observation,
    build_observation,
    pair_table,
)
from quietsky.env.reward import (
    Reward,
    RewardTerms,
)
from quietsky.errors import ConfigError
from quietsky.metrics import LATER_METRICS, empty_metric_fields
from quietsky.network import Network, load_network
from quietsky.noise import npd_curve
from quietsky.registry import ALIASES, ENV_ID, REGISTRY
from quietsky.sim.backends import MotionModel, motion_model
from quietsky.sim.core import Simulator
from quietsky.sim.state import LATER_STATE_FIELDS

JITTER_STREAM = 1  # appended to a jitter's seed: its draws are not those of rho or a policy


class VectorEnv:
    """``num_envs`` episodes of the scenario in lockstep; arrays in, arrays out."""

    metadata = {"env_id": ENV_ID, "autoreset_mode": "same-step"}

    def __init__(
        self,
        config: EnvConfig | None = None,
        num_envs: int = 1,
        network: Network | None = None,
        autoreset: bool = True,
        motion: MotionModel | None = None,
    ) -> None:
        """``network``: the scenario's network (default: ``config.scenario``'s, through the
        shared cache :func:`quietsky.network.load_network`); ``motion``: the simulator's motion
        model (default: the one ``config.backend`` names, :mod:`quietsky.sim.backends`);
        ``autoreset=False`` leaves a finished env finished (its steps do nothing) until
        :meth:`reset`; the PettingZoo adapter uses that."""
        self.config = config or EnvConfig()
        self.autoreset = autoreset
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        self.net = network if network is not None else load_network(self.config.scenario)
        check_horizon(self.net, self.config)
        sep = self.net.scenario.separation
        if motion is None:
            motion = motion_model(self.config.backend, self.net, num_envs, self.config.sim)
        self.sim = Simulator(
            self.net,
            num_envs,
            self.config.sim,
            neighbour_radius_m=sep.communication_distance_m,
            motion=motion,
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
    def reset(
        self, seed: int | None = None, episode_seeds: Sequence[int] | None = None
    ) -> tuple[Observation, dict]:
        """Start every env afresh; episodes are numbered from 0 (``seed`` is recorded; it and
        the episode numbers seed the per-episode draws: rho, the schedule's jitter).
        ``episode_seeds`` [E]: the jitter's seed of each env's episode instead."""
        self.seed = seed
        everyone = np.ones(self.num_envs, dtype=bool)
        self.episode = np.arange(self.num_envs)
        self._next_episode = self.num_envs
        self.sim.reset(None, self._departure_offsets(everyone, episode_seeds))
        self._draw_rho(everyone)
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
        infos: dict[str, Any] = {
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
                sim.reset(mask, self._departure_offsets(mask))
                self._draw_rho(mask)
                obs = self._observe()
        infos["episode_index"] = self.episode.copy()
        self.obs = obs
        return obs, terms.total, terminated, truncated, infos

    def reset_envs(
        self, envs: np.ndarray, episode_seeds: Sequence[int] | None = None
    ) -> Observation:
        """Start new episodes in the envs of the boolean mask ``envs`` (for ``autoreset=False``;
        ``episode_seeds``: the jitter's seed of each, in the mask's order)."""
        envs = np.asarray(envs, dtype=bool)
        for e in np.flatnonzero(envs):
            self.episode[e] = self._next_episode
            self._next_episode += 1
        self.sim.reset(envs, self._departure_offsets(envs, episode_seeds))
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
        self.sim.close()

    # -- pieces ---------------------------------------------------------------------------------
    def _draw_rho(self, envs: np.ndarray) -> None:
        """With ``rho_range`` (``rho_values``), give the envs of the mask a new rho, uniform on
        the range (the list), drawn from (reset seed, episode number): the same episode gets
        the same rho however many envs run."""
        rr, rv = self.config.rho_range, self.config.rho_values
        if rr is None and rv is None:
            return
        vals = cast(tuple[float, ...], rv)  # not None where rr is None
        for e in np.flatnonzero(envs):
            u = np.random.default_rng([self.seed or 0, int(self.episode[e])]).random()
            self.rho[e] = (
                rr[0] + (rr[1] - rr[0]) * u if rr is not None else vals[int(u * len(vals))]
            )

    def _departure_offsets(
        self, envs: np.ndarray, episode_seeds: Sequence[int] | None = None
    ) -> np.ndarray | None:
        """With ``departure_jitter_s`` J, [E, N] offsets uniform on [-J, J] for the envs of the
        mask (other rows 0), each env's drawn from its episode seed (default: from the reset
        seed and the episode number, like rho): the same episode gets the same schedule however
        many envs run. None without jitter."""
        j = self.config.departure_jitter_s
        if not j:
            return None
        idx = np.flatnonzero(envs)
        if episode_seeds is not None and len(episode_seeds) != idx.size:
            raise ValueError(f"episode_seeds: {len(episode_seeds)} seeds for {idx.size} envs")
        offsets = np.zeros((self.num_envs, self.net.num_aircraft))
        for k, e in enumerate(idx):
            key = (
                [int(episode_seeds[k])]
                if episode_seeds is not None
                else [self.seed or 0, int(self.episode[e])]
            )
            rng = np.random.default_rng(key + [JITTER_STREAM])
            offsets[e] = rng.uniform(-j, j, self.net.num_aircraft)
        return offsets

    def _observe(self, pairs=None) -> Observation:
        rho = self.rho if self.config.rho_input else None
        return build_observation(self.sim, self.config.observation, pairs=pairs, rho=rho)

    def _rewards(self, pairs) -> RewardTerms:
        varying = self.config.rho_choices is not None
        return self.reward(self.sim, pairs, rho=self.rho if varying else None)


def make(env_id: str = ENV_ID, num_envs: int = 1, preset: str = "default", **kwargs) -> VectorEnv:
    """Create a registered env: ``make("quietsky/Network-v2", scenario="my-city.toml",
    num_envs=8, rho=0.3)``; ``quietsky/SouthAustin-v2`` fixes the scenario."""
    if env_id in ALIASES:
        import warnings

        warnings.warn(
            f"{env_id} is an alias of {ALIASES[env_id]}: the aircraft motion changed since "
            "(CHANGELOG.md, 'Env ids'), so its episodes differ from the old id's",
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

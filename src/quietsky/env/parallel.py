"""PettingZoo ``ParallelEnv`` adapter over one :class:`~quietsky.env.vector.VectorEnv`.

All dict <-> array conversion lives here. Agent names are the aircraft ids of the schedule
(``PAABC0`` ...), stable for the whole episode; ``possible_agents`` lists all of them in
schedule order and ``agents`` the ones airborne now, growing at take-offs and shrinking at
arrivals. Spaces (one object per agent, cached):

* observation: ``Dict(own=Box(0, 1, (5,)), intruders=Box(0, 1, (K, 3)),
  intruder_mask=MultiBinary(K), action_mask=MultiBinary(3))``, float32 / int8; the action mask
  sits in the observation dict as PettingZoo recommends;
* action: ``Discrete(3)`` (0 descend, 1 hold, 2 climb).

``reset(seed=S)`` seeds every possible agent's action and observation space, present or not,
with a seed derived from ``S`` and the agent's index in ``possible_agents``
(:func:`agent_space_seed`), so aircraft that take off later sample the same actions in two envs
reset with the same seed (PettingZoo's seed test samples them). ``reset()`` without a seed
leaves the spaces' generators as they are.

``step`` returns, for every agent that acted, its reward, termination, truncation, info
(``reward_noise``, ``reward_separation``, ``reward_energy``, ``n_same``) and observation (its
final one if it finished), and for every agent that took off during the step its first
observation with reward 0 and both flags False. Stretches with no aircraft airborne (before a
later departure) are simulated inside the call, so ``agents`` is empty only when the episode is
over.
``infos`` of the step that ends an episode carry ``"__episode__"``: both metric protocols.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from quietsky.env.vector import ENV_ID, EnvConfig, VectorEnv


def agent_space_seed(seed: int, index: int, which: int) -> int:
    """A 32-bit seed for space ``which`` (0 action, 1 observation) of agent ``index``, derived
    from the reset seed by :class:`numpy.random.SeedSequence` (independent streams)."""
    return int(np.random.SeedSequence([seed, index, which]).generate_state(1)[0])


class QuietskyParallelEnv(ParallelEnv):
    metadata = {"name": ENV_ID.replace("/", "_"), "render_modes": [], "is_parallelizable": True}

    def __init__(self, config: EnvConfig | None = None, **kwargs) -> None:
        cfg = (config or EnvConfig()).with_(**kwargs)
        self._env = VectorEnv(cfg, 1, autoreset=False)
        self.config = cfg
        # named after the scenario, not after one city
        self.metadata = {**self.metadata, "name": f"quietsky_{self._env.net.scenario.name}_v2"}
        self.possible_agents = list(self._env.net.ac_ids)
        self._ac_index = {name: k for k, name in enumerate(self.possible_agents)}
        self._obs_spaces: dict[str, spaces.Space] = {}
        self._act_spaces: dict[str, spaces.Space] = {}
        self.agents: list[str] = []
        self.render_mode = None
        self.last_episode: dict | None = None
        self._space_seed: int | None = None  # the last reset seed; spaces made later use it

    # -- spaces ----------------------------------------------------------------------------------
    def observation_space(self, agent: str) -> spaces.Space:
        if agent not in self._obs_spaces:
            self._check(agent)
            K = self.config.num_intruders
            self._obs_spaces[agent] = spaces.Dict(
                {
                    "own": spaces.Box(0.0, 1.0, (5,), np.float32),
                    "intruders": spaces.Box(0.0, 1.0, (K, 3), np.float32),
                    "intruder_mask": spaces.MultiBinary(K),
                    "action_mask": spaces.MultiBinary(3),
                }
            )
            self._seed_space(agent, 1)
        return self._obs_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        if agent not in self._act_spaces:
            self._check(agent)
            self._act_spaces[agent] = spaces.Discrete(3)
            self._seed_space(agent, 0)
        return self._act_spaces[agent]

    # -- API -------------------------------------------------------------------------------------
    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
                raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
            # spaces not made yet are seeded when first asked for (_seed_space)
            self._space_seed = int(seed)
            for agent in self._act_spaces:
                self._seed_space(agent, 0)
            for agent in self._obs_spaces:
                self._seed_space(agent, 1)
        obs, _ = self._env.reset(seed)
        self.last_episode = None
        self._skip_empty()
        self.agents = self._airborne()
        return {a: self._obs_of(a) for a in self.agents}, {a: {} for a in self.agents}

    def step(self, actions: dict):
        env = self._env
        st = env.sim.state
        arr = np.ones((1, env.max_aircraft), dtype=np.int64)
        slot = self._slots()
        for agent, a in actions.items():
            if agent not in slot:
                raise ValueError(f"{agent!r} is not an active agent (agents: {self.agents[:5]}...)")
            arr[0, slot[agent]] = int(a)
        before = list(self.agents)
        _, rew, term, trunc, infos = env.step(arr)
        slot_of = {self.possible_agents[st.ac[0, s]]: s for s in np.flatnonzero(st.used[0])}
        obs, rewards, terms, truncs, info = {}, {}, {}, {}, {}
        for agent in before:
            s = slot_of[agent]
            obs[agent] = self._obs_of(agent, s)
            rewards[agent] = float(rew[0, s])
            terms[agent] = bool(term[0, s])
            truncs[agent] = bool(trunc[0, s])
            info[agent] = {
                "reward_noise": float(infos["reward_noise"][0, s]),
                "reward_separation": float(infos["reward_separation"][0, s]),
                "reward_energy": float(infos["reward_energy"][0, s]),
                "n_same": int(infos["n_same"][0, s]),
            }
        if infos["episodes"]:
            self.last_episode = infos["episodes"][0]
        self._skip_empty()
        self.agents = self._airborne()
        for agent in self.agents:
            if agent not in obs:  # took off during the step
                obs[agent] = self._obs_of(agent)
                rewards[agent], terms[agent], truncs[agent], info[agent] = 0.0, False, False, {}
        if self.last_episode is not None and not self.agents:
            for agent in info:
                info[agent]["__episode__"] = self.last_episode["scalars"]
        return obs, rewards, terms, truncs, info

    def close(self) -> None:
        pass

    # -- helpers ---------------------------------------------------------------------------------
    def _seed_space(self, agent: str, which: int) -> None:
        if self._space_seed is None:
            return
        space = (self._act_spaces, self._obs_spaces)[which][agent]
        space.seed(agent_space_seed(self._space_seed, self._ac_index[agent], which))

    def _check(self, agent: str) -> None:
        if agent not in self._ac_index:
            raise KeyError(f"unknown agent {agent!r}")

    def _slots(self) -> dict[str, int]:
        st = self._env.sim.state
        return {self.possible_agents[st.ac[0, s]]: int(s) for s in np.flatnonzero(st.airborne[0])}

    def _airborne(self) -> list[str]:
        st = self._env.sim.state
        ac = np.sort(st.ac[0, st.airborne[0]])
        return [self.possible_agents[k] for k in ac]

    def _obs_of(self, agent: str, s: int | None = None) -> dict:
        o = self._env.obs
        assert o is not None
        if s is None:
            s = self._slots()[agent]
        return {
            "own": o.own[0, s].copy(),
            "intruders": o.intr[0, s].copy(),
            "intruder_mask": o.intr_mask[0, s].astype(np.int8),
            "action_mask": o.action_mask[0, s].astype(np.int8),
        }

    def _skip_empty(self) -> None:
        """Simulate stretches with nobody airborne (waiting for a later departure)."""
        env = self._env
        st = env.sim.state
        while not st.airborne[0].any() and not st.finished[0]:
            _, _, _, _, infos = env.step(np.ones((1, env.max_aircraft), dtype=np.int64))
            if infos["episodes"]:
                self.last_episode = infos["episodes"][0]


def parallel_env(config: EnvConfig | None = None, **kwargs) -> QuietskyParallelEnv:
    """The PettingZoo parallel env; keyword arguments override :class:`EnvConfig` fields."""
    return QuietskyParallelEnv(config, **kwargs)

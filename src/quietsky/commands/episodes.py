"""The typed configuration of ``quietsky simulate`` and ``quietsky evaluate``:
:class:`EpisodesConfig`.

The two commands are one run (a policy over episodes, summarised and optionally written) with
different defaults (:data:`DEFAULTS`, which the parser's options show). :meth:`EpisodesConfig.
from_args` is the one place the command line's namespace becomes a configuration; the command
then reads only the :class:`EpisodesConfig`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from quietsky.env.config import dcb_overrides
from quietsky.errors import ConfigError

#: the settings whose defaults differ between the commands (evaluate's policy has none: it is
#: required)
DEFAULTS: dict[str, dict[str, Any]] = {
    "simulate": {"policy": "always-climb", "episodes": 8, "num_envs": 8},
    "evaluate": {"episodes": 100, "num_envs": 8},
}


@dataclass(frozen=True)
class EpisodesConfig:
    """Everything ``quietsky simulate`` and ``quietsky evaluate`` need: which policy runs, on
    which env (overrides of the policy's own), for how many episodes, and where the results go."""

    command: str
    """the command run: simulate or evaluate (the same run with different defaults)"""
    policy: str
    """baseline name, checkpoint path (.pt), pretrained:rho=R or plan:PLAN.json"""
    episodes: int
    """number of episodes"""
    num_envs: int
    """episodes simulated side by side"""
    seed: int = 0
    """run seed: one seed gives one result"""
    scenario: str | None = None
    """built-in name or path of the scenario; None: the checkpoint's (south-austin for
    baselines)"""
    rho: float | None = None
    """the reward's noise weight; None: the checkpoint's (the env default for baselines)"""
    timing: str | None = None
    """default or paper; None: the checkpoint's (default for baselines)"""
    greedy: bool = False
    """learned policies: the most likely valid command instead of a sample"""
    device: str = "cpu"
    """learned policies: torch device"""
    threads: int | None = None
    """learned policies: torch threads for inference; None: auto"""
    backend: str = "builtin"
    """the simulator backend: builtin or bluesky"""
    dcb_headway_s: float | None = None
    """ground-delay DCB headway (s) at every node; None: the policy's env decides"""
    dcb_nodes: tuple[tuple[str, float], ...] = ()
    """per-node DCB headways: (name, s) pairs"""
    dcb_replan_s: float | None = None
    """rolling DCB re-plan interval (s); None or 0: the static plan"""
    departure_jitter_s: float | None = None
    """every departure of an episode moved by a uniform draw in [-J, J] s from the episode's
    seed; None: the policy's env decides (0: the scenario's schedule)"""
    out: Path | None = None
    """directory for episodes.csv, zones.csv, summary.json and manifest.json; None: nothing
    written"""
    quiet: bool = False
    """results only: no progress bar"""

    def __post_init__(self) -> None:
        if self.command not in DEFAULTS:
            raise ConfigError(
                f"unknown episode command {self.command!r}; expected {' or '.join(DEFAULTS)}"
            )

    @property
    def dcb_env(self) -> dict:
        """The EnvConfig DCB fields this run sets; empty when it sets none."""
        return dcb_overrides(self.dcb_headway_s, self.dcb_nodes, self.dcb_replan_s)

    @property
    def env_changes(self) -> dict:
        """The EnvConfig fields this run sets on the policy's env (DCB, departure jitter)."""
        jitter = self.departure_jitter_s
        return {**self.dcb_env, **({} if jitter is None else {"departure_jitter_s": jitter})}

    @classmethod
    def from_args(cls, ns, command: str) -> EpisodesConfig:
        """The run ``quietsky <command>`` (simulate or evaluate) was asked for, from its parsed
        arguments (left as they are)."""
        return cls(
            command=command,
            policy=ns.policy,
            episodes=ns.episodes,
            num_envs=ns.num_envs,
            seed=ns.seed,
            scenario=ns.scenario,
            rho=ns.rho,
            timing=ns.timing,
            greedy=ns.greedy,
            device=ns.device,
            threads=ns.threads,
            backend=ns.sim_backend,
            dcb_headway_s=ns.dcb,
            dcb_nodes=tuple(ns.dcb_node or ()),
            dcb_replan_s=ns.dcb_replan,
            departure_jitter_s=ns.departure_jitter,
            out=Path(ns.out) if ns.out else None,
            quiet=ns.quiet,
        )

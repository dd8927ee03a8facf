"""The typed configurations of the study commands: ``sweep`` (a
:class:`~quietsky.experiments.sweep.SweepConfig` and an :class:`ExecutorConfig`, both from
:func:`sweep_from_args`), ``reproduce`` (:class:`ReproduceConfig`), ``curve``
(:class:`CurveConfig`) and ``plot`` (:class:`PlotConfig`).

Each ``from_args`` is the one place a command line's namespace becomes that command's
configuration (the namespace left as it is); the command then reads only the configuration.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

from quietsky.env.config import dcb_overrides
from quietsky.errors import ConfigError
from quietsky.experiments.sweep.config import SweepConfig, parse_rho_range
from quietsky.experiments.sweep.executors import BACKENDS


@dataclass(frozen=True)
class ExecutorConfig:
    """Who runs a study's cells, and the directory they go to."""

    #: the allowed values of the fields that have a fixed set
    CHOICES: ClassVar[dict[str, tuple[str, ...]]] = {"executor": BACKENDS}

    out: Path
    """the study directory"""
    executor: str = "local"
    """who runs the cells: local (processes on this machine) or ray (a Ray cluster)"""
    workers: int | None = None
    """local: processes; None: the CPU count"""
    address: str | None = None
    """ray: cluster address; None: a local instance"""
    allow_scenario_change: bool = False
    """resume although the scenario file changed since the run started"""

    @classmethod
    def from_args(cls, ns, default_out: str) -> ExecutorConfig:
        """The executor options of a study command (``default_out``: without ``--out``)."""
        return cls(
            out=Path(ns.out or default_out),
            executor=ns.executor,
            workers=ns.workers,
            address=ns.address,
            allow_scenario_change=ns.allow_scenario_change,
        )


def sweep_from_args(ns) -> tuple[SweepConfig, ExecutorConfig]:
    """The sweep ``quietsky sweep`` was asked for, and who runs it where."""
    seeds = 1 if ns.pretrained else _default(SweepConfig, "seeds")
    cfg = SweepConfig(
        rhos=parse_rho_range(ns.rho),
        seeds=ns.seeds if ns.seeds is not None else seeds,
        source="pretrained" if ns.pretrained else "train",
        preset=ns.preset,
        env_preset=ns.env_preset,
        scenario=ns.scenario,
        train_updates=ns.updates,
        eval_episodes=ns.episodes,
        conditioned=ns.conditioned,
        conditioned_only=ns.conditioned_only,
        conditioned_updates=ns.conditioned_updates,
        conditioned_rhos=ns.conditioned_rhos,
        snapshot_every=ns.snapshot_every,
        **dcb_overrides(ns.dcb, ns.dcb_node, ns.dcb_replan),
        energy_weights=ns.energy_weights,
        energy_term=ns.energy_term,
        imitate=ns.imitate,
        imitate_updates=ns.imitate_updates or 0,
        imitate_smoothing=ns.imitate_smoothing,
        select_by=ns.select_by,
        eval_jitter_s=ns.eval_jitter,
    )
    out = f"runs/sweep-{'pretrained' if ns.pretrained else ns.preset}"
    return cfg, ExecutorConfig.from_args(ns, out)


#: the studies of ``quietsky reproduce``
STUDIES = ("full", "quick", "pretrained", "front", "beyond")


@dataclass(frozen=True)
class ReproduceConfig:
    """What ``quietsky reproduce`` runs: one study, by whom and where."""

    CHOICES: ClassVar[dict[str, tuple[str, ...]]] = {"study": STUDIES}

    study: str
    """full, quick, pretrained (the shipped policies evaluated), front (the learned-front
    study) or beyond (planners and ground-delay DCB against the policies and rules)"""
    executor: ExecutorConfig
    """who runs the study's cells, and the study directory"""
    sweep: SweepConfig | None = None
    """the study's sweep; None for beyond"""
    curve_episodes: int | None = None
    """learning curves of the sweep's front: evaluation episodes per snapshot; None: none"""
    curve_updates: tuple[int, ...] = ()
    """the update counts of the learning curves"""
    command: str = "quietsky reproduce"
    """the command line the report records"""
    scenario: str = "south-austin"
    """beyond: built-in name or scenario path"""
    beyond_episodes: int = 10
    """beyond: episodes per policy and DCB headway"""

    def __post_init__(self) -> None:
        if self.study not in STUDIES:
            raise ConfigError(f"unknown study {self.study!r}; expected one of {', '.join(STUDIES)}")
        if (self.sweep is None) != (self.study == "beyond"):
            raise ConfigError("a reproduce study has a sweep unless it is beyond")

    @property
    def curve(self) -> dict | None:
        """The learning curves' settings (:func:`quietsky.experiments.report.reproduce`)."""
        if self.curve_episodes is None:
            return None
        return {"episodes": self.curve_episodes, "updates": self.curve_updates}

    @classmethod
    def from_args(cls, ns, argv: Sequence[str]) -> ReproduceConfig:
        """The study ``quietsky reproduce`` was asked for (``argv``: the command line after the
        program name, recorded in the report when it is this command's)."""
        flags = ("quick", "pretrained", "front", "beyond")
        chosen = [s for s in flags if getattr(ns, s)]
        if len(chosen) > 1:
            raise ConfigError(
                "--quick, --pretrained, --front and --beyond are different studies; choose one"
            )
        study = chosen[0] if chosen else "full"
        executor = ExecutorConfig.from_args(ns, f"runs/reproduce-{study}".removesuffix("-full"))
        if study == "beyond":
            return cls(study, executor, scenario=ns.scenario, beyond_episodes=ns.episodes or 10)
        from quietsky.experiments import report as R

        curve_episodes: int | None = None
        curve_updates: tuple[int, ...] = ()
        if study == "pretrained":
            sweep = R.pretrained_study(ns.episodes)
        elif study == "front":
            sweep = R.FRONT
            curve_episodes, curve_updates = R.FRONT_CURVE_EPISODES, R.FRONT_CURVE_UPDATES
        else:
            sweep = R.QUICK if study == "quick" else R.FULL
        if ns.episodes and study != "pretrained":
            sweep = dataclasses.replace(sweep, eval_episodes=ns.episodes)
            if curve_episodes is not None:
                curve_episodes = min(curve_episodes, ns.episodes)
        if list(argv[:1]) == ["reproduce"]:
            command = "quietsky " + " ".join(argv)
        else:
            command = "quietsky reproduce" + "".join(f" --{s}" for s in chosen)
        return cls(study, executor, sweep, curve_episodes, curve_updates, command)


@dataclass(frozen=True)
class CurveConfig:
    """What ``quietsky curve`` evaluates: a sweep's snapshots, for learning curves."""

    sweep: Path
    """a sweep directory run with --snapshot-every N"""
    episodes: int = 20
    """evaluation episodes per snapshot: the first N of the sweep's"""
    modes: tuple[str, ...] = ("sampled", "greedy")
    """evaluation modes"""
    updates: tuple[int, ...] | None = None
    """only these update counts; None: all"""
    workers: int | None = None
    """processes; None: the CPU count"""

    @classmethod
    def from_args(cls, ns) -> CurveConfig:
        """The curves ``quietsky curve`` was asked for."""
        return cls(
            sweep=Path(ns.sweep),
            episodes=ns.episodes,
            modes=tuple(m.strip() for m in ns.modes.split(",") if m.strip()),
            updates=_int_list(ns.updates, "--updates"),
            workers=ns.workers,
        )


@dataclass(frozen=True)
class PlotConfig:
    """What ``quietsky plot`` draws: a sweep's figures (and energy fronts)."""

    results: Path
    """a sweep directory (or its results.csv)"""
    out: Path
    """the figure directory"""
    vs: str | None = None
    """another sweep whose energy fronts a 2-D weight sweep's are set against (named as given)"""

    @classmethod
    def from_args(cls, ns) -> PlotConfig:
        """The figures ``quietsky plot`` was asked for."""
        results = Path(ns.results)
        return cls(results=results, out=Path(ns.out or results / "figures"), vs=ns.vs)


def _int_list(text: str | None, option: str) -> tuple[int, ...] | None:
    if text is None:
        return None
    try:
        values = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        values = []
    if not values or min(values) < 1:
        raise ConfigError(f"{option} {text!r}: expected a comma list of update counts, e.g. 40,80")
    return tuple(values)


def _default(cls: type, name: str):
    return next(f.default for f in dataclasses.fields(cls) if f.name == name)

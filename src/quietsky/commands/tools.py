"""The typed configurations of the commands that render, export, check or plan episodes:
``replay`` (:class:`ReplayConfig`), ``noise-map`` (:class:`NoiseMapConfig`), ``validate-sim``
(:class:`ValidateSimConfig`), ``export bluesky`` (:class:`ExportBlueskyConfig`), ``export
trajectory`` (:class:`ExportTrajectoryConfig`) and ``plan`` (:class:`PlanConfig`); the
benchmarks', the scenario files' and the shipped policies' are in :mod:`quietsky.commands.kit`.

Each ``from_args`` is the one place a command line's namespace becomes that command's
configuration (the namespace left as it is); the command then reads only the configuration.
Input paths are kept as given (the messages name them so); output paths are :class:`Path`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

from quietsky.errors import ConfigError


@dataclass(frozen=True)
class EpisodeSource:
    """The episode a visual command shows: recorded now (``policy``) or saved (``trajectory``)."""

    policy: str | None = None
    """baseline, checkpoint path or pretrained:rho=R, whose episode is recorded; None: a saved
    trajectory is used"""
    trajectory: str | None = None
    """a saved .traj.npz, as given; None: an episode of ``policy`` is recorded"""
    scenario: str | None = None
    """built-in name or path of the scenario; None: the checkpoint's or the trajectory's
    (south-austin for baselines)"""
    seed: int = 0
    """the recorded episode's seed"""
    greedy: bool = False
    """learned policies: the most likely valid command instead of a sample"""
    threads: int | None = None
    """learned policies: torch threads for inference; None: auto"""

    def __post_init__(self) -> None:
        if (self.policy is None) == (self.trajectory is None):
            raise ConfigError("an episode source is a policy or a trajectory, not both or none")

    @classmethod
    def from_args(cls, ns) -> EpisodeSource:
        """The episode options of ``replay`` and ``noise-map`` (one of --policy and
        --trajectory checked given)."""
        return cls(
            policy=ns.policy or None,
            trajectory=ns.trajectory or None,
            scenario=ns.scenario,
            seed=ns.seed,
            greedy=ns.greedy,
            threads=ns.threads,
        )


@dataclass(frozen=True)
class ReplayConfig:
    """What ``quietsky replay`` renders, and where."""

    source: EpisodeSource
    """the episode rendered"""
    stem: Path
    """output stem: STEM.traj.npz (a recorded episode), STEM.html and STEM.gif"""
    gif: bool = True
    """the GIF too, not only the HTML page"""
    quiet: bool = False
    """results only: no progress bar"""

    @classmethod
    def from_args(cls, ns) -> ReplayConfig:
        """The replay ``quietsky replay`` was asked for (``--out``'s .html, .gif, .npz or
        .traj.npz suffix dropped from the stem)."""
        if not ns.policy and not ns.trajectory:
            raise ConfigError("give --policy to record an episode, or --trajectory to render one")
        if ns.policy and ns.trajectory:
            raise ConfigError(
                "--policy records a new episode, --trajectory renders a saved one; choose one"
            )
        out = Path(ns.out)
        stem = out.with_suffix("") if out.suffix in (".html", ".gif", ".npz") else out
        if stem.name.endswith(".traj"):
            stem = stem.with_name(stem.name[: -len(".traj")])
        return cls(EpisodeSource.from_args(ns), stem, gif=not ns.no_gif, quiet=ns.quiet)

    def path(self, suffix: str) -> Path:
        """The output file with ``suffix`` (``.html``, ``.gif`` or ``.traj.npz``)."""
        return self.stem.with_name(self.stem.name + suffix)


@dataclass(frozen=True)
class NoiseMapConfig:
    """What ``quietsky noise-map`` maps (and compares), and where."""

    source: EpisodeSource
    """the episode mapped"""
    out: Path
    """the output directory"""
    grid_m: float = 100.0
    """receiver grid spacing, m"""
    compare: str | None = None
    """a second policy, recorded with the same seed: difference map and area table"""
    compare_trajectory: str | None = None
    """a second saved trajectory (of the same network), as given"""
    quiet: bool = False
    """results only: no progress bar"""

    @property
    def two(self) -> bool:
        """Whether there is a second map (a difference map and an area table)."""
        return bool(self.compare or self.compare_trajectory)

    @classmethod
    def from_args(cls, ns) -> NoiseMapConfig:
        """The map ``quietsky noise-map`` was asked for."""
        if not ns.policy and not ns.trajectory:
            raise ConfigError(
                "give --policy to record an episode, or --trajectory to map a saved one"
            )
        if ns.policy and ns.trajectory:
            raise ConfigError("give --policy or --trajectory, not both")
        if ns.compare and ns.compare_trajectory:
            raise ConfigError("give --compare or --compare-trajectory, not both")
        return cls(
            source=EpisodeSource.from_args(ns),
            out=Path(ns.out),
            grid_m=ns.grid_m,
            compare=ns.compare or None,
            compare_trajectory=ns.compare_trajectory or None,
            quiet=ns.quiet,
        )


#: the policies ``validate-sim`` compares when none is given
VALIDATE_SIM_POLICIES = ("always-climb", "layer-by-route")


@dataclass(frozen=True)
class ValidateSimConfig:
    """What ``quietsky validate-sim`` flies on both backends."""

    policies: tuple[str, ...] = VALIDATE_SIM_POLICIES
    """the policies compared: baselines, checkpoints or pretrained:rho=R (flown greedily)"""
    episodes: int = 1
    """episodes per policy"""
    seed: int = 0
    """the first episode's seed"""
    scenario: str = "south-austin"
    """built-in name or path of the scenario"""
    timing: str = "default"
    """default or paper"""
    decisions: str = "replay"
    """replay (BlueSky flies the built-in run's commands) or closed-loop (the policy flies each
    backend on its own observations)"""
    quiet: bool = False
    """results only: no progress bar"""

    @classmethod
    def from_args(cls, ns) -> ValidateSimConfig:
        """The comparison ``quietsky validate-sim`` was asked for."""
        return cls(
            policies=tuple(ns.policy) if ns.policy else VALIDATE_SIM_POLICIES,
            episodes=ns.episodes,
            seed=ns.seed,
            scenario=ns.scenario,
            timing=ns.timing,
            decisions=ns.decisions,
            quiet=ns.quiet,
        )


@dataclass(frozen=True)
class ExportBlueskyConfig:
    """What ``quietsky export bluesky`` writes: a scenario (and an episode) as a .scn file."""

    scenario: str
    """built-in name or path of the scenario"""
    out: Path
    """the .scn file to write"""
    trajectory: str | None = None
    """a recorded episode (.traj.npz, as given) whose take-offs and level changes are
    replayed; None: the scenario only"""

    @classmethod
    def from_args(cls, ns) -> ExportBlueskyConfig:
        """The export ``quietsky export bluesky`` was asked for."""
        return cls(ns.scenario, Path(ns.out), ns.trajectory or None)


@dataclass(frozen=True)
class ExportTrajectoryConfig:
    """What ``quietsky export trajectory`` writes: a recorded episode as CSV or GeoJSON."""

    CHOICES: ClassVar[dict[str, tuple[str, ...]]] = {"format": ("csv", "geojson")}

    trajectory: str
    """the .traj.npz (from quietsky replay or noise-map), as given"""
    out: Path
    """the file to write"""
    format: str
    """csv (a row per aircraft and decision time) or geojson (a LineString per aircraft)"""

    def __post_init__(self) -> None:
        if self.format not in self.CHOICES["format"]:
            raise ConfigError(f"unknown trajectory format {self.format!r}; expected csv or geojson")

    @classmethod
    def from_args(cls, ns) -> ExportTrajectoryConfig:
        """The export ``quietsky export trajectory`` was asked for (the format, where not
        given, from the --out suffix)."""
        suffixes = {".csv": "csv", ".geojson": "geojson", ".json": "geojson"}
        fmt = ns.format or suffixes.get(Path(ns.out).suffix.lower())
        if fmt is None:
            raise ConfigError(
                f"--out {ns.out}: give --format csv|geojson, or a .csv or .geojson name"
            )
        return cls(ns.trajectory, Path(ns.out), fmt)


@dataclass(frozen=True)
class PlanConfig:
    """What ``quietsky plan`` solves: a static layer assignment with global information."""

    CHOICES: ClassVar[dict[str, tuple[str, ...]]] = {
        "method": ("milp", "greedy"),
        "weights": ("ones", "ambient", "population"),
    }

    out: Path
    """the plan file to write (JSON)"""
    scenario: str = "south-austin"
    """built-in name or path of the scenario"""
    method: str = "milp"
    """solver: milp or greedy"""
    headway_s: float | None = None
    """separation window at every node, s; None: 2 x the LOS distance at cruise speed"""
    weights: str = "ones"
    """zone weights of the noise cost: ones, ambient or population"""
    time_limit_s: float = 60.0
    """MILP time limit, s"""
    energy_weight: float = 0.0
    """weight of the climb energy (kWh) against the noise cost"""
    dcb_headway_s: float | None = None
    """ground-delay DCB headway (s) at every node, applied before planning; None: none"""
    dcb_nodes: tuple[tuple[str, float], ...] = ()
    """per-node DCB headways: (name, s) pairs"""

    @classmethod
    def from_args(cls, ns) -> PlanConfig:
        """The plan ``quietsky plan`` was asked for."""
        return cls(
            out=Path(ns.out),
            scenario=ns.scenario,
            method=ns.method,
            headway_s=ns.headway,
            weights=ns.weights,
            time_limit_s=ns.time_limit,
            energy_weight=ns.energy_weight,
            dcb_headway_s=ns.dcb,
            dcb_nodes=tuple(ns.dcb_node or ()),
        )

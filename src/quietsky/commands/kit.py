"""The typed configurations of the toolkit's own commands: the benchmarks (``bench sim|env``:
:class:`BenchConfig`; ``bench eval|soak|noise-map|train|scale``: :class:`BenchEvalConfig`,
:class:`BenchSoakConfig`, :class:`BenchNoiseConfig`, :class:`BenchTrainConfig`,
:class:`BenchScaleConfig`), the scenario files (``scenario show|validate|new|generate|schema``:
:class:`ScenarioShowConfig` ... :class:`ScenarioSchemaConfig`) and the shipped policies
(``pretrained list|export``: :class:`PretrainedConfig`).

Each ``from_args`` is the one place a command line's namespace becomes that command's
configuration (the namespace left as it is); the command then reads only the configuration.
Input paths are kept as given (the messages name them so); output paths are :class:`Path`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar

from quietsky.errors import ConfigError

if TYPE_CHECKING:
    from quietsky.scenario.generate import CityParams


@dataclass(frozen=True)
class BenchConfig:
    """What ``quietsky bench sim`` and ``bench env`` time."""

    CHOICES: ClassVar[dict[str, tuple[str, ...]]] = {
        "kind": ("sim", "env"),
        "kernel": ("auto", "numba", "numpy", "both"),
    }

    kind: str = "sim"
    """sim (the simulator) or env (the full env step, next to the simulator alone)"""
    scenario: str = "south-austin"
    """built-in name or path of the scenario"""
    envs: tuple[int, ...] = (1, 8, 64)
    """the num_envs timed"""
    min_seconds: float = 3.0
    """timed stepping per configuration, s"""
    kernel: str = "auto"
    """simulator kernels: auto, numba, numpy (the reference) or both, back to back"""
    substeps: int = 4
    """simulator substeps per decision (bench env: 4)"""
    vs_bluesky: bool = False
    """bench sim: also BlueSky in the same run, and ratios"""

    @property
    def kinds(self) -> tuple[str, ...]:
        """What is timed: the simulator, and for bench env the env step too."""
        return ("sim", "env") if self.kind == "env" else ("sim",)

    @classmethod
    def from_args(cls, ns) -> BenchConfig:
        """The benchmark ``quietsky bench sim|env`` was asked for."""
        return cls(
            kind=ns.bench_command,
            scenario=ns.scenario,
            envs=tuple(ns.envs),
            min_seconds=ns.min_seconds,
            kernel=ns.kernel,
            substeps=getattr(ns, "substeps", 4),
            vs_bluesky=getattr(ns, "vs_bluesky", False),
        )


@dataclass(frozen=True)
class BenchEvalConfig:
    """What ``quietsky bench eval`` times: learned-policy evaluation at 1, all and auto
    threads."""

    scenario: str = "south-austin"
    """built-in name or path of the scenario"""
    envs: tuple[int, ...] = (1, 8, 32)
    """the num_envs timed"""
    presets: tuple[str, ...] = ("fast", "paper")
    """the PPO presets whose (untrained) models are timed"""
    min_seconds: float = 3.0
    """timed seconds per configuration"""
    load: int = 0
    """busy-looping processes run meanwhile (a loaded machine)"""

    @classmethod
    def from_args(cls, ns) -> BenchEvalConfig:
        """The benchmark ``quietsky bench eval`` was asked for (--presets checked)."""
        from quietsky.bench import EVAL_PRESETS

        presets = tuple(x.strip() for x in ns.presets.split(",") if x.strip())
        bad = [p for p in presets if p not in EVAL_PRESETS]
        if bad or not presets:
            raise ConfigError(
                f"--presets {ns.presets!r}: expected names from {', '.join(EVAL_PRESETS)}"
            )
        return cls(ns.scenario, tuple(ns.envs), presets, ns.min_seconds, ns.load)


@dataclass(frozen=True)
class BenchSoakConfig:
    """What ``quietsky bench soak`` runs: many episodes, memory sampled (is there a leak?)."""

    scenario: str = "south-austin"
    """built-in name or path of the scenario"""
    simulate: int = 1000
    """episodes of the random policy"""
    learned: int = 200
    """episodes of the learned policy, after them"""
    policy: str = "pretrained:rho=0.5"
    """the learned policy: a checkpoint or pretrained:rho=R"""
    num_envs: int = 8
    """episodes simulated side by side"""

    @classmethod
    def from_args(cls, ns) -> BenchSoakConfig:
        """The soak ``quietsky bench soak`` was asked for."""
        return cls(ns.scenario, ns.simulate, ns.learned, ns.policy, ns.num_envs)


@dataclass(frozen=True)
class BenchNoiseConfig:
    """What ``quietsky bench noise-map`` times: the noise map of one always-climb episode."""

    scenario: str = "south-austin"
    """built-in name or path of the scenario"""
    grid_m: float = 100.0
    """receiver grid spacing, m"""

    @classmethod
    def from_args(cls, ns) -> BenchNoiseConfig:
        """The benchmark ``quietsky bench noise-map`` was asked for."""
        return cls(ns.scenario, ns.grid_m)


@dataclass(frozen=True)
class BenchTrainConfig:
    """What ``quietsky bench train`` times: training of every PPO preset."""

    scenario: str = "south-austin"
    """built-in name or path of the scenario"""
    updates: int = 4
    """PPO updates per preset (the first excluded from the means)"""

    @classmethod
    def from_args(cls, ns) -> BenchTrainConfig:
        """The benchmark ``quietsky bench train`` was asked for."""
        return cls(ns.scenario, ns.updates)


@dataclass(frozen=True)
class BenchScaleConfig:
    """What ``quietsky bench scale`` times: the env step of generated cities."""

    levels: tuple[tuple[float, int], ...]
    """the cities: (traffic, vertiports) pairs"""
    seed: int = 0
    """the cities' seed"""
    physics: bool = True
    """the LOS and noise scaling checks too"""
    out: Path | None = None
    """directory for scale.csv, scale.json, scale.md and the figure; None: printed only"""

    @classmethod
    def from_args(cls, ns) -> BenchScaleConfig:
        """The benchmark ``quietsky bench scale`` was asked for (no --levels: the
        :data:`~quietsky.experiments.scaling.SCALE_LEVELS`)."""
        from quietsky.experiments.scaling import SCALE_LEVELS

        return cls(
            levels=tuple(ns.levels or SCALE_LEVELS),
            seed=ns.seed,
            physics=not ns.no_physics,
            out=Path(ns.out) if ns.out else None,
        )


@dataclass(frozen=True)
class ScenarioShowConfig:
    """What ``quietsky scenario show`` summarises."""

    scenario: str
    """built-in name or path of the scenario"""

    @classmethod
    def from_args(cls, ns) -> ScenarioShowConfig:
        """The scenario ``quietsky scenario show`` was asked for."""
        return cls(ns.scenario)


@dataclass(frozen=True)
class ScenarioValidateConfig:
    """What ``quietsky scenario validate`` checks."""

    path: str
    """the scenario file, as given"""
    strict: bool = False
    """warnings (legal but suspicious input) are errors too"""

    @classmethod
    def from_args(cls, ns) -> ScenarioValidateConfig:
        """The check ``quietsky scenario validate`` was asked for."""
        return cls(ns.path, getattr(ns, "strict", False))


@dataclass(frozen=True)
class ScenarioNewConfig:
    """What ``quietsky scenario new`` writes: the commented template."""

    name: str
    """the scenario's name (letters, digits, '_' and '-'; the template checks it)"""
    out: Path
    """the file to write"""
    force: bool = False
    """overwrite an existing file"""

    @classmethod
    def from_args(cls, ns) -> ScenarioNewConfig:
        """The template ``quietsky scenario new`` was asked for (no --out: NAME.toml)."""
        return cls(ns.name, Path(ns.out) if ns.out else Path(f"{ns.name}.toml"), ns.force)


@dataclass(frozen=True)
class ScenarioGenerateConfig:
    """What ``quietsky scenario generate`` writes: a synthetic city."""

    city: CityParams
    """the city generated: vertiports, traffic (x South Austin's flights per hour), seed"""
    out: Path
    """the file to write"""
    name: str | None = None
    """the scenario's name; None: city-n<N>-x<X>-s<S>"""
    force: bool = False
    """overwrite an existing file"""

    @classmethod
    def from_args(cls, ns) -> ScenarioGenerateConfig:
        """The city ``quietsky scenario generate`` was asked for."""
        from quietsky.scenario.generate import CityParams

        city = CityParams(vertiports=ns.vertiports, traffic=ns.traffic, seed=ns.seed)
        return cls(city, Path(ns.out), ns.name, ns.force)


@dataclass(frozen=True)
class ScenarioSchemaConfig:
    """Where ``quietsky scenario schema`` puts the JSON Schema of scenario files."""

    out: Path | None = None
    """the file to write; None: printed"""

    @classmethod
    def from_args(cls, ns) -> ScenarioSchemaConfig:
        """The output ``quietsky scenario schema`` was asked for."""
        return cls(Path(ns.out) if ns.out else None)


@dataclass(frozen=True)
class PretrainedConfig:
    """What ``quietsky pretrained list|export`` does with the shipped policies."""

    CHOICES: ClassVar[dict[str, tuple[str, ...]]] = {"action": ("list", "export")}

    action: str = "list"
    """list (the shipped policies, with their recorded evaluation) or export (maintainers: a
    sweep's policies become the shipped set)"""
    sweep: str | None = None
    """export: the sweep directory, as given (the index's recipe records it so)"""
    seed: int = 0
    """export: the seed whose policies are exported"""
    to: Path | None = None
    """export: the destination; None: the package's pretrained folder"""

    def __post_init__(self) -> None:
        if self.action not in self.CHOICES["action"]:
            raise ConfigError(f"unknown pretrained action {self.action!r}; expected list or export")
        if (self.action == "export") != (self.sweep is not None):
            raise ConfigError("pretrained export takes a sweep directory, and only export does")

    @property
    def command(self) -> str:
        """The command line the exported index records."""
        return f"quietsky pretrained export {self.sweep} --seed {self.seed}"

    @classmethod
    def from_args(cls, ns) -> PretrainedConfig:
        """What ``quietsky pretrained list|export`` was asked for."""
        if ns.pretrained_command == "list":
            return cls("list")
        return cls("export", ns.sweep, ns.seed, Path(ns.to) if ns.to else None)

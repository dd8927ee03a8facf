"""The typed configurations the visual, export, plan, bench, scenario and pretrained commands
build at the command line's boundary (quietsky.commands.tools, quietsky.commands.kit)."""

from __future__ import annotations

from pathlib import Path

import pytest

from quietsky.commands import kit as K
from quietsky.commands import tools as T
from quietsky.errors import ConfigError
from tests.cli import parse_cli


@pytest.mark.parametrize(
    "cls, argv",
    [
        (T.ReplayConfig, ["replay", "--policy", "always-climb", "--out", "x/r.traj.npz"]),
        (T.NoiseMapConfig, ["noise-map", "--trajectory", "t.traj.npz", "--out", "nm"]),
        (T.ValidateSimConfig, ["validate-sim"]),
        (T.ExportBlueskyConfig, ["export", "bluesky", "south-austin", "--out", "s.scn"]),
        (T.ExportTrajectoryConfig, ["export", "trajectory", "t.traj.npz", "--out", "t.json"]),
        (T.PlanConfig, ["plan", "--out", "p.json", "--dcb-node", "vertiports=8"]),
        (K.BenchConfig, ["bench", "env", "--envs", "1,2"]),
        (K.BenchEvalConfig, ["bench", "eval", "--presets", "fast"]),
        (K.BenchSoakConfig, ["bench", "soak"]),
        (K.BenchNoiseConfig, ["bench", "noise-map"]),
        (K.BenchTrainConfig, ["bench", "train"]),
        (K.BenchScaleConfig, ["bench", "scale", "--no-physics"]),
        (K.ScenarioShowConfig, ["scenario", "show", "south-austin"]),
        (K.ScenarioValidateConfig, ["scenario", "validate", "a.toml", "--strict"]),
        (K.ScenarioNewConfig, ["scenario", "new", "my-city"]),
        (K.ScenarioGenerateConfig, ["scenario", "generate", "--out", "c.toml"]),
        (K.ScenarioSchemaConfig, ["scenario", "schema"]),
        (K.PretrainedConfig, ["pretrained", "export", "runs/sw/", "--seed", "2"]),
    ],
    ids=lambda v: v.__name__ if isinstance(v, type) else None,
)
def test_from_args_leaves_the_namespace(cls, argv):
    ns, before = parse_cli(*argv)
    assert isinstance(cls.from_args(ns), cls)
    assert vars(ns) == before


def test_replay_and_noise_map_configs():
    cfg = T.ReplayConfig.from_args(
        parse_cli("replay", "--trajectory", "t", "--out", "o.traj.npz")[0]
    )
    assert cfg.stem == Path("o") and cfg.path(".gif") == Path("o.gif") and cfg.gif
    assert cfg.source == T.EpisodeSource(trajectory="t")
    with pytest.raises(ConfigError, match="give --policy"):
        T.ReplayConfig.from_args(parse_cli("replay", "--out", "o")[0])
    with pytest.raises(ConfigError, match="choose one"):
        T.ReplayConfig.from_args(
            parse_cli("replay", "--policy", "a", "--trajectory", "t", "--out", "o")[0]
        )
    nm = T.NoiseMapConfig.from_args(
        parse_cli("noise-map", "--policy", "a", "--compare", "b", "--out", "o")[0]
    )
    assert nm.two and nm.grid_m == 100.0 and nm.source.policy == "a"
    with pytest.raises(ConfigError, match="not both"):
        T.NoiseMapConfig.from_args(
            parse_cli(
                "noise-map",
                "--policy",
                "a",
                "--compare",
                "b",
                "--compare-trajectory",
                "t",
                "--out",
                "o",
            )[0]
        )
    with pytest.raises(ConfigError):
        T.EpisodeSource()


def test_export_and_plan_configs():
    ex = T.ExportTrajectoryConfig.from_args(
        parse_cli("export", "trajectory", "t", "--out", "a.json")[0]
    )
    assert ex.format == "geojson"
    with pytest.raises(ConfigError, match="give --format"):
        T.ExportTrajectoryConfig.from_args(
            parse_cli("export", "trajectory", "t", "--out", "a.txt")[0]
        )
    plan = T.PlanConfig.from_args(parse_cli("plan", "--out", "p.json", "--dcb", "5")[0])
    assert plan == T.PlanConfig(Path("p.json"), dcb_headway_s=5.0)
    vs = T.ValidateSimConfig.from_args(parse_cli("validate-sim", "--policy", "hold-lowest")[0])
    assert vs.policies == ("hold-lowest",)
    assert T.ValidateSimConfig.from_args(parse_cli("validate-sim")[0]) == T.ValidateSimConfig()


def test_bench_configs():
    assert K.BenchConfig.from_args(parse_cli("bench", "env")[0]).kinds == ("sim", "env")
    assert K.BenchConfig.from_args(parse_cli("bench", "sim", "--substeps", "2")[0]).substeps == 2
    with pytest.raises(ConfigError, match="--presets"):
        K.BenchEvalConfig.from_args(parse_cli("bench", "eval", "--presets", "nope")[0])
    scale = K.BenchScaleConfig.from_args(parse_cli("bench", "scale", "--levels", "1:10")[0])
    assert scale.levels == ((1.0, 10),) and scale.physics and scale.out is None


def test_scenario_and_pretrained_configs():
    new = K.ScenarioNewConfig.from_args(parse_cli("scenario", "new", "c")[0])
    assert new.out == Path("c.toml") and not new.force
    gen = K.ScenarioGenerateConfig.from_args(
        parse_cli("scenario", "generate", "--seed", "3", "--out", "c.toml")[0]
    )
    assert (gen.city.vertiports, gen.city.seed, gen.name) == (10, 3, None)
    assert K.PretrainedConfig.from_args(parse_cli("pretrained", "list")[0]) == K.PretrainedConfig()
    exp = K.PretrainedConfig.from_args(
        parse_cli("pretrained", "export", "runs/sw/", "--seed", "2")[0]
    )
    assert exp.command == "quietsky pretrained export runs/sw/ --seed 2" and exp.to is None
    with pytest.raises(ConfigError):
        K.PretrainedConfig("export")

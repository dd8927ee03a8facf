"""``scenario show``, ``scenario validate``, ``scenario new`` and ``scenario schema``."""

from __future__ import annotations

from quietsky.cli.tables import print_rows, scenario_summary
from quietsky.commands import kit as K


def cmd_scenario_show(args) -> int:
    from quietsky.network import build_network
    from quietsky.scenario import load_scenario

    cfg = K.ScenarioShowConfig.from_args(args)
    sc = load_scenario(cfg.scenario)
    print_rows(scenario_summary(sc, build_network(sc)))
    return 0


def cmd_scenario_validate(args) -> int:
    """Errors exit 2 (the first one); warnings are printed, and exit 2 too with ``--strict``."""
    from quietsky.scenario import ScenarioError, load_scenario_file_with_warnings

    cfg = K.ScenarioValidateConfig.from_args(args)
    sc, warnings = load_scenario_file_with_warnings(cfg.path)
    for w in warnings:
        print(f"warning: {w}")
    if warnings and cfg.strict:
        raise ScenarioError(cfg.path, "", f"{len(warnings)} warning(s) and --strict")
    print(
        f"OK: {cfg.path}: {len(sc.vertiports)} vertiports, {len(sc.links)} links, "
        f"{len(sc.layers_ft)} layers, {len(sc.routes)} routes, {sc.num_aircraft} aircraft"
    )
    return 0


def cmd_scenario_new(args) -> int:
    """``scenario new NAME``: write the commented template (validated first), never over a
    file unless ``--force``."""
    from quietsky.cli.args import out_file
    from quietsky.errors import ConfigError
    from quietsky.io import atomic_write_text
    from quietsky.scenario import parse_scenario
    from quietsky.scenario.template import template

    cfg = K.ScenarioNewConfig.from_args(args)
    text = template(cfg.name)  # ConfigError for a name that is not an id
    path = cfg.out
    if path.exists() and not path.is_dir() and not cfg.force:
        raise ConfigError(f"{path} already exists; pass --force to overwrite it")
    out_file(path)
    sc = parse_scenario(text, str(path))  # the template must always validate
    atomic_write_text(path, text)
    print(
        f"wrote {path}: scenario {sc.name!r}, {len(sc.vertiports)} vertiports, "
        f"{len(sc.links)} links, {len(sc.layers_ft)} layers, {len(sc.routes)} routes, "
        f"{sc.num_aircraft} aircraft"
    )
    print("next: edit it (every key is commented), then")
    print(f"  quietsky scenario validate {path}")
    print(f"  quietsky simulate --scenario {path}")
    return 0


def cmd_scenario_generate(args) -> int:
    """``scenario generate``: a synthetic city (:mod:`quietsky.scenario.generate`), validated
    before it is written, never over a file unless ``--force``."""
    from quietsky.cli.args import out_file
    from quietsky.errors import ConfigError
    from quietsky.io import atomic_write_text
    from quietsky.scenario import parse_scenario
    from quietsky.scenario.generate import city_toml, generate_city

    cfg = K.ScenarioGenerateConfig.from_args(args)
    params, path = cfg.city, cfg.out
    if path.exists() and not path.is_dir() and not cfg.force:
        raise ConfigError(f"{path} already exists; pass --force to overwrite it")
    out_file(path)
    city = generate_city(params)
    text = city_toml(city, cfg.name)
    sc = parse_scenario(text, str(path))  # what is written always validates
    atomic_write_text(path, text)
    print(
        f"wrote {path}: scenario {sc.name!r}, {len(sc.vertiports)} vertiports, "
        f"{len(sc.links)} links, {len(sc.routes)} routes, {sc.num_aircraft} aircraft at "
        f"{city.spacing_s:g} s spacing per first link (traffic x{params.traffic:g})"
    )
    return 0


def cmd_scenario_schema(args) -> int:
    """``scenario schema``: the JSON Schema of scenario files, printed or written to ``--out``."""
    import json

    from quietsky.scenario.schema import json_schema

    cfg = K.ScenarioSchemaConfig.from_args(args)
    text = json.dumps(json_schema(), indent=2, allow_nan=False) + "\n"
    if cfg.out is None:
        print(text, end="")
        return 0
    from quietsky.cli.args import out_file
    from quietsky.io import atomic_write_text

    path = out_file(cfg.out)
    atomic_write_text(path, text)
    print(f"wrote {path}: JSON Schema (draft 2020-12) of quietsky scenario files")
    return 0

"""``scenario show`` and ``scenario validate``."""

from __future__ import annotations

from quietsky.cli.tables import print_rows, scenario_summary


def cmd_scenario_show(args) -> int:
    from quietsky.network import build_network
    from quietsky.scenario import load_scenario

    sc = load_scenario(args.scenario)
    print_rows(scenario_summary(sc, build_network(sc)))
    return 0


def cmd_scenario_validate(args) -> int:
    from quietsky.scenario import load_scenario_file

    sc = load_scenario_file(args.path)
    print(
        f"OK: {args.path}: {len(sc.vertiports)} vertiports, {len(sc.links)} links, "
        f"{len(sc.layers_ft)} layers, {len(sc.routes)} routes, {sc.num_aircraft} aircraft"
    )
    return 0

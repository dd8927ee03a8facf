"""``simulate``, ``evaluate`` and ``plan``: run a policy over episodes, or plan a static layer
assignment (``train``: :mod:`quietsky.cli.train`)."""

from __future__ import annotations

import sys

from quietsky.cli import args as A
from quietsky.cli.tables import print_summary
from quietsky.commands.episodes import EpisodesConfig
from quietsky.commands.tools import PlanConfig
from quietsky.logs import LOG


def cmd_simulate(args) -> int:
    """The command line's boundary: the namespace becomes an EpisodesConfig here, and only
    here."""
    return run_policy(EpisodesConfig.from_args(args, "simulate"))


def cmd_evaluate(args) -> int:
    """As :func:`cmd_simulate`, with evaluate's defaults."""
    return run_policy(EpisodesConfig.from_args(args, "evaluate"))


def run_policy(cfg: EpisodesConfig) -> int:
    """simulate and evaluate: the same run with different defaults."""
    from tqdm import tqdm

    from quietsky.compose import resolve_run, run_episodes
    from quietsky.env.vector import check_horizon
    from quietsky.experiments.results import manifest, summary_of, write_run

    out = A.out_dir(cfg.out) if cfg.out else None  # before any work
    run = resolve_run(
        cfg.policy,
        cfg.scenario,
        cfg.greedy,
        cfg.rho,
        cfg.backend,
        cfg.device,
        cfg.threads,
        cfg.timing,
        cfg.env_changes,
    )
    env_config = run.env_config
    check_horizon(run.net, env_config)  # fail before any progress output
    if env_config.backend == "bluesky":
        from quietsky.bluesky.session import require_bluesky

        require_bluesky()
    bar = tqdm(
        total=cfg.episodes, unit="episode", desc=run.label, disable=cfg.quiet, file=sys.stderr
    )
    try:
        records = run_episodes(
            run.net,
            run.policy,
            cfg.episodes,
            cfg.seed,
            cfg.num_envs,
            env_config,
            on_episode=lambda r: bar.update(1),
        )
    finally:
        bar.close()
    sc = run.net.scenario
    summary = summary_of(records)
    if out is not None:
        config = {
            "policy": run.label,
            "episodes": cfg.episodes,
            "seed": cfg.seed,
            "num_envs": cfg.num_envs,
            "env": env_config,
            **({"checkpoint": cfg.policy, "greedy": cfg.greedy} if run.learned else {}),
        }
        write_run(out, records, {"scenario": sc.name, "policy": run.label}, manifest(sc, config))
    print_summary(
        f"{sc.name} · {run.label} · {cfg.episodes} episode(s) · seed {cfg.seed} · "
        f"{env_config.timing} timing · rho {env_config.rho:g}" + A.dcb_text(env_config),
        summary,
        sc.layers_ft,
        truncated=sum(bool(r.scalars.get("truncated")) for r in records),
        limit_s=env_config.max_episode_s,
    )
    if out is not None:
        print(f"  results written to {out}/ (episodes.csv, zones.csv, summary.json, manifest.json)")
    return 0


def cmd_plan(args) -> int:
    from quietsky.compose import load_network
    from quietsky.io import atomic_write_text
    from quietsky.planning.plan import make_plan, plan_text

    cfg = PlanConfig.from_args(args)
    out = A.out_file(cfg.out)
    net = load_network(cfg.scenario)
    LOG.info(
        "planning %d flights with %s%s ...",
        net.num_aircraft,
        cfg.method,
        f" (time limit {cfg.time_limit_s:g} s)" if cfg.method == "milp" else "",
    )
    plan, seconds = make_plan(
        net,
        cfg.method,
        cfg.headway_s,
        cfg.weights,
        cfg.time_limit_s,
        cfg.dcb_headway_s or 0.0,
        energy_weight=cfg.energy_weight,
        dcb_nodes=cfg.dcb_nodes,
    )
    atomic_write_text(out, plan_text(plan))
    counts = [0] * net.num_layers
    for k in plan["layer"].values():
        counts[k] += 1
    dcb = cfg.dcb_headway_s or 0
    print(
        f"{net.scenario.name} · {cfg.method} plan · headway {plan['headway_s']:.2f} s · "
        f"{plan['windows']} windows · {net.num_aircraft} flights"
        + (f" · after DCB at {dcb:g} s" if dcb or cfg.dcb_nodes else "")
        + "".join(f", {n} {h:g} s" for n, h in cfg.dcb_nodes)
    )
    print(
        f"  status {plan['status']}; objective {plan['objective']:.2f} (slack {plan['slack']}); "
        f"solved in {seconds:.2f} s"
    )
    shares = ", ".join(f"{ft} ft: {n}" for ft, n in zip(net.scenario.layers_ft, counts))
    print(f"  flights per layer: {shares}")
    print(f"  written to {out}; fly it with: quietsky simulate --policy plan:{out}")
    return 0

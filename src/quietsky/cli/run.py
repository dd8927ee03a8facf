"""``simulate``, ``evaluate`` and ``train``: run a policy over episodes, or train one."""

from __future__ import annotations

import sys
from pathlib import Path

from quietsky.cli import args as A
from quietsky.cli.tables import print_summary
from quietsky.logs import LOG


def cmd_simulate(args) -> int:
    return cmd_evaluate(args)


def cmd_evaluate(args) -> int:
    """simulate and evaluate: the same run with different defaults."""
    from tqdm import tqdm

    from quietsky.env.vector import check_horizon
    from quietsky.experiments.resolve import resolve_run
    from quietsky.experiments.results import manifest, summary_of, write_run
    from quietsky.experiments.simulate import run_episodes

    out = A.out_dir(args.out) if args.out else None  # before any work
    run = resolve_run(
        args.policy,
        args.scenario,
        args.greedy,
        args.rho,
        args.backend,
        args.device,
        args.threads,
        args.timing,
        A.dcb_env(args),
    )
    env_config = run.env_config
    check_horizon(run.net, env_config)  # fail before any progress output
    if env_config.backend == "bluesky":
        from quietsky.bluesky.session import require_bluesky

        require_bluesky()
    bar = tqdm(
        total=args.episodes, unit="episode", desc=run.label, disable=args.quiet, file=sys.stderr
    )
    try:
        records = run_episodes(
            run.net,
            run.policy,
            args.episodes,
            args.seed,
            args.num_envs,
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
            "episodes": args.episodes,
            "seed": args.seed,
            "num_envs": args.num_envs,
            "env": env_config,
            **({"checkpoint": args.policy, "greedy": args.greedy} if run.learned else {}),
        }
        write_run(out, records, {"scenario": sc.name, "policy": run.label}, manifest(sc, config))
    print_summary(
        f"{sc.name} · {run.label} · {args.episodes} episode(s) · seed {args.seed} · "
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
    from quietsky.io import atomic_write_text
    from quietsky.network import build_network
    from quietsky.planning.plan import make_plan, plan_text
    from quietsky.scenario import load_scenario

    out = A.out_file(args.out)
    net = build_network(load_scenario(args.scenario))
    LOG.info(
        "planning %d flights with %s%s ...",
        net.num_aircraft,
        args.method,
        f" (time limit {args.time_limit:g} s)" if args.method == "milp" else "",
    )
    plan, seconds = make_plan(
        net,
        args.method,
        args.headway,
        args.weights,
        args.time_limit,
        args.dcb or 0.0,
        energy_weight=args.energy_weight,
        dcb_nodes=tuple(args.dcb_node or ()),
    )
    atomic_write_text(out, plan_text(plan))
    counts = [0] * net.num_layers
    for k in plan["layer"].values():
        counts[k] += 1
    print(
        f"{net.scenario.name} · {args.method} plan · headway {plan['headway_s']:.2f} s · "
        f"{plan['windows']} windows · {net.num_aircraft} flights"
        + (f" · after DCB at {args.dcb or 0:g} s" if args.dcb or args.dcb_node else "")
        + "".join(f", {n} {h:g} s" for n, h in args.dcb_node or ())
    )
    print(
        f"  status {plan['status']}; objective {plan['objective']:.2f} (slack {plan['slack']}); "
        f"solved in {seconds:.2f} s"
    )
    shares = ", ".join(f"{ft} ft: {n}" for ft, n in zip(net.scenario.layers_ft, counts))
    print(f"  flights per layer: {shares}")
    print(f"  written to {out}; fly it with: quietsky simulate --policy plan:{out}")
    return 0


def cmd_train(args) -> int:
    from tqdm import tqdm

    from quietsky.agent.config import conditioned_env
    from quietsky.agent.device import check_device
    from quietsky.agent.ppo import Budget, check_snapshot_every, make_train_config
    from quietsky.experiments.cells import rho_text
    from quietsky.experiments.train import run_training
    from quietsky.scenario import load_scenario

    if args.updates is None and args.steps is None and args.minutes is None:
        args.minutes = 5.0
    conditioned = isinstance(args.rho, (tuple, list))
    rho, extra = args.rho, {}
    if isinstance(args.rho, tuple):
        rho, extra = conditioned_env(rho_range=args.rho)
    elif conditioned:
        rho, extra = conditioned_env(rho_values=args.rho)
    if args.energy_weight:
        extra.update(energy_weight=args.energy_weight, energy_term=args.energy_term)
    extra.update(A.dcb_env(args))
    lo, hi = (min(args.rho), max(args.rho)) if conditioned else (rho, rho)
    cfg = make_train_config(
        rho, args.preset, args.seed, args.env_preset, args.threads, scenario=args.scenario,
        norm_adv_by=args.adv_norm, rho_knots=args.rho_knots, **extra,
    )  # fmt: skip
    rho_name = f"{rho_text(lo)}-{rho_text(hi)}-conditioned" if conditioned else rho_text(rho)
    if isinstance(args.rho, tuple):
        rho_desc = f"{lo:g}:{hi:g}"
    else:
        rho_desc = ",".join(f"{r:g}" for r in args.rho) if conditioned else f"{rho:g}"
    check_snapshot_every(args.snapshot_every, cfg.ppo.eval_every)  # before the run exists
    budget = Budget(updates=args.updates, env_steps=args.steps, minutes=args.minutes)
    check_device(args.device)
    load_scenario(args.scenario)  # a bad scenario fails before the run directory exists
    energy = f"-energy{rho_text(args.energy_weight)}" if args.energy_weight else ""
    out = Path(args.out or f"runs/rho{rho_name}{energy}-{args.preset}-seed{args.seed}")
    if (out / "last.pt").exists() and not args.resume:
        raise A.CliError(
            f"{out} already holds a run (last.pt); pass --resume to continue it or "
            "choose another --out"
        )
    A.out_dir(out)
    if budget.updates:
        total, unit = budget.updates, "update"
    elif budget.env_steps:
        total, unit = budget.env_steps, "step"
    else:
        total, unit = max(1, int(budget.minutes * 60)), "s"
    bar = tqdm(
        total=total, unit=unit, disable=args.quiet, file=sys.stderr, desc=f"train rho={rho_desc}"
    )
    state = {"eval": None}

    def on_update(row):
        done = {"update": row["update"], "step": row["env_steps"], "s": int(row["seconds"])}[unit]
        bar.update(max(0, min(done, total) - bar.n))
        if "eval" in row:
            state["eval"] = row["eval"]
        post = {
            "steps/s": f"{row['env_steps'] / max(row['seconds'], 1e-9):.0f}",
            "reward": f"{row['mean_reward']:.3f}",
        }
        if state["eval"]:
            ev = state["eval"]
            post.update(
                {
                    "eval LOS": f"{ev['clean_los_events']:.0f}",
                    "eval noise dB": f"{ev['clean_median_noise_increase_db']:.2f}",
                }
            )
        bar.set_postfix(post, refresh=False)

    try:
        res = run_training(
            cfg,
            out,
            budget,
            resume=args.resume,
            device=args.device,
            on_update=on_update,
            allow_scenario_change=args.allow_scenario_change,
            snapshot_every=args.snapshot_every,
        )
    finally:
        bar.close()
    print(
        f"trained {res.updates} updates, {res.env_steps:,} env steps, {res.transitions:,} "
        f"aircraft transitions in {res.seconds:.0f} s"
    )
    if res.evals:
        ev = res.evals[-1]
        print(
            f"last evaluation ({cfg.ppo.eval_episodes} episodes, "
            f"{'greedy' if cfg.ppo.eval_greedy else 'sampled'}): return/aircraft "
            f"{ev['return_per_aircraft']:.2f}, clean LOS {ev['clean_los_events']:.1f}, "
            f"clean median noise {ev['clean_median_noise_increase_db']:.2f} dB, top-layer "
            f"{ev['clean_top_layer_fraction']:.3f}"
        )
        print(
            f"best evaluation at update {res.best_update}: return/aircraft "
            f"{res.best_eval_return:.2f} -> {out / 'best.pt'}"
        )
    print(
        f"run directory: {out}/ (last.pt, best.pt, progress.csv, eval.csv, tb/, learning_curve.png)"
    )
    return 0

"""``quietsky`` command line: a thin shell over the library (argparse, no logic of its own)."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Sequence
from pathlib import Path

from quietsky import __version__


class CliError(Exception):
    """A user-facing error: printed as ``error: ...`` with exit status 2."""


# -- scenario ----------------------------------------------------------------------------------


def scenario_summary(sc) -> list[tuple[str, str]]:
    from quietsky.network import build_network

    net = build_network(sc)
    times = sorted({d.time_s for d in sc.departures})
    rule = sc.schedule_rule
    how = rule.kind + (f", {rule.spacing_s:g} s spacing" if rule.spacing_s else "")
    flown = float(sum(net.route_length_m[net.ac_route]))
    return [
        ("scenario", f"{sc.name}  ({sc.source})"),
        ("description", sc.description),
        ("vertiports", str(len(sc.vertiports))),
        ("links", f"{len(sc.links)} directional"),
        ("layers", f"{len(sc.layers_ft)}: " + ", ".join(f"{z:g}" for z in sc.layers_ft) + " ft"),
        ("OD pairs", str(len(sc.routes))),
        ("aircraft", str(sc.num_aircraft)),
        (
            "departure times",
            f"{len(times)} from {times[0]:g} to {times[-1]:g} s ({how})" if times else "none",
        ),
        (
            "route length",
            f"{net.route_length_m.sum() / 1000:.1f} km over {len(sc.routes)} routes "
            f"({net.route_length_m.min() / 1000:.1f} to {net.route_length_m.max() / 1000:.1f} km "
            f"each); {flown / 1000:.1f} km flown by the schedule",
        ),
        (
            "aircraft type",
            f"{sc.performance.aircraft_type}, {sc.performance.cruise_cas_kt:g} kt CAS",
        ),
        ("sha256", sc.content_hash()),
    ]


def cmd_scenario_show(args) -> int:
    from quietsky.scenario import load_scenario

    rows = scenario_summary(load_scenario(args.scenario))
    w = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"{k:<{w}}  {v}")
    return 0


def cmd_scenario_validate(args) -> int:
    from quietsky.scenario import load_scenario_file

    sc = load_scenario_file(args.path)
    print(
        f"OK: {args.path}: {len(sc.vertiports)} vertiports, {len(sc.links)} links, "
        f"{len(sc.layers_ft)} layers, {len(sc.routes)} routes, {sc.num_aircraft} aircraft"
    )
    return 0


# -- simulate ----------------------------------------------------------------------------------


def print_summary(title: str, summary: dict, layers_ft) -> None:
    def cell(key: str, fmt: str) -> str:
        s = summary.get(key)
        if s is None or not s["n"]:
            return "-"
        v = format(s["mean"], fmt)
        return v if s["n"] < 2 else f"{v} ± {format(s['ci95'], fmt)}"

    rows = [
        ("LOS events / episode", "clean_los_events", "paper_los_events", ".1f"),
        ("LOS seconds / episode", "clean_los_seconds", "paper_los_seconds", ".0f"),
        ("min separation, m", "clean_min_separation_m", None, ".1f"),
        (
            "median zone noise increase, dB",
            "clean_median_noise_increase_db",
            "paper_median_noise_increase_db",
            ".2f",
        ),
        ("top-layer fraction", "clean_top_layer_fraction", "paper_top_layer_fraction", ".3f"),
    ]
    rows += [
        (f"  share at {z:g} ft", f"clean_alt_frac_{z:g}ft", f"paper_alt_frac_{z:g}ft", ".3f")
        for z in layers_ft
    ]
    table = [("metric (mean ± 95% CI)", "clean", "paper")]
    table += [(name, cell(c, f), cell(p, f) if p else "-") for name, c, p, f in rows]
    w0 = max(len(r[0]) for r in table)
    w1 = max(len(r[1]) for r in table)
    w2 = max(len(r[2]) for r in table)
    print(title)
    for i, (a, b, c) in enumerate(table):
        print(f"  {a:<{w0}}  {b:>{w1}}  {c:>{w2}}")
        if i == 0:
            print("  " + "-" * (w0 + w1 + w2 + 4))
    extra = [
        ("flight time, s", "flight_time_mean_s", ".0f"),
        ("ground holds", "ground_holds", ".1f"),
        ("episode duration, s", "episode_duration_s", ".0f"),
        ("throughput, aircraft/h", "throughput_per_h", ".1f"),
    ]
    print("  " + "; ".join(f"{name} {cell(k, f)}" for name, k, f in extra))


def _run_policy(args, sc, net, policy, env_config, label: str, extra_config: dict) -> int:
    """Shared by ``simulate`` and ``evaluate``: run, print the summary, write the results."""
    from tqdm import tqdm

    from quietsky.experiments.results import manifest, summary_of, write_run
    from quietsky.experiments.simulate import run_episodes

    if args.episodes < 1:
        raise CliError(f"--episodes must be >= 1, got {args.episodes}")
    if args.num_envs < 1:
        raise CliError(f"--num-envs must be >= 1, got {args.num_envs}")
    if env_config.backend == "bluesky":  # fail before any progress output
        from quietsky.bluesky.session import BlueSkyError, require_bluesky

        try:
            require_bluesky()
        except BlueSkyError as e:
            raise CliError(str(e)) from None
    bar = tqdm(total=args.episodes, unit="episode", desc=label, disable=args.quiet, file=sys.stderr)
    records = run_episodes(
        net,
        policy,
        args.episodes,
        args.seed,
        args.num_envs,
        env_config,
        on_episode=lambda r: bar.update(1),
    )
    bar.close()
    summary = summary_of(records)
    if args.out:
        config = {
            "policy": label,
            "episodes": args.episodes,
            "seed": args.seed,
            "num_envs": args.num_envs,
            "env": env_config,
            **extra_config,
        }
        write_run(args.out, records, {"scenario": sc.name, "policy": label}, manifest(sc, config))
    print_summary(
        f"{sc.name} · {label} · {args.episodes} episode(s) · seed {args.seed} · "
        f"{env_config.timing} timing · rho {env_config.rho:g}",
        summary,
        sc.layers_ft,
    )
    if args.out:
        print(
            f"  results written to {Path(args.out)}/ (episodes.csv, zones.csv, summary.json, "
            "manifest.json)"
        )
    return 0


def _env_config(base, rho):
    try:
        return base if rho is None else base.with_(rho=rho)
    except ValueError as e:
        raise CliError(str(e)) from None


def cmd_simulate(args) -> int:
    return cmd_evaluate(args)


def cmd_evaluate(args) -> int:
    from quietsky.policies import BASELINES

    policy, env_config, net, label = _policy_and_env(
        args.policy,
        args.scenario,
        args.greedy,
        args.rho,
        args.backend,
        args.device,
        args.threads,
        getattr(args, "timing", None),
    )
    extra = {} if args.policy in BASELINES else {"checkpoint": args.policy, "greedy": args.greedy}
    return _run_policy(args, net.scenario, net, policy, env_config, label, extra)


def cmd_train(args) -> int:
    from tqdm import tqdm

    from quietsky.agent.checkpoint import CheckpointError
    from quietsky.agent.ppo import Budget, make_train_config
    from quietsky.experiments.train import run_training

    if args.updates is None and args.steps is None and args.minutes is None:
        args.minutes = 5.0
    try:
        cfg = make_train_config(
            args.rho, args.preset, args.seed, args.env_preset, args.threads, scenario=args.scenario
        )
        budget = Budget(updates=args.updates, env_steps=args.steps, minutes=args.minutes)
    except ValueError as e:
        raise CliError(str(e)) from None
    out = Path(args.out or f"runs/rho{args.rho:g}-{args.preset}-seed{args.seed}")
    if (out / "last.pt").exists() and not args.resume:
        raise CliError(
            f"{out} already holds a run (last.pt); pass --resume to continue it or "
            "choose another --out"
        )
    if budget.updates:
        total, unit = budget.updates, "update"
    elif budget.env_steps:
        total, unit = budget.env_steps, "step"
    else:
        total, unit = int(budget.minutes * 60), "s"
    bar = tqdm(
        total=total, unit=unit, disable=args.quiet, file=sys.stderr, desc=f"train rho={args.rho:g}"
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
            cfg, out, budget, resume=args.resume, device=args.device, on_update=on_update
        )
    except CheckpointError as e:
        raise CliError(str(e)) from None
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


# -- bench -------------------------------------------------------------------------------------


def _sweep_config(args):
    from quietsky.experiments.sweep import SweepConfig, SweepError, parse_rho_range

    try:
        pretrained = getattr(args, "pretrained", False)
        return SweepConfig(
            rhos=parse_rho_range(args.rho),
            seeds=args.seeds if args.seeds is not None else (1 if pretrained else 3),
            source="pretrained" if pretrained else "train",
            preset=args.preset,
            env_preset=args.env_preset,
            scenario=args.scenario,
            train_updates=args.updates,
            eval_episodes=args.episodes,
        )
    except SweepError as e:
        raise CliError(str(e)) from None


def _progress_cb(total: int, quiet: bool, label: str):
    from tqdm import tqdm

    bar = tqdm(total=total, unit="cell", desc=label, disable=quiet, file=sys.stderr)
    return bar, (lambda res: (bar.update(1), bar.set_postfix_str(res["cell"], refresh=False)))


def cmd_sweep(args) -> int:
    from quietsky.experiments.sweep import SweepError, cells_of, run_sweep

    if args.backend not in ("local", "ray"):
        raise CliError(f"unknown backend {args.backend!r}; expected local or ray")
    cfg = _sweep_config(args)
    out = Path(args.out or f"runs/sweep-{'pretrained' if args.pretrained else args.preset}")
    bar, cb = _progress_cb(len(cells_of(cfg)), args.quiet, "sweep")
    try:
        run_sweep(
            cfg, out, backend=args.backend, workers=args.workers, address=args.address, on_done=cb
        )
    except SweepError as e:
        raise CliError(str(e)) from None
    finally:
        bar.close()
    print(
        f"sweep finished: {len(cfg.rhos)} rho x {cfg.seeds} seed(s) + "
        f"{len(cfg.baselines)} baselines -> {out}/ (results.csv, zones.csv.gz, summary.csv)"
    )
    print(f"figures: quietsky plot {out} --out {out / 'figures'}")
    return 0


def cmd_plot(args) -> int:
    from quietsky.experiments.figures import plot_all
    from quietsky.experiments.sweep import SweepError

    out = Path(args.out or Path(args.results) / "figures")
    try:
        paths = plot_all(args.results, out)
    except SweepError as e:
        raise CliError(str(e)) from None
    print(f"wrote {len(paths)} files to {out}/:")
    for p in paths:
        if p.suffix == ".png":
            print(f"  {p.stem} (.png, .svg)")
    return 0


def cmd_reproduce(args) -> int:
    from quietsky.experiments.report import FULL, QUICK, pretrained_study, reproduce
    from quietsky.experiments.sweep import SweepError, cells_of

    if args.backend not in ("local", "ray"):
        raise CliError(f"unknown backend {args.backend!r}; expected local or ray")
    if args.quick and args.pretrained:
        raise CliError("--quick and --pretrained are two different studies; choose one")
    if args.episodes is not None and args.episodes < 1:
        raise CliError(f"--episodes must be >= 1, got {args.episodes}")
    try:
        cfg = (
            pretrained_study(args.episodes) if args.pretrained else (QUICK if args.quick else FULL)
        )
    except SweepError as e:
        raise CliError(str(e)) from None
    if args.episodes and not args.pretrained:
        cfg = dataclasses.replace(cfg, eval_episodes=args.episodes)
    kind = "-pretrained" if args.pretrained else ("-quick" if args.quick else "")
    out = Path(args.out or f"runs/reproduce{kind}")
    bar, cb = _progress_cb(len(cells_of(cfg)), args.quiet, "reproduce")
    command = (
        "quietsky " + " ".join(sys.argv[1:])
        if sys.argv[1:2] == ["reproduce"]
        else "quietsky reproduce"
        + (" --quick" if args.quick else "")
        + (" --pretrained" if args.pretrained else "")
    )
    try:
        res = reproduce(
            out,
            config=cfg,
            backend=args.backend,
            workers=args.workers,
            address=args.address,
            on_done=cb,
            command=command,
        )
    except SweepError as e:
        raise CliError(str(e)) from None
    finally:
        bar.close()
    print(
        f"study finished in {res['wall_s'] / 60:.1f} min: report {res['report']}, "
        f"{len(res['figures'])} figure files in {out / 'figures'}/"
    )
    for c in res["checks"]:
        print(f"  [{'ok' if c.passed else 'FAILED'}] {c.name}: {c.value}")
    return 0


def cmd_pretrained(args) -> int:
    from quietsky.pretrained import index

    if args.pretrained_command == "list":
        idx = index()
        if not idx["policies"]:
            print("no pretrained policies in this installation")
            return 0
        recipe = idx["recipe"]
        print(
            f"recipe: {recipe['command'] or '(sweep)'}; seed {recipe['seed']}; "
            f"{recipe['evaluation']}"
        )
        for rho, entry in sorted(idx["policies"].items(), key=lambda kv: float(kv[0])):
            s = entry["evaluation"]["sampled"]["summary"]
            print(
                f"  pretrained:rho={rho:<4}  clean LOS {s['clean_los_events']['mean']:6.1f}  "
                f"clean noise {s['clean_median_noise_increase_db']['mean']:.2f} dB  "
                f"top {s['clean_top_layer_fraction']['mean']:.3f}  ({entry['file']})"
            )
        return 0
    from quietsky.experiments.pretrained import PRETRAINED_DIR, export_pretrained

    dest = Path(args.to or PRETRAINED_DIR)
    idx = export_pretrained(
        args.sweep,
        args.seed,
        dest,
        command=f"quietsky pretrained export {args.sweep} --seed {args.seed}",
    )
    print(f"exported {len(idx['policies'])} policies to {dest}/")
    return 0


def _policy_and_env(
    name: str,
    scenario: str | None,
    greedy: bool,
    rho: float | None = None,
    backend: str = "builtin",
    device: str = "cpu",
    threads: int | None = None,
    timing: str | None = None,
):
    """(policy, env config, network, label) for a baseline, checkpoint or pretrained name;
    ``threads`` are a learned policy's inference threads (None: auto)."""
    from quietsky.env.vector import EnvConfig
    from quietsky.network import build_network
    from quietsky.policies import BASELINES, make_policy
    from quietsky.scenario import load_scenario

    if name in BASELINES:
        env_config = _env_config(
            EnvConfig(scenario=scenario or "south-austin", backend=backend), rho
        )
        if timing:
            env_config = env_config.with_(timing=timing)
        net = build_network(load_scenario(env_config.scenario))
        return make_policy(name, net), env_config, net, name
    path = name
    if name.startswith("pretrained:"):
        from quietsky.pretrained import resolve

        try:
            path = str(resolve(name))
        except ValueError as e:
            raise CliError(str(e)) from None
    if not path.endswith(".pt"):
        raise CliError(
            f"unknown policy {name!r}; expected a checkpoint path (.pt), "
            f"pretrained:rho=R or one of {', '.join(BASELINES)}"
        )
    from quietsky.agent.checkpoint import CheckpointError
    from quietsky.agent.policy import load_policy

    try:
        policy, cfg = load_policy(path, greedy=greedy, device=device, threads=threads)
    except CheckpointError as e:
        raise CliError(str(e)) from None
    env_config = cfg.env.with_(backend=backend)
    if scenario:
        env_config = env_config.with_(scenario=scenario)
    if timing:
        env_config = env_config.with_(timing=timing)
    env_config = _env_config(env_config, rho)
    net = build_network(load_scenario(env_config.scenario))
    return policy, env_config, net, f"{name} ({'greedy' if greedy else 'sampled'})"


def _trajectory(args, policy_name: str, traj_path: str | None, out_hint: Path):
    from quietsky.network import build_network
    from quietsky.scenario import load_scenario
    from quietsky.viz.trajectory import Trajectory, record_episode

    if traj_path:
        try:
            traj = Trajectory.load(traj_path)
        except ValueError as e:
            raise CliError(str(e)) from None
        net = build_network(
            load_scenario(
                args.scenario or traj.meta["scenario_source"]
                if not traj.meta["scenario_source"].startswith("<")
                else traj.meta["scenario"]
            )
        )
        return traj, net
    policy, env_config, net, label = _policy_and_env(
        policy_name, args.scenario, args.greedy, threads=args.threads
    )
    traj, _ = record_episode(net, policy, args.seed, env_config, label)
    traj.save(out_hint)
    return traj, net


def cmd_replay(args) -> int:
    from quietsky.viz.replay import render_gif, render_html

    if not args.policy and not args.trajectory:
        raise CliError("give --policy to record an episode, or --trajectory to render one")
    out = Path(args.out)
    stem = out.with_suffix("") if out.suffix in (".html", ".gif", ".npz") else out
    if stem.name.endswith(".traj"):
        stem = stem.with_name(stem.name[: -len(".traj")])
    stem.parent.mkdir(parents=True, exist_ok=True)
    traj, net = _trajectory(
        args, args.policy, args.trajectory, stem.with_name(stem.name + ".traj.npz")
    )
    written = [] if args.trajectory else [stem.with_name(stem.name + ".traj.npz")]
    written.append(render_html(traj, net, stem.with_name(stem.name + ".html")))
    if not args.no_gif:
        written.append(render_gif(traj, net, stem.with_name(stem.name + ".gif")))
    n_los = len(set(zip(traj.los_i.tolist(), traj.los_j.tolist())))
    print(
        f"{traj.meta['scenario']} · {traj.meta['policy']} · seed {traj.meta['seed']}: "
        f"{traj.num_steps} decision steps, {len(set(traj.ac.tolist()))} aircraft, "
        f"{n_los} aircraft pairs seen in LOS"
    )
    for p in written:
        print(f"  {p}")
    return 0


def cmd_noise_map(args) -> int:
    from quietsky.viz.noise_map import noise_map

    if args.grid_m <= 0:
        raise CliError(f"--grid-m must be > 0, got {args.grid_m}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    traj, net = _trajectory(args, args.policy, args.trajectory, out / "episode.traj.npz")
    other = None
    if args.compare or args.compare_trajectory:
        other, _ = _trajectory(
            args, args.compare, args.compare_trajectory, out / "episode_compare.traj.npz"
        )
    summary = noise_map(traj, net, out, args.grid_m, other)
    m = summary["map"]
    print(
        f"{m['policy']}: {m['receivers']:,} receivers x {m['flights']} flights in "
        f"{m['compute_s']:.1f} s; max {m['max_db']:.1f} dB(A); area above 45/50/55 dB: "
        + ", ".join(f"{v:.2f}" for v in m["area_above_km2"].values())
        + " km²"
    )
    if "areas_table" in summary:
        print(summary["areas_table"])
    print(
        f"written to {out}/ (noise_map*.png, noise_grid*.csv, noise_map.json"
        + (", areas.md)" if other is not None else ")")
    )
    return 0


def cmd_bench_noise(args) -> int:
    from quietsky.bench import machine
    from quietsky.network import build_network
    from quietsky.policies import make_policy
    from quietsky.scenario import load_scenario
    from quietsky.viz.noise_map import compute_grid
    from quietsky.viz.trajectory import record_episode

    net = build_network(load_scenario(args.scenario))
    traj, _ = record_episode(net, make_policy("always-climb", net), 0, None, "always-climb")
    grid = compute_grid(traj, net, args.grid_m)
    n = grid.leq_db.size * grid.flights
    print(
        f"quietsky {__version__} · noise map · {args.scenario} · always-climb · "
        f"{args.grid_m:g} m grid"
    )
    print(f"machine: {machine()}")
    print(
        f"{grid.leq_db.size:,} receivers x {grid.flights} flights = {n:,} pairs in "
        f"{grid.seconds:.2f} s: {n / grid.seconds:,.0f} receiver-passages/s"
    )
    return 0


def cmd_validate_sim(args) -> int:
    from quietsky.bluesky.session import require_bluesky
    from quietsky.bluesky.validate import compare_episode, comparison_rows, format_rows
    from quietsky.env.vector import EnvConfig
    from quietsky.experiments.simulate import episode_seeds
    from quietsky.network import build_network
    from quietsky.policies import make_policy
    from quietsky.scenario import load_scenario

    require_bluesky()
    if args.episodes < 1:
        raise CliError(f"--episodes must be >= 1, got {args.episodes}")
    net = build_network(load_scenario(args.scenario))
    env_config = EnvConfig(scenario=args.scenario, timing=args.timing)
    all_ok = True
    for name in args.policy or ["always-climb", "layer-by-route"]:
        runs = []
        for _ep, seed in enumerate(episode_seeds(args.seed, args.episodes)):
            runs.append(
                compare_episode(net, lambda n=name: make_policy(n, net), seed, env_config, name)
            )
        rows, ok = comparison_rows(runs)
        all_ok &= ok
        print(
            f"validate-sim · {net.scenario.name} · {name} · {args.episodes} episode(s) · "
            f"{args.timing} timing"
        )
        print(format_rows(rows))
        print(f"  {'all within tolerance' if ok else 'OUTSIDE TOLERANCE'}\n")
    return 0 if all_ok else 1


def cmd_export(args) -> int:
    from quietsky.bluesky.export import export_scenario
    from quietsky.network import build_network
    from quietsky.scenario import load_scenario
    from quietsky.viz.trajectory import Trajectory

    net = build_network(load_scenario(args.scenario))
    traj = None
    if args.trajectory:
        try:
            traj = Trajectory.load(args.trajectory)
        except ValueError as e:
            raise CliError(str(e)) from None
        if traj.meta["scenario_sha256"] != net.scenario.content_hash():
            raise CliError(
                f"{args.trajectory} was recorded on another scenario than {args.scenario}"
            )
    path = export_scenario(net, args.out, traj)
    n = sum(1 for line in path.read_text().splitlines() if ">CRE " in line)
    print(
        f"wrote {path}: {n} aircraft, {len(net.scenario.links) * 2} waypoints"
        + (f", level changes of {traj.meta['policy']}" if traj else "")
    )
    return 0


def cmd_bench_train(args) -> int:
    import tempfile

    from quietsky.agent.ppo import PPO_PRESETS, Budget, make_train_config, train
    from quietsky.bench import machine

    print(
        f"quietsky {__version__} · training throughput · {args.scenario} · rho 0.5 · "
        f"{args.updates} updates per preset (the first excluded from the means)"
    )
    print(f"machine: {machine()}")
    print(
        f"{'preset':>6}  {'transitions/s':>13}  {'rollout s':>9}  {'update s':>8}  "
        f"{'samples/update':>14}"
    )
    for name in PPO_PRESETS:
        cfg = make_train_config(0.5, name, 0, scenario=args.scenario)
        with tempfile.TemporaryDirectory() as tmp:
            res = train(cfg, tmp, Budget(updates=args.updates))
        h = res.history
        per_update = [b["transitions"] - a["transitions"] for a, b in zip(h, h[1:])]
        rows = h[1:] or h
        ro = sum(r["rollout_s"] for r in rows) / len(rows)
        up = sum(r["update_s"] for r in rows) / len(rows)
        n = sum(per_update) / len(per_update) if per_update else h[0]["transitions"]
        print(f"{name:>6}  {n / (ro + up):>13,.0f}  {ro:>9.2f}  {up:>8.2f}  {n:>14,.0f}")
    return 0


def cmd_bench_eval(args) -> int:
    from quietsky.bench import bench_eval, machine

    envs = _int_list(args.envs, "--envs")
    presets = tuple(x.strip() for x in args.presets.split(",") if x.strip())
    try:
        rows = bench_eval(
            presets, args.scenario, envs, min_seconds=args.min_seconds, load=args.load
        )
    except ValueError as e:
        raise CliError(str(e)) from None
    print(
        f"quietsky {__version__} · learned-policy evaluation (sampled, untrained model) · "
        f"{args.scenario} · aircraft-steps/s"
        + (f" · {args.load} busy process(es) running meanwhile" if args.load else "")
    )
    print(f"machine: {machine()}")
    print(
        f"{'preset':>6}  {'num_envs':>8}  {'1 thread':>9}  {'all cores':>9}  {'auto':>9}  "
        f"{'auto threads':>12}  {'auto / all cores':>16}"
    )
    by = {(r["preset"], r["num_envs"], r["threads"]): r for r in rows}
    for preset in presets:
        for n in envs:
            one, full, auto = (by[(preset, n, t)] for t in ("1", "default", "auto"))
            used = "/".join(str(t) for t in auto["threads_used"])
            print(
                f"{preset:>6}  {n:>8}  {one['rate']:>9,.0f}  {full['rate']:>9,.0f}  "
                f"{auto['rate']:>9,.0f}  {used:>12}  {auto['rate'] / full['rate']:>15.2f}x"
            )
    return 0


def _int_list(text: str, option: str) -> tuple[int, ...]:
    try:
        values = tuple(int(x) for x in text.split(","))
    except ValueError:
        raise CliError(f"{option} must be comma-separated integers, got {text!r}") from None
    if any(n < 1 or n > 4096 for n in values):
        raise CliError(f"{option} values must be in [1, 4096], got {text!r}")
    return values


def _bench_vs_bluesky(args, envs, substeps) -> int:
    from quietsky.bench import bench, machine
    from quietsky.bluesky.session import require_bluesky

    require_bluesky()
    print(
        f"quietsky {__version__} · built-in vs BlueSky · {args.scenario} · always-climb · "
        f"{substeps} substeps · BlueSky one env (one simulation per process)"
    )
    print(f"machine: {machine()}")
    res = {}
    for kind, n in (("sim", 1), ("bluesky-sim", 1), ("env", max(envs)), ("bluesky-env", 1)):
        (r,) = bench(kind, args.scenario, (n,), args.min_seconds, substeps)
        res[kind] = r
        print(
            f"{kind:>12}  num_envs {n:>3}  {r['rate']:>12,.0f} aircraft-steps/s  "
            f"peak RSS {r['peak_rss_mb']:.0f} MB"
        )
    print(f"ratio, simulator at one env: {res['sim']['rate'] / res['bluesky-sim']['rate']:.1f}x")
    print(
        f"ratio, env step (built-in at {max(envs)} envs vs BlueSky): "
        f"{res['env']['rate'] / res['bluesky-env']['rate']:.1f}x"
    )
    return 0


def cmd_bench(args) -> int:
    from quietsky.bench import bench, machine

    envs = _int_list(args.envs, "--envs")
    kinds = ("sim", "env") if args.bench_command == "env" else ("sim",)
    substeps = getattr(args, "substeps", 4)
    if getattr(args, "vs_bluesky", False):
        return _bench_vs_bluesky(args, envs, substeps)
    what = "simulator and full env step" if len(kinds) == 2 else "simulator"
    print(
        f"quietsky {__version__} · {what} throughput · {args.scenario} · always-climb · "
        f"{substeps} substeps"
    )
    print(f"machine: {machine()}")
    print(
        f"{'what':>4}  {'num_envs':>8}  {'aircraft-steps/s':>16}  {'episodes':>8}  "
        f"{'seconds':>7}  {'peak RSS MB':>11}"
    )
    for kind in kinds:
        for r in bench(kind, args.scenario, envs, args.min_seconds, substeps):
            print(
                f"{kind:>4}  {r['num_envs']:>8}  {r['rate']:>16,.0f}  {r['episodes']:>8}  "
                f"{r['seconds']:>7.1f}  {r['peak_rss_mb']:>11.0f}"
            )
    return 0


# -- parser ------------------------------------------------------------------------------------


def _threads_type(text: str):
    from quietsky.agent.threads import parse_threads

    try:
        return parse_threads(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e).removeprefix("--threads must be ")) from None


def threads_arg(p) -> None:
    p.add_argument(
        "--threads",
        type=_threads_type,
        default=None,
        metavar="N|auto",
        help="learned policies: torch threads for inference (default auto: one thread unless a "
        "forward pass is large; see quietsky bench eval)",
    )


def _positive_int(option: str):
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}") from None
        if v < 1:
            raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {v}")
        return v

    parse.__name__ = option
    return parse


def _seed_arg(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer seed, got {text!r}") from None
    if not 0 <= v < 2**63:
        raise argparse.ArgumentTypeError(f"expected a seed in [0, 2**63), got {v}")
    return v


def build_parser() -> argparse.ArgumentParser:
    from quietsky.policies import BASELINES

    p = argparse.ArgumentParser(
        prog="quietsky",
        description="Quiet and safe UAM traffic management: simulate, train and evaluate "
        "altitude-control policies.",
    )
    p.add_argument("--version", action="version", version=f"quietsky {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    sc = sub.add_parser("scenario", help="inspect or check scenario files")
    scs = sc.add_subparsers(dest="scenario_command", required=True)
    show = scs.add_parser("show", help="summarise a built-in scenario or a scenario file")
    show.add_argument("scenario", help="built-in name (south-austin) or path to a .toml file")
    show.set_defaults(func=cmd_scenario_show)
    val = scs.add_parser("validate", help="check a scenario file and report the first problem")
    val.add_argument("path", help="path to a .toml scenario file")
    val.set_defaults(func=cmd_scenario_validate)

    def policy_run_args(p, episodes: int, num_envs: int) -> None:
        """Shared by simulate and evaluate (the same run, different defaults)."""
        p.add_argument(
            "--episodes",
            type=_positive_int("--episodes"),
            default=episodes,
            help=f"number of episodes (default: {episodes})",
        )
        p.add_argument("--seed", type=_seed_arg, default=0, help="run seed (default: 0)")
        p.add_argument(
            "--num-envs",
            type=_positive_int("--num-envs"),
            default=num_envs,
            help=f"episodes simulated side by side (default: {num_envs})",
        )
        p.add_argument(
            "--scenario",
            help="built-in name or path (default: the checkpoint's; south-austin for baselines)",
        )
        p.add_argument(
            "--rho",
            type=float,
            help="rho of the reported return per aircraft (default: the checkpoint's, "
            "0.5 for baselines)",
        )
        p.add_argument(
            "--timing",
            choices=["default", "paper"],
            help="default: 4 s decisions with 4 x 1 s substeps; paper: one 4 s step "
            "(the reference timing); default: the checkpoint's (default for baselines)",
        )
        p.add_argument(
            "--greedy", action="store_true", help="learned policies: most likely valid command"
        )
        p.add_argument("--device", default="cpu", help="learned policies: torch device")
        threads_arg(p)
        p.add_argument(
            "--out", help="directory for episodes.csv, zones.csv, summary.json, manifest.json"
        )
        p.add_argument("--quiet", action="store_true", help="no progress bar")
        p.add_argument(
            "--backend",
            choices=["builtin", "bluesky"],
            default="builtin",
            help="who flies the aircraft: the built-in simulator or BlueSky (quietsky[bluesky]; "
            "one process per env)",
        )

    sim = sub.add_parser(
        "simulate", help="run episodes of a policy and summarise both metric protocols"
    )
    sim.add_argument(
        "--policy",
        default="always-climb",
        help=f"baseline ({', '.join(BASELINES)}; default always-climb), checkpoint path or "
        "pretrained:rho=R",
    )
    policy_run_args(sim, episodes=8, num_envs=8)
    sim.set_defaults(func=cmd_simulate)

    tr = sub.add_parser("train", help="train a D2MAV-A policy with PPO for one rho")
    tr.add_argument(
        "--rho",
        type=float,
        required=True,
        help="noise weight in [0, 1]: 0 separation only, 1 noise only",
    )
    tr.add_argument("--preset", default="fast", help="PPO preset: fast (default) or paper")
    tr.add_argument(
        "--env-preset",
        default="default",
        help="env preset: default (corrected MDP) or paper (the reference's)",
    )
    tr.add_argument("--scenario", default="south-austin")
    tr.add_argument("--seed", type=_seed_arg, default=0)
    g = tr.add_argument_group("budget (the first reached stops; default --minutes 5)")
    g.add_argument("--steps", type=int, help="total env steps (4 s decisions x envs)")
    g.add_argument("--minutes", type=float, help="training wall-clock minutes")
    g.add_argument("--updates", type=int, help="total PPO updates")
    tr.add_argument("--out", help="run directory (default runs/rho<R>-<preset>-seed<S>)")
    tr.add_argument(
        "--resume", action="store_true", help="continue the run in --out from its last checkpoint"
    )
    tr.add_argument("--device", default="cpu", help="torch device (cpu, cuda, cuda:1, ...)")
    tr.add_argument(
        "--threads",
        type=_positive_int("--threads"),
        help="torch threads of the optimisation (default: the preset's, 2; part of the run's "
        "configuration: one thread count gives one result)",
    )
    tr.add_argument("--quiet", action="store_true", help="no progress bar")
    tr.set_defaults(func=cmd_train)

    ev = sub.add_parser("evaluate", help="evaluate a checkpoint or a baseline over episodes")
    ev.add_argument(
        "--policy",
        required=True,
        help="checkpoint path (runs/NAME/best.pt), pretrained:rho=R or a baseline name",
    )
    policy_run_args(ev, episodes=100, num_envs=8)
    ev.set_defaults(func=cmd_evaluate)

    def sweep_args(p, full_default: bool) -> None:
        p.add_argument("--preset", default="fast", help="PPO preset (default fast)")
        p.add_argument("--env-preset", default="default")
        p.add_argument("--scenario", default="south-austin")
        p.add_argument("--updates", type=int, default=250, help="PPO updates per (rho, seed)")
        p.add_argument(
            "--episodes", type=int, default=100, help="evaluation episodes per policy (default 100)"
        )

    def backend_args(p) -> None:
        p.add_argument("--backend", default="local", help="local (process pool) or ray")
        p.add_argument("--workers", type=int, help="local: processes (default: CPU count)")
        p.add_argument("--address", help="ray: cluster address (default: a local instance)")
        p.add_argument("--quiet", action="store_true")

    sw = sub.add_parser(
        "sweep", help="train and evaluate one policy per (rho, seed), and the baselines"
    )
    sw.add_argument(
        "--rho",
        default="0:1:0.1",
        help="start:stop:step (stop included) or a comma list (default 0:1:0.1)",
    )
    sw.add_argument(
        "--seeds", type=int, help="training seeds per rho (default 3; 1 with --pretrained)"
    )
    sw.add_argument(
        "--pretrained",
        action="store_true",
        help="evaluate the policies shipped with the package instead of training (minutes)",
    )
    sweep_args(sw, True)
    sw.add_argument("--out", help="sweep directory (default runs/sweep-<preset>)")
    backend_args(sw)
    sw.set_defaults(func=cmd_sweep)

    pl = sub.add_parser("plot", help="the trade-off figures of a sweep (PNG and SVG)")
    pl.add_argument("results", help="a sweep directory (or its results.csv)")
    pl.add_argument("--out", help="figure directory (default RESULTS/figures)")
    pl.set_defaults(func=cmd_plot)

    rp = sub.add_parser("reproduce", help="the whole study: sweep, figures, Markdown report")
    rp.add_argument(
        "--quick",
        action="store_true",
        help="rho 0, 0.5, 1; one seed; 60 updates; 20 episodes (< 10 min on 2 cores)",
    )
    rp.add_argument(
        "--pretrained",
        action="store_true",
        help="evaluate the shipped policies on the study's episodes instead of training",
    )
    rp.add_argument(
        "--episodes",
        type=int,
        help="evaluation episodes per policy (default 100; 20 with --quick)",
    )
    rp.add_argument("--out", help="study directory (default runs/reproduce[-quick|-pretrained])")
    backend_args(rp)
    rp.set_defaults(func=cmd_reproduce)

    pt = sub.add_parser("pretrained", help="the policies shipped with the package")
    pts = pt.add_subparsers(dest="pretrained_command", required=True)
    pts.add_parser("list", help="list them with their recorded evaluation").set_defaults(
        func=cmd_pretrained
    )
    pe = pts.add_parser("export", help="(maintainers) make a sweep's policies the shipped set")
    pe.add_argument("sweep")
    pe.add_argument("--seed", type=int, default=0)
    pe.add_argument("--to", help="destination (default: the package's pretrained folder)")
    pe.set_defaults(func=cmd_pretrained)

    rpl = sub.add_parser("replay", help="record an episode and render it (GIF and HTML)")
    rpl.add_argument("--policy", help="baseline, checkpoint path or pretrained:rho=R")
    rpl.add_argument("--trajectory", help="render a saved .traj.npz instead of recording")
    rpl.add_argument("--scenario", help="default: south-austin (or the checkpoint's)")
    rpl.add_argument("--seed", type=int, default=0)
    rpl.add_argument("--greedy", action="store_true")
    threads_arg(rpl)
    rpl.add_argument("--no-gif", action="store_true", help="only the HTML page")
    rpl.add_argument(
        "--out", required=True, help="output stem: writes STEM.traj.npz, STEM.html, STEM.gif"
    )
    rpl.set_defaults(func=cmd_replay)

    nm = sub.add_parser("noise-map", help="hourly noise level over a receiver grid")
    nm.add_argument("--policy", help="baseline, checkpoint path or pretrained:rho=R")
    nm.add_argument("--trajectory", help="use a saved .traj.npz instead of recording")
    nm.add_argument("--compare", help="a second policy: difference map and area table")
    nm.add_argument("--compare-trajectory", help="a second saved trajectory")
    nm.add_argument("--scenario")
    nm.add_argument("--seed", type=int, default=0)
    nm.add_argument("--greedy", action="store_true")
    threads_arg(nm)
    nm.add_argument("--grid-m", type=float, default=100.0, help="receiver spacing (default 100)")
    nm.add_argument("--out", required=True, help="output directory")
    nm.set_defaults(func=cmd_noise_map)

    vs = sub.add_parser(
        "validate-sim",
        help="the same schedule and policy on the built-in simulator and on BlueSky, side by side",
    )
    vs.add_argument(
        "--policy",
        action="append",
        help="baseline to compare (repeatable; default always-climb and layer-by-route)",
    )
    vs.add_argument("--episodes", type=int, default=1)
    vs.add_argument("--seed", type=int, default=0)
    vs.add_argument("--scenario", default="south-austin")
    vs.add_argument("--timing", choices=["default", "paper"], default="default")
    vs.set_defaults(func=cmd_validate_sim)

    ex = sub.add_parser("export", help="export a scenario to another tool")
    exs = ex.add_subparsers(dest="export_target", required=True)
    exb = exs.add_parser("bluesky", help="a BlueSky scenario file (.scn)")
    exb.add_argument("scenario", help="built-in name or path")
    exb.add_argument("--out", required=True, help="the .scn file to write")
    exb.add_argument(
        "--trajectory",
        help="replay a recorded episode's take-offs and level "
        "changes (.traj.npz from quietsky replay)",
    )
    exb.set_defaults(func=cmd_export)

    bench = sub.add_parser("bench", help="throughput benchmarks")
    bs = bench.add_subparsers(dest="bench_command", required=True)
    for name, helptext in (
        ("sim", "simulator aircraft-steps per second at several num_envs"),
        (
            "env",
            "full env step (simulation, observations, rewards, metrics) next to the "
            "simulator alone",
        ),
    ):
        b = bs.add_parser(name, help=helptext)
        b.add_argument("--scenario", default="south-austin")
        b.add_argument("--envs", default="1,8,64", help="comma-separated num_envs (default 1,8,64)")
        b.add_argument(
            "--min-seconds",
            type=float,
            default=3.0,
            help="timed stepping per configuration (default 3)",
        )
        if name == "sim":
            b.add_argument(
                "--vs-bluesky",
                action="store_true",
                help="also BlueSky (quietsky[bluesky]) in the same run, and ratios",
            )
            b.add_argument(
                "--substeps",
                type=int,
                default=4,
                help="physics substeps (default 4; the env uses its default timing)",
            )
        b.set_defaults(func=cmd_bench)
    bn = bs.add_parser("noise-map", help="receiver-passages per second of the noise map")
    bn.add_argument("--scenario", default="south-austin")
    bn.add_argument("--grid-m", type=float, default=100.0)
    bn.set_defaults(func=cmd_bench_noise)
    be = bs.add_parser(
        "eval", help="learned-policy evaluation throughput: 1 thread, all cores and auto"
    )
    be.add_argument("--scenario", default="south-austin")
    be.add_argument("--envs", default="1,8,32", help="comma-separated num_envs (default 1,8,32)")
    be.add_argument("--presets", default="fast,paper", help="PPO presets (default fast,paper)")
    be.add_argument("--min-seconds", type=float, default=3.0)
    be.add_argument(
        "--load",
        type=int,
        default=0,
        help="busy-looping processes to run meanwhile (measures a loaded machine; default 0)",
    )
    be.set_defaults(func=cmd_bench_eval)
    bt = bs.add_parser("train", help="training throughput of both presets (rollout vs update)")
    bt.add_argument("--scenario", default="south-austin")
    bt.add_argument("--updates", type=int, default=4)
    bt.set_defaults(func=cmd_bench_train)
    return p


def _bluesky_error():
    from quietsky.bluesky.session import BlueSkyError

    return BlueSkyError


def main(argv: Sequence[str] | None = None) -> int:
    from quietsky.scenario import ScenarioError

    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (CliError, ScenarioError, _bluesky_error()) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. piped into head: stop quietly
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

"""``replay``, ``noise-map``, ``export bluesky``, ``export trajectory`` and ``validate-sim``."""

from __future__ import annotations

from pathlib import Path

from quietsky.cli import args as A


def _load_trajectory(path: str, scenario: str | None):
    """A saved trajectory and the network it was recorded on (checked by content hash)."""
    from quietsky.network import build_network
    from quietsky.scenario import load_scenario
    from quietsky.viz.trajectory import Trajectory

    traj = Trajectory.load(path)
    source = traj.meta["scenario_source"]
    name = scenario or (traj.meta["scenario"] if source.startswith("<") else source)
    net = build_network(load_scenario(name))
    if traj.meta["scenario_sha256"] != net.scenario.content_hash():
        raise A.CliError(
            f"{path} was recorded on another scenario than {name} (content hashes differ)"
        )
    return traj, net


def _trajectory(args, policy_name: str | None, traj_path: str | None, out_path: Path | None):
    """Record an episode of ``policy_name`` (saved to ``out_path``) or load ``traj_path``."""
    if traj_path:
        return _load_trajectory(traj_path, args.scenario)
    from quietsky.experiments.resolve import resolve_run

    run = resolve_run(policy_name, args.scenario, args.greedy, threads=args.threads)
    return _record(args, run, out_path), run.net


def _record(args, run, out_path: Path | None):
    from quietsky.viz.trajectory import record_episode

    traj, _ = record_episode(run.net, run.policy, args.seed, run.env_config, run.label)
    if out_path is not None:
        traj.save(out_path)
    return traj


def cmd_replay(args) -> int:
    from quietsky.viz.replay import render_gif, render_html

    if not args.policy and not args.trajectory:
        raise A.CliError("give --policy to record an episode, or --trajectory to render one")
    if args.policy and args.trajectory:
        raise A.CliError(
            "--policy records a new episode, --trajectory renders a saved one; choose one"
        )
    out = Path(args.out)
    stem = out.with_suffix("") if out.suffix in (".html", ".gif", ".npz") else out
    if stem.name.endswith(".traj"):
        stem = stem.with_name(stem.name[: -len(".traj")])
    A.out_file(stem.with_name(stem.name + ".html"))
    traj_path = stem.with_name(stem.name + ".traj.npz")
    with A.progress(3 - bool(args.no_gif), "stage", "replay", args.quiet) as bar:
        traj, net = _trajectory(args, args.policy, args.trajectory, traj_path)
        bar.update(1, "episode")
        written = [] if args.trajectory else [traj_path]
        written.append(render_html(traj, net, stem.with_name(stem.name + ".html")))
        bar.update(1, "html")
        if not args.no_gif:
            written.append(render_gif(traj, net, stem.with_name(stem.name + ".gif")))
            bar.update(1, "gif")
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
    from quietsky.experiments.resolve import resolve_run
    from quietsky.viz.noise_map import check_grid_budget, noise_map

    if not args.policy and not args.trajectory:
        raise A.CliError("give --policy to record an episode, or --trajectory to map a saved one")
    if args.policy and args.trajectory:
        raise A.CliError("give --policy or --trajectory, not both")
    if args.compare and args.compare_trajectory:
        raise A.CliError("give --compare or --compare-trajectory, not both")
    out = A.out_dir(args.out)
    if args.trajectory:
        traj, net = _load_trajectory(args.trajectory, args.scenario)
        check_grid_budget(net, args.grid_m, max(1, net.num_aircraft))
        run = None
    else:
        run = resolve_run(args.policy, args.scenario, args.greedy, threads=args.threads)
        net = run.net
        check_grid_budget(net, args.grid_m, max(1, net.num_aircraft))  # before recording
    two = bool(args.compare or args.compare_trajectory)
    with A.progress(2 + two, "stage", "noise-map", args.quiet) as bar:
        if run is not None:
            traj = _record(args, run, out / "episode.traj.npz")
        bar.update(1, "episode")
        other = None
        here = net.scenario.name if net.scenario.source.startswith("<") else net.scenario.source
        if args.compare_trajectory:  # the second map must be of the same network
            other, _ = _load_trajectory(args.compare_trajectory, here)
        elif args.compare:
            cmp_run = resolve_run(args.compare, here, args.greedy, threads=args.threads)
            other = _record(args, cmp_run, out / "episode_compare.traj.npz")
        if two:
            bar.update(1, "second episode")
        summary = noise_map(traj, net, out, args.grid_m, other)
        bar.update(1, "maps")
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
    print("  GIS: " + ", ".join(summary["gis_files"]) + " (x_m/y_m and GeoTIFFs in local_crs.wkt)")
    if "geotiff_skipped" in summary:
        print(f"  {summary['geotiff_skipped']}")
    return 0


def cmd_validate_sim(args) -> int:
    from quietsky.bluesky.session import require_bluesky
    from quietsky.bluesky.validate import compare_episode, comparison_rows, format_rows
    from quietsky.experiments.resolve import resolve_run
    from quietsky.experiments.simulate import episode_seeds

    require_bluesky()
    all_ok = True
    names = args.policy or ["always-climb", "layer-by-route"]
    tables = []  # printed after the progress bar is gone
    with A.progress(len(names) * args.episodes, "episode", "validate-sim", args.quiet) as bar:
        for name in names:
            # a learned policy flies greedily: both backends then take the same decisions
            run = resolve_run(name, args.scenario, greedy=True, timing=args.timing)
            env_config = run.env_config.with_(timing=args.timing)

            def factory(name=name):
                return resolve_run(name, args.scenario, greedy=True, timing=args.timing).policy

            runs = []
            for seed in episode_seeds(args.seed, args.episodes):
                runs.append(compare_episode(run.net, factory, seed, env_config, run.label))
                bar.update(1, name)
            rows, ok = comparison_rows(runs, args.timing)
            all_ok &= ok
            tables.append(
                f"validate-sim · {run.net.scenario.name} · {run.label} · {args.episodes} "
                f"episode(s) · {args.timing} timing\n{format_rows(rows)}\n"
                f"  {'all within tolerance' if ok else 'OUTSIDE TOLERANCE'}\n"
            )
    print("\n".join(tables))
    return 0 if all_ok else 1


def cmd_export(args) -> int:
    from quietsky.bluesky.export import export_scenario
    from quietsky.network import build_network
    from quietsky.scenario import load_scenario

    out = A.out_file(args.out)
    if args.trajectory:
        traj, net = _load_trajectory(args.trajectory, args.scenario)
    else:
        traj, net = None, build_network(load_scenario(args.scenario))
    path = export_scenario(net, out, traj)
    n = sum(1 for line in path.read_text().splitlines() if ">CRE " in line)
    print(
        f"wrote {path}: {n} aircraft, {len(net.scenario.links) * 2} waypoints"
        + (f", level changes of {traj.meta['policy']}" if traj else "")
    )
    return 0


def cmd_export_trajectory(args) -> int:
    from quietsky.gis import write_trajectory
    from quietsky.viz.trajectory import Trajectory

    fmt = args.format or {".csv": "csv", ".geojson": "geojson", ".json": "geojson"}.get(
        Path(args.out).suffix.lower()
    )
    if fmt is None:
        raise A.CliError(f"--out {args.out}: give --format csv|geojson, or a .csv or .geojson name")
    out = A.out_file(args.out)
    traj = Trajectory.load(args.trajectory)
    path = write_trajectory(traj, out, fmt)
    fly = traj.airborne
    rows = f"{traj.step.size} rows, " if fmt == "csv" else ""
    print(
        f"wrote {path}: {len(set(traj.ac[fly].tolist()))} aircraft, {rows}{int(fly.sum())} "
        f"airborne samples every {traj.dt_s:g} s ({traj.meta['policy']} on "
        f"{traj.meta['scenario']}, seed {traj.meta['seed']})"
    )
    return 0

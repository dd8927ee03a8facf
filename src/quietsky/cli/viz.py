"""``replay``, ``noise-map``, ``export bluesky``, ``export trajectory`` and ``validate-sim``."""

from __future__ import annotations

from pathlib import Path

from quietsky.cli import args as A
from quietsky.commands.tools import (
    EpisodeSource,
    ExportBlueskyConfig,
    ExportTrajectoryConfig,
    NoiseMapConfig,
    ReplayConfig,
    ValidateSimConfig,
)


def _load_trajectory(path: str, scenario: str | None):
    """A saved trajectory and the network it was recorded on (checked by content hash)."""
    from quietsky.compose import load_network
    from quietsky.viz.trajectory import Trajectory

    traj = Trajectory.load(path)
    source = traj.meta["scenario_source"]
    name = scenario or (traj.meta["scenario"] if source.startswith("<") else source)
    net = load_network(name)
    if traj.meta["scenario_sha256"] != net.scenario.content_hash():
        raise A.CliError(
            f"{path} was recorded on another scenario than {name} (content hashes differ)"
        )
    return traj, net


def _trajectory(src: EpisodeSource, out_path: Path | None):
    """Record an episode of ``src.policy`` (saved to ``out_path``) or load ``src.trajectory``."""
    if src.trajectory:
        return _load_trajectory(src.trajectory, src.scenario)
    from quietsky.compose import resolve_run

    assert src.policy is not None  # an EpisodeSource has a policy or a trajectory
    run = resolve_run(src.policy, src.scenario, src.greedy, threads=src.threads)
    return _record(src.seed, run, out_path), run.net


def _record(seed: int, run, out_path: Path | None):
    from quietsky.compose import record_episode

    traj, _ = record_episode(run.net, run.policy, seed, run.env_config, run.label)
    if out_path is not None:
        traj.save(out_path)
    return traj


def cmd_replay(args) -> int:
    from quietsky.viz.replay import render_gif, render_html

    cfg = ReplayConfig.from_args(args)
    A.out_file(cfg.path(".html"))
    traj_path = cfg.path(".traj.npz")
    with A.progress(2 + cfg.gif, "stage", "replay", cfg.quiet) as bar:
        traj, net = _trajectory(cfg.source, traj_path)
        bar.update(1, "episode")
        written = [] if cfg.source.trajectory else [traj_path]
        written.append(render_html(traj, net, cfg.path(".html")))
        bar.update(1, "html")
        if cfg.gif:
            written.append(render_gif(traj, net, cfg.path(".gif")))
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
    from quietsky.compose import resolve_run
    from quietsky.viz.noise_map import check_grid_budget, noise_map

    cfg = NoiseMapConfig.from_args(args)
    src = cfg.source
    out = A.out_dir(cfg.out)
    if src.trajectory:
        traj, net = _load_trajectory(src.trajectory, src.scenario)
        check_grid_budget(net, cfg.grid_m, max(1, net.num_aircraft))
        run = None
    else:
        assert src.policy is not None  # an EpisodeSource has a policy or a trajectory
        run = resolve_run(src.policy, src.scenario, src.greedy, threads=src.threads)
        net = run.net
        check_grid_budget(net, cfg.grid_m, max(1, net.num_aircraft))  # before recording
    with A.progress(2 + cfg.two, "stage", "noise-map", cfg.quiet) as bar:
        if run is not None:
            traj = _record(src.seed, run, out / "episode.traj.npz")
        bar.update(1, "episode")
        other = None
        here = net.scenario.name if net.scenario.source.startswith("<") else net.scenario.source
        if cfg.compare_trajectory:  # the second map must be of the same network
            other, _ = _load_trajectory(cfg.compare_trajectory, here)
        elif cfg.compare:
            cmp_run = resolve_run(cfg.compare, here, src.greedy, threads=src.threads)
            other = _record(src.seed, cmp_run, out / "episode_compare.traj.npz")
        if cfg.two:
            bar.update(1, "second episode")
        summary = noise_map(traj, net, out, cfg.grid_m, other)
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
    from quietsky.compose import episode_seeds, resolve_run

    cfg = ValidateSimConfig.from_args(args)
    require_bluesky()
    all_ok = True
    tables = []  # printed after the progress bar is gone
    total = len(cfg.policies) * cfg.episodes
    with A.progress(total, "episode", "validate-sim", cfg.quiet) as bar:
        for name in cfg.policies:
            # a learned policy flies greedily (with closed-loop decisions too, both backends
            # then decide alike as long as their states agree)
            run = resolve_run(name, cfg.scenario, greedy=True, timing=cfg.timing)
            env_config = run.env_config.with_(timing=cfg.timing)

            def factory(name=name):
                return resolve_run(name, cfg.scenario, greedy=True, timing=cfg.timing).policy

            runs = []
            for seed in episode_seeds(cfg.seed, cfg.episodes):
                runs.append(
                    compare_episode(run.net, factory, seed, env_config, run.label, cfg.decisions)
                )
                bar.update(1, name)
            rows, ok = comparison_rows(runs, cfg.timing)
            all_ok &= ok
            tables.append(
                f"validate-sim · {run.net.scenario.name} · {run.label} · {cfg.episodes} "
                f"episode(s) · {cfg.timing} timing · {cfg.decisions} decisions\n"
                f"{format_rows(rows)}\n"
                f"  {'all within tolerance' if ok else 'OUTSIDE TOLERANCE'}\n"
            )
    print("\n".join(tables))
    return 0 if all_ok else 1


def cmd_export(args) -> int:
    from quietsky.bluesky.export import export_scenario
    from quietsky.compose import load_network

    cfg = ExportBlueskyConfig.from_args(args)
    out = A.out_file(cfg.out)
    if cfg.trajectory:
        traj, net = _load_trajectory(cfg.trajectory, cfg.scenario)
    else:
        traj, net = None, load_network(cfg.scenario)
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

    cfg = ExportTrajectoryConfig.from_args(args)
    out = A.out_file(cfg.out)
    traj = Trajectory.load(cfg.trajectory)
    path = write_trajectory(traj, out, cfg.format)
    fly = traj.airborne
    rows = f"{traj.step.size} rows, " if cfg.format == "csv" else ""
    print(
        f"wrote {path}: {len(set(traj.ac[fly].tolist()))} aircraft, {rows}{int(fly.sum())} "
        f"airborne samples every {traj.dt_s:g} s ({traj.meta['policy']} on "
        f"{traj.meta['scenario']}, seed {traj.meta['seed']})"
    )
    return 0

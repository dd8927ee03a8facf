"""``bench``: throughput benchmarks (the numbers the README quotes)."""

from __future__ import annotations

from pathlib import Path

from quietsky import __version__
from quietsky.cli.args import CliError
from quietsky.commands import kit as K


def cmd_bench(args) -> int:
    from quietsky.bench import bench
    from quietsky.provenance import machine

    cfg = K.BenchConfig.from_args(args)
    if cfg.vs_bluesky:
        return _bench_vs_bluesky(cfg)
    what = "simulator and full env step" if len(cfg.kinds) == 2 else "simulator"
    print(
        f"quietsky {__version__} · {what} throughput · {cfg.scenario} · always-climb · "
        f"{cfg.substeps} substeps"
    )
    print(f"machine: {machine()}")
    both = cfg.kernel == "both"
    print(
        f"{'what':>4}  {'num_envs':>8}  {'kernel':>6}  {'aircraft-steps/s':>16}  "
        f"{'episodes':>8}  {'seconds':>7}  {'peak RSS MB':>11}" + ("  vs numpy" if both else "")
    )
    for kind in cfg.kinds:
        for n in cfg.envs:  # with both: the reference, then the kernels, back to back
            rows = [
                bench(kind, cfg.scenario, (n,), cfg.min_seconds, cfg.substeps, k)[0]
                for k in (("numpy", "numba") if both else (cfg.kernel,))
            ]
            for r in rows:
                ratio = f"  {r['rate'] / rows[0]['rate']:>7.2f}x" if both else ""
                print(
                    f"{kind:>4}  {r['num_envs']:>8}  {r['kernel']:>6}  {r['rate']:>16,.0f}  "
                    f"{r['episodes']:>8}  {r['seconds']:>7.1f}  {r['peak_rss_mb']:>11.0f}{ratio}"
                )
    return 0


def _bench_vs_bluesky(cfg: K.BenchConfig) -> int:
    from quietsky.bench import bench
    from quietsky.bluesky.session import require_bluesky
    from quietsky.provenance import machine

    require_bluesky()
    print(
        f"quietsky {__version__} · built-in vs BlueSky · {cfg.scenario} · always-climb · "
        f"{cfg.substeps} substeps · BlueSky one env (one simulation per process)"
    )
    print(f"machine: {machine()}")
    res = {}
    top = max(cfg.envs)
    for kind, n in (("sim", 1), ("bluesky-sim", 1), ("env", top), ("bluesky-env", 1)):
        (r,) = bench(kind, cfg.scenario, (n,), cfg.min_seconds, cfg.substeps)
        res[kind] = r
        print(
            f"{kind:>12}  num_envs {n:>3}  {r['rate']:>12,.0f} aircraft-steps/s  "
            f"peak RSS {r['peak_rss_mb']:.0f} MB"
        )
    print(f"ratio, simulator at one env: {res['sim']['rate'] / res['bluesky-sim']['rate']:.1f}x")
    print(
        f"ratio, env step (built-in at {top} envs vs BlueSky): "
        f"{res['env']['rate'] / res['bluesky-env']['rate']:.1f}x"
    )
    return 0


def cmd_bench_eval(args) -> int:
    from quietsky.bench import bench_eval
    from quietsky.provenance import machine

    cfg = K.BenchEvalConfig.from_args(args)
    rows = bench_eval(
        cfg.presets, cfg.scenario, cfg.envs, min_seconds=cfg.min_seconds, load=cfg.load
    )
    print(
        f"quietsky {__version__} · learned-policy evaluation (sampled, untrained model) · "
        f"{cfg.scenario} · aircraft-steps/s"
        + (f" · {cfg.load} busy process(es) running meanwhile" if cfg.load else "")
    )
    print(f"machine: {machine()}")
    print(
        f"{'preset':>6}  {'num_envs':>8}  {'1 thread':>9}  {'all cores':>9}  {'auto':>9}  "
        f"{'auto threads':>12}  {'auto / all cores':>16}"
    )
    by = {(r["preset"], r["num_envs"], r["threads"]): r for r in rows}
    for preset in cfg.presets:
        for n in cfg.envs:
            one, full, auto = (by[(preset, n, t)] for t in ("1", "default", "auto"))
            used = "/".join(str(t) for t in auto["threads_used"])
            print(
                f"{preset:>6}  {n:>8}  {one['rate']:>9,.0f}  {full['rate']:>9,.0f}  "
                f"{auto['rate']:>9,.0f}  {used:>12}  {auto['rate'] / full['rate']:>15.2f}x"
            )
    return 0


def cmd_bench_noise(args) -> int:
    from quietsky.compose import load_network, record_episode, resolve_policy
    from quietsky.provenance import machine
    from quietsky.viz.noise_map import compute_grid

    cfg = K.BenchNoiseConfig.from_args(args)
    net = load_network(cfg.scenario)
    traj, _ = record_episode(net, resolve_policy("always-climb", net), 0, None, "always-climb")
    grid = compute_grid(traj, net, cfg.grid_m)
    n = grid.leq_db.size * grid.flights
    print(
        f"quietsky {__version__} · noise map · {cfg.scenario} · always-climb · "
        f"{cfg.grid_m:g} m grid"
    )
    print(f"machine: {machine()}")
    print(
        f"{grid.leq_db.size:,} receivers x {grid.flights} flights = {n:,} pairs in "
        f"{grid.seconds:.2f} s: {n / grid.seconds:,.0f} receiver-passages/s"
    )
    return 0


def cmd_bench_train(args) -> int:
    import tempfile

    from quietsky.agent.ppo import PPO_PRESETS, Budget, make_train_config, train
    from quietsky.provenance import machine

    cfg = K.BenchTrainConfig.from_args(args)
    print(
        f"quietsky {__version__} · training throughput · {cfg.scenario} · rho 0.5 · "
        f"{cfg.updates} updates per preset (the first excluded from the means)"
    )
    print(f"machine: {machine()}")
    print(
        f"{'preset':>6}  {'transitions/s':>13}  {'rollout s':>9}  {'update s':>8}  "
        f"{'samples/update':>14}"
    )
    for name in PPO_PRESETS:
        train_cfg = make_train_config(0.5, name, 0, scenario=cfg.scenario)
        with tempfile.TemporaryDirectory() as tmp:
            res = train(train_cfg, tmp, Budget(updates=cfg.updates))
        h = res.history
        per_update = [b["transitions"] - a["transitions"] for a, b in zip(h, h[1:])]
        rows = h[1:] or h
        ro = sum(r["rollout_s"] for r in rows) / len(rows)
        up = sum(r["update_s"] for r in rows) / len(rows)
        n = sum(per_update) / len(per_update) if per_update else h[0]["transitions"]
        print(f"{name:>6}  {n / (ro + up):>13,.0f}  {ro:>9.2f}  {up:>8.2f}  {n:>14,.0f}")
    return 0


def cmd_bench_soak(args) -> int:
    from quietsky.bench import bench_soak, growth_kb_per_episode
    from quietsky.compose import learned_policy_path
    from quietsky.provenance import machine
    from quietsky.scenario import load_scenario

    cfg = K.BenchSoakConfig.from_args(args)
    load_scenario(cfg.scenario)  # bad arguments fail before the first phase, not after it
    if not Path(learned_policy_path(cfg.policy)).is_file():
        raise CliError(f"--policy {cfg.policy}: no such checkpoint file")
    print(
        f"quietsky {__version__} · soak · {cfg.scenario} · {cfg.simulate:,} episodes of "
        f"random, then {cfg.learned:,} of {cfg.policy} (sampled), {cfg.num_envs} envs"
    )
    print(f"machine: {machine()}")
    print(f"{'phase':>8}  {'episodes':>8}  {'RSS MB':>8}  {'Python objects':>14}")

    def show(phase, s):
        print(
            f"{phase:>8}  {s['episodes']:>8}  {s['rss_mb']:>8.1f}  {s['objects']:>14,}", flush=True
        )

    res = bench_soak(
        cfg.scenario, cfg.simulate, cfg.learned, cfg.policy, cfg.num_envs, on_block=show
    )
    st = res["start"]
    print(f"start: RSS {st['rss_mb']:.1f} MB, {st['objects']:,} Python objects")
    for phase, samples in res["phases"].items():
        first, second = growth_kb_per_episode(samples)
        objs = samples[-1]["objects"] - samples[0]["objects"]
        print(
            f"{phase}: RSS {samples[0]['rss_mb']:.1f} -> {samples[-1]['rss_mb']:.1f} MB; "
            f"growth {_kb(first)} KB/episode in the first half, {_kb(second)} in the second; "
            f"Python objects {objs:+,} from the first block to the last"
        )
    return 0


def _kb(v: float) -> str:
    """A growth rate, or n/a where a phase had too few blocks to measure one."""
    return "n/a" if v != v else f"{v:.1f}"

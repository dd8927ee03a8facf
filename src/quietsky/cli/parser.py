"""The ``quietsky`` argument parser: every subcommand, its options and their types."""

from __future__ import annotations

import argparse

from quietsky import __version__
from quietsky.cli import args as A
from quietsky.cli import bench, run, scenario, study, viz
from quietsky.limits import MAX_EPISODES, MAX_SEEDS

_UPDATES = A.int_in(1, 10**9)
_WORKERS = A.int_in(1, 1024)
_MIN_SECONDS = A.float_in(0.0, 3600.0)
_GRID_M = A.float_in(0.0, 1e6)


def _int_list(text: str) -> tuple[int, ...]:
    try:
        values = tuple(int(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated integers, got {text!r}"
        ) from None
    if not values or any(not 1 <= n <= 4096 for n in values):
        raise argparse.ArgumentTypeError(f"expected values in [1, 4096], got {text!r}")
    return values


def _scale_levels(text: str) -> tuple[tuple[float, int], ...]:
    """``TRAFFIC:VERTIPORTS,...`` (``bench scale --levels``)."""
    out = []
    for item in text.split(","):
        t, _, v = item.strip().partition(":")
        try:
            traffic, vertiports = float(t), int(v)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected TRAFFIC:VERTIPORTS pairs such as 1:10,10:50, got {item!r}"
            ) from None
        if not (0.0 < traffic <= 1000.0 and 2 <= vertiports <= 500):
            raise argparse.ArgumentTypeError(
                f"{item!r}: traffic must be in (0, 1000] and vertiports in [2, 500]"
            )
        out.append((traffic, vertiports))
    return tuple(out)


def _dcb(p, rolling: bool = True) -> None:
    p.add_argument(
        "--dcb",
        type=A.float_in(0.0, 3600.0, lo_open=False),
        default=None,
        metavar="HEADWAY_S",
        help="ground-delay demand-capacity balancing before the episode: minimum headway in "
        "seconds between planned passages at every node (vertiports and link crossings; "
        "default: off)",
    )
    p.add_argument(
        "--dcb-node",
        type=A.dcb_node,
        action="append",
        metavar="NAME=S",
        help="DCB headway of some nodes instead: NAME is vertiports, crossings or a vertiport "
        "id; repeatable (default: --dcb everywhere)",
    )
    if not rolling:
        return
    p.add_argument(
        "--dcb-replan",
        type=A.float_in(0.0, 86_400.0),
        default=None,
        metavar="S",
        help="rolling DCB: every S seconds, re-plan the flights not yet created around where "
        "the traffic is (default: the static plan only)",
    )


def build_parser() -> argparse.ArgumentParser:
    from quietsky.policies import BASELINES

    p = argparse.ArgumentParser(
        prog="quietsky",
        description="Quiet and safe UAM traffic management: simulate, train and evaluate "
        "altitude-control policies.",
    )
    p.add_argument("--version", action="version", version=f"quietsky {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    _scenario(sub)
    _runs(sub, BASELINES)
    _train(sub)
    _studies(sub)
    _viz(sub)
    _bench(sub)
    _verbosity(p)
    _fill_help(p)
    return p


def _verbosity(parser: argparse.ArgumentParser) -> None:
    """``--quiet`` and ``--verbose`` on every command (through :mod:`quietsky.logs`)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                _verbosity(sub)
    if "func" not in parser._defaults:
        return
    have = {o for a in parser._actions for o in a.option_strings}
    if "--quiet" not in have:
        parser.add_argument("--quiet", action="store_true")
    if "--verbose" not in have:
        parser.add_argument(
            "--verbose",
            action="store_true",
            help="debug detail on stderr, third-party output (BlueSky's) included",
        )


#: help of options that many commands share, where a command gives none of its own
COMMON_HELP = {
    "scenario": "built-in name (south-austin, lakeside) or path to a scenario .toml "
    "(default: %(default)s)",
    "seed": "random seed: one seed gives one result (default: %(default)s)",
    "quiet": "results only: no progress bar, no notes (warnings and errors still show)",
    "greedy": "learned policies: the most likely valid command instead of a sample",
    "env_preset": "env preset: default, paper, rich, risk or rich-risk (default: %(default)s)",
    "episodes": "number of episodes (default: %(default)s)",
    "timing": "default: 4 s decisions with 4 x 1 s substeps; paper: one 4 s step "
    "(default: %(default)s)",
    "min_seconds": "timed seconds per configuration (default: %(default)s)",
    "num_envs": "episodes simulated side by side (default: %(default)s)",
    "grid_m": "receiver grid spacing, m (default: %(default)s)",
    "updates": "PPO updates (default: %(default)s)",
}


def _fill_help(parser: argparse.ArgumentParser) -> None:
    """Give every option without help text its common one (a test checks none is left)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                _fill_help(sub)
        elif action.option_strings:
            if action.help is None and action.dest in COMMON_HELP:
                action.help = COMMON_HELP[action.dest]
            shown = action.default not in (None, False, argparse.SUPPRESS)
            if shown and action.help and "default" not in action.help:
                action.help += " (default: %(default)s)"  # every default on show


def _scenario(sub) -> None:
    sc = sub.add_parser("scenario", help="inspect or check scenario files")
    scs = sc.add_subparsers(dest="scenario_command", required=True)
    show = scs.add_parser("show", help="summarise a built-in scenario or a scenario file")
    show.add_argument("scenario", help="built-in name (south-austin) or path to a .toml file")
    show.set_defaults(func=scenario.cmd_scenario_show)
    val = scs.add_parser("validate", help="check a scenario file and report the first problem")
    val.add_argument("path", help="path to a .toml scenario file")
    val.add_argument(
        "--strict",
        action="store_true",
        help="treat warnings (legal but suspicious input) as errors: exit 2 if there are any",
    )
    val.set_defaults(func=scenario.cmd_scenario_validate)
    new = scs.add_parser("new", help="write a commented template scenario to start from")
    new.add_argument("name", help="the scenario's name (letters, digits, '_' and '-')")
    new.add_argument("--out", help="file to write (default: NAME.toml in this directory)")
    new.add_argument("--force", action="store_true", help="overwrite an existing file")
    new.set_defaults(func=scenario.cmd_scenario_new)
    gen = scs.add_parser(
        "generate", help="write a synthetic city: population, vertiports, corridors, demand"
    )
    gen.add_argument("--vertiports", type=A.int_in(3, 500), default=10, help="(default 10)")
    gen.add_argument(
        "--traffic",
        type=A.float_in(0.0, 1000.0),
        default=1.0,
        help="flights per hour as a multiple of South Austin's 255 (default 1)",
    )
    gen.add_argument("--seed", type=A.seed, default=0)
    gen.add_argument("--name", help="the scenario's name (default city-n<N>-x<X>-s<S>)")
    gen.add_argument("--out", required=True, help="file to write")
    gen.add_argument("--force", action="store_true", help="overwrite an existing file")
    gen.set_defaults(func=scenario.cmd_scenario_generate)
    sch = scs.add_parser("schema", help="print the JSON Schema of scenario files (for editors)")
    sch.add_argument("--out", help="write it to this file instead of printing it")
    sch.set_defaults(func=scenario.cmd_scenario_schema)


def _policy_run_args(p, episodes: int, num_envs: int) -> None:
    """Shared by simulate and evaluate (the same run, different defaults)."""
    p.add_argument(
        "--episodes",
        type=A.episodes,
        default=episodes,
        help=f"number of episodes (default: {episodes})",
    )
    p.add_argument("--seed", type=A.seed, default=0, help="run seed (default: 0)")
    p.add_argument(
        "--num-envs",
        type=A.num_envs,
        default=num_envs,
        help=f"episodes simulated side by side (default: {num_envs})",
    )
    p.add_argument(
        "--scenario",
        help="built-in name or path (default: the checkpoint's; south-austin for baselines)",
    )
    p.add_argument(
        "--rho",
        type=A.rho,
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
    _dcb(p)
    p.add_argument("--device", default="cpu", help="learned policies: torch device")
    A.add_threads(p)
    p.add_argument(
        "--out", help="directory for episodes.csv, zones.csv, summary.json, manifest.json"
    )
    p.add_argument("--quiet", action="store_true")
    p.add_argument(
        "--backend",
        choices=["builtin", "bluesky"],
        default="builtin",
        help="who flies the aircraft: the built-in simulator or BlueSky (quietsky[bluesky]; "
        "one process per env)",
    )


def _runs(sub, baselines) -> None:
    sim = sub.add_parser(
        "simulate", help="run episodes of a policy and summarise both metric protocols"
    )
    sim.add_argument(
        "--policy",
        default="always-climb",
        help=f"baseline ({', '.join(baselines)}; default always-climb), checkpoint path, "
        "pretrained:rho=R or plan:PLAN.json (quietsky plan)",
    )
    _policy_run_args(sim, episodes=8, num_envs=8)
    sim.set_defaults(func=run.cmd_simulate)
    pl = sub.add_parser(
        "plan", help="a static layer assignment with global information (MILP or greedy)"
    )
    pl.add_argument("--scenario", default="south-austin", help="built-in name or path")
    pl.add_argument(
        "--method", choices=["milp", "greedy"], default="milp", help="solver (default milp)"
    )
    pl.add_argument(
        "--headway",
        type=A.float_in(0.0, 3600.0),
        default=None,
        help="separation window at every node, s (default: 2 x the LOS distance at cruise "
        "speed, 9.7 s on South Austin)",
    )
    pl.add_argument(
        "--weights",
        choices=["ones", "ambient", "population"],
        default="ones",
        help="zone weights of the noise cost: 1 everywhere, 1 where the level exceeds the "
        "zone's ambient, or the people living in the zone (the scenario's population keys; "
        "generated cities have them) (default ones)",
    )
    pl.add_argument(
        "--time-limit",
        type=A.float_in(0.0, 86_400.0),
        default=60.0,
        help="MILP time limit, s (default 60; a plan stopped by it says so)",
    )
    pl.add_argument(
        "--energy-weight",
        type=A.float_in(0.0, 1e6, lo_open=False),
        default=0.0,
        help="weight of the climb energy (kWh) against the noise cost (default 0)",
    )
    _dcb(pl, rolling=False)
    pl.add_argument("--out", required=True, help="plan file to write (JSON)")
    pl.set_defaults(func=run.cmd_plan)
    ev = sub.add_parser("evaluate", help="evaluate a checkpoint or a baseline over episodes")
    ev.add_argument(
        "--policy",
        required=True,
        help="checkpoint path (runs/NAME/best.pt), pretrained:rho=R or a baseline name",
    )
    _policy_run_args(ev, episodes=100, num_envs=8)
    ev.set_defaults(func=run.cmd_evaluate)


def _allow_change(p) -> None:
    p.add_argument(
        "--allow-scenario-change",
        action="store_true",
        help="resume although the scenario file changed since the run started",
    )


def _train(sub) -> None:
    tr = sub.add_parser("train", help="train a D2MAV-A policy with PPO for one rho")
    tr.add_argument(
        "--rho",
        type=A.rho_or_range,
        required=True,
        help="noise weight in [0, 1]: 0 separation only, 1 noise only; LO:HI trains one "
        "rho-conditioned policy, each env drawing its rho uniformly on [LO, HI] per episode; "
        "A,B,... one drawing it from the list (a value given twice is drawn twice as often)",
    )
    tr.add_argument("--preset", default="fast", help="PPO preset: fast (default) or paper")
    tr.add_argument(
        "--adv-norm",
        choices=("minibatch", "env"),
        default=None,
        help="normalise advantages per minibatch or per env and update (default: env for a "
        "rho-conditioned policy, each env having its own rho; else the preset's, minibatch)",
    )
    tr.add_argument(
        "--rho-knots",
        type=A.knot_list,
        default=None,
        help="a rho-conditioned policy's per-rho heads: increasing comma list of rho values, or "
        "none for one head (default: a list's own values, 5 even knots on a range)",
    )
    tr.add_argument(
        "--env-preset",
        default="default",
        help="env preset: default (corrected MDP), paper (the reference's), rich, risk, rich-risk",
    )
    tr.add_argument(
        "--energy-weight",
        type=A.float_in(0.0, 1.0, lo_open=False),
        default=0.0,
        help="weight of the energy reward term (default 0; rho + weight <= 1, the rest is "
        "separation; 0.05 with --energy-term per-climb)",
    )
    tr.add_argument(
        "--energy-term",
        choices=["power", "per-climb"],
        default="power",
        help="power: battery energy above level flight; per-climb: a fixed 0.05 per climb",
    )
    tr.add_argument("--scenario", default="south-austin")
    tr.add_argument("--seed", type=A.seed, default=0)
    g = tr.add_argument_group("budget (the first reached stops; default --minutes 5)")
    g.add_argument("--steps", type=A.int_in(1, 10**15), help="total env steps (4 s x envs)")
    g.add_argument(
        "--minutes",
        type=A.float_in(0.0, 525_600.0),
        help="training wall-clock minutes (at least one update always runs)",
    )
    g.add_argument("--updates", type=_UPDATES, help="total PPO updates")
    tr.add_argument("--out", help="run directory (default runs/rho<R>-<preset>-seed<S>)")
    tr.add_argument(
        "--resume", action="store_true", help="continue the run in --out from its last checkpoint"
    )
    _allow_change(tr)
    tr.add_argument("--device", default="cpu", help="torch device (cpu, cuda, cuda:1, ...)")
    tr.add_argument(
        "--threads",
        type=A.int_in(1, 4096),
        help="torch threads of the optimisation (default: the preset's, 2; part of the run's "
        "configuration: one thread count gives one result)",
    )
    _dcb(tr)
    tr.add_argument("--quiet", action="store_true")
    tr.set_defaults(func=run.cmd_train)


def _sweep_args(p) -> None:
    _dcb(p)
    p.add_argument("--preset", default="fast", help="PPO preset (default fast)")
    p.add_argument("--env-preset", default="default")
    p.add_argument("--scenario", default="south-austin")
    p.add_argument("--updates", type=_UPDATES, default=250, help="PPO updates per (rho, seed)")
    p.add_argument(
        "--episodes",
        type=A.int_in(1, MAX_EPISODES),
        default=100,
        help="evaluation episodes per policy (default 100)",
    )


def _backend_args(p) -> None:
    p.add_argument(
        "--backend", choices=["local", "ray"], default="local", help="local (processes) or ray"
    )
    p.add_argument("--workers", type=_WORKERS, help="local: processes (default: CPU count)")
    p.add_argument("--address", help="ray: cluster address (default: a local instance)")
    _allow_change(p)
    p.add_argument("--quiet", action="store_true")


def _studies(sub) -> None:
    sw = sub.add_parser(
        "sweep", help="train and evaluate one policy per (rho, seed), and the baselines"
    )
    sw.add_argument(
        "--rho",
        default="0:1:0.1",
        help="start:stop:step (stop included) or a comma list (default 0:1:0.1)",
    )
    sw.add_argument(
        "--seeds",
        type=A.int_in(1, MAX_SEEDS),
        help="training seeds per rho (default 3; 1 with --pretrained)",
    )
    sw.add_argument(
        "--conditioned",
        action="store_true",
        help="also one rho-conditioned policy per seed (rho uniform on the grid's range), "
        "evaluated at every rho of the grid on the same episodes",
    )
    sw.add_argument(
        "--conditioned-rhos",
        type=A.rho_list,
        help="the comma list each rho-conditioned policy draws its training rho from, a value "
        "given twice drawn twice as often (default: uniform on the grid's range)",
    )
    sw.add_argument(
        "--conditioned-updates",
        type=_UPDATES,
        help="PPO updates of each rho-conditioned policy (default: --updates)",
    )
    sw.add_argument(
        "--snapshot-every",
        type=A.int_in(1, 10**9),
        help="keep each cell's best.pt every N updates (a multiple of the preset's evaluation "
        "interval, 10 for fast) for `quietsky curve`",
    )
    sw.add_argument(
        "--energy-weights",
        type=A.weight_list,
        default=(0.0,),
        metavar="W[,W...]",
        help="the energy axis of a 2-D weight grid: one cell per (rho, w_E) with rho + w_E <= "
        "1 (the separation weight is the rest; default 0: no energy term)",
    )
    sw.add_argument(
        "--energy-term",
        choices=["power", "per-climb"],
        default="power",
        help="power: battery energy above level flight; per-climb: the fixed penalty of 0.05 "
        "per climb (energy weights 0.05), at every rho (default power)",
    )
    sw.add_argument(
        "--pretrained",
        action="store_true",
        help="evaluate the policies shipped with the package instead of training (minutes)",
    )
    _sweep_args(sw)
    sw.add_argument("--out", help="sweep directory (default runs/sweep-<preset>)")
    _backend_args(sw)
    sw.set_defaults(func=study.cmd_sweep)

    pl = sub.add_parser("plot", help="the trade-off figures of a sweep (PNG and SVG)")
    pl.add_argument("results", help="a sweep directory (or its results.csv)")
    pl.add_argument("--out", help="figure directory (default RESULTS/figures)")
    pl.add_argument(
        "--vs",
        help="a 2-D weight sweep's energy fronts against another sweep's (e.g. the per-climb "
        "penalty's): its learned hypervolume on the same anchors",
    )
    pl.set_defaults(func=study.cmd_plot)

    cv = sub.add_parser(
        "curve", help="learning curves of a sweep's front: hypervolume against PPO updates"
    )
    cv.add_argument("sweep", help="a sweep directory run with --snapshot-every N")
    cv.add_argument(
        "--episodes",
        type=A.int_in(1, MAX_EPISODES),
        default=20,
        help="evaluation episodes per snapshot: the first N of the sweep's (default 20)",
    )
    cv.add_argument("--modes", default="sampled,greedy", help="evaluation modes (default both)")
    cv.add_argument("--updates", help="only these update counts (comma list; default all)")
    cv.add_argument("--workers", type=_WORKERS, help="processes (default: CPU count)")
    cv.add_argument("--quiet", action="store_true")
    cv.set_defaults(func=study.cmd_curve)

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
        "--front",
        action="store_true",
        help="the learned-front study: env preset rich-risk, rho 0-0.3, 3 seeds, per-rho and "
        "rho-conditioned policies, learning curves of the hypervolume (~2 h on 2 cores)",
    )
    rp.add_argument(
        "--beyond",
        action="store_true",
        help="planners and ground-delay DCB against the policies and rules: every policy at "
        "DCB headways 0, 5, 10, 20 s on --scenario (10 episodes each; ~10 min on 2 cores)",
    )
    rp.add_argument(
        "--scenario",
        default="south-austin",
        help="with --beyond: built-in name or scenario path (default: %(default)s)",
    )
    rp.add_argument(
        "--episodes",
        type=A.int_in(1, MAX_EPISODES),
        help="evaluation episodes per policy (default 100; 20 with --quick; 10 with --beyond)",
    )
    rp.add_argument(
        "--out",
        help="study directory (default runs/reproduce[-quick|-pretrained|-front|-beyond])",
    )
    _backend_args(rp)
    rp.set_defaults(func=study.cmd_reproduce)

    pt = sub.add_parser("pretrained", help="the policies shipped with the package")
    pts = pt.add_subparsers(dest="pretrained_command", required=True)
    pts.add_parser("list", help="list them with their recorded evaluation").set_defaults(
        func=study.cmd_pretrained
    )
    pe = pts.add_parser(
        "export",
        help="(maintainers) make a sweep's policies the shipped set; from a sweep --pretrained, "
        "re-record the shipped policies' evaluations (after a simulator change)",
    )
    pe.add_argument("sweep")
    pe.add_argument("--seed", type=A.int_in(0, MAX_SEEDS), default=0)
    pe.add_argument("--to", help="destination (default: the package's pretrained folder)")
    pe.set_defaults(func=study.cmd_pretrained)


def _viz(sub) -> None:
    rpl = sub.add_parser("replay", help="record an episode and render it (GIF and HTML)")
    rpl.add_argument("--policy", help="baseline, checkpoint path or pretrained:rho=R")
    rpl.add_argument("--trajectory", help="render a saved .traj.npz instead of recording")
    rpl.add_argument("--scenario", help="default: south-austin (or the checkpoint's)")
    rpl.add_argument("--seed", type=A.seed, default=0)
    rpl.add_argument("--greedy", action="store_true")
    A.add_threads(rpl)
    rpl.add_argument("--no-gif", action="store_true", help="only the HTML page")
    rpl.add_argument(
        "--out", required=True, help="output stem: writes STEM.traj.npz, STEM.html, STEM.gif"
    )
    rpl.set_defaults(func=viz.cmd_replay)

    nm = sub.add_parser("noise-map", help="hourly noise level over a receiver grid")
    nm.add_argument("--policy", help="baseline, checkpoint path or pretrained:rho=R")
    nm.add_argument("--trajectory", help="use a saved .traj.npz instead of recording")
    nm.add_argument("--compare", help="a second policy: difference map and area table")
    nm.add_argument("--compare-trajectory", help="a second saved trajectory")
    nm.add_argument("--scenario")
    nm.add_argument("--seed", type=A.seed, default=0)
    nm.add_argument("--greedy", action="store_true")
    A.add_threads(nm)
    nm.add_argument(
        "--grid-m", type=_GRID_M, default=100.0, help="receiver spacing, m (default 100)"
    )
    nm.add_argument("--out", required=True, help="output directory")
    nm.set_defaults(func=viz.cmd_noise_map)

    vs = sub.add_parser(
        "validate-sim",
        help="the same schedule and policy on the built-in simulator and on BlueSky, side by side",
    )
    vs.add_argument(
        "--policy",
        action="append",
        help="policy to compare: baseline, checkpoint or pretrained:rho=R (flown greedily); "
        "repeatable; default always-climb and layer-by-route",
    )
    vs.add_argument("--episodes", type=A.int_in(1, 10_000), default=1)
    vs.add_argument("--seed", type=A.seed, default=0)
    vs.add_argument("--scenario", default="south-austin")
    vs.add_argument("--timing", choices=["default", "paper"], default="default")
    vs.set_defaults(func=viz.cmd_validate_sim)

    ex = sub.add_parser("export", help="export a scenario or a recorded episode to another tool")
    exs = ex.add_subparsers(dest="export_target", required=True)
    exb = exs.add_parser("bluesky", help="a BlueSky scenario file (.scn)")
    exb.add_argument("scenario", help="built-in name or path")
    exb.add_argument("--out", required=True, help="the .scn file to write")
    exb.add_argument(
        "--trajectory",
        help="replay a recorded episode's take-offs and level "
        "changes (.traj.npz from quietsky replay)",
    )
    exb.set_defaults(func=viz.cmd_export)
    ext = exs.add_parser(
        "trajectory",
        help="a recorded episode as CSV (a row per aircraft and decision time) or GeoJSON (a "
        "LineString per aircraft), in latitude, longitude and altitude",
    )
    ext.add_argument("trajectory", help="the .traj.npz (from quietsky replay or noise-map)")
    ext.add_argument(
        "--format",
        choices=["csv", "geojson"],
        help="default: from the --out suffix (.csv, .geojson or .json)",
    )
    ext.add_argument("--out", required=True, help="the file to write")
    ext.set_defaults(func=viz.cmd_export_trajectory)


def _bench(sub) -> None:
    b_ = sub.add_parser("bench", help="throughput benchmarks")
    bs = b_.add_subparsers(dest="bench_command", required=True)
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
        b.add_argument(
            "--envs",
            type=_int_list,
            default=(1, 8, 64),
            help="comma-separated num_envs (default 1,8,64)",
        )
        b.add_argument(
            "--min-seconds",
            type=_MIN_SECONDS,
            default=3.0,
            help="timed stepping per configuration (default 3)",
        )
        b.add_argument(
            "--kernel",
            choices=("auto", "numba", "numpy", "both"),
            default="auto",
            help="simulator kernels: auto (numba when installed), numba, numpy (the reference), "
            "or both, back to back per configuration, with their ratio (default auto)",
        )
        if name == "sim":
            b.add_argument(
                "--vs-bluesky",
                action="store_true",
                help="also BlueSky (quietsky[bluesky]) in the same run, and ratios",
            )
            b.add_argument(
                "--substeps",
                type=A.int_in(1, 1000),
                default=4,
                help="physics substeps (default 4; the env uses its default timing)",
            )
        b.set_defaults(func=bench.cmd_bench)
    be = bs.add_parser(
        "eval", help="learned-policy evaluation throughput: 1 thread, all cores and auto"
    )
    be.add_argument("--scenario", default="south-austin")
    be.add_argument("--envs", type=_int_list, default=(1, 8, 32), help="comma-separated num_envs")
    be.add_argument("--presets", default="fast,paper", help="PPO presets (default fast,paper)")
    be.add_argument("--min-seconds", type=_MIN_SECONDS, default=3.0)
    be.add_argument(
        "--load",
        type=A.int_in(0, 256),
        default=0,
        help="busy-looping processes to run meanwhile (measures a loaded machine; default 0)",
    )
    be.set_defaults(func=bench.cmd_bench_eval)
    bk = bs.add_parser("soak", help="memory over many episodes (is there a leak?)")
    bk.add_argument("--scenario", default="south-austin")
    bk.add_argument("--simulate", type=A.int_in(1, 10**6), default=1000, help="random episodes")
    bk.add_argument("--learned", type=A.int_in(1, 10**6), default=200, help="learned episodes")
    bk.add_argument("--policy", default="pretrained:rho=0.5", help="the learned policy")
    bk.add_argument("--num-envs", type=A.num_envs, default=8)
    bk.set_defaults(func=bench.cmd_bench_soak)
    bn = bs.add_parser("noise-map", help="receiver-passages per second of the noise map")
    bn.add_argument("--scenario", default="south-austin")
    bn.add_argument("--grid-m", type=_GRID_M, default=100.0)
    bn.set_defaults(func=bench.cmd_bench_noise)
    bsc = bs.add_parser(
        "scale",
        help="env step cost of generated cities at traffic x1 to x100, and physics checks",
    )
    bsc.add_argument(
        "--levels",
        type=_scale_levels,
        default=None,
        help="TRAFFIC:VERTIPORTS pairs (default 1:10,3:20,10:50,30:100,100:200)",
    )
    bsc.add_argument("--seed", type=A.int_in(0, 2**31 - 1), default=0, help="city seed")
    bsc.add_argument(
        "--no-physics", action="store_true", help="skip the LOS and noise scaling checks"
    )
    bsc.add_argument("--out", default=None, help="directory for scale.csv, scale.json, scale.png")
    bsc.set_defaults(func=bench.cmd_bench_scale)
    bt = bs.add_parser("train", help="training throughput of both presets (rollout vs update)")
    bt.add_argument("--scenario", default="south-austin")
    bt.add_argument("--updates", type=A.int_in(1, 10_000), default=4)
    bt.set_defaults(func=bench.cmd_bench_train)

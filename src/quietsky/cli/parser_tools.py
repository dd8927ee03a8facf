"""The visual and benchmark commands' options: replay, noise-map, GIS export, bench."""

from __future__ import annotations

from quietsky.cli import args as A
from quietsky.cli import bench, bench_scale, viz
from quietsky.cli.fields import add_fields
from quietsky.cli.options import GRID_M, MIN_SECONDS, int_list, scale_levels
from quietsky.commands.tools import EpisodeSource
from quietsky.env.config import EnvConfig
from quietsky.sim.config import SimConfig


def add_viz_commands(sub) -> None:
    rpl = sub.add_parser("replay", help="record an episode and render it (GIF and HTML)")
    rpl.add_argument("--policy", help="baseline, checkpoint path or pretrained:rho=R")
    rpl.add_argument("--trajectory", help="render a saved .traj.npz instead of recording")
    add_fields(rpl, EpisodeSource, ["scenario"])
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
    add_fields(nm, EpisodeSource, ["scenario"])
    nm.add_argument("--seed", type=A.seed, default=0)
    nm.add_argument("--greedy", action="store_true")
    A.add_threads(nm)
    nm.add_argument(
        "--grid-m", type=GRID_M, default=100.0, help="receiver spacing, m (default 100)"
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
    vs.add_argument(
        "--decisions",
        choices=("replay", "closed-loop"),
        default="replay",
        help="replay (default): BlueSky flies the commands the policy gave in the built-in run, "
        "so only the simulators differ; closed-loop: the policy flies each backend on its own "
        "observations",
    )
    add_fields(vs, EnvConfig, ["scenario", "timing"])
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


def add_bench_commands(sub) -> None:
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
            type=int_list,
            default=(1, 8, 64),
            help="comma-separated num_envs (default 1,8,64)",
        )
        b.add_argument(
            "--min-seconds",
            type=MIN_SECONDS,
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
            add_fields(
                b,
                SimConfig,
                ["substeps"],
                substeps=dict(type=A.int_in(1, 1000), more="; bench env uses the env's timing"),
            )
        b.set_defaults(func=bench.cmd_bench)
    be = bs.add_parser(
        "eval", help="learned-policy evaluation throughput: 1 thread, all cores and auto"
    )
    be.add_argument("--scenario", default="south-austin")
    be.add_argument("--envs", type=int_list, default=(1, 8, 32), help="comma-separated num_envs")
    be.add_argument("--presets", default="fast,paper", help="PPO presets (default fast,paper)")
    be.add_argument("--min-seconds", type=MIN_SECONDS, default=3.0)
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
    bn.add_argument("--grid-m", type=GRID_M, default=100.0)
    bn.set_defaults(func=bench.cmd_bench_noise)
    bsc = bs.add_parser(
        "scale",
        help="env step cost of generated cities at traffic x1 to x100, and physics checks",
    )
    bsc.add_argument(
        "--levels",
        type=scale_levels,
        default=None,
        help="TRAFFIC:VERTIPORTS pairs (default 1:10,3:20,10:50,30:100,100:200)",
    )
    bsc.add_argument("--seed", type=A.int_in(0, 2**31 - 1), default=0, help="city seed")
    bsc.add_argument(
        "--no-physics", action="store_true", help="skip the LOS and noise scaling checks"
    )
    bsc.add_argument("--out", default=None, help="directory for scale.csv, scale.json, scale.png")
    bsc.set_defaults(func=bench_scale.cmd_bench_scale)
    bt = bs.add_parser("train", help="training throughput of both presets (rollout vs update)")
    bt.add_argument("--scenario", default="south-austin")
    bt.add_argument("--updates", type=A.int_in(1, 10_000), default=4)
    bt.set_defaults(func=bench.cmd_bench_train)

"""The study commands' options: sweep, curve, plot, reproduce, pretrained, the beyond and energy
studies."""

from __future__ import annotations

from quietsky.cli import args as A
from quietsky.cli import study
from quietsky.cli.options import UPDATES, WORKERS, allow_change, dcb_options
from quietsky.limits import MAX_EPISODES, MAX_SEEDS


def _sweep_args(p) -> None:
    dcb_options(p)
    p.add_argument("--preset", default="fast", help="PPO preset (default fast)")
    p.add_argument("--env-preset", default="default")
    p.add_argument("--scenario", default="south-austin")
    p.add_argument("--updates", type=UPDATES, default=250, help="PPO updates per (rho, seed)")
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
    p.add_argument("--workers", type=WORKERS, help="local: processes (default: CPU count)")
    p.add_argument("--address", help="ray: cluster address (default: a local instance)")
    allow_change(p)
    p.add_argument("--quiet", action="store_true")


def add_study_commands(sub) -> None:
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
        type=UPDATES,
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
    cv.add_argument("--workers", type=WORKERS, help="processes (default: CPU count)")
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
        "rho-conditioned policies, learning curves of the hypervolume (hours on 2 cores: README)",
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

"""The study commands' options: sweep, curve, plot, reproduce, pretrained, the beyond and energy
studies."""

from __future__ import annotations

from quietsky.cli import args as A
from quietsky.cli import reproduce, study
from quietsky.cli.fields import add_alias, add_fields, field_default
from quietsky.cli.options import UPDATES, WORKERS, allow_change, dcb_options
from quietsky.experiments.sweep.config import SweepConfig
from quietsky.limits import MAX_EPISODES, MAX_SEEDS


def _sweep_args(p) -> None:
    dcb_options(p)
    add_fields(
        p,
        SweepConfig,
        {
            "preset": "--preset",
            "env_preset": "--env-preset",
            "scenario": "--scenario",
            "train_updates": "--updates",
            "eval_episodes": "--episodes",
        },
        train_updates=dict(type=UPDATES),
        eval_episodes=dict(type=A.int_in(1, MAX_EPISODES)),
    )


def _executor_args(p) -> None:
    p.add_argument(
        "--executor",
        choices=["local", "ray"],
        default="local",
        help="who runs the cells: local (processes on this machine) or ray (a Ray cluster)",
    )
    add_alias(p, "--executor", "--backend")
    p.add_argument("--workers", type=WORKERS, help="local: processes (default: CPU count)")
    p.add_argument("--address", help="ray: cluster address (default: a local instance)")
    allow_change(p)
    p.add_argument("--quiet", action="store_true")


def add_study_commands(sub) -> None:
    sw = sub.add_parser(
        "sweep", help="train and evaluate one policy per (rho, seed), and the baselines"
    )
    add_fields(
        sw,
        SweepConfig,
        {
            "rhos": "--rho",
            "seeds": "--seeds",
            "conditioned": "--conditioned",
            "conditioned_only": "--conditioned-only",
            "conditioned_rhos": "--conditioned-rhos",
            "conditioned_updates": "--conditioned-updates",
            "snapshot_every": "--snapshot-every",
            "energy_weights": "--energy-weights",
            "energy_term": "--energy-term",
            "imitate": "--imitate",
            "imitate_updates": "--imitate-updates",
            "imitate_smoothing": "--imitate-smoothing",
            "select_by": "--select-by",
            "eval_jitter_s": "--eval-jitter",
        },
        rhos=dict(
            type=None, default="0:1:0.1", more=": start:stop:step (stop included) or a comma list"
        ),
        seeds=dict(
            type=A.int_in(1, MAX_SEEDS),
            default=None,
            default_text=f"{field_default(SweepConfig, 'seeds')}; 1 with --pretrained",
        ),
        conditioned_rhos=dict(type=A.rho_list),
        conditioned_updates=dict(type=UPDATES, default_text="--updates"),
        snapshot_every=dict(type=A.int_in(1, 10**9)),
        energy_weights=dict(type=A.weight_list, metavar="W[,W...]"),
        imitate=dict(default_text="none"),
        imitate_updates=dict(type=A.int_in(1, 10**9), default=None, default_text="none"),
        imitate_smoothing=dict(type=A.float_in(0.0, 0.95, lo_open=False)),
        eval_jitter_s=dict(type=A.float_in(0.0, 3600.0, lo_open=False), metavar="S"),
    )
    sw.add_argument(
        "--pretrained",
        action="store_true",
        help="evaluate the policies shipped with the package instead of training (minutes)",
    )
    _sweep_args(sw)
    sw.add_argument("--out", help="sweep directory (default runs/sweep-<preset>)")
    _executor_args(sw)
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
        help="the learned-front study: env preset rich-route-risk, rho 0-0.3, 3 seeds, per-rho and "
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
    _executor_args(rp)
    rp.set_defaults(func=reproduce.cmd_reproduce)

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

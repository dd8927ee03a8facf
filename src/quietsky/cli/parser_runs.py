"""The run commands' options: simulate, evaluate, plan and train."""

from __future__ import annotations

from quietsky.agent.config import RANGE_KNOTS, Budget, PPOConfig
from quietsky.cli import args as A
from quietsky.cli import run, train
from quietsky.cli.fields import add_alias, add_fields, field_default
from quietsky.cli.options import UPDATES, allow_change, dcb_options
from quietsky.commands.episodes import DEFAULTS as EPISODES_DEFAULTS
from quietsky.commands.train import DEFAULT_MINUTES, RunConfig
from quietsky.env.config import EnvConfig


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
    env_default = lambda name: field_default(EnvConfig, name)  # noqa: E731
    add_fields(
        p,
        EnvConfig,
        ["scenario", "rho", "timing"],
        scenario=dict(
            default=None, default_text=f"the checkpoint's; {env_default('scenario')} for baselines"
        ),
        rho=dict(
            type=A.rho,
            default=None,
            default_text=f"the checkpoint's, {env_default('rho'):g} for baselines",
        ),
        timing=dict(
            default=None, default_text=f"the checkpoint's; {env_default('timing')} for baselines"
        ),
    )
    p.add_argument(
        "--greedy", action="store_true", help="learned policies: most likely valid command"
    )
    dcb_options(p)
    add_fields(
        p,
        EnvConfig,
        {"departure_jitter_s": "--departure-jitter"},
        departure_jitter_s=dict(
            type=A.float_in(0.0, 3600.0, lo_open=False),
            default=None,
            metavar="S",
            default_text="the checkpoint's; 0 for baselines",
        ),
    )
    p.add_argument("--device", default="cpu", help="learned policies: torch device")
    A.add_threads(p)
    p.add_argument(
        "--out", help="directory for episodes.csv, zones.csv, summary.json, manifest.json"
    )
    p.add_argument("--quiet", action="store_true")
    add_fields(p, EnvConfig, {"backend": "--sim-backend"})
    add_alias(p, "--sim-backend", "--backend")


def add_run_commands(sub, baselines) -> None:
    sim = sub.add_parser(
        "simulate", help="run episodes of a policy and summarise both metric protocols"
    )
    sim_default = EPISODES_DEFAULTS["simulate"]
    sim.add_argument(
        "--policy",
        default=sim_default["policy"],
        help=f"baseline ({', '.join(baselines)}; default {sim_default['policy']}), checkpoint "
        "path, pretrained:rho=R or plan:PLAN.json (quietsky plan)",
    )
    _policy_run_args(sim, sim_default["episodes"], sim_default["num_envs"])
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
    dcb_options(pl, rolling=False)
    pl.add_argument("--out", required=True, help="plan file to write (JSON)")
    pl.set_defaults(func=run.cmd_plan)
    ev = sub.add_parser("evaluate", help="evaluate a checkpoint or a baseline over episodes")
    ev.add_argument(
        "--policy",
        required=True,
        help="checkpoint path (runs/NAME/best.pt), pretrained:rho=R or a baseline name",
    )
    ev_default = EPISODES_DEFAULTS["evaluate"]
    _policy_run_args(ev, ev_default["episodes"], ev_default["num_envs"])
    ev.set_defaults(func=run.cmd_evaluate)


def add_train_command(sub) -> None:
    """``train``: every option but --out, --quiet and --allow-scenario-change sets a field of
    the run's :class:`~quietsky.commands.train.RunConfig` (:meth:`RunConfig.from_args`)."""
    tr = sub.add_parser("train", help="train a D2MAV-A policy with PPO for one rho")
    add_fields(
        tr,
        EnvConfig,
        ["rho"],
        rho=dict(
            type=A.rho_or_range,
            required=True,
            more="; LO:HI trains one rho-conditioned policy, each env drawing its rho uniformly "
            "on [LO, HI] per episode; A,B,... one drawing it from the list (a value given twice "
            "is drawn twice as often)",
        ),
    )
    add_fields(tr, RunConfig, ["preset"])
    add_fields(
        tr,
        PPOConfig,
        {
            "norm_adv_by": "--adv-norm",
            "rho_knots": "--rho-knots",
            "anneal_lr": "--anneal-lr",
            "imitate": "--imitate",
            "imitate_updates": "--imitate-updates",
            "imitate_smoothing": "--imitate-smoothing",
            "select_by": "--select-by",
            "eval_jitter_s": "--eval-jitter",
        },
        norm_adv_by=dict(
            default=None,
            default_text="env for a rho-conditioned policy, each env having its own rho; else "
            "the preset's, minibatch",
        ),
        rho_knots=dict(
            type=A.knot_list,
            default=None,
            default_text=f"a list's own values, {RANGE_KNOTS} even knots on a range",
        ),
        imitate=dict(default_text="none"),
        imitate_updates=dict(type=A.int_in(1, 10**9), default=None, default_text="none"),
        imitate_smoothing=dict(type=A.float_in(0.0, 0.95, lo_open=False)),
        eval_jitter_s=dict(type=A.float_in(0.0, 3600.0, lo_open=False), metavar="S"),
    )
    add_fields(tr, RunConfig, ["env_preset"])
    add_fields(
        tr,
        EnvConfig,
        ["energy_weight", "energy_term", "scenario"],
        energy_weight=dict(type=A.float_in(0.0, 1.0, lo_open=False)),
    )
    add_fields(tr, RunConfig, ["seed"], seed=dict(type=A.seed))
    g = tr.add_argument_group(
        f"budget (the first reached stops; default --minutes {DEFAULT_MINUTES:g})"
    )
    add_fields(
        g,
        Budget,
        {"env_steps": "--steps", "minutes": "--minutes", "updates": "--updates"},
        env_steps=dict(type=A.int_in(1, 10**15)),
        minutes=dict(type=A.float_in(0.0, 525_600.0)),
        updates=dict(type=UPDATES),
    )
    tr.add_argument("--out", help="run directory (default runs/rho<R>-<preset>-seed<S>)")
    add_fields(
        tr, RunConfig, ["resume", "snapshot_every"], snapshot_every=dict(type=UPDATES, metavar="K")
    )
    allow_change(tr)
    add_fields(tr, RunConfig, ["device"])
    add_fields(
        tr,
        PPOConfig,
        {"num_threads": "--threads"},
        num_threads=dict(
            type=A.int_in(1, 4096),
            default=None,
            default_text=f"the preset's, {field_default(PPOConfig, 'num_threads')}",
        ),
    )
    dcb_options(tr)
    tr.add_argument("--quiet", action="store_true")
    tr.set_defaults(func=train.cmd_train)

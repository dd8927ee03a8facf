"""``train``: one PPO training run, configured by a :class:`~quietsky.commands.train.RunConfig`."""

from __future__ import annotations

import sys

from quietsky.cli import args as A
from quietsky.commands.train import RunConfig


def cmd_train(args) -> int:
    """The command line's boundary: the namespace becomes a RunConfig here, and only here."""
    return train(RunConfig.from_args(args), quiet=args.quiet)


def train(run: RunConfig, quiet: bool = False) -> int:
    from tqdm import tqdm

    from quietsky.agent.device import check_device
    from quietsky.experiments.train import run_training
    from quietsky.scenario import load_scenario

    check_device(run.device)
    load_scenario(run.scenario)  # a bad scenario fails before the run directory exists
    out = run.out
    if (out / "last.pt").exists() and not run.resume:
        raise A.CliError(
            f"{out} already holds a run (last.pt); pass --resume to continue it or "
            "choose another --out"
        )
    A.out_dir(out)
    budget = run.budget
    if budget.updates:
        total, unit = budget.updates, "update"
    elif budget.env_steps:
        total, unit = budget.env_steps, "step"
    else:
        assert budget.minutes is not None  # a budget has updates, env steps or minutes
        total, unit = max(1, int(budget.minutes * 60)), "s"
    bar = tqdm(
        total=total, unit=unit, disable=quiet, file=sys.stderr, desc=f"train rho={run.rho_label}"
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
            run.train_config,
            out,
            budget,
            resume=run.resume,
            device=run.device,
            on_update=on_update,
            allow_scenario_change=run.allow_scenario_change,
            snapshot_every=run.snapshot_every,
        )
    finally:
        bar.close()
    _report(run, res)
    return 0


def _report(run: RunConfig, res) -> None:
    out, ppo = run.out, run.ppo
    print(
        f"trained {res.updates} updates, {res.env_steps:,} env steps, {res.transitions:,} "
        f"aircraft transitions in {res.seconds:.0f} s"
    )
    if res.evals:
        ev = res.evals[-1]
        print(
            f"last evaluation ({ppo.eval_episodes} episodes, "
            f"{'greedy' if ppo.eval_greedy else 'sampled'}): return/aircraft "
            f"{ev['return_per_aircraft']:.2f}, clean LOS {ev['clean_los_events']:.1f}, "
            f"clean median noise {ev['clean_median_noise_increase_db']:.2f} dB, top-layer "
            f"{ev['clean_top_layer_fraction']:.3f}"
        )
        what = "return/aircraft" if ppo.select_by == "return" else "selection score"
        print(
            f"best evaluation at update {res.best_update}: {what} "
            f"{res.best_eval_value:.2f} -> {out / 'best.pt'}"
        )
    print(
        f"run directory: {out}/ (last.pt, best.pt, progress.csv, eval.csv, tb/, learning_curve.png)"
    )

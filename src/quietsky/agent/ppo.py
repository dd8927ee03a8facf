"""PPO for the shared D2MAV-A policy, CleanRL style: the training loop (this module), which reads
top to bottom, its configuration (:mod:`quietsky.agent.config`) and its pure losses
(:mod:`quietsky.agent.losses`).

Implementation details (numbered, as CleanRL documents its PPO):

1. Rollouts of ``rollout_steps`` decision steps over ``num_envs`` batched envs that keep running
   across updates (episodes are far longer than a rollout: ~650 steps for South Austin).
2. Every airborne aircraft is a sample; storage is dense ``[T, E*A]`` for rewards, values and
   flags, the observations only for active slots. Each transition is used exactly once.
3. The policy samples only commands the env's action mask allows (masked logits are -inf), so
   steps where a level change is in progress have one valid command, probability 1, and add
   nothing to the policy gradient (spec 9.8).
4. :func:`gae` takes separate ``terminated`` and ``truncated`` flags: no bootstrap after an
   arrival, a bootstrap from the value of the kept final observation after a time-limit
   truncation, and a bootstrap from the value of the next observation at the rollout cut.
5. Inactive slots never enter a loss, an advantage statistic or a logged mean.
6. :func:`ppo_loss`: clipped surrogate on the chosen action's ratio, full categorical entropy,
   MSE or Huber value loss, all as per-sample means (spec 9.20).
7. Advantages are normalised per minibatch when ``norm_adv`` (not in the paper preset).
8. Adam, optional global gradient-norm clipping and linear learning-rate annealing.
9. Determinism: the run seed seeds the model initialisation, a torch generator for action
   sampling and a numpy generator for minibatch shuffles; torch runs with deterministic
   algorithms and fixed thread counts: ``num_threads`` for the optimisation, and for the
   rollout's small forward passes the ``auto`` rule of :mod:`quietsky.agent.threads` (one
   thread unless a pass is large), capped at ``num_threads``. One seed gives the same weights
   bit for bit.
10. Imitation first (``imitate``, beyond the reference): for the first ``imitate_updates``
    updates the model learns a rule's commands in the states its own sampled policy flies into
    (DAgger: the cross-entropy to the rule's command, and the value loss on the returns,
    :func:`~quietsky.agent.losses.imitation_loss`); PPO then starts from a policy that flies
    like the rule, with a value function of its own returns.
11. Model selection: a periodic evaluation on held-out episode seeds (greedy by default) picks
    ``best.pt`` by mean return per aircraft, not a noisy training mean (spec 9.21), or with
    ``select_by="front"`` by the evaluation's ``selection_score`` (the study's own objectives,
    :func:`quietsky.experiments.front.selection_score`); a tie goes to the later checkpoint
    (:func:`improves`).
12. ``last.pt`` holds everything (model, optimizer, RNG states, the envs' full state, progress),
    written atomically every ``checkpoint_every`` updates, so ``--resume`` after any
    interruption, SIGKILL included, continues exactly where the checkpoint left off.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from quietsky.agent.checkpoint import (
    CheckpointError,
    arrays_to_tensors,
    check_resume,
    check_snapshot_every,
    load_checkpoint,
    rng_state,
    save_checkpoint,
    set_rng_state,
    snapshot,
    tensors_to_arrays,
)
from quietsky.agent.config import (
    PPO_PRESETS,
    SELECTIONS,
    Budget,
    PPOConfig,
    TrainConfig,
    make_train_config,
)
from quietsky.agent.device import check_device
from quietsky.agent.losses import gae, normalise_per_env, ppo_loss
from quietsky.agent.model import D2MAVA
from quietsky.agent.rollout import collect_rollout, optimise
from quietsky.env.vector import VectorEnv

#: configuration and losses live in quietsky.agent.config and .losses; imported from here too
__all__ = [
    "PPO_PRESETS",
    "Budget",
    "PPOConfig",
    "TrainConfig",
    "TrainResult",
    "gae",
    "improves",
    "make_train_config",
    "ppo_loss",
    "train",
]


# ---------------------------------------------------------------------------------------------
# Model selection
# ---------------------------------------------------------------------------------------------


def improves(eval_return: float, best_return: float) -> bool:
    """Whether an evaluation replaces ``best.pt``: a higher return, or an equal one.

    Greedy evaluation on fixed seeds is deterministic, so once the arg-max behaviour stops
    changing (e.g. every aircraft climbs) every later evaluation ties exactly while training
    keeps sharpening the action distribution. Ties therefore go to the later, further-trained
    checkpoint; keeping the first would freeze an early, high-entropy policy as ``best``.
    """
    return eval_return >= best_return


# ---------------------------------------------------------------------------------------------
# Helpers around the model
# ---------------------------------------------------------------------------------------------


def new_model(cfg: TrainConfig, device) -> D2MAVA:
    from quietsky.env.observation import feature_counts

    torch.manual_seed(cfg.seed)
    n_own, n_intr = feature_counts(cfg.env.obs_features, cfg.env.rho_input)
    mcfg = dataclasses.replace(cfg.ppo.model, own_features=n_own, intruder_features=n_intr)
    return D2MAVA(mcfg).to(device)


def model_payload(model: D2MAVA, cfg: TrainConfig) -> dict:
    return {
        "model_config": dataclasses.asdict(model.config),
        "config": cfg.to_dict(),
        "model": {k: v.detach().cpu() for k, v in model.state_dict().items()},
    }


# ---------------------------------------------------------------------------------------------
# The training loop
# ---------------------------------------------------------------------------------------------


@dataclass
class Progress:
    """Where a run stands (saved in ``last.pt`` as ``progress``, a dict of these fields)."""

    update: int = 0
    env_steps: int = 0
    transitions: int = 0
    seconds: float = 0.0
    best_eval_value: float = -math.inf  # the best evaluation's SELECTIONS[select_by] value
    best_update: int = -1
    episodes: int = 0

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> Progress:
        if "best_eval_return" in d and "best_eval_value" not in d:  # checkpoints before 0.3
            d = {**d, "best_eval_value": d["best_eval_return"]}
        return cls(**{f.name: d[f.name] for f in dataclasses.fields(cls) if f.name in d})


@dataclass
class TrainResult:
    out_dir: Path
    updates: int
    env_steps: int
    transitions: int
    seconds: float
    best_eval_value: float  # of the evaluation column SELECTIONS[select_by]
    best_update: int
    history: list[dict]
    evals: list[dict]


def train(
    cfg: TrainConfig,
    out_dir: str | Path,
    budget: Budget,
    resume: bool = False,
    device: str = "cpu",
    on_update: Callable[[dict], None] | None = None,
    evaluate: Callable[[D2MAVA, TrainConfig, int], dict] | None = None,
    logger=None,
    allow_scenario_change: bool = False,
    snapshot_every: int | None = None,
) -> TrainResult:
    """Train until ``budget`` is spent (a fresh run makes at least one update); everything goes
    to ``out_dir``.

    ``snapshot_every`` (a multiple of ``eval_every``) keeps a copy of ``best.pt`` as it stands
    after every such update in ``snapshots/best-u<update>.pt``: the ``best.pt`` a run with that
    many updates would have produced (nothing in a run depends on its budget), so a learning
    curve of the final selection can be drawn after one run.

    ``evaluate(model, cfg, update) -> dict`` (with ``return_per_aircraft``) runs the periodic
    evaluation; ``logger`` receives ``log(row: dict, step: int)`` calls (TensorBoard, CSV).
    A resume refuses a scenario whose content changed since the checkpoint unless
    ``allow_scenario_change``.
    """
    out = Path(out_dir)
    ppo = cfg.ppo
    check_snapshot_every(snapshot_every, ppo.eval_every)
    out.mkdir(parents=True, exist_ok=True)
    dev = check_device(device)
    if dev.type == "cuda":
        # deterministic cuBLAS needs a fixed workspace (set before the first CUDA call)
        os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")
    torch.set_num_threads(ppo.num_threads)
    torch.use_deterministic_algorithms(True)

    # -- setup (fresh or from last.pt) --------------------------------------------------------
    env = VectorEnv(cfg.env, ppo.num_envs)
    E = env.num_envs
    scenario_sha = env.net.scenario.content_hash()
    model = new_model(cfg, dev)
    optimizer = torch.optim.Adam(model.parameters(), lr=ppo.learning_rate, eps=ppo.adam_eps)
    generator = torch.Generator(device=dev).manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    prog = Progress()
    history: list[dict] = []
    evals: list[dict] = []
    last_path = out / "last.pt"
    if resume and last_path.exists():
        ck = load_checkpoint(last_path)
        check_resume(ck, cfg, last_path, scenario_sha, allow_scenario_change)
        model.load_state_dict(ck["model"])
        optimizer.load_state_dict(ck["optimizer"])
        set_rng_state(rng, ck["rng"]["numpy"])
        generator.set_state(ck["rng"]["generator"])
        torch.set_rng_state(ck["rng"]["torch"])
        prog = Progress.from_dict(ck["progress"])
        history, evals = list(ck["history"]), list(ck["evals"])
        try:
            obs = env.set_state(tensors_to_arrays(ck["env_state"]))
        except (ValueError, KeyError, IndexError) as e:
            raise CheckpointError(
                f"{last_path}: the saved env state does not fit the scenario as it is now "
                f"({str(e).splitlines()[0]}); the run cannot resume on it"
            ) from None
    else:
        obs, _ = env.reset(seed=cfg.seed)
    t_start = time.perf_counter() - prog.seconds
    teacher = None
    if ppo.imitate:
        from quietsky.policies import make_baseline

        teacher = make_baseline(ppo.imitate, env.net)  # a rule without randomness or state

    first = prog.update == 0
    while first or not budget.spent(prog.update, prog.env_steps, time.perf_counter() - t_start):
        first = False
        if ppo.anneal_lr and budget.updates:
            frac = 1.0 - prog.update / budget.updates
            optimizer.param_groups[0]["lr"] = frac * ppo.learning_rate

        # -- 1. rollout: T steps of every env ---------------------------------------------------
        imitating = teacher is not None and prog.update < ppo.imitate_updates
        ro, obs = collect_rollout(
            env, model, obs, generator, cfg, dev, teacher if imitating else None
        )
        T = ppo.rollout_steps
        finished, rollout_s = ro.finished, ro.seconds

        # -- 2. advantages ----------------------------------------------------------------------
        adv, ret = gae(
            ro.reward, ro.value, ro.term, ro.trunc, ro.active, ro.next_values, ro.trunc_value,
            ppo.gamma, ppo.gae_lambda,
        )  # fmt: skip
        act_mask = ro.active
        b = {k: torch.cat(v) for k, v in ro.stored.items()}
        if ppo.norm_adv and ppo.norm_adv_by == "env":
            adv = normalise_per_env(adv, act_mask, E)
        b["adv"] = torch.as_tensor(adv[act_mask], dtype=torch.float32, device=dev)
        b["ret"] = torch.as_tensor(ret[act_mask], dtype=torch.float32, device=dev)
        n = int(b["adv"].shape[0])

        # -- 3. optimise: epochs x shuffled minibatches ------------------------------------------
        stats, update_s = optimise(model, optimizer, b, rng, ppo, dev, imitate=imitating)

        # -- 4. bookkeeping, logging, evaluation, checkpoints ------------------------------------
        prog.update += 1
        prog.env_steps += T * E
        prog.transitions += n
        prog.episodes += len(finished)
        prog.seconds = time.perf_counter() - t_start
        v_all = ro.value[act_mask]
        row = {
            "update": prog.update,
            "env_steps": prog.env_steps,
            "transitions": prog.transitions,
            "seconds": round(prog.seconds, 3),
            "transitions_per_s": n / max(rollout_s + update_s, 1e-9),
            "rollout_s": rollout_s,
            "update_s": update_s,
            "mean_reward": float(ro.reward[act_mask].mean()) if n else 0.0,
            "explained_variance": _explained_variance(v_all, ret[act_mask]),
            "learning_rate": optimizer.param_groups[0]["lr"],
            "episodes": prog.episodes,
            **stats,
        }
        if finished:
            last_ep = finished[-1]["scalars"]
            row["train_clean_los_events"] = last_ep["clean_los_events"]
            row["train_clean_top_layer_fraction"] = last_ep["clean_top_layer_fraction"]
        history.append(row)
        if logger is not None:
            logger.log(row, prog.env_steps)
        is_last = budget.spent(prog.update, prog.env_steps, prog.seconds)
        if evaluate is not None and (prog.update % ppo.eval_every == 0 or is_last):
            ev = {
                "update": prog.update,
                "env_steps": prog.env_steps,
                **evaluate(model, cfg, prog.update),
            }
            evals.append(ev)
            if logger is not None:
                logger.log(
                    {
                        "update": prog.update,
                        **{
                            f"eval/{k}": v
                            for k, v in ev.items()
                            if k not in ("update", "env_steps")
                        },
                    },
                    prog.env_steps,
                )
            chosen = ev[SELECTIONS[ppo.select_by]]
            if improves(chosen, prog.best_eval_value):
                prog.best_eval_value = chosen
                prog.best_update = prog.update
                save_checkpoint(
                    out / "best.pt",
                    {
                        "kind": "policy",
                        **model_payload(model, cfg),
                        "scenario_sha256": scenario_sha,
                        "eval": ev,
                        "progress": prog.to_dict(),
                    },
                )
            row["eval"] = ev
        if snapshot_every and prog.update % snapshot_every == 0:
            snapshot(out, prog.update)
        if on_update is not None:
            on_update(row)
        if prog.update % ppo.checkpoint_every == 0 or is_last:
            save_checkpoint(
                last_path,
                {
                    "kind": "train",
                    **model_payload(model, cfg),
                    "scenario_sha256": scenario_sha,
                    "optimizer": optimizer.state_dict(),
                    "rng": {
                        "numpy": rng_state(rng),
                        "generator": generator.get_state(),
                        "torch": torch.get_rng_state(),
                    },
                    "progress": prog.to_dict(),
                    "history": [{k: v for k, v in r.items() if k != "eval"} for r in history],
                    "evals": evals,
                    "env_state": arrays_to_tensors(env.get_state()),
                },
            )
    return TrainResult(
        out,
        prog.update,
        prog.env_steps,
        prog.transitions,
        prog.seconds,
        prog.best_eval_value,
        prog.best_update,
        history,
        evals,
    )


def _explained_variance(v: np.ndarray, r: np.ndarray) -> float:
    var = float(np.var(r)) if r.size else 0.0
    return float(1.0 - np.var(r - v) / var) if var > 0 else float("nan")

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
10. Model selection: a periodic evaluation on held-out episode seeds (greedy by default) picks
    ``best.pt`` by mean return per aircraft, not a noisy training mean (spec 9.21); a tie goes
    to the later checkpoint (:func:`improves`).
11. ``last.pt`` holds everything (model, optimizer, RNG states, the envs' full state, progress),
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
    load_checkpoint,
    rng_state,
    save_checkpoint,
    set_rng_state,
    tensors_to_arrays,
)
from quietsky.agent.config import (
    PPO_PRESETS,
    Budget,
    PPOConfig,
    TrainConfig,
    make_train_config,
)
from quietsky.agent.device import check_device
from quietsky.agent.losses import gae, ppo_loss
from quietsky.agent.model import D2MAVA
from quietsky.agent.threads import auto_threads, macs_per_row
from quietsky.env.observation import Observation
from quietsky.env.vector import VectorEnv
from quietsky.errors import ConfigError
from quietsky.io import atomic_write_bytes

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


def observation_tensors(obs: Observation, idx: np.ndarray, device) -> tuple[torch.Tensor, ...]:
    """Model inputs for the flat slots ``idx`` of a batched observation."""
    K = obs.intr.shape[2]
    own = torch.from_numpy(obs.own.reshape(-1, obs.own.shape[-1])[idx])
    intr = torch.from_numpy(obs.intr.reshape(-1, K, obs.intr.shape[-1])[idx])
    imask = torch.from_numpy(obs.intr_mask.reshape(-1, K)[idx])
    amask = torch.from_numpy(obs.action_mask.reshape(-1, 3)[idx])
    return own.to(device), intr.to(device), imask.to(device), amask.to(device)


def sample_actions(logits: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
    probs = torch.softmax(logits, dim=-1)
    return torch.multinomial(probs, 1, generator=generator).squeeze(1)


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
    best_eval_return: float = -math.inf
    best_update: int = -1
    episodes: int = 0

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> Progress:
        return cls(**{f.name: d[f.name] for f in dataclasses.fields(cls) if f.name in d})


@dataclass
class Rollout:
    """``T`` decision steps of every env: dense ``[T, E * A]`` arrays for rewards, values and
    flags, the model inputs and sampled actions of the active slots only (in step order)."""

    reward: np.ndarray  # [T, E*A]
    value: np.ndarray  # [T, E*A] value estimate of each active slot
    trunc_value: np.ndarray  # [T, E*A] value of the kept final observation (truncations)
    active: np.ndarray  # [T, E*A] bool
    term: np.ndarray  # [T, E*A] bool
    trunc: np.ndarray  # [T, E*A] bool
    stored: dict[str, list]  # own, intr, imask, amask, action, logp: a tensor per step
    next_values: np.ndarray  # [E*A] value of the observation after the last step
    finished: list[dict]  # episodes that ended during the rollout
    seconds: float


def collect_rollout(env, model, obs, generator, cfg: TrainConfig, dev) -> tuple[Rollout, object]:
    """Run ``rollout_steps`` steps of ``env`` from ``obs`` with the sampled policy; returns the
    rollout and the observation it ends on."""
    ppo = cfg.ppo
    t0 = time.perf_counter()
    E, A = env.num_envs, env.max_aircraft
    T = ppo.rollout_steps
    dense = {k: np.zeros((T, E * A)) for k in ("reward", "value", "trunc_value")}
    flags = {k: np.zeros((T, E * A), dtype=bool) for k in ("active", "term", "trunc")}
    stored: dict[str, list] = {k: [] for k in ("own", "intr", "imask", "amask", "action", "logp")}
    finished = []
    model.eval()
    row_macs = macs_per_row(ppo.hidden, ppo.trunk, cfg.env.num_intruders)
    for t in range(T):
        idx = np.flatnonzero(obs.active.reshape(-1))
        inputs = observation_tensors(obs, idx, dev)
        if dev.type == "cpu":  # small passes single-threaded (auto rule)
            torch.set_num_threads(auto_threads(idx.size, row_macs, ppo.num_threads))
        with torch.no_grad():
            logits, value = model(*inputs)
            action = sample_actions(logits, generator)
            logp = torch.log_softmax(logits, -1).gather(1, action[:, None]).squeeze(1)
        actions = np.ones(E * A, dtype=np.int64)
        actions[idx] = action.cpu().numpy()
        obs, reward, term, trunc, info = env.step(actions.reshape(E, A))
        flags["active"][t, idx] = True
        dense["value"][t, idx] = value.cpu().numpy()
        dense["reward"][t] = reward.reshape(-1)
        flags["term"][t] = term.reshape(-1)
        flags["trunc"][t] = trunc.reshape(-1)
        if trunc.any():  # bootstrap from the kept final observation
            tidx = np.flatnonzero(trunc.reshape(-1))
            with torch.no_grad():
                _, tv = model(*observation_tensors(info["final_observation"], tidx, dev))
            dense["trunc_value"][t, tidx] = tv.cpu().numpy()
        for name, x in zip(("own", "intr", "imask", "amask"), inputs):
            stored[name].append(x)
        stored["action"].append(action)
        stored["logp"].append(logp)
        finished += info["episodes"]
    idx = np.flatnonzero(obs.active.reshape(-1))
    next_values = np.zeros(E * A)
    with torch.no_grad():
        next_values[idx] = model(*observation_tensors(obs, idx, dev))[1].cpu().numpy()
    rollout = Rollout(
        dense["reward"], dense["value"], dense["trunc_value"], flags["active"], flags["term"],
        flags["trunc"], stored, next_values, finished, time.perf_counter() - t0,
    )  # fmt: skip
    return rollout, obs


def normalise_per_env(adv: np.ndarray, active: np.ndarray, num_envs: int) -> np.ndarray:
    """Advantages ``[T, E * A]`` with each env's active samples scaled to mean 0, std 1 (an env
    with one sample keeps it centred only); inactive entries stay 0."""
    T, n = adv.shape
    a = adv.reshape(T, num_envs, n // num_envs)
    m = active.reshape(a.shape)
    out = np.zeros_like(a)
    for e in range(num_envs):
        x = a[:, e][m[:, e]]
        if x.size:
            sd = x.std(ddof=1) if x.size > 1 else 0.0
            out[:, e][m[:, e]] = (x - x.mean()) / (sd + 1e-8)
    return out.reshape(T, n)


def optimise(model, optimizer, batch: dict, rng, ppo: PPOConfig, dev) -> tuple[dict, float]:
    """``epochs`` passes of shuffled minibatches over ``batch`` (the rollout's active samples
    with their advantages ``adv`` and returns ``ret``); returns the mean loss statistics and
    the seconds it took."""
    t1 = time.perf_counter()
    torch.set_num_threads(ppo.num_threads)
    model.train()
    b = batch
    n = int(b["adv"].shape[0])
    stats_sum: dict[str, float] = {}
    n_mb = 0
    for _ in range(ppo.epochs):
        perm = torch.as_tensor(rng.permutation(n), device=dev)
        for start in range(0, n, ppo.minibatch_size):
            mb = perm[start : start + ppo.minibatch_size]
            logits, values = model(b["own"][mb], b["intr"][mb], b["imask"][mb], b["amask"][mb])
            a_mb = b["adv"][mb]
            if ppo.norm_adv and ppo.norm_adv_by == "minibatch" and mb.numel() > 1:
                a_mb = (a_mb - a_mb.mean()) / (a_mb.std() + 1e-8)
            loss, st = ppo_loss(
                logits, values, b["action"][mb], b["logp"][mb], a_mb, b["ret"][mb],
                ppo.clip_coef, ppo.vf_coef, ppo.ent_coef, ppo.value_loss,
            )  # fmt: skip
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            if ppo.max_grad_norm is not None:
                torch.nn.utils.clip_grad_norm_(model.parameters(), ppo.max_grad_norm)
            optimizer.step()
            for k, v in st.items():
                stats_sum[k] = stats_sum.get(k, 0.0) + v
            n_mb += 1
    return {k: v / max(n_mb, 1) for k, v in stats_sum.items()}, time.perf_counter() - t1


@dataclass
class TrainResult:
    out_dir: Path
    updates: int
    env_steps: int
    transitions: int
    seconds: float
    best_eval_return: float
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
        _check_resume(ck, cfg, last_path, scenario_sha, allow_scenario_change)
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

    first = prog.update == 0
    while first or not budget.spent(prog.update, prog.env_steps, time.perf_counter() - t_start):
        first = False
        if ppo.anneal_lr and budget.updates:
            frac = 1.0 - prog.update / budget.updates
            optimizer.param_groups[0]["lr"] = frac * ppo.learning_rate

        # -- 1. rollout: T steps of every env ---------------------------------------------------
        ro, obs = collect_rollout(env, model, obs, generator, cfg, dev)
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
        stats, update_s = optimise(model, optimizer, b, rng, ppo, dev)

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
            if improves(ev["return_per_aircraft"], prog.best_eval_return):
                prog.best_eval_return = ev["return_per_aircraft"]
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
            _snapshot(out, prog.update)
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
        prog.best_eval_return,
        prog.best_update,
        history,
        evals,
    )


def check_snapshot_every(snapshot_every: int | None, eval_every: int) -> None:
    if snapshot_every is None:
        return
    ok = isinstance(snapshot_every, int) and not isinstance(snapshot_every, bool)
    if not ok or snapshot_every < 1 or snapshot_every % eval_every:
        raise ConfigError(
            f"snapshot_every must be a positive multiple of the preset's eval_every "
            f"({eval_every}), got {snapshot_every!r}"
        )


def snapshot_path(out: Path, update: int) -> Path:
    return Path(out) / "snapshots" / f"best-u{update:06d}.pt"


def _snapshot(out: Path, update: int) -> None:
    best = out / "best.pt"
    if best.exists():
        atomic_write_bytes(snapshot_path(out, update), best.read_bytes())


def _explained_variance(v: np.ndarray, r: np.ndarray) -> float:
    var = float(np.var(r)) if r.size else 0.0
    return float(1.0 - np.var(r - v) / var) if var > 0 else float("nan")


def _check_resume(
    ck: dict, cfg: TrainConfig, path: Path, scenario_sha: str, allow_scenario_change: bool
) -> None:
    if ck.get("kind") != "train":
        raise CheckpointError(f"{path}: a {ck.get('kind')!r} checkpoint cannot be resumed")
    saved_sha = ck.get("scenario_sha256")
    if saved_sha is not None and saved_sha != scenario_sha and not allow_scenario_change:
        raise CheckpointError(
            f"{path}: the scenario {cfg.env.scenario!r} changed since this run was checkpointed "
            f"(content SHA-256 {saved_sha[:12]}... then, {scenario_sha[:12]}... now); resuming "
            "would mix two scenarios in one policy. Restore the scenario, train into another "
            "--out, or pass --allow-scenario-change"
        )
    saved = TrainConfig.from_dict(ck["config"])
    if saved != cfg:
        diff = [
            f"{part}.{k}: checkpoint {a!r}, now {b!r}"
            for part in ("env", "ppo")
            for k, a in dataclasses.asdict(getattr(saved, part)).items()
            if (b := dataclasses.asdict(getattr(cfg, part))[k]) != a
        ]
        if saved.seed != cfg.seed:
            diff.append(f"seed: checkpoint {saved.seed}, now {cfg.seed}")
        raise CheckpointError(
            f"{path}: the run's configuration differs from the checkpoint's ({'; '.join(diff)}); "
            "resume with the same arguments or use another --out"
        )

"""The one episode loop: N episodes of a policy on a scenario, batched over E envs, with their
metrics, and an ``on_step`` hook for whatever else a caller records (trajectories).

Episodes run in :class:`~quietsky.env.vector.VectorEnv` (so baselines and learned policies go
through exactly the same simulation, observations, rewards and metrics). Each episode k draws
its policy randomness from its own seed (``episode_seeds(seed, N)[k]``) and envs restart
independently, so an episode's result does not depend on ``num_envs`` or on which env ran it.
Besides the metrics of both protocols, every episode reports ``return_per_aircraft`` (the sum
of all rewards over the episode divided by the number of aircraft) for the env's ``rho``, and
the two reward terms per aircraft-step and summed per aircraft, from which the return for any
other ``rho`` follows.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from quietsky.env.vector import EnvConfig, VectorEnv
from quietsky.network import Network
from quietsky.viz.trajectory import Trajectory, TrajectoryRecorder

#: called after the reset (``k = 0``, ``info`` None) and after every step ``k`` with the step's info
OnStep = Callable[[VectorEnv, int, "dict | None"], None]


@dataclass
class EpisodeRecord:
    episode: int
    seed: int
    scalars: dict
    zones: dict
    aircraft: dict | None = None  # per scheduled aircraft: id, flight_time_s, hold_time_s


def episode_seeds(seed: int, n: int) -> list[int]:
    """Independent 32-bit seeds for episodes 0..n-1 of a run seeded with ``seed``."""
    return [int(c.generate_state(1)[0]) for c in np.random.SeedSequence(seed).spawn(n)]


def run_episodes(
    net: Network,
    policy,
    episodes: int,
    seed: int = 0,
    num_envs: int = 1,
    env_config: EnvConfig | None = None,
    on_episode: Callable[[EpisodeRecord], None] | None = None,
    indices: Sequence[int] | None = None,
    on_step: OnStep | None = None,
) -> list[EpisodeRecord]:
    """Run ``episodes`` episodes (or only those of ``indices``); ``on_episode`` is called as each
    one finishes, ``on_step`` after the reset and after every step (in this process: not with
    the BlueSky backend's processes). With the BlueSky backend, ``num_envs`` > 1 runs that many
    processes."""
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    if num_envs < 1:
        raise ValueError(f"num_envs must be >= 1, got {num_envs}")
    env_config = env_config or EnvConfig()
    todo = list(range(episodes)) if indices is None else list(indices)
    if env_config.backend == "bluesky" and min(num_envs, len(todo)) > 1:
        if on_step is not None:
            raise ValueError("on_step needs the episodes in this process: num_envs=1 for BlueSky")
        return _run_processes(net, policy, episodes, seed, num_envs, env_config, on_episode, todo)
    E = min(num_envs, len(todo))
    env = VectorEnv(env_config, E, network=net, autoreset=False)
    try:
        return _run(env, net, policy, episodes, seed, on_episode, todo, on_step)
    finally:
        env.close()


def _run_processes(net, policy, episodes, seed, num_envs, env_config, on_episode, todo):
    """One process per env (BlueSky is one simulation per process), episodes dealt round-robin."""
    from quietsky.procs import process_pool

    n = min(num_envs, len(todo))
    parts = [todo[k::n] for k in range(n)]
    with process_pool(n) as pool:  # the processes die with this one, however it ends
        futures = [
            pool.submit(run_episodes, net, policy, episodes, seed, 1, env_config, None, p)
            for p in parts
        ]
        records = [r for f in futures for r in f.result()]
    records.sort(key=lambda r: r.episode)
    if on_episode is not None:
        for r in records:
            on_episode(r)
    return records


def _run(env, net, policy, episodes, seed, on_episode, todo, on_step) -> list[EpisodeRecord]:
    E = env.num_envs
    if hasattr(policy, "bind"):  # planners that read the world state (quietsky.planning)
        policy.bind(env)
    seeds = episode_seeds(seed, episodes)
    running = np.array(todo[:E])  # episode index per env, -1 when idle
    obs, _ = env.reset(episode_seeds=[seeds[k] for k in running])  # (a jittered schedule's)
    policy.reset(np.ones(E, dtype=bool), [seeds[k] for k in running])
    totals = np.zeros((E, 4))  # reward, noise, separation and energy terms, summed over agents
    counts = np.zeros(E)
    queue = list(todo[E:])
    done: dict[int, EpisodeRecord] = {}
    k_step = 0
    if on_step is not None:
        on_step(env, k_step, None)
    while len(done) < len(todo):
        obs, rew, _, _, info = env.step(policy.act(obs))
        k_step += 1
        if on_step is not None:
            on_step(env, k_step, info)
        acted = info["acted"]
        totals[:, 0] += rew.sum(axis=1)
        totals[:, 1] += np.where(acted, info["reward_noise"], 0.0).sum(axis=1)
        totals[:, 2] += np.where(acted, info["reward_separation"], 0.0).sum(axis=1)
        totals[:, 3] += np.where(acted, info["reward_energy"], 0.0).sum(axis=1)
        counts += acted.sum(axis=1)
        if not info["episodes"]:
            continue
        restart = np.zeros(E, dtype=bool)
        new_seeds = []
        for ep in info["episodes"]:
            e = ep["env"]
            k = int(running[e])
            n_ac = net.num_aircraft
            scalars = {
                **ep["scalars"],
                "return_per_aircraft": float(totals[e, 0] / n_ac),
                "mean_noise_term": float(totals[e, 1] / max(counts[e], 1)),
                "mean_separation_term": float(totals[e, 2] / max(counts[e], 1)),
                # return per aircraft for any rho: -(rho * noise + (1 - rho) * separation)
                "noise_term_per_aircraft": float(totals[e, 1] / n_ac),
                "separation_term_per_aircraft": float(totals[e, 2] / n_ac),
                "mean_energy_term": float(totals[e, 3] / max(counts[e], 1)),
                "energy_term_per_aircraft": float(totals[e, 3] / n_ac),
            }
            rec = EpisodeRecord(k, seeds[k], scalars, ep["zones"], ep.get("aircraft"))
            done[k] = rec
            totals[e] = 0.0
            counts[e] = 0.0
            if on_episode is not None:
                on_episode(rec)
            if queue:
                k_next = queue.pop(0)
                running[e] = k_next
                restart[e] = True
                new_seeds.append(seeds[k_next])
            else:
                running[e] = -1
        if restart.any():
            obs = env.reset_envs(restart, [seeds[k] for k in running[restart]])
            policy.reset(restart, new_seeds)
    return [done[k] for k in todo]


def record_episode(
    net: Network,
    policy,
    seed: int = 0,
    env_config: EnvConfig | None = None,
    policy_name: str = "",
) -> tuple[Trajectory, dict]:
    """Run one episode of ``policy`` and record it (:class:`TrajectoryRecorder` as the loop's
    ``on_step``); returns (trajectory, the env's episode result)."""
    cfg = env_config or EnvConfig()
    rec = TrajectoryRecorder(net)
    run_episodes(net, policy, 1, seed, 1, cfg, on_step=rec)
    meta = rec.meta(policy_name or getattr(policy, "name", "policy"), seed, cfg)
    return rec.trajectory(meta), rec.result

"""Throughput benchmarks (the numbers the README quotes).

One aircraft-step is one airborne aircraft advanced through one decision step; the policy is
``always-climb`` and every metric of both protocols is on. Each configuration runs in a fresh
subprocess (so its peak resident memory is its own) until at least ``min_seconds`` are timed.

``sim``  the built-in simulator alone, whole episodes;
``env``  the full batched env step: simulation, observations (K = 16), rewards, metrics, with
         same-step autoreset;
``bluesky-sim`` / ``bluesky-env``  the same with BlueSky flying the aircraft (one env: BlueSky
         is one simulation per process).
``eval``  learned-policy evaluation: the env step plus the policy's forward pass (sampled), an
         untrained model of a PPO preset, at a fixed torch thread count (:func:`bench_eval`).
"""

from __future__ import annotations

import contextlib
import io
import multiprocessing as mp
import os
import resource
import time

import numpy as np


def _warm_up(sim_or_env, actions) -> None:
    """A few untimed steps: load (or compile) the numba kernels and touch the buffers, so the
    timed steps measure the steady state; the caller resets afterwards."""
    sim_or_env.reset()
    for _ in range(3):
        sim_or_env.step(actions)


def _worker(
    kind: str, scenario: str, num_envs: int, min_seconds: float, substeps: int, q, kernel="auto"
) -> None:
    if kernel != "auto":  # the simulators below resolve "auto" through the variable
        os.environ["QUIETSKY_KERNEL"] = kernel
    from quietsky.compose import load_network
    from quietsky.sim.backends import motion_model
    from quietsky.sim.core import SimConfig, Simulator

    net = load_network(scenario)
    steps = episodes = 0
    elapsed = 0.0
    backend, _, kind = kind.rpartition("-")
    if kind == "sim":
        cfg = SimConfig(substeps=substeps)
        with contextlib.redirect_stdout(io.StringIO()):  # BlueSky's start-up chatter
            motion = motion_model(backend or "builtin", net, num_envs, cfg)
            sim = Simulator(net, num_envs, cfg, motion=motion)
        climb = np.full((num_envs, sim.max_aircraft), 2, dtype=np.int64)
        _warm_up(sim, climb)
        while elapsed < min_seconds:
            sim.reset()
            t0 = time.perf_counter()
            while not sim.state.finished.all():
                steps += int(sim.state.airborne.sum())
                sim.step(climb)
            elapsed += time.perf_counter() - t0
            episodes += num_envs
    else:
        from quietsky.env.vector import EnvConfig, VectorEnv

        env_cfg = EnvConfig(scenario=scenario, backend=backend or "builtin")
        with contextlib.redirect_stdout(io.StringIO()):  # BlueSky's start-up chatter
            env = VectorEnv(env_cfg, num_envs, network=net)
        climb = np.full((num_envs, env.max_aircraft), 2, dtype=np.int64)
        _warm_up(env, climb)
        obs, _ = env.reset()
        t0 = time.perf_counter()
        while elapsed < min_seconds:
            steps += int(obs.active.sum())
            obs, _, _, _, info = env.step(climb)
            episodes += len(info["episodes"])
            elapsed = time.perf_counter() - t0
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    compiled = (sim if kind == "sim" else env.sim).compiled
    q.put(
        {
            "kind": kind,
            "kernel": "numba" if compiled else "numpy",
            "num_envs": num_envs,
            "aircraft_steps": steps,
            "seconds": elapsed,
            "episodes": episodes,
            "rate": steps / elapsed,
            "peak_rss_mb": rss_mb,
        }
    )


def bench(
    kind: str = "sim",
    scenario: str = "south-austin",
    envs: tuple[int, ...] = (1, 8, 64),
    min_seconds: float = 3.0,
    substeps: int = 4,
    kernel: str = "auto",
) -> list[dict]:
    """Run the ``sim`` (simulator only) or ``env`` (full env step) benchmark; ``kernel``: the
    simulator kernels (``SimConfig.kernel``: auto, numba or numpy)."""
    if kind not in ("sim", "env", "bluesky-sim", "bluesky-env"):
        raise ValueError(f"unknown benchmark {kind!r}; expected sim, env, bluesky-sim, bluesky-env")
    ctx = mp.get_context("spawn")
    out = []
    for n in envs:
        q = ctx.Queue()
        p = ctx.Process(target=_worker, args=(kind, scenario, n, min_seconds, substeps, q, kernel))
        p.start()
        res = q.get()
        p.join()
        out.append(res)
    return out


def _scale_worker(traffic: float, vertiports: int, seed: int, q) -> None:
    import tempfile
    from pathlib import Path

    from quietsky.compose import load_network
    from quietsky.env.vector import EnvConfig, VectorEnv
    from quietsky.experiments.scaling import generated_scenario

    with tempfile.TemporaryDirectory() as tmp:
        path = generated_scenario(vertiports, traffic, seed, Path(tmp))
        t0 = time.perf_counter()
        net = load_network(path)
        build_s = time.perf_counter() - t0
        env = VectorEnv(EnvConfig(scenario=str(path)), 1, network=net, autoreset=False)
    climb = np.full((1, env.max_aircraft), 2, dtype=np.int64)
    _warm_up(env, climb)
    obs, _ = env.reset(seed=seed)
    steps = airborne = peak = 0
    t0 = time.perf_counter()
    while True:
        n = int(obs.active.sum())
        airborne += n
        peak = max(peak, n)
        obs, _, _, _, info = env.step(climb)
        steps += 1
        if info["episodes"]:
            break
    elapsed = time.perf_counter() - t0
    q.put(
        {
            "traffic": traffic,
            "vertiports": vertiports,
            "flights": net.num_aircraft,
            "steps": steps,
            "mean_airborne": airborne / steps,
            "peak_airborne": peak,
            "rate": airborne / elapsed,
            "s_per_step": elapsed / steps,
            "s_per_aircraft_step": elapsed / max(airborne, 1),
            "episode_s": elapsed,
            "build_s": build_s,
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        }
    )


def bench_scale(levels, seed: int = 0) -> list[dict]:
    """One whole episode of the full env step (one env, always-climb, every metric on) of a
    generated city per ``(traffic, vertiports)`` level, each in a fresh process (its own peak
    RSS; the network build is timed apart). Aircraft-steps are airborne aircraft per step."""
    ctx = mp.get_context("spawn")
    out = []
    for traffic, vertiports in levels:
        q = ctx.Queue()
        p = ctx.Process(target=_scale_worker, args=(float(traffic), int(vertiports), seed, q))
        p.start()
        out.append(q.get())
        p.join()
    return out


# -- learned-policy evaluation --------------------------------------------------------------------

#: What ``bench eval`` runs per preset: (PPO preset, env preset). ``paper`` is the reference's
#: 256/512 model with its 50 intruder rows.
EVAL_PRESETS = {"fast": ("fast", "default"), "paper": ("paper", "paper")}


def _eval_worker(preset: str, scenario: str, num_envs: int, threads: str, min_seconds, q) -> None:
    import torch

    from quietsky.agent.policy import LearnedPolicy
    from quietsky.agent.ppo import make_train_config, new_model
    from quietsky.env.vector import VectorEnv

    ppo_preset, env_preset = EVAL_PRESETS[preset]
    cfg = make_train_config(0.5, ppo_preset, 0, env_preset, scenario=scenario)
    # "default": torch's own count (one per core), what quietsky used before --threads
    if threads == "auto":
        fixed = None
    else:
        fixed = torch.get_num_threads() if threads == "default" else int(threads)
    policy = LearnedPolicy(new_model(cfg, "cpu"), threads=fixed)
    env = VectorEnv(cfg.env, num_envs)
    obs, _ = env.reset()
    policy.reset(np.ones(num_envs, dtype=bool), list(range(num_envs)))
    for _ in range(20):  # warm-up: the first forward passes allocate
        obs, *_ = env.step(policy.act(obs))
    steps, elapsed, t0 = 0, 0.0, time.perf_counter()
    used: set[int] = set()
    while elapsed < min_seconds:
        steps += int(obs.active.sum())
        obs, *_ = env.step(policy.act(obs))
        used.add(torch.get_num_threads())
        elapsed = time.perf_counter() - t0
    q.put(
        {
            "preset": preset,
            "num_envs": num_envs,
            "threads": threads,
            "threads_used": sorted(used),
            "rate": steps / elapsed,
        }
    )


def _spin() -> None:  # pragma: no cover - a CPU hog for the loaded measurement
    while True:
        pass


def bench_eval(
    presets: tuple[str, ...] = ("fast", "paper"),
    scenario: str = "south-austin",
    envs: tuple[int, ...] = (1, 8, 32),
    threads: tuple[str, ...] = ("1", "default", "auto"),
    min_seconds: float = 3.0,
    load: int = 0,
) -> list[dict]:
    """Learned-policy aircraft-steps/s per (preset, num_envs, threads), each in a fresh process.
    ``threads``: "1", "default" (torch's, one per core), "auto" (quietsky's rule) or a count.
    ``load`` busy-looping processes run meanwhile (a loaded machine)."""
    for preset in presets:
        if preset not in EVAL_PRESETS:
            raise ValueError(f"unknown preset {preset!r}; expected {', '.join(EVAL_PRESETS)}")
    ctx = mp.get_context("spawn")
    hogs = [ctx.Process(target=_spin, daemon=True) for _ in range(load)]
    for h in hogs:
        h.start()
    out = []
    try:
        for preset in presets:
            for n in envs:
                for t in threads:
                    q = ctx.Queue()
                    p = ctx.Process(
                        target=_eval_worker, args=(preset, scenario, n, str(t), min_seconds, q)
                    )
                    p.start()
                    out.append(q.get())
                    p.join()
    finally:
        for h in hogs:
            h.terminate()
            h.join()
    return out


# -- soak: memory over many episodes --------------------------------------------------------------


def rss_mb() -> float:
    """Current resident set size of this process, MB (Linux; peak RSS elsewhere)."""
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6
    except OSError:  # pragma: no cover - not Linux
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def bench_soak(
    scenario: str = "south-austin",
    simulate_episodes: int = 1000,
    learned_episodes: int = 200,
    learned_policy: str = "pretrained:rho=0.5",
    num_envs: int = 8,
    blocks: int = 10,
    on_block=None,
) -> dict:
    """Run many episodes in this process, in blocks, and sample memory after each block.

    Phase 1: ``simulate_episodes`` of the ``random`` baseline; phase 2: ``learned_episodes``
    of a learned policy (sampled); each phase in ``blocks`` blocks. Each sample: episodes so
    far, RSS (MB) and the number of live Python objects after a garbage collection, so growth
    can be told apart: Python objects that pile up (a leak) or allocator pages that stay
    mapped (not one).
    """
    import gc

    from quietsky.compose import resolve_run, run_episodes

    phases = {}
    start = {"rss_mb": rss_mb(), "objects": len(gc.get_objects())}
    for phase, name, total in (
        ("simulate", "random", simulate_episodes),
        ("learned", learned_policy, learned_episodes),
    ):
        run = resolve_run(name, scenario, threads=1)
        samples, done, k = [], 0, 0
        block = max(1, -(-total // blocks))
        while done < total:
            n = min(block, total - done)
            run_episodes(run.net, run.policy, n, seed=k, num_envs=min(num_envs, n))
            done += n
            k += 1
            gc.collect()
            samples.append({"episodes": done, "rss_mb": rss_mb(), "objects": len(gc.get_objects())})
            if on_block is not None:
                on_block(phase, samples[-1])
        phases[phase] = samples
    return {"start": start, "phases": phases}


def growth_kb_per_episode(samples: list[dict]) -> tuple[float, float]:
    """RSS growth, KB per episode, over the first and the second half of the samples."""
    if len(samples) < 3:
        return float("nan"), float("nan")
    mid = len(samples) // 2

    def slope(a: dict, b: dict) -> float:
        return (b["rss_mb"] - a["rss_mb"]) * 1000.0 / max(1, b["episodes"] - a["episodes"])

    return slope(samples[0], samples[mid]), slope(samples[mid], samples[-1])

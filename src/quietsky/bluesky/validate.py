"""Cross-validation of the built-in simulator against BlueSky (``quietsky validate-sim``).

The same schedule and policy run on both backends (each episode recorded as a trajectory). By
default (``decisions="replay"``) BlueSky flies the commands the policy gave in the built-in run,
aircraft by aircraft and decision step by decision step, so the comparison measures the two
simulators alone; the policy still sees BlueSky's observations, and how many of its decisions
there would have differed is reported (:class:`DecisionStats`). With ``"closed-loop"`` each
backend's run is flown by the policy on its own observations: a learned policy whose greedy
decisions flip on small state differences then diverges (a measure of the policy's
sensitivity, not of the simulators'). The comparison covers per-aircraft flight times,
altitude profiles (RMSE over every aircraft and decision time both backends have airborne),
ground-hold times, LOS events, median zone noise
under both metric protocols and the paper protocol's altitude shares. Tolerances
(:data:`TOLERANCES`, issue 12), per timing:

* default timing (built-in vs BlueSky 1.1.1): median flight time within 0.5 %, altitude RMSE
  within 5 m, clean LOS within 1 and paper LOS equal per episode, median zone noise within
  0.3 dB, paper altitude shares within 0.01;
* paper timing (built-in vs BlueSky's paper mode, the reference's take-off): paper LOS within
  2, paper altitude shares within 0.01 each, paper median noise within 0.05 dB; flight time,
  RMSE and clean LOS as in the default timing (clean LOS within 2).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from quietsky.compose import record_episode
from quietsky.env.vector import EnvConfig
from quietsky.policies.base import CLIMB, DESCEND, HOLD
from quietsky.viz.trajectory import Trajectory

DECISIONS = ("replay", "closed-loop")


@dataclass(frozen=True)
class Tolerances:
    flight_time: float = 0.005  # median relative difference of per-aircraft flight times
    alt_rmse_m: float = 5.0
    clean_los: float = 1.0  # events per episode
    paper_los: float = 0.0
    clean_noise_db: float = 0.3
    paper_noise_db: float = 0.3
    paper_share: float = 0.01  # each layer's paper altitude share


TOLERANCES = {
    "default": Tolerances(),
    "paper": Tolerances(clean_los=2.0, paper_los=2.0, paper_noise_db=0.05),
}


@dataclass
class Row:
    quantity: str
    builtin: str
    bluesky: str
    difference: str
    tolerance: str
    ok: bool | None


def altitude_rmse(a: Trajectory, b: Trajectory) -> float:
    """RMSE (m) of the altitudes of every (decision step, aircraft) both trajectories have
    airborne; nan when they share none."""

    def key(t):
        return {(int(s), int(k)): z for s, k, z, f in zip(t.step, t.ac, t.alt_m, t.airborne) if f}

    ka, kb = key(a), key(b)
    common = ka.keys() & kb.keys()
    if not common:
        return float("nan")
    d = np.array([ka[c] - kb[c] for c in common], dtype=np.float64)
    return float(np.sqrt(np.mean(d * d)))


@dataclass
class DecisionStats:
    """What the replayed run's policy would have done: of the ``compared`` commands replayed to
    aircraft the built-in run also commanded, ``differ`` differ from the policy's own decision on
    the replaying backend's observations; ``unmatched`` active aircraft had no built-in command
    at that step (they hold)."""

    compared: int = 0
    differ: int = 0
    unmatched: int = 0


class _Recorder:
    """A policy wrapper for the first (built-in) run: the command of every active aircraft at
    every decision step, by schedule index (one env)."""

    def __init__(self, policy) -> None:
        self.policy, self.env = policy, None
        self.name = getattr(policy, "name", "policy")
        self.steps: list[dict[int, int]] = []
        self.against = 0  # level changes commanded against a residual vertical speed

    def bind(self, env) -> None:  # planners read the world state: pass it on
        self.env = env
        if hasattr(self.policy, "bind"):
            self.policy.bind(env)

    def _count_against(self, cmd: np.ndarray, idx: np.ndarray) -> None:
        """Count the commands of level aircraft whose direction opposes their vertical speed
        (the residual of a capture: a reversal right after it)."""
        if self.env is None:
            return
        st = self.env.sim.state
        way = np.where(cmd == CLIMB, 1.0, np.where(cmd == DESCEND, -1.0, 0.0))
        self.against += int(((way * st.vs_mps[0, idx] < 0) & ~st.changing[0, idx]).sum())

    def reset(self, envs, seeds) -> None:
        self.policy.reset(envs, seeds)

    @staticmethod
    def _slots(obs) -> tuple[np.ndarray, np.ndarray]:
        """(active slots of env 0, their aircraft's schedule indices)."""
        idx = np.flatnonzero(obs.active[0])
        return idx, obs.aircraft[0, idx]

    def act(self, obs) -> np.ndarray:
        a = np.asarray(self.policy.act(obs))
        idx, ac = self._slots(obs)
        self.steps.append(dict(zip(ac.tolist(), a[0, idx].tolist())))
        self._count_against(a[0, idx], idx)
        return a


class _Replayer(_Recorder):
    """A policy wrapper for the second run: flies the recorded commands (hold where there is
    none) and counts where the wrapped policy, on this run's observations, would differ."""

    def __init__(self, policy, steps: list[dict[int, int]]) -> None:
        super().__init__(policy)
        self.recorded, self.k, self.stats = steps, 0, DecisionStats()

    def act(self, obs) -> np.ndarray:
        own = np.asarray(self.policy.act(obs))  # keeps the policy's own state in step
        rec = self.recorded[self.k] if self.k < len(self.recorded) else {}
        self.k += 1
        out = np.full_like(own, HOLD)
        idx, ac = self._slots(obs)
        for i, k in zip(idx.tolist(), ac.tolist()):
            if k not in rec:
                self.stats.unmatched += 1
                continue
            out[0, i] = rec[k]
            self.stats.compared += 1
            self.stats.differ += int(rec[k] != own[0, i])
        return out


def compare_episode(
    net,
    policy_factory,
    seed: int,
    env_config: EnvConfig | None = None,
    name: str = "",
    decisions: str = "replay",
    backend: str = "bluesky",
) -> dict:
    """Run one episode on the built-in backend and on ``backend``; returns the trajectories and
    episode results, how many level changes the built-in run commanded against a residual
    vertical speed (``against``), and with ``decisions="replay"`` the :class:`DecisionStats`
    of the second run (which flies the first run's commands)."""
    if decisions not in DECISIONS:
        raise ValueError(f"decisions must be one of {', '.join(DECISIONS)}, got {decisions!r}")
    cfg = env_config or EnvConfig()
    first = _Recorder(policy_factory())
    traj_q, res_q = record_episode(net, first, seed, cfg, name)
    second = _Replayer(policy_factory(), first.steps) if decisions == "replay" else None
    traj_b, res_b = record_episode(
        net, second or policy_factory(), seed, replace(cfg, backend=backend), name
    )
    out = {"builtin": (traj_q, res_q), "bluesky": (traj_b, res_b), "against": first.against}
    if second is not None:
        out["decisions"] = second.stats
    return out


def comparison_rows(runs: list[dict], timing: str = "default") -> tuple[list[Row], bool]:
    """Table rows over the episodes of ``runs`` (from :func:`compare_episode`)."""
    tol = TOLERANCES[timing]
    ft_rel, ft_q, ft_b, holds_q, holds_b, hold_d, rmse = [], [], [], [], [], [], []
    layers = [k for k in runs[0]["builtin"][1]["scalars"] if k.startswith("paper_alt_frac_")]
    keys = (
        "clean_los_events",
        "paper_los_events",
        "clean_median_noise_increase_db",
        "paper_median_noise_increase_db",
        *layers,
    )
    per_ep: dict[str, tuple[list[float], list[float]]] = {k: ([], []) for k in keys}
    for run in runs:
        (tq, rq), (tb, rb) = run["builtin"], run["bluesky"]
        fq = np.array(rq["aircraft"]["flight_time_s"], dtype=float)
        fb = np.array(rb["aircraft"]["flight_time_s"], dtype=float)
        ok = np.isfinite(fq) & np.isfinite(fb)
        ft_rel += list(np.abs(fb[ok] - fq[ok]) / fq[ok])
        ft_q += list(fq[ok])
        ft_b += list(fb[ok])
        hq = np.nan_to_num(np.array(rq["aircraft"]["hold_time_s"], dtype=float))
        hb = np.nan_to_num(np.array(rb["aircraft"]["hold_time_s"], dtype=float))
        holds_q.append(hq.sum())
        holds_b.append(hb.sum())
        hold_d.append(float(np.max(np.abs(hq - hb))) if hq.size else 0.0)
        rmse.append(altitude_rmse(tq, tb))
        for k, (a, b) in per_ep.items():
            a.append(rq["scalars"][k])
            b.append(rb["scalars"][k])
    rows: list[Row] = []
    med_rel = float(np.median(ft_rel))
    rows.append(
        Row(
            "median per-aircraft flight time",
            f"{np.median(ft_q):.1f} s",
            f"{np.median(ft_b):.1f} s",
            f"median {100 * med_rel:.2f} %, max {100 * max(ft_rel):.2f} %",
            f"median ≤ {100 * tol.flight_time:g} %",
            med_rel <= tol.flight_time,
        )
    )
    r = float(np.sqrt(np.mean(np.square(rmse))))
    rows.append(
        Row(
            "altitude-profile RMSE",
            "-",
            "-",
            f"{r:.1f} m",
            f"≤ {tol.alt_rmse_m:g} m",
            r <= tol.alt_rmse_m,
        )
    )
    stats = [run["decisions"] for run in runs if "decisions" in run]
    if stats:
        n, d, u = (sum(getattr(x, f) for x in stats) for f in ("compared", "differ", "unmatched"))
        rows.append(
            Row(
                "commands replayed (built-in run's)",
                f"{n}",
                "replayed",
                f"policy on BlueSky's states: {d} differ ({100 * d / max(n, 1):.2f} %); "
                f"{u} unmatched",
                "-",
                None,
            )
        )
    if any("against" in run for run in runs):
        rows.append(
            Row(
                "level changes against a residual vertical speed",
                f"{sum(run.get('against', 0) for run in runs)}",
                "-",
                "reversals right after a capture: "
                + (
                    "BlueSky 1.1.1's 4 s steps leave spec §2.2 there"
                    if timing == "paper"
                    else "BlueSky at 1 s flies them as quietsky does"
                ),
                "-",
                None,
            )
        )
    rows.append(
        Row(
            "ground-hold time (total per episode)",
            f"{np.mean(holds_q):.0f} s",
            f"{np.mean(holds_b):.0f} s",
            f"max per-aircraft |diff| {max(hold_d):.0f} s",
            "-",
            None,
        )
    )
    for key, label, limit in (
        ("clean_los_events", "LOS events, clean", tol.clean_los),
        ("paper_los_events", "LOS events, paper", tol.paper_los),
    ):
        a, b = per_ep[key]
        worst = float(np.max(np.abs(np.subtract(b, a))))
        rows.append(
            Row(
                label,
                f"{np.mean(a):.1f}",
                f"{np.mean(b):.1f}",
                f"{np.mean(np.subtract(b, a)):+.1f} per episode (max |d| {worst:g})",
                "equal" if limit == 0 else f"±{limit:g} per episode",
                worst <= limit,
            )
        )
    for key, label, limit in (
        ("clean_median_noise_increase_db", "median zone noise, clean", tol.clean_noise_db),
        ("paper_median_noise_increase_db", "median zone noise, paper", tol.paper_noise_db),
    ):
        a, b = per_ep[key]
        d = np.subtract(b, a)
        rows.append(
            Row(
                label,
                f"{np.mean(a):.2f} dB",
                f"{np.mean(b):.2f} dB",
                f"{np.mean(d):+.3f} dB (max |d| {np.max(np.abs(d)):.3f})",
                f"≤ {limit:g} dB",
                bool(np.max(np.abs(d)) <= limit),
            )
        )
    for key in layers:
        a, b = per_ep[key]
        d = np.subtract(b, a)
        rows.append(
            Row(
                f"paper altitude share, {key.removeprefix('paper_alt_frac_')}",
                f"{np.mean(a):.3f}",
                f"{np.mean(b):.3f}",
                f"{np.mean(d):+.4f} (max |d| {np.max(np.abs(d)):.4f})",
                f"±{tol.paper_share:g}",
                bool(np.max(np.abs(d)) <= tol.paper_share),
            )
        )
    return rows, all(r.ok is not False for r in rows)


def format_rows(rows: list[Row]) -> str:
    """The comparison rows as an aligned text table (quantity, both values, difference,
    tolerance, ok)."""
    head = ("quantity", "built-in", "BlueSky", "difference", "tolerance", "ok")
    table = [head] + [
        (
            r.quantity,
            r.builtin,
            r.bluesky,
            r.difference,
            r.tolerance,
            "-" if r.ok is None else ("yes" if r.ok else "NO"),
        )
        for r in rows
    ]
    w = [max(len(row[i]) for row in table) for i in range(len(head))]
    out = ["  ".join(c.ljust(w[i]) for i, c in enumerate(row)) for row in table]
    out.insert(1, "  ".join("-" * x for x in w))
    return "\n".join(out)

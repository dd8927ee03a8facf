"""A policy's paper-protocol losses of separation, and how early each risk term saw them.

    python tools/paper_conflicts.py POLICY [--rho R] [--sampled]

For every pair that enters a paper-protocol LOS (3-D distance below d_LOS, the reference's link
filter, remaining routes crossing: ``quietsky.sim.recorder.record_paper_samples``) in episode 0
(one env, the evaluation seed of the sweeps), it prints the step, the two routes, their
altitudes and targets, and for each risk term (straight-line ``risk``, ``route-risk``) how many
seconds before the event, and at what horizontal distance, the term began to count the pair
without a break. A term that counts a conflict only seconds before it leaves a policy no time to
change level (a layer change takes ~20 s on South Austin).
"""

from __future__ import annotations

import argparse

import numpy as np

from quietsky.compose import resolve_run, run_episodes
from quietsky.env.observation import pair_table
from quietsky.env.reward import default_vertical_threshold_m, predicted_conflicts
from quietsky.sim.recorder import paper_los_pairs

TERMS = {"risk": False, "route-risk": True}  # name -> along_routes
EVAL_SEED = 20250117  # the sweeps' first evaluation seed


def env0_paper_los_pairs(sim) -> list[tuple[int, int]]:
    """(slot, slot) pairs of env 0 in paper-protocol LOS now (the recorder's own test over
    every pair of airborne aircraft)."""
    st = sim.state
    idx = np.flatnonzero(st.airborne[0])
    ii, jj = np.triu_indices(idx.size, 1)
    ce = np.zeros(ii.size, dtype=np.int64)
    _, pi, pj = paper_los_pairs(sim, ce, idx[ii], idx[jj], st.zone_iv)
    return [(int(a), int(b)) for a, b in zip(pi, pj)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("policy", help="a checkpoint, pretrained:... or a baseline")
    ap.add_argument("--rho", type=float, default=None, help="the env's rho (conditioned policies)")
    ap.add_argument("--sampled", action="store_true", help="sample actions (default greedy)")
    args = ap.parse_args()
    run = resolve_run(args.policy, greedy=not args.sampled, rho=args.rho, threads=1)
    net = run.net
    thr = default_vertical_threshold_m(net)
    comm = net.scenario.separation.communication_distance_m
    flagged: list[dict[str, set]] = []  # per step: term -> unordered slot pairs it counts
    dist: list[dict] = []  # per step: pair -> horizontal distance
    in_los: set = set()
    events = []

    interval = [4.0]

    def on_step(env, k, info):
        sim = env.sim
        st = sim.state
        interval[0] = sim.config.decision_interval_s
        was_acted = st.acted.copy()
        st.acted[:] = st.airborne  # every airborne aircraft is asked (the terms' ownship rule)
        pairs = pair_table(sim, comm)
        now = {}
        for name, along in TERMS.items():
            fi, fj = predicted_conflicts(sim, pairs, thr, along_routes=along)
            A = st.airborne.shape[1]
            now[name] = {
                (min(a, b), max(a, b)) for a, b, e in zip(fi % A, fj % A, fi // A) if e == 0
            }
        st.acted[:] = was_acted
        flagged.append(now)
        dist.append({})
        current = set(env0_paper_los_pairs(sim))
        for a, b in current - in_los:
            events.append((k, a, b, int(st.route[0, a]), int(st.route[0, b]),
                           st.alt_m[0, a], st.target_alt_m[0, a],
                           st.alt_m[0, b], st.target_alt_m[0, b]))  # fmt: skip
        in_los.clear()
        in_los.update(current)
        for p in {p for s in now.values() for p in s}:
            dist[-1][p] = float(np.hypot(st.x_m[0, p[0]] - st.x_m[0, p[1]],
                                         st.y_m[0, p[0]] - st.y_m[0, p[1]]))  # fmt: skip

    (rec,) = run_episodes(net, run.policy, 1, EVAL_SEED, 1, run.env_config, on_step=on_step)
    dt = interval[0]
    print(
        f"{run.label} at rho {run.env_config.rho:g}: {rec.scalars['paper_los_events']} paper "
        f"and {rec.scalars['clean_los_events']} clean LOS events in episode 0; "
        f"{len(events)} pairs entered a paper LOS"
    )
    print("step  routes   altitude -> target (m)        " + "  ".join(
        f"{t:>22}" for t in TERMS))  # fmt: skip
    for k, a, b, ra, rb, za, ta, zb, tb in events:
        cells = []
        for name in TERMS:
            j = k
            while j > 0 and (min(a, b), max(a, b)) in flagged[j][name]:
                j -= 1
            first = j + 1
            if first > k:
                cells.append(f"{'not counted':>22}")
            else:
                d = dist[first].get((min(a, b), max(a, b)), float("nan"))
                cells.append(f"{(k - first) * dt:5.0f} s before, {d:5.0f} m")
        print(
            f"{k:4d}  {ra:>3}/{rb:<3}  {za:4.0f}->{ta:4.0f} / {zb:4.0f}->{tb:4.0f}     "
            + "  ".join(cells)
        )


if __name__ == "__main__":
    main()

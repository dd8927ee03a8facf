"""Whole South Austin episodes against slow loop-over-aircraft references (issue 2 acceptance 4).

The reference runs with the paper timing (one substep per decision step), records every aircraft
before and after each step, and recomputes from scratch, looping over aircraft, what the
simulator accumulates with its neighbour list and vectorised filters.
"""

import copy
from dataclasses import fields

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from quietsky import metrics as M
from quietsky.sim.core import SimConfig, Simulator
from quietsky.sim.separation import los_in_interval
from quietsky.sim.state import SCHEDULE_FIELDS
from tests.sim.test_separation import slow_paths_intersect, slow_remaining_path

D = 150.0


def actions_for(sim, salt=0):
    """Per-aircraft pseudo-random commands (a function of aircraft id and time, not of slot)."""
    st = sim.state
    h = (st.ac * 7919 + (st.t_s[:, None] // 4).astype(np.int64) * 104729 + salt) % 1009
    return np.where(h < 700, 1, np.where(h < 900, 2, 0)).astype(np.int64)


def positions(st, slots):
    return np.stack([st.x_m[0, slots], st.y_m[0, slots], st.alt_m[0, slots]], axis=1)


@pytest.fixture(scope="module")
def reference_run(sa_net):
    net = sa_net
    sim = Simulator(net, 1, SimConfig.paper())
    st = sim.state
    prev_in: dict[tuple[int, int], bool] = {}
    paper_prev: dict[int, bool] = {}
    ref = {
        "events": 0,
        "seconds": 0.0,
        "dmin": np.inf,
        "paper_events": 0,
        "zone_sum": np.zeros(net.num_zones),
        "zone_cnt": np.zeros(net.num_zones, int),
    }
    while not st.finished[0]:
        slots = np.flatnonzero(st.airborne[0])
        ids = st.ac[0, slots].copy()
        p0 = positions(st, slots)
        sim.step(actions_for(sim))
        p1 = positions(st, slots)
        flags = {int(i): False for i in ids}
        for a in range(len(slots)):
            if a + 1 < len(slots):
                b = np.arange(a + 1, len(slots))
                r0 = tuple((p0[a] - p0[b]).T)
                r1 = tuple((p1[a] - p1[b]).T)
                d_min, t_los = los_in_interval(r0, r1, 4.0, D)
                end = np.linalg.norm(p1[a] - p1[b], axis=1)
                for k, bb in enumerate(b):
                    key = (int(ids[a]), int(ids[bb]))
                    if d_min[k] < D and not prev_in.get(key, False):
                        ref["events"] += 1
                    prev_in[key] = bool(end[k] < D)
                    ref["seconds"] += t_los[k]
                    ref["dmin"] = min(ref["dmin"], d_min[k])
                    if end[k] < D:
                        sa_, sb_ = slots[a], slots[bb]
                        la = net.zb_link_paper[st.zone_iv[0, sa_]]
                        lb = net.zb_link_paper[st.zone_iv[0, sb_]]
                        if la >= 0 and lb >= 0 and (la == lb or net.link_reverse[la] == lb):
                            continue
                        pa = slow_remaining_path(
                            net, st.route[0, sa_], st.leg[0, sa_], st.x_m[0, sa_], st.y_m[0, sa_]
                        )
                        pb = slow_remaining_path(
                            net, st.route[0, sb_], st.leg[0, sb_], st.x_m[0, sb_], st.y_m[0, sb_]
                        )
                        if slow_paths_intersect(pa, pb):
                            flags[int(ids[a])] = flags[int(ids[bb])] = True
        for i, f in flags.items():
            if f and not paper_prev.get(i, False):
                ref["paper_events"] += 1
            paper_prev[i] = f
        total = np.zeros(net.num_zones)
        for s in slots:
            z_ft = st.alt_m[0, s] * 3.28084
            lvl = (
                88.09 + 3.21 * np.log10(z_ft) - 2.62 * np.log10(z_ft) ** 2
                if z_ft > 999.999
                else 0.0
            )
            iv = st.zone_iv[0, s]
            if net.zb_vport[iv] >= 0:
                total[net.zb_vport[iv]] += 10 ** (lvl / 10)
            if net.zb_link_paper[iv] >= 0:
                total[net.num_vertiports + net.zb_link_paper[iv]] += 10 ** (lvl / 10)
        with np.errstate(divide="ignore"):
            inc = np.maximum(10 * np.log10(total) - net.zone_ambient_db, 0.0)
        ref["zone_sum"] += inc
        ref["zone_cnt"] += inc > 0
    return sim, ref


def test_clean_los_equals_loop_reference(reference_run):
    sim, ref = reference_run
    r = sim.episode_result(0)["scalars"]
    assert ref["events"] > 20  # the random commands make plenty of encounters
    assert r["clean_los_events"] == ref["events"]
    assert r["clean_los_seconds"] == pytest.approx(ref["seconds"], rel=1e-9)
    assert r["clean_min_separation_m"] == pytest.approx(ref["dmin"], rel=1e-9)


def test_paper_los_equals_loop_reference(reference_run):
    sim, ref = reference_run
    assert ref["paper_events"] > 0
    assert sim.episode_result(0)["scalars"]["paper_los_events"] == ref["paper_events"]


def test_paper_zone_noise_equals_loop_reference(reference_run):
    sim, ref = reference_run
    assert np.allclose(sim.metrics.paper_zone_sum[0], ref["zone_sum"], rtol=1e-9, atol=1e-9)
    assert np.array_equal(sim.metrics.paper_zone_count[0], ref["zone_cnt"])


# -- slot permutation and inactive slots ---------------------------------------------------------


def clone(sim):
    other = copy.copy(sim)
    other.state = sim.state.copy()
    other.metrics = M.copy_metrics(sim.metrics)
    return other


def permute_slots(sim, perm):
    """New slot b holds what old slot perm[b] held."""
    st, ms = sim.state, sim.metrics
    A = st.max_aircraft
    for f in fields(st):
        v = getattr(st, f.name)
        if f.name in SCHEDULE_FIELDS:  # per scheduled aircraft, not per slot
            continue
        if isinstance(v, np.ndarray) and v.shape[:2] == (sim.num_envs, A) and v.ndim == 2:
            setattr(st, f.name, v[:, perm].copy())
    inv = np.argsort(perm)
    i, j = inv[st.cand_i], inv[st.cand_j]
    st.cand_i, st.cand_j = np.minimum(i, j), np.maximum(i, j)
    st.cand_dz_m = np.where(i > j, -st.cand_dz_m, st.cand_dz_m)
    st.cand_fi = st.cand_e * A + st.cand_i
    st.cand_fj = st.cand_e * A + st.cand_j
    for name in ("visit_zone", "visit_energy", "visit_dur_s", "paper_flag"):
        setattr(ms, name, getattr(ms, name)[:, perm].copy())


def finish(sim):
    while not sim.state.finished.all():
        sim.step(actions_for(sim, salt=1))
    return [sim.episode_result(e)["scalars"] for e in range(sim.num_envs)]


@pytest.fixture(scope="module")
def mid_episode(sa_net):
    sim = Simulator(sa_net, 2)
    for _ in range(150):
        sim.step(actions_for(sim, salt=1))
    assert sim.state.airborne.sum() > 20
    return sim


#: each example flies the rest of two South Austin episodes (~1 s): few of them
FEW = settings(max_examples=2, deadline=None)


@FEW
@given(seed=st.integers(0, 2**32 - 1))
@example(seed=12345)  # the original case (the rng fixture's seed)
def test_results_invariant_to_slot_permutation(mid_episode, seed):
    rng = np.random.default_rng(seed)
    a = finish(clone(mid_episode))
    b_sim = clone(mid_episode)
    permute_slots(b_sim, rng.permutation(b_sim.max_aircraft))
    b = finish(b_sim)
    for ra, rb in zip(a, b):
        assert ra.keys() == rb.keys()
        for k in ra:
            if isinstance(ra[k], (bool, int)):
                assert ra[k] == rb[k], k
            else:
                assert rb[k] == pytest.approx(ra[k], rel=1e-9, abs=1e-9), k


@FEW
@given(seed=st.integers(0, 2**32 - 1))
@example(seed=12345)  # the original case (the rng fixture's seed)
def test_inactive_slots_change_nothing(mid_episode, seed):
    rng = np.random.default_rng(seed)
    a = finish(clone(mid_episode))
    b_sim = clone(mid_episode)
    st, ms = b_sim.state, b_sim.metrics
    free = ~st.used
    assert free.any()
    for name in (
        "x_m",
        "y_m",
        "alt_m",
        "s_m",
        "vs_mps",
        "gs_mps",
        "target_alt_m",
        "t_spawn_s",
        "t_takeoff_s",
    ):
        v = getattr(st, name)
        v[free] = rng.uniform(-5e3, 5e3, v.shape)[free]
    st.route[free] = rng.integers(0, b_sim.net.num_routes, st.route.shape)[free]
    st.layer[free] = rng.integers(0, 5, st.layer.shape)[free]
    st.last_action[free] = rng.integers(0, 3, st.layer.shape)[free]
    ms.visit_zone[free] = rng.integers(0, b_sim.net.num_zones, st.route.shape)[free]
    ms.visit_energy[free] = rng.uniform(0, 1e9, st.route.shape)[free]
    b = finish(b_sim)
    assert a == b

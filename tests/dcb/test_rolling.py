"""Rolling DCB: re-plans from the env's own traffic (quietsky.dcb.rolling and the simulator)."""

import numpy as np
import pytest

from quietsky.dcb import check_plan, node_headways, node_passages
from quietsky.dcb.rolling import csr_rows, predicted_passages, replan
from quietsky.sim.core import SimConfig, Simulator
from tests.dcb.test_dcb import csr
from tests.sim.test_sim import episode, same


def test_csr_rows_picks_rows_in_the_given_order():
    ptr = np.array([0, 2, 3, 6])
    sub, idx = csr_rows(ptr, np.array([2, 0]))
    assert sub.tolist() == [0, 3, 5] and idx.tolist() == [3, 4, 5, 0, 1]


def test_predicted_passages_from_progress():
    ptr, node, off = csr([[(0, 0.0), (1, 100.0), (2, 200.0)], [(3, 0.0), (1, 50.0)]])
    # at 1,000 s flight 0 is 1,500 m along (at 10 m/s: 150 s of its plan behind it, so its
    # passages fall at 850, 950, 1,050 s) and flight 1 waits on the ground (1,000, 1,050 s)
    flights, progress = np.array([0, 1]), np.array([1500.0, 0.0])
    n, t = predicted_passages(ptr, node, off, flights, progress, 1000.0, 10.0, 0.0)
    assert n.tolist() == [0, 1, 2, 3, 1]
    np.testing.assert_allclose(t, [850.0, 950.0, 1050.0, 1000.0, 1050.0])
    n, t = predicted_passages(ptr, node, off, flights, progress, 1000.0, 10.0, 900.0)
    assert n.tolist() == [1, 2, 3, 1]  # the passage at 850 s is older than 900 s
    np.testing.assert_allclose(t, [950.0, 1050.0, 1000.0, 1050.0])


def test_replan_keeps_off_fixed_passages_and_never_leaves_before_now(rng):
    for _ in range(40):
        n = int(rng.integers(2, 30))
        sched = rng.uniform(0, 600, n)
        passages = [
            list(zip(rng.choice(4, 2, replace=False).tolist(), [0.0, float(rng.uniform(10, 90))]))
            for _ in range(n)
        ]
        ptr, node, off = csr(passages)
        pending = np.sort(rng.choice(n, int(rng.integers(1, n + 1)), replace=False))
        h = rng.uniform(2, 30, 4)
        fn, ft = rng.integers(0, 4, 10), rng.uniform(200, 500, 10)
        now = 300.0
        d = replan(sched, pending, ptr, node, off, h, now, 4.0, fn, ft)
        assert (sched[pending] + d >= now - 1e-9).all() and (d >= 0).all()
        sub, idx = csr_rows(ptr, pending)
        assert check_plan(sched[pending], d, sub, node[idx], off[idx], h, fn, ft) == []


def test_a_replan_interval_longer_than_the_episode_is_the_static_plan(sa_net):
    _, static = episode(sa_net, 1, SimConfig(dcb_headway_s=10.0))
    _, late = episode(sa_net, 1, SimConfig(dcb_headway_s=10.0, dcb_replan_s=20_000.0))
    assert same(static, late)


@pytest.fixture(scope="module")
def rolling_runs(sa_net):
    cfg = SimConfig(dcb_headway_s=10.0, dcb_replan_s=60.0)
    runs = [episode(sa_net, 1, cfg, policy=p) for p in (2, 1)]  # always climb, hold lowest

    class Recording(Simulator):  # every re-plan's inputs and result, per env
        log: list = []

        def _replan_dcb(self, e):
            st = self.state
            k = int(st.next_dep[e])
            super()._replan_dcb(e)
            self.log.append((e, float(st.t_s[e]), st.dep_order[e, k:].copy(),
                             st.dcb_delay_s[e].copy()))  # fmt: skip

    sim = Recording(sa_net, 2, cfg)
    acts = np.stack([np.full(sim.max_aircraft, 2), np.full(sim.max_aircraft, 1)])
    while not sim.state.finished.all():
        sim.step(acts)
    return runs, sim, [sim.episode_result(e) for e in range(2)]


def test_rolling_replans_each_env_from_its_own_traffic(rolling_runs):
    (single, two_env, two_res) = rolling_runs
    for e in range(2):  # env e of a two-env run = a one-env run of its policy
        sim1, (res1,) = single[e]
        assert same(res1, two_res[e])
        assert np.array_equal(sim1.state.dcb_delay_s[0], two_env.state.dcb_delay_s[e])
    # the envs' traffic differs (climbing aircraft fly faster), so do their plans
    assert not np.array_equal(two_env.state.dcb_delay_s[0], two_env.state.dcb_delay_s[1])


def test_rolling_schedule_invariants(rolling_runs, sa_net):
    _, sim, res = rolling_runs
    st = sim.state
    times = [t for _, t, _, _ in sim.log]
    assert len(sim.log) >= 2 * 30 and all(t % 60.0 == 0 for t in times)
    for e in range(2):
        assert (np.diff(st.dep_sorted_s[e]) >= 0).all()
        np.testing.assert_array_equal(st.dep_time_s[e][st.dep_order[e]], st.dep_sorted_s[e])
        d = st.dcb_delay_s[e]
        assert (d >= 0).all() and np.allclose(d / 4.0, np.round(d / 4.0))
        np.testing.assert_allclose(st.dep_time_s[e], sa_net.ac_dep_time_s + d)
        assert res[e]["scalars"]["aircraft_done"] == sa_net.num_aircraft
        assert res[e]["scalars"]["dcb_delay_total_s"] == d.sum()
    # a re-plan never moves a flight's creation before the re-plan
    for _, t, pending, delay in sim.log:
        assert (sa_net.ac_dep_time_s[pending] + delay[pending] >= t - 1e-9).all()


def test_rolling_is_deterministic(sa_net, rolling_runs):
    (single, _, _) = rolling_runs
    _, again = episode(sa_net, 1, SimConfig(dcb_headway_s=10.0, dcb_replan_s=60.0), policy=2)
    assert same(single[0][1], again)


def test_rolling_checkpoint_restores_the_schedule_and_old_checkpoints_keep_the_static_one():
    from quietsky.env.vector import EnvConfig, VectorEnv
    from quietsky.sim.state import LATER_STATE_FIELDS

    cfg = EnvConfig(dcb_headway_s=10.0, dcb_replan_s=60.0)
    env = VectorEnv(cfg, 1)
    env.reset(seed=0)
    climb = np.full((1, env.max_aircraft), 2)
    for _ in range(200):
        env.step(climb)
    saved = env.get_state()
    other = VectorEnv(cfg, 1)
    other.reset(seed=0)
    other.set_state(saved)
    for k in LATER_STATE_FIELDS:
        assert np.array_equal(getattr(other.sim.state, k), getattr(env.sim.state, k))
    old = {k: v for k, v in saved.items() if k.removeprefix("state.") not in LATER_STATE_FIELDS}
    fresh = VectorEnv(cfg, 1)
    fresh.reset(seed=0)
    fresh.set_state(old)  # a checkpoint from before the per-env schedule
    assert np.array_equal(fresh.sim.state.dep_time_s, np.atleast_2d(fresh.sim.dep_time_s))


def test_node_headways_are_used_by_rolling_replans(sa_net):
    cfg = SimConfig(dcb_headway_s=6.0, dcb_nodes=(("vertiports", 12.0),), dcb_replan_s=120.0)
    sim, (res,) = episode(sa_net, 1, cfg)
    assert (sim.dcb_node_h == node_headways(sa_net, 6.0, cfg.dcb_nodes)).all()
    assert res["scalars"]["dcb_delayed_flights"] > 0
    assert node_passages(sa_net)[0][-1] > 0

import numpy as np
import pytest

from quietsky.cli import main
from quietsky.dcb import check_plan, delay_metrics, ground_delays, node_passages
from quietsky.dcb.rbs import ration_by_schedule
from quietsky.sim.core import SimConfig
from tests.test_sim import episode, same


def csr(passages):
    """[(node, offset), ...] per flight -> ptr, node, offset."""
    ptr = np.cumsum([0] + [len(p) for p in passages])
    node = np.array([n for p in passages for n, _ in p], dtype=np.int64)
    off = np.array([o for p in passages for _, o in p], dtype=np.float64)
    return ptr, node, off


def test_three_flights_at_one_node_are_spaced_by_the_headway():
    sched = np.zeros(3)
    ptr, node, off = csr([[(0, 0.0)], [(0, 0.0)], [(0, 0.0)]])
    np.testing.assert_allclose(ration_by_schedule(sched, ptr, node, off, 10.0), [0, 10, 20])
    # on a 4 s grid the same plan rounds up: 12 s then 24 s (12 + 10 needs 22 -> 24)
    np.testing.assert_allclose(ration_by_schedule(sched, ptr, node, off, 10.0, 4.0), [0, 12, 24])
    assert not ration_by_schedule(sched, ptr, node, off, 0.0).any()


def test_first_scheduled_first_served():
    # flight 1 is scheduled first: it keeps its slot, flight 0 waits
    sched = np.array([5.0, 0.0])
    ptr, node, off = csr([[(3, 0.0)], [(3, 0.0)]])
    np.testing.assert_allclose(ration_by_schedule(sched, ptr, node, off, 30.0), [25.0, 0.0])


@pytest.mark.parametrize("quantum", [0.0, 4.0])
def test_random_plans_are_feasible_and_minimal(rng, quantum):
    for _ in range(100):
        n = int(rng.integers(2, 40))
        sched = np.round(rng.uniform(0, 600, n), 1)
        passages = []
        for _ in range(n):
            nodes = rng.choice(6, size=int(rng.integers(1, 4)), replace=False)
            offs = np.sort(rng.uniform(0, 400, nodes.size))
            offs[0] = 0.0
            passages.append(list(zip(nodes.tolist(), offs.tolist())))
        ptr, node, off = csr(passages)
        h = float(rng.uniform(5, 60))
        d = ration_by_schedule(sched, ptr, node, off, h, quantum)
        assert check_plan(sched, d, ptr, node, off, h) == []
        if quantum:
            assert np.allclose(d / quantum, np.round(d / quantum))
        # minimal: one step less delay for any delayed flight conflicts with a flight served
        # before it (first come, first served)
        order = np.argsort(sched, kind="stable")
        rank = np.empty(n, dtype=np.int64)
        rank[order] = np.arange(n)
        for f in np.flatnonzero(d > 0):
            less = d.copy()
            less[f] = max(0.0, d[f] - (quantum or 1e-3))
            earlier = [g for g in range(n) if rank[g] < rank[f]] + [f]
            sub = [passages[g] for g in earlier]
            p2, n2, o2 = csr(sub)
            assert check_plan(sched[earlier], less[earlier], p2, n2, o2, h), (f, d[f])


def test_check_plan_finds_a_conflict():
    ptr, node, off = csr([[(0, 0.0)], [(0, 3.0)]])
    assert check_plan(np.zeros(2), np.zeros(2), ptr, node, off, 10.0)
    assert check_plan(np.zeros(2), np.array([0.0, 7.0]), ptr, node, off, 10.0) == []


def test_node_passages_run_from_origin_to_destination(south_austin, sa_net):
    ptr, node, off = node_passages(sa_net)
    vid = {v.id: k for k, v in enumerate(south_austin.vertiports)}
    for f in range(sa_net.num_aircraft):
        route = south_austin.routes[sa_net.ac_route[f]]
        visits = [vid[v] for v in south_austin.route_vertiports(route)]
        mine = node[ptr[f] : ptr[f + 1]].tolist()
        assert mine[0] == visits[0] and mine[-1] == visits[-1]
        assert set(visits) <= set(mine)
        assert off[ptr[f]] == 0.0 and (np.diff(off[ptr[f] : ptr[f + 1]]) > 0).all()


def test_sim_with_dcb_off_is_unchanged_and_on_delays_departures(sa_net):
    _, base = episode(sa_net, 1, SimConfig())
    _, off = episode(sa_net, 1, SimConfig(dcb_headway_s=0.0))
    assert same(base, off)
    cfg = SimConfig(dcb_headway_s=15.0)
    sim, (res,) = episode(sa_net, 1, cfg)
    delay = ground_delays(sa_net, 15.0, cfg.decision_interval_s)
    np.testing.assert_allclose(sim.dep_time_s, sa_net.ac_dep_time_s + delay)
    assert res["scalars"] == {**res["scalars"], **delay_metrics(delay)}
    assert res["scalars"]["dcb_delayed_flights"] > 0
    assert res["scalars"]["aircraft_done"] == sa_net.num_aircraft
    assert res["scalars"]["ground_holds"] <= base[0]["scalars"]["ground_holds"] + 5
    # the delayed schedule is still created in order of its times
    assert (np.diff(sim.dep_sorted_s) >= 0).all()


def test_simulate_dcb_flag(capsys):
    assert main(["simulate", "--episodes", "1", "--num-envs", "1", "--quiet", "--dcb", "10"]) == 0
    out = capsys.readouterr().out
    assert "DCB headway 10 s" in out and "DCB ground delay: total, s" in out


def test_bad_dcb_flag_exits_2(capsys):
    with pytest.raises(SystemExit) as e:
        main(["simulate", "--dcb", "-3"])
    assert e.value.code == 2
    assert "--dcb" in capsys.readouterr().err

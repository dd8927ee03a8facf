import math
from bisect import bisect_right, insort

import numpy as np
import pytest

from quietsky.dcb import check_plan, delay_metrics, ground_delays, node_passages
from quietsky.dcb.nodes import network_nodes, route_nodes
from quietsky.dcb.rbs import ration_by_schedule
from quietsky.network import build_network
from quietsky.scenario import load_scenario
from quietsky.sim.core import SimConfig
from tests.sim.test_sim import episode, same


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


def _stepping_reference(sched_s, ptr, node, offset_s, headway_s, quantum_s=0.0):
    """The first ration-by-schedule of quietsky: step past one conflicting passage at a time
    (sorted lists per node). The busy-block version must give the same delays."""
    eps, h = 1e-9, float(headway_s)
    delay = np.zeros(len(sched_s))
    taken = {}
    for f in np.argsort(sched_s, kind="stable"):
        mine = list(zip(node[ptr[f] : ptr[f + 1]].tolist(), offset_s[ptr[f] : ptr[f + 1]]))
        d, moved = 0.0, True
        while moved:
            moved = False
            for v, o in mine:
                lst = taken.get(v, [])
                base = sched_s[f] + o
                i = bisect_right(lst, base + d - h + eps)
                while i < len(lst) and lst[i] < base + d + h - eps:
                    d = lst[i] + h - base
                    if quantum_s > 0:
                        d = math.ceil(d / quantum_s - 1e-9) * quantum_s
                    moved = True
                    i = bisect_right(lst, base + d - h + eps, i)
        delay[f] = d
        for v, o in mine:
            insort(taken.setdefault(v, []), sched_s[f] + d + o)
    return delay


@pytest.mark.parametrize("quantum", [0.0, 4.0])
def test_busy_blocks_give_the_stepping_searchs_delays(rng, quantum):
    for k in range(60):
        n = int(rng.integers(2, 300))
        grid = k % 2 == 0  # integer times: passages exactly one or two headways apart
        sched = rng.integers(0, 200, n).astype(float) if grid else rng.uniform(0, 300, n)
        passages = []
        for _ in range(n):
            nodes = rng.choice(5, size=int(rng.integers(1, 4)), replace=False)
            offs = np.sort(
                rng.integers(0, 100, nodes.size) if grid else rng.uniform(0, 200, nodes.size)
            )
            passages.append(list(zip(nodes.tolist(), offs.astype(float).tolist())))
        ptr, node, off = csr(passages)
        h = 10.0 if grid else float(rng.uniform(5, 60))
        got = ration_by_schedule(sched, ptr, node, off, h, quantum)
        want = _stepping_reference(sched, ptr, node, off, h, quantum)
        assert np.array_equal(got, want), k


def _dense_route_nodes(net, chunk=512):
    """The first route-node search of quietsky: every route leg against every node, densely.
    The per-segment search must give the same nodes and distances."""
    legs = net.route_legs_xy_m  # [R, K, 2, 2], NaN padded
    R, K = legs.shape[:2]
    c, radius = network_nodes(net)  # [M, 2], [M]
    s0 = np.full((R, K), np.nan)
    k = np.arange(K)
    valid = k[None, :] < net.route_n_legs[:, None]
    g = np.where(valid, net.route_leg_first[:, None] + k[None, :], 0)
    s0[valid] = net.leg_s0_m[g[valid]]
    nodes, dists = [], []
    for lo in range(0, R, chunk):
        a = legs[lo : lo + chunk, :, 0][:, :, None]  # [r, K, 1, 2]
        b = legs[lo : lo + chunk, :, 1][:, :, None]
        ab = b - a
        len2 = (ab**2).sum(-1)
        with np.errstate(invalid="ignore", divide="ignore"):
            t = np.clip(((c[None, None] - a) * ab).sum(-1) / len2, 0.0, 1.0)
        t = np.where(len2 > 0, t, 0.0)
        p = a + t[..., None] * ab
        d = np.hypot(*(p - c[None, None]).transpose(3, 0, 1, 2))  # [r, K, V]
        d = np.where(np.isnan(d), np.inf, d)
        best = np.argmin(d, axis=1)  # [r, V] closest leg
        dmin = np.take_along_axis(d, best[:, None], axis=1)[:, 0]
        tb = np.take_along_axis(t, best[:, None], axis=1)[:, 0]
        s = np.take_along_axis(s0[lo : lo + chunk], best, axis=1) + tb * np.sqrt(
            np.take_along_axis(len2, best[:, None], axis=1)[:, 0]
        )
        for i in range(dmin.shape[0]):
            v = np.flatnonzero(dmin[i] < radius)
            order = np.argsort(s[i, v], kind="stable")
            nodes.append(v[order])
            dists.append(s[i, v][order])
    return nodes, dists


@pytest.mark.parametrize("name", ["south-austin", "lakeside", "generated"])
def test_route_nodes_per_segment_equal_the_dense_search(name, tmp_path):
    if name == "generated":
        from quietsky.experiments.scaling import generated_scenario

        name = str(generated_scenario(25, 2.0, 3, tmp_path))
    net = build_network(load_scenario(name))
    got, want = route_nodes(net), _dense_route_nodes(net)
    assert len(got[0]) == len(want[0]) == len(net.route_n_legs)
    for a, b in zip(got[0], want[0]):
        assert np.array_equal(a, b)
    for a, b in zip(got[1], want[1]):
        assert np.array_equal(a, b)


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


def test_simulate_dcb_flag(run_cli):
    code, out, _ = run_cli(
        "simulate", "--episodes", "1", "--num-envs", "1", "--quiet", "--dcb", "10"
    )
    assert code == 0
    assert "DCB headway 10 s" in out and "DCB ground delay: total, s" in out


def test_bad_dcb_flag_exits_2(run_cli):
    code, _, err = run_cli("simulate", "--dcb", "-3")
    assert code == 2
    assert "--dcb" in err


@pytest.mark.parametrize("quantum", [0.0, 4.0])
def test_per_node_headways_fixed_passages_and_earliest_times(rng, quantum):
    """Random instances with a headway per node (some 0), fixed passages and an earliest
    time: feasible (the checker), never before the earliest time, and minimal."""
    for _ in range(60):
        n, n_nodes = int(rng.integers(2, 30)), 5
        sched = np.round(rng.uniform(0, 400, n), 1)
        passages = []
        for _ in range(n):
            nodes = rng.choice(n_nodes, size=int(rng.integers(1, 4)), replace=False)
            passages.append(list(zip(nodes.tolist(), np.sort(rng.uniform(0, 200, nodes.size)))))
        ptr, node, off = csr(passages)
        h = rng.uniform(0, 40, n_nodes)
        h[0] = 0.0  # node 0 has no limit
        fn, ft = rng.integers(0, n_nodes, 8), rng.uniform(0, 500, 8)
        early = float(rng.uniform(0, 300))
        kw = dict(earliest_s=np.full(n, early), fixed_node=fn, fixed_t=ft)
        d = ration_by_schedule(sched, ptr, node, off, h, quantum, **kw)
        assert check_plan(sched, d, ptr, node, off, h, fn, ft) == []
        assert (sched + d >= early - 1e-9).all()
        order = np.argsort(sched, kind="stable")
        rank = np.empty(n, dtype=np.int64)
        rank[order] = np.arange(n)
        step = quantum or 1e-3
        for f in np.flatnonzero(sched + d - step >= early - 1e-9):
            if d[f] < step:
                continue
            less = d.copy()
            less[f] = d[f] - step
            earlier = [g for g in range(n) if rank[g] < rank[f]] + [f]
            p2, n2, o2 = csr([passages[g] for g in earlier])
            assert check_plan(sched[earlier], less[earlier], p2, n2, o2, h, fn, ft), (f, d[f])


def test_a_node_without_a_limit_delays_nobody():
    ptr, node, off = csr([[(0, 0.0), (1, 5.0)], [(0, 0.0), (1, 5.0)]])
    d = ration_by_schedule(np.zeros(2), ptr, node, off, np.array([0.0, 30.0]))
    np.testing.assert_allclose(d, [0.0, 30.0])
    d = ration_by_schedule(np.zeros(2), ptr, node, off, np.array([30.0, 0.0]))
    np.testing.assert_allclose(d, [0.0, 30.0])
    assert not ration_by_schedule(np.zeros(2), ptr, node, off, np.zeros(2)).any()


def test_check_plan_sees_fixed_passages():
    ptr, node, off = csr([[(0, 0.0)]])
    assert check_plan(np.zeros(1), np.zeros(1), ptr, node, off, 10.0, [0], [4.0])
    assert check_plan(np.zeros(1), np.array([14.0]), ptr, node, off, 10.0, [0], [4.0]) == []
    # two fixed passages too close are nobody's fault
    assert check_plan(np.zeros(1), np.array([30.0]), ptr, node, off, 10.0, [0, 0], [0, 1]) == []


def test_node_headways_groups_then_vertiports(crossing_scenario):
    from quietsky.dcb import node_headways
    from quietsky.errors import ConfigError

    net = build_network(load_scenario(str(crossing_scenario)))
    V = net.num_vertiports
    M = network_nodes(net)[1].size
    assert M == V + 1  # the two routes cross outside the vertiports
    h = node_headways(net, 10.0)
    assert h.shape == (M,) and (h == 10.0).all()
    ids = [v.id for v in net.scenario.vertiports]
    h = node_headways(net, 10.0, [(ids[2], 30.0), ("vertiports", 5.0), ("crossings", 0.0)])
    assert h[2] == 30.0 and (np.delete(h[:V], 2) == 5.0).all() and (h[V:] == 0.0).all()
    with pytest.raises(ConfigError, match="'nowhere' is neither a group"):
        node_headways(net, 10.0, [("nowhere", 3.0)])


def test_sim_with_node_headways_keeps_each_nodes_headway(sa_net):
    from quietsky.dcb import node_headways

    ids = [v.id for v in sa_net.scenario.vertiports]
    nodes = (("vertiports", 4.0), (ids[0], 40.0))
    cfg = SimConfig(dcb_headway_s=8.0, dcb_nodes=nodes)
    sim, (res,) = episode(sa_net, 1, cfg)
    h = node_headways(sa_net, 8.0, nodes)
    ptr, node, off = node_passages(sa_net)
    delay = sim.state.dcb_delay_s[0]
    assert check_plan(sa_net.ac_dep_time_s, delay, ptr, node, off, h) == []
    assert check_plan(sa_net.ac_dep_time_s, delay, ptr, node, off, 40.0)  # not everywhere
    assert res["scalars"]["dcb_delay_total_s"] == delay.sum() > 0


def test_dcb_node_flag_and_its_errors(run_cli):
    argv = ["simulate", "--episodes", "1", "--num-envs", "1", "--quiet"]
    r = run_cli(*argv, "--dcb", "6", "--dcb-node", "DT=20", "--dcb-node", "crossings=0")
    assert r.returncode == 0
    assert "DCB headway 6 s, DT 20 s, crossings 0 s" in r.stdout
    r = run_cli(*argv, "--dcb-node", "DT")
    assert r.returncode == 2 and "NAME=SECONDS" in r.stderr
    r = run_cli(*argv, "--dcb-node", "Nowhere=5")
    assert r.returncode == 2
    assert "'Nowhere' is neither a group" in r.stderr
    r = run_cli(*argv, "--dcb-replan", "60")
    assert r.returncode == 2
    assert "dcb_replan_s needs a DCB headway" in r.stderr

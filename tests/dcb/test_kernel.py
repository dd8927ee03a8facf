"""The compiled ration-by-schedule against the Python reference: the same delays, bit for bit."""

import numpy as np
import pytest

from quietsky.dcb.rbs import ration_by_schedule
from tests.dcb.test_dcb import csr

pytest.importorskip("numba")


def random_instance(rng, k):
    n = int(rng.integers(1, 400))
    grid = k % 2 == 0  # integer times: passages exactly one or two headways apart
    sched = rng.integers(0, 300, n).astype(float) if grid else rng.uniform(0, 600, n)
    n_nodes = int(rng.integers(1, 9))
    passages = []
    for _ in range(n):
        nodes = rng.choice(n_nodes, size=int(rng.integers(1, min(n_nodes, 4) + 1)), replace=False)
        offs = np.sort(
            rng.integers(0, 100, nodes.size) if grid else rng.uniform(0, 200, nodes.size)
        )
        passages.append(list(zip(nodes.tolist(), offs.astype(float).tolist())))
    ptr, node, off = csr(passages)
    h = rng.uniform(0, 40, n_nodes)
    h[rng.random(n_nodes) < 0.2] = 0.0  # some nodes without a limit
    if grid:
        h = np.round(h)
    kw = {}
    if k % 3 == 0:  # a rolling re-plan's inputs: fixed passages and an earliest time
        m = int(rng.integers(0, 60))
        kw["fixed_node"] = rng.integers(0, n_nodes, m)
        kw["fixed_t"] = rng.uniform(0, 500, m)
        kw["earliest_s"] = np.full(n, float(rng.uniform(0, 200)))
    return sched, ptr, node, off, h, kw


@pytest.mark.parametrize("quantum", [0.0, 4.0])
def test_kernel_gives_the_reference_delays(rng, quantum):
    for k in range(80):
        sched, ptr, node, off, h, kw = random_instance(rng, k)
        got = ration_by_schedule(sched, ptr, node, off, h, quantum, kernel="numba", **kw)
        want = ration_by_schedule(sched, ptr, node, off, h, quantum, kernel="python", **kw)
        assert np.array_equal(got, want), k


def test_kernel_on_a_generated_city_equals_the_reference(tmp_path):
    from quietsky.dcb import node_passages
    from quietsky.experiments.scaling import generated_scenario
    from quietsky.network import build_network
    from quietsky.scenario import load_scenario

    net = build_network(load_scenario(generated_scenario(25, 3.0, 1, tmp_path)))
    ptr, node, off = node_passages(net)
    args = (net.ac_dep_time_s, ptr, node, off, 10.0, 4.0)
    got = ration_by_schedule(*args, kernel="numba")
    assert np.array_equal(got, ration_by_schedule(*args, kernel="python"))
    assert (got > 0).sum() > 10


def test_unknown_kernel_is_an_error():
    with pytest.raises(ValueError, match="kernel"):
        ration_by_schedule(np.zeros(1), np.array([0, 1]), np.zeros(1, int), np.zeros(1), 5.0,
                           kernel="fortran")  # fmt: skip

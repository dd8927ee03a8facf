"""The neighbour list's functions (quietsky.sim.neighbours) on a South Austin episode."""

import numpy as np

from quietsky.sim import neighbours
from quietsky.sim.core import SimConfig, Simulator
from quietsky.sim.separation import close_pairs


def _busy(sa_net, kernel):
    sim = Simulator(sa_net, 2, SimConfig(kernel=kernel), neighbour_radius_m=2500.0)
    climb = np.full((2, sim.max_aircraft), 2)
    for _ in range(150):
        sim.step(climb)
    return sim


def test_the_list_holds_every_close_pair_and_current_separations(sa_net):
    sim = _busy(sa_net, "numpy")
    st, hi = sim.state, sim.window()
    # the Verlet guarantee: every pair within the neighbour radius now (the list was built
    # with a skin of neighbour_list_steps steps of closing speed)
    e, i, j = close_pairs(
        st.x_m[:, :hi], st.y_m[:, :hi], st.alt_m[:, :hi], st.airborne[:, :hi],
        sim.neighbour_radius_m,
    )  # fmt: skip
    listed = set(zip(st.cand_e.tolist(), st.cand_i.tolist(), st.cand_j.tolist()))
    assert len(e) > 50 and set(zip(e.tolist(), i.tolist(), j.tolist())) <= listed
    A = st.max_aircraft
    dx = st.x_m.reshape(-1)[st.cand_fi] - st.x_m.reshape(-1)[st.cand_fj]
    dy = st.y_m.reshape(-1)[st.cand_fi] - st.y_m.reshape(-1)[st.cand_fj]
    assert np.array_equal(st.cand_fi, st.cand_e * A + st.cand_i)
    assert np.array_equal(st.cand_d2_m2, dx * dx + dy * dy)


def test_drop_freed_and_near_pairs_agree_with_their_kernels(sa_net):
    from quietsky.sim.core import compiled_kernels

    sim = _busy(sa_net, "numpy")
    st = sim.state
    k = compiled_kernels("numba", sa_net, sim.tas)
    gone = np.zeros(st.airborne.size, dtype=bool)
    gone[st.cand_fi[::3]] = True  # a third of the pairs' first ends leave
    before = {name: getattr(st, name).copy() for name in neighbours.CAND_FIELDS}
    neighbours.drop_freed(st, gone)
    ref = {name: getattr(st, name) for name in neighbours.CAND_FIELDS}
    assert not (gone[ref["cand_fi"]] | gone[ref["cand_fj"]]).any()
    assert 0 < ref["cand_e"].size < before["cand_e"].size
    for name, v in before.items():
        setattr(st, name, v)
    neighbours.drop_freed(st, gone, k)
    for name in neighbours.CAND_FIELDS:
        assert np.array_equal(getattr(st, name), ref[name]), name
    st.acted[:] = st.airborne
    e, i, j, idx = neighbours.near_pairs(st, 1000.0, 200.0)
    assert np.all(st.cand_d2_m2[idx] < 1000.0**2) and np.all(np.abs(st.cand_dz_m[idx]) < 200.0)
    assert np.array_equal(e, st.cand_e[idx])

import numpy as np
import pytest

from quietsky.env.observation import ObservationConfig, build_observation
from quietsky.sim.core import Simulator
from quietsky.units import M_TO_FT


@pytest.fixture(scope="module")
def busy(sa_net):
    sim = Simulator(sa_net, 2, neighbour_radius_m=2500.0)
    rng = np.random.default_rng(0)
    for _ in range(120):
        sim.step(rng.integers(0, 3, (2, sim.max_aircraft)))
    return sim


def test_shapes_ranges_and_masks(busy):
    obs = build_observation(busy, ObservationConfig(num_intruders=8))
    E, A = busy.num_envs, busy.max_aircraft
    assert obs.own.shape == (E, A, 5) and obs.intr.shape == (E, A, 8, 3)
    assert obs.intr_mask.shape == (E, A, 8) and obs.action_mask.shape == (E, A, 3)
    for arr in (obs.own, obs.intr):
        assert np.isfinite(arr).all() and arr.min() >= 0.0 and arr.max() <= 1.0
    # inactive slots are zero, except aircraft that arrived in the last step (final observation)
    assert not obs.own[~(obs.active | busy.state.done_now)].any()
    assert not obs.intr[~obs.intr_mask].any()  # padded rows are zero and masked
    assert not obs.intr_mask[~obs.active].any()
    assert obs.action_mask[..., 1].all()
    assert obs.intr_mask.any()


def test_intruders_nearest_first_within_range(busy):
    obs = build_observation(busy, ObservationConfig(num_intruders=50))
    st = busy.state
    for e in range(busy.num_envs):
        for a in np.flatnonzero(obs.active[e])[:15]:
            d = np.hypot(st.x_m[e] - st.x_m[e, a], st.y_m[e] - st.y_m[e, a])
            others = np.flatnonzero(st.airborne[e] & (d < 2500.0))
            others = others[others != a]
            expect = np.sort(d[others]) / 2500.0
            got = obs.intr[e, a, obs.intr_mask[e, a], 0]
            assert np.allclose(got, expect[: len(got)]) and len(got) == min(50, len(others))


def test_relative_altitude_and_own_features(busy):
    obs = build_observation(busy)
    st = busy.state
    e, a = np.argwhere(obs.intr_mask[:, :, 0])[0]
    d = np.hypot(st.x_m[e] - st.x_m[e, a], st.y_m[e] - st.y_m[e, a])
    d[~st.airborne[e]] = np.inf
    d[a] = np.inf
    j = int(np.argmin(d))
    rel = (st.alt_m[e, a] - st.alt_m[e, j]) * M_TO_FT
    assert obs.intr[e, a, 0, 1] == pytest.approx(np.clip((rel / 2000 + 1) / 2, 0, 1), abs=1e-6)
    assert obs.own[e, a, 0] == pytest.approx(st.alt_m[e, a] * M_TO_FT / 3000, abs=1e-6)


def test_neighbour_list_must_cover_the_range(sa_net):
    sim = Simulator(sa_net, 1)
    with pytest.raises(ValueError, match="neighbour_radius_m"):
        build_observation(sim)
    assert build_observation(sim, intruders=False).intr.shape[2] == 0


def test_config_validation():
    with pytest.raises(ValueError, match="num_intruders"):
        ObservationConfig(num_intruders=0)
    with pytest.raises(ValueError, match="previous_action"):
        ObservationConfig(previous_action="last")


def head_on_sim(offset_m: float = 0.0):
    """Two aircraft flying toward each other at 1000 ft on parallel lanes ``offset_m`` apart."""
    from quietsky.network import build_network
    from quietsky.scenario import parse_scenario
    from tests.builders import scenario_toml

    L = 8_000.0
    text = scenario_toml(
        {"A": (0.0, 0.0), "B": (L, 0.0)},
        {
            "AB": ("A", "B", (0.0, 0.0), (L, 0.0)),
            "BA": ("B", "A", (L, offset_m), (0.0, offset_m)),
        },
        {"AB": ["AB"], "BA": ["BA"]},
        [("AB", 0.0), ("BA", 0.0)],
        h_accel=3.5,
    )
    sim = Simulator(build_network(parse_scenario(text)), 1, neighbour_radius_m=2500.0)
    hold = np.ones((1, sim.max_aircraft), dtype=int)
    st = sim.state
    while not (st.airborne[0, :2].all() and (st.alt_m[0, :2] == 1000 / M_TO_FT).all()):
        sim.step(hold)
    while np.hypot(st.x_m[0, 0] - st.x_m[0, 1], st.y_m[0, 0] - st.y_m[0, 1]) > 2000.0:
        sim.step(hold)  # in range, well before they meet
    return sim


def test_rich_features_with_known_answers():
    sim = head_on_sim()
    obs = build_observation(sim, ObservationConfig(num_intruders=4, features="rich"))
    st = sim.state
    assert obs.own.shape[-1] == 9 and obs.intr.shape[-1] == 8
    a = int(np.flatnonzero(st.ac[0] == 0)[0])  # flying east
    assert obs.own[0, a, 5] == pytest.approx(1.0, abs=1e-6)  # sin(90 deg) -> 1
    assert obs.own[0, a, 6] == pytest.approx(0.5, abs=1e-6)  # cos(90 deg) -> 0.5
    L = sim.net.route_length_m[st.route[0, a]]
    assert obs.own[0, a, 7] == pytest.approx((L - st.s_m[0, a]) / L, abs=1e-6)
    d = np.hypot(st.x_m[0, 0] - st.x_m[0, 1], st.y_m[0, 0] - st.y_m[0, 1])
    assert obs.intr_mask[0, a, 0] and 1000.0 < d < 2000.0
    row = obs.intr[0, a, 0]
    assert row[3] == pytest.approx(0.5, abs=1e-3) and row[4] == pytest.approx(1.0, abs=1e-6)
    v = st.gs_mps[0, :2].sum()  # closing head-on at both speeds
    assert row[5] == pytest.approx((v / (2 * sim.tas.max_tas_mps) + 1) / 2, abs=1e-4)
    assert row[6] == pytest.approx(min(d / v / 120.0, 1.0), abs=1e-4)
    assert row[7] == 1.0  # the remaining routes overlap (the same corridor, reversed)
    base = build_observation(sim, ObservationConfig(num_intruders=4))
    assert np.array_equal(base.own, obs.own[..., :5]) and np.array_equal(
        base.intr, obs.intr[..., :3]
    )


def test_rich_features_tell_diverging_from_converging():
    sim = head_on_sim()
    hold = np.ones((1, sim.max_aircraft), dtype=int)
    st = sim.state
    cfg = ObservationConfig(num_intruders=4, features="rich")
    while np.hypot(st.x_m[0, 0] - st.x_m[0, 1], st.y_m[0, 0] - st.y_m[0, 1]) > 2400.0:
        sim.step(hold)
    before = build_observation(sim, cfg)
    x0 = st.x_m[0, 0]
    while st.x_m[0, 0] < st.x_m[0, 1] + 300.0 or st.x_m[0, 0] - x0 < 0:  # until they have passed
        sim.step(hold)
    after = build_observation(sim, cfg)
    a = 0
    assert before.intr[0, a, 0, 5] > 0.5 > after.intr[0, a, 0, 5]  # closing, then opening
    assert before.intr[0, a, 0, 6] < 1.0 and after.intr[0, a, 0, 6] == 1.0  # tcpa: diverging
    assert before.intr[0, a, 0, 4] > 0.5 > after.intr[0, a, 0, 4]  # ahead, then behind


def test_right_of_way_is_one_of_each_pair():
    sim = head_on_sim()
    st = sim.state
    rich = build_observation(sim, ObservationConfig(num_intruders=4, features="rich"))
    obs = build_observation(sim, ObservationConfig(num_intruders=4, features="rich-priority"))
    assert obs.intr.shape[-1] == 9 and np.array_equal(obs.intr[..., :8], rich.intr)
    assert np.array_equal(obs.own, rich.own)
    a0, a1 = (int(np.flatnonzero(st.ac[0] == i)[0]) for i in (0, 1))
    assert st.t_takeoff_s[0, a0] == st.t_takeoff_s[0, a1]  # a tie: the schedule index decides
    assert obs.intr[0, a0, 0, 8] == 0.0 and obs.intr[0, a1, 0, 8] == 1.0


def test_right_of_way_follows_take_off_order_on_south_austin():
    from quietsky.compose import load_network
    from quietsky.env.pairs import pair_table
    from quietsky.env.rich import right_of_way

    sim = Simulator(load_network("south-austin"), 1, neighbour_radius_m=2500.0)
    climb = np.full((1, sim.max_aircraft), 2, dtype=int)
    for _ in range(150):
        sim.step(climb)
    p = pair_table(sim, sim.net.scenario.separation.communication_distance_m)
    r_ij, r_ji = right_of_way(sim, p.f_own, p.f_other), right_of_way(sim, p.f_other, p.f_own)
    assert p.f_own.size > 20
    assert np.array_equal(r_ij + r_ji, np.ones_like(r_ij))  # exactly one of each pair
    t = sim.state.t_takeoff_s.reshape(-1)
    assert np.all(r_ij[t[p.f_other] < t[p.f_own]] == 1.0)
    assert np.all(r_ij[t[p.f_other] > t[p.f_own]] == 0.0)
    obs = build_observation(sim, ObservationConfig(num_intruders=16, features="rich-priority"))
    col = obs.intr[..., 8][obs.intr_mask]
    assert 0 < col.sum() < col.size  # some rows have it, some not


def test_plan_features_show_the_layer_by_route_plan(busy):
    from quietsky.policies import make_baseline

    rich = build_observation(busy, ObservationConfig(num_intruders=8, features="rich"))
    obs = build_observation(busy, ObservationConfig(num_intruders=8, features="rich-plan"))
    assert obs.own.shape[-1] == 11 and np.array_equal(obs.own[..., :9], rich.own)
    assert np.array_equal(obs.intr, rich.intr)
    net, st = busy.net, busy.state
    plan = make_baseline("layer-by-route", net).route_layer[st.route]
    top_ft = net.scenario.layers_ft[-1]
    act = obs.active
    want_alt = (net.layers_m[plan] * M_TO_FT / top_ft)[act]
    assert np.allclose(obs.own[..., 9][act], want_alt, atol=1e-6)
    want_off = ((plan - st.layer) / (net.num_layers - 1) + 1.0) / 2.0
    assert np.allclose(obs.own[..., 10][act], want_off[act], atol=1e-6)
    on_plan = act & (plan == st.layer)
    assert on_plan.any() and (act & ~on_plan).any()  # random commands: some on, some off it
    assert np.all(obs.own[..., 10][on_plan] == 0.5)
    assert not obs.own[~busy.state.done_now & ~act].any()


def test_unknown_feature_set():
    from quietsky.errors import ConfigError

    with pytest.raises(ConfigError, match="features must be one of base, rich"):
        ObservationConfig(features="everything")

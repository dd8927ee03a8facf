"""The reward's separation terms: straight-line and route-aware conflict prediction."""

import numpy as np
import pytest

from quietsky.env.observation import pair_table
from quietsky.env.reward import (
    RISK_LOOKAHEAD_S,
    ROUTE_RISK_STEP_S,
    conflict_counts,
    route_conflict_counts,
)
from quietsky.sim.core import Simulator
from quietsky.units import M_TO_FT
from tests.builders import scenario_toml


def turn_then_head_on():
    """Two aircraft flying parallel 1600 m apart (A north on x = 0, B south on x = 1600), whose
    routes turn at y = 0 onto one corridor towards each other: a conflict beyond the turns."""
    from quietsky.network import build_network
    from quietsky.scenario import parse_scenario

    text = scenario_toml(
        {
            "A": (0.0, -1600.0), "M": (0.0, 0.0), "E": (3000.0, 0.0),
            "N": (1600.0, 1600.0), "P": (1600.0, 0.0),
        },
        {
            "AM": ("A", "M", (0.0, -1600.0), (0.0, 0.0)),
            "ME": ("M", "E", (0.0, 0.0), (3000.0, 0.0)),
            "NP": ("N", "P", (1600.0, 1600.0), (1600.0, 0.0)),
            "PM": ("P", "M", (1600.0, 0.0), (0.0, 0.0)),
        },
        {"AE": ["AM", "ME"], "NM": ["NP", "PM"]},
        [("AE", 0.0), ("NM", 0.0)],
        h_accel=3.5,
    )  # fmt: skip
    net = build_network(parse_scenario(text))
    return net, Simulator(net, 1, neighbour_radius_m=2500.0)


def _airborne_at(sim: Simulator, before_turn_m: float) -> None:
    st = sim.state
    hold = np.ones((1, sim.max_aircraft), dtype=int)
    while not (st.airborne[0, :2].all() and (st.alt_m[0, :2] >= 1000 / M_TO_FT - 1e-6).all()):
        sim.step(hold)
    while abs(st.y_m[0, 0]) > before_turn_m:  # A is this far before its turn
        sim.step(hold)


def test_route_risk_sees_a_conflict_beyond_the_turns_the_straight_line_misses():
    net, sim = turn_then_head_on()
    _airborne_at(sim, 700.0)
    st = sim.state
    pairs = pair_table(sim, 2500.0)
    # straight lines: parallel, 1600 m apart; along the routes they meet at x = 800 in < 60 s
    assert conflict_counts(sim, pairs, 150.0)[0, :2].tolist() == [0, 0]
    assert route_conflict_counts(sim, pairs, 150.0)[0, :2].tolist() == [1, 1]
    meet_s = (abs(st.y_m[0, 0]) + 800.0) / st.gs_mps[0, 0]
    assert meet_s < RISK_LOOKAHEAD_S


def test_route_risk_is_the_brute_force_prediction_on_south_austin():
    """Every examined pair's verdict equals stepping both aircraft along their routes by hand."""
    from quietsky.compose import load_network
    from quietsky.env.reward import _risk_candidates

    net = load_network("south-austin")
    sim = Simulator(net, 2, neighbour_radius_m=2500.0)
    rng = np.random.default_rng(3)
    for _ in range(200):
        sim.step(rng.integers(0, 3, (2, sim.max_aircraft)))
    st = sim.state
    st.acted[:] = st.airborne  # every airborne aircraft examined
    pairs = pair_table(sim, 2500.0)
    fi, fj = _risk_candidates(sim, pairs, 150.0)
    assert fi.size > 20
    route, s, gs = st.route.reshape(-1), st.s_m.reshape(-1), st.gs_mps.reshape(-1)
    want = np.zeros(st.airborne.size, dtype=np.int64)
    for i, j in zip(fi, fj):
        hit = False
        for t in np.arange(0.0, RISK_LOOKAHEAD_S + 1e-9, ROUTE_RISK_STEP_S):
            pos = [
                net.locate(np.array([route[k]]), np.array([min(s[k] + gs[k] * t, net.route_length_m[route[k]])]))[1:]
                for k in (i, j)
            ]  # fmt: skip
            hit |= float(np.hypot(pos[0][0] - pos[1][0], pos[0][1] - pos[1][1])[0]) < 150.0
        want[i] += hit
    got = route_conflict_counts(sim, pairs, 150.0).reshape(-1)
    assert np.array_equal(got, want) and want.sum() > 0


@pytest.mark.parametrize("offset_m", [0.0, 300.0])
def test_on_straight_routes_both_predictions_agree(offset_m):
    from tests.env.test_observation import head_on_sim

    sim = head_on_sim(offset_m)
    st = sim.state
    hold = np.ones((1, sim.max_aircraft), dtype=int)
    while np.hypot(st.x_m[0, 0] - st.x_m[0, 1], st.y_m[0, 0] - st.y_m[0, 1]) > 1500.0:
        sim.step(hold)
    pairs = pair_table(sim, 2500.0)
    straight = conflict_counts(sim, pairs, 150.0)[0, :2].tolist()
    assert route_conflict_counts(sim, pairs, 150.0)[0, :2].tolist() == straight
    assert straight == ([1, 1] if offset_m == 0.0 else [0, 0])


def test_route_risk_is_an_option_beyond_the_paper():
    from quietsky.env import ENV_ID, make
    from quietsky.env.vector import ENV_PRESETS

    with pytest.raises(ValueError, match="separation_term 'route-risk' needs reward 'default'"):
        ENV_PRESETS["paper"].with_(separation_term="route-risk")
    env = make(ENV_ID, preset="rich-route-risk", num_envs=1)
    obs, _ = env.reset(seed=0)
    total = 0.0
    for _ in range(300):
        obs, rew, *_ = env.step(np.full(obs.active.shape, 1))  # hold: conflicts at one layer
        total += float(rew.sum())
    assert total < 0.0  # the term penalises the predicted conflicts of hold-lowest


def test_los_counts_are_the_aircraft_within_d_los_and_read_the_full_penalty():
    """risk-los: n_los is every other airborne aircraft closer than d_LOS in 3-D (brute force
    over the slots), and an aircraft in LOS reads R_sep = 1 where risk alone gives lambda n."""
    from quietsky.compose import load_network
    from quietsky.env.reward import Reward, los_counts
    from quietsky.noise import npd_curve

    net = load_network("south-austin")
    sim = Simulator(net, 2, neighbour_radius_m=2500.0)
    st = sim.state
    climb = np.full((2, sim.max_aircraft), 2)  # always-climb: LOS at the top layer
    low = net.layers_m[0] - 1e-6
    want = np.zeros(st.airborne.shape, dtype=np.int64)
    for _ in range(400):
        sim.step(climb)
        for e in range(2):
            idx = np.flatnonzero(st.airborne[e])
            p = np.stack([st.x_m[e, idx], st.y_m[e, idx], st.alt_m[e, idx]], axis=1)
            d = np.linalg.norm(p[:, None] - p[None], axis=2)
            close = (d < 150.0) & ~np.eye(idx.size, dtype=bool)
            own = st.acted[e, idx] & (st.alt_m[e, idx] >= low)
            want[e] = 0
            want[e, idx] = np.where(own, close.sum(axis=1), 0)
        if want.sum() >= 4:
            break
    assert want.sum() >= 4  # a state with aircraft in LOS was reached
    pairs = pair_table(sim, 2500.0)
    assert np.array_equal(los_counts(sim, pairs), want)
    curve = npd_curve()
    risk = Reward(net, 0.0, curve, separation="risk")(sim, pairs)
    both = Reward(net, 0.0, curve, separation="risk-los")(sim, pairs)
    assert np.array_equal(both.n_same, risk.n_same)
    in_los = want > 0
    assert np.all(both.separation[in_los] == 1.0) and np.all(both.total[in_los] == -1.0)
    assert np.array_equal(both.separation[~in_los], risk.separation[~in_los])
    assert (risk.separation[in_los] < 1.0).any()  # the term adds what risk alone does not see

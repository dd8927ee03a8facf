"""Hand-built scenarios with known answers (issue 2 acceptance 3) and simulator properties."""

import json

import numpy as np
import pytest

from quietsky.atmosphere import cas_to_tas_mps
from quietsky.sim.core import SimConfig, Simulator
from quietsky.units import FT_TO_M, KT_TO_MPS
from tests.builders import build, run, straight

PAPER = SimConfig.paper()


def level_at_1000(sim):
    while not (sim.state.airborne[0, 0] and sim.state.alt_m[0, 0] == sim.state.target_alt_m[0, 0]):
        sim.step(np.ones((1, sim.max_aircraft), dtype=int))


def climb_samples(sim, level_steps: int) -> tuple[float, list[float]]:
    """Hold ``level_steps`` steps, then climb 500 ft: (seconds taken, 4 s samples in ft)."""
    st = sim.state
    hold = np.ones((1, sim.max_aircraft), dtype=int)
    for _ in range(level_steps):
        sim.step(hold)
    t0 = st.t_s[0]
    climb = hold * 2
    sim.step(climb)
    alts = [st.alt_m[0, 0] / FT_TO_M]
    while st.changing[0, 0]:
        sim.step(climb)  # ignored while changing
        alts.append(st.alt_m[0, 0] / FT_TO_M)
    return float(st.t_s[0] - t0), alts


@pytest.mark.parametrize("config", [PAPER, SimConfig()], ids=["paper", "default"])
def test_500ft_climb_from_rest_takes_6_steps(config):
    _, net, sim = straight(20_000.0, config=config)
    level_at_1000(sim)
    st = sim.state
    assert st.alt_m[0, 0] == pytest.approx(1000 * FT_TO_M)
    seconds, alts = climb_samples(sim, level_steps=1)  # one level step: no vertical speed left
    assert seconds == 24.0
    assert st.alt_m[0, 0] == 1500 * FT_TO_M and st.layer[0, 0] == 1
    if config.substeps == 1:
        assert alts == pytest.approx([1080, 1180, 1280, 1380, 1480, 1500], abs=1e-6)
    sim.step(np.ones((1, sim.max_aircraft), dtype=int))
    assert st.alt_m[0, 0] == 1500 * FT_TO_M


def test_change_right_after_a_capture_paper_takes_5_steps():
    # spec 2.2: the capture leaves 1.524 m/s, so the next change starts at 7.62 m/s
    _, _, sim = straight(20_000.0, config=PAPER)
    level_at_1000(sim)  # returns on the step that captured 1000 ft
    assert sim.state.vs_mps[0, 0] == pytest.approx(7.62 - 4 * 1.524)
    seconds, alts = climb_samples(sim, level_steps=0)
    assert seconds == 20.0
    assert alts == pytest.approx([1100, 1200, 1300, 1400, 1500], abs=1e-6)
    seconds, alts = climb_samples(sim, level_steps=0)  # again at once: 5 steps again
    assert seconds == 20.0 and alts[0] == pytest.approx(1600, abs=1e-6)


@pytest.mark.parametrize(
    "capture, vs, first_ft", [("residual", 3 * 1.524 - 1.524, 1085.0), ("zero", 0.0, 1050.0)]
)
def test_change_right_after_a_capture_default_timing(capture, vs, first_ft):
    # 1 s substeps: the residual capture (default, as BlueSky at 1 s) leaves the vertical speed
    # decaying by 1.524 m/s per second, 3.048 m/s at the end of the capturing step, so the next
    # climb's first 4 s cover 4.572 + 6.096 + 7.62 + 7.62 m = 85 ft; the zero capture (quietsky
    # before 0.3) starts it from rest: 1.524 + 3.048 + 4.572 + 6.096 m = 50 ft
    _, _, sim = straight(20_000.0, config=SimConfig(capture=capture))
    level_at_1000(sim)
    assert sim.state.vs_mps[0, 0] == pytest.approx(vs)
    seconds, alts = climb_samples(sim, level_steps=0)
    assert seconds == 24.0 and len(alts) == 6
    assert alts[0] == pytest.approx(first_ft, abs=1e-6) and alts[-1] == pytest.approx(1500.0)


def test_take_off_climb_cannot_be_changed():
    _, _, sim = straight(20_000.0, config=PAPER)
    st = sim.state
    sim.step(np.full((1, sim.max_aircraft), 2))  # t = 4: the t = 0 departure is created
    assert st.used[0, 0] and st.t_s[0] == 4.0 and st.alt_m[0, 0] == 0.0
    n = 0
    while st.alt_m[0, 0] < 1000 * FT_TO_M:
        sim.step(np.full((1, sim.max_aircraft), 2))
        n += 1
        if st.alt_m[0, 0] < 1000 * FT_TO_M:
            assert st.target_alt_m[0, 0] == 1000 * FT_TO_M
    # ground to 1000 ft in 11 steps (44 s), the climb commands during take-off had no effect
    assert n == 11 and st.t_s[0] == 48.0 and st.layer[0, 0] == 0


@pytest.mark.parametrize("config", [PAPER, SimConfig()], ids=["paper", "default"])
def test_straight_flight_time(config):
    L = 20_000.0
    _, net, sim = straight(L, config=config)
    run(sim, 1)
    r = sim.episode_result(0)["scalars"]
    tas = cas_to_tas_mps(60 * KT_TO_MPS, 1000 * FT_TO_M)
    expect = (net.route_length_m[0] - 500.0) / tas
    if config.takeoff == "aligned":
        assert r["flight_time_mean_s"] == pytest.approx(expect, rel=0.01)
    else:  # the north step and the turn onto the first leg cost 0-24 s (spec 2.6 item 1)
        assert expect < r["flight_time_mean_s"] < expect + 24.0
    assert r["aircraft_done"] == 1 and not r["truncated"]


def test_removal_when_less_than_500m_remain():
    _, net, sim = straight(8_000.0, config=PAPER)
    st = sim.state
    L = net.route_length_m[0]
    prev_remaining = None
    while not st.finished[0]:
        sim.step(np.ones((1, sim.max_aircraft), dtype=int))
        if st.done_now[0, 0]:
            assert L - st.s_m[0, 0] < 500.0
            assert prev_remaining >= 500.0
            break
        prev_remaining = L - st.s_m[0, 0]
    assert st.finished[0] and st.n_done[0] == 1
    sim.step(np.ones((1, sim.max_aircraft), dtype=int))
    assert not st.used.any()  # the slot is freed at the next step


def head_on(second_climbs: bool):
    L = 8_000.0
    sc, net, sim = build(
        {"A": (0.0, 0.0), "B": (L, 0.0)},
        {"AB": ("A", "B", (0.0, 0.0), (L, 0.0)), "BA": ("B", "A", (L, 0.0), (0.0, 0.0))},
        {"AB": ["AB"], "BA": ["BA"]},
        [("AB", 0.0), ("BA", 0.0)],
    )
    state = {"climbed": False}

    def actions(s):
        a = np.ones((1, s.max_aircraft), dtype=int)
        st = s.state
        slot = int(np.flatnonzero(st.ac[0] == 1)[0]) if (st.ac[0] == 1).any() else None
        if (
            second_climbs
            and slot is not None
            and not state["climbed"]
            and st.alt_m[0, slot] == 1000 * FT_TO_M
        ):
            a[0, slot] = 2
            state["climbed"] = True
        return a

    run(sim, actions)
    return sim.episode_result(0)["scalars"]


def test_head_on_same_layer_one_los_event():
    r = head_on(second_climbs=False)
    assert r["clean_los_events"] == 1
    assert r["clean_min_separation_m"] < 5.0
    # 150 m each side at a closing speed of 2 x TAS
    tas = cas_to_tas_mps(60 * KT_TO_MPS, 1000 * FT_TO_M)
    assert r["clean_los_seconds"] == pytest.approx(300.0 / (2 * tas), rel=0.02)


def test_head_on_adjacent_layers_no_los():
    r = head_on(second_climbs=True)
    assert r["clean_los_events"] == 0
    assert r["clean_min_separation_m"] == pytest.approx(500 * FT_TO_M, abs=1.0)


def test_ground_hold():
    # two aircraft on the same route 4 s apart: the second waits until the first is 225 m away
    _, net, sim = straight(10_000.0, departures=[("AB", 0.0), ("AB", 4.0)])
    st = sim.state
    hold = np.ones((1, sim.max_aircraft), dtype=int)
    sim.step(hold)  # t = 4: the second is created on the ground, the first ~124 m away
    assert st.used[0, 1] and not st.airborne[0, 1]
    dist = np.hypot(st.x_m[0, 0] - st.x_m[0, 1], st.y_m[0, 0] - st.y_m[0, 1])
    assert dist < 225.0
    x_wait = st.x_m[0, 1]
    while not st.airborne[0, 1]:
        d = np.hypot(st.x_m[0, 0] - st.x_m[0, 1], st.y_m[0, 0] - st.y_m[0, 1])
        assert d < 225.0 and st.x_m[0, 1] == x_wait
        sim.step(hold)
    assert np.hypot(st.x_m[0, 0] - st.x_m[0, 1], st.y_m[0, 0] - st.y_m[0, 1]) >= 225.0
    run(sim, 1)
    r = sim.episode_result(0)["scalars"]
    assert r["ground_holds"] == 1 and r["ground_hold_total_s"] == pytest.approx(4.0)


def test_episode_ends_when_all_done_and_truncation_guard():
    _, _, sim = straight(10_000.0, departures=[("AB", 0.0), ("AB", 200.0)])
    run(sim, 1)
    assert sim.state.t_s[0] < 1000.0 and not sim.state.truncated[0]
    _, _, sim = straight(10_000.0, config=SimConfig(max_episode_s=100.0))
    run(sim, 1)
    assert sim.state.truncated[0] and sim.episode_result(0)["scalars"]["truncated"]


def test_empty_sky_before_first_departure():
    _, _, sim = straight(5_000.0, departures=[("AB", 40.0)])
    assert sim.window() == 0
    n = run(sim, 1)
    assert sim.state.n_done[0] == 1 and n > 10


def test_invalid_actions_and_shapes():
    _, _, sim = straight(5_000.0)
    with pytest.raises(ValueError, match="shape"):
        sim.step(np.ones((2, sim.max_aircraft), dtype=int))
    with pytest.raises(ValueError, match="0 \\(descend\\)"):
        sim.step(np.full((1, sim.max_aircraft), 3))


def test_capacity_error():
    from quietsky.sim.traffic import CapacityError

    sc, net, _ = straight(5_000.0, departures=[("AB", 0.0), ("AB", 0.0)])
    with pytest.raises(CapacityError, match="raise max_aircraft"):
        Simulator(net, 1, SimConfig(max_aircraft=1))


# -- South Austin properties ---------------------------------------------------------------------


def episode(net, num_envs=1, config=None, policy=2, seed=None):
    sim = Simulator(net, num_envs, config)
    rng = np.random.default_rng(seed)
    while not sim.state.finished.all():
        a = (
            rng.integers(0, 3, (num_envs, sim.max_aircraft))
            if seed is not None
            else np.full((num_envs, sim.max_aircraft), policy)
        )
        sim.step(a)
    return sim, [sim.episode_result(e) for e in range(num_envs)]


def same(a, b) -> bool:
    """Exact equality, NaN equal to NaN (JSON prints floats exactly)."""
    return json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


def test_same_actions_same_metrics_bit_for_bit(sa_net):
    _, a = episode(sa_net, 2, seed=3)
    _, b = episode(sa_net, 2, seed=3)
    assert same(a, b)
    _, c = episode(sa_net, 2, seed=4)
    assert not same(c, a)


def test_neighbour_list_interval_changes_nothing(sa_net):
    _, a = episode(sa_net, 2, SimConfig(neighbour_list_steps=1), seed=5)
    _, b = episode(sa_net, 2, SimConfig(neighbour_list_steps=8), seed=5)
    for ra, rb in zip(a, b):
        for k, v in ra["scalars"].items():
            assert rb["scalars"][k] == pytest.approx(v, rel=1e-12, abs=1e-9), k


def test_always_climb_quieter_than_hold_lowest(sa_net):
    _, (climb,) = episode(sa_net, policy=2)
    _, (hold,) = episode(sa_net, policy=1)
    c, h = climb["scalars"], hold["scalars"]
    assert c["clean_median_noise_increase_db"] < h["clean_median_noise_increase_db"]
    assert c["paper_median_noise_increase_db"] < h["paper_median_noise_increase_db"]
    assert c["clean_top_layer_fraction"] > 0.7 > h["clean_top_layer_fraction"] == 0.0
    assert c["paper_top_layer_fraction"] > 0.7 > h["paper_top_layer_fraction"] == 0.0
    assert c["aircraft_done"] == h["aircraft_done"] == 136


def test_south_austin_episode_shape(sa_net):
    _, (r,) = episode(sa_net, config=PAPER, policy=1)
    s = r["scalars"]
    assert 2500 < s["episode_duration_s"] < 2800  # last departure at 1800 s plus its flight
    assert s["paper_zones_with_values"] == 37  # the 31 used links + DT, HP, PP, SA, SV, WL
    assert s["clean_zones_with_events"] == 41  # + the 8 origin zones, climbing aircraft count
    assert s["paper_los_events"] % 2 == 0  # per-aircraft runs: symmetric encounters count twice


def test_departure_offsets_move_and_reorder_the_schedule(sa_net):
    climb = np.full((2, sa_net.num_aircraft), 2, dtype=int)
    plain = Simulator(sa_net, 2)
    moved = Simulator(sa_net, 2)
    moved.reset(None, np.zeros((2, sa_net.num_aircraft)))  # zero offsets: the same episode
    while not plain.state.finished.all():
        plain.step(climb)
        moved.step(climb)
    assert np.array_equal(plain.metrics.los_events, moved.metrics.los_events)
    assert np.array_equal(plain.metrics.flight_time_s, moved.metrics.flight_time_s)

    offsets = np.zeros((2, sa_net.num_aircraft))
    offsets[1] = np.linspace(-90.0, 90.0, sa_net.num_aircraft)[::-1]
    sim = Simulator(sa_net, 2)
    sim.reset(np.array([False, True]), offsets)
    st = sim.state
    assert np.array_equal(st.dep_time_s[0], sim.dep_time_s)  # env 0 was not reset
    want = np.maximum(sim.dep_time_s + offsets[1], 0.0)
    assert np.array_equal(st.dep_time_s[1], want)
    assert np.all(np.diff(st.dep_sorted_s[1]) >= 0)
    assert np.array_equal(st.dep_time_s[1][st.dep_order[1]], st.dep_sorted_s[1])
    spawned = np.full(sa_net.num_aircraft, np.nan)
    while not st.finished.all():
        sim.step(climb)
        used = st.used[1]
        spawned[st.ac[1, used]] = np.where(
            np.isnan(spawned[st.ac[1, used]]), st.t_spawn_s[1, used], spawned[st.ac[1, used]]
        )
    # each aircraft is created at the first decision time at or after its moved departure
    assert np.all(spawned >= want - 1e-9) and np.all(spawned < want + 4.0 + 1e-9)
    with pytest.raises(ValueError, match="departure_offsets_s must have shape"):
        sim.reset(None, np.zeros((1, sa_net.num_aircraft)))

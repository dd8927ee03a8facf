"""Lateral navigation (spec 2.6): bank-limited turns, fly-by waypoints, the reference take-off.

Known answers from the formulas: turn radius r = V^2 / (g tan bank), anticipation distance
r |tan(max(dpsi, 5 deg) / 2)|, turn rate g tan(bank) / V.
"""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st_

from quietsky.sim import lateral
from quietsky.sim.core import SimConfig
from quietsky.units import FT_TO_M
from tests.builders import build, run, straight

G = 9.80665
PAPER = SimConfig.paper()


def radius_formula(v_mps: float, bank_deg: float = 25.0) -> float:
    return v_mps**2 / (G * math.tan(math.radians(bank_deg)))


def circumradius(p, q, r) -> float:
    a, b, c = np.linalg.norm(q - r), np.linalg.norm(p - r), np.linalg.norm(p - q)
    area2 = abs((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]))
    return a * b * c / (2.0 * area2)


def corner(L: float = 3_000.0, **kw):
    """A (0, 0) -> P (L, 0) -> C (2L, 0) -> B (2L, L): straight through P, 90 deg left at C."""
    return build(
        {"A": (0.0, 0.0), "P": (L, 0.0), "C": (2 * L, 0.0), "B": (2 * L, L)},
        {
            "AP": ("A", "P", (0.0, 0.0), (L, 0.0)),
            "PC": ("P", "C", (L, 0.0), (2 * L, 0.0)),
            "CB": ("C", "B", (2 * L, 0.0), (2 * L, L)),
        },
        {"AB": ["AP", "PC", "CB"]},
        [("AB", 0.0)],
        **kw,
    )


def corner_legs(net) -> tuple[int, int, int]:
    """(leg into P, leg into C, leg out of C) of the corner route."""
    into_c = int(np.argmax(net.leg_turn_rad))
    into_p = int(np.flatnonzero(net.leg_next == into_c)[-1])
    return into_p, into_c, int(net.leg_next[into_c])


def test_leg_turn_angles_of_the_corner():
    _, net, sim = corner()
    into_p, into_c, out = corner_legs(net)
    assert net.leg_turn_rad[[into_p, into_c, out]] == pytest.approx([0, math.pi / 2, 0], abs=1e-3)
    assert net.leg_next[out] == -1
    # the straight-through waypoint anticipates as a 5 deg turn, the corner as 90 deg
    assert sim.antic_factor[[into_p, into_c]] == pytest.approx(
        [math.tan(math.radians(2.5)), 1.0], rel=1e-3
    )


@pytest.mark.parametrize("bank", [25.0, 35.0])
def test_right_angle_corner_pure_function(bank):
    # one aircraft at constant speed flies into the corner in 0.02 s substeps
    _, net, _ = corner()
    v, dt = 31.0, 0.02
    tan_b = math.tan(math.radians(bank))
    antic = np.abs(np.tan(0.5 * np.maximum(net.leg_turn_rad, lateral.MIN_TURN_RAD)))
    r = radius_formula(v, bank)
    _, into_c, out = corner_legs(net)
    cx, cy = net.leg_end_xy_m[into_c]
    x0, y0 = cx - 1_500.0, cy
    S = int(3_000.0 / (v * dt))
    xs, ys, _, legs, _, _ = lateral.fly(
        np.array([x0]),
        np.array([y0]),
        np.array([math.pi / 2]),  # east, along leg PC
        np.array([into_c]),
        np.array([net.leg_s1_m[into_c] - r * antic[into_c]]),
        np.array([False]),
        np.full((S, 1), v),
        dt,
        tan_b,
        net,
        antic,
    )
    k = int(np.argmax(legs[:, 0] == out))  # the substep in which CB became active
    d_switch = math.hypot(cx - xs[k, 0], cy - ys[k, 0])
    # the switch came within one substep's run of the anticipation distance r tan(45 deg) = r
    assert r * antic[into_c] - v * dt <= d_switch < r * antic[into_c]
    assert d_switch == pytest.approx(r, rel=0.01)
    # the turn: heading rate g tan(bank) / V, so the path is an arc of radius r
    omega = G * tan_b / v
    n_turn = int(0.5 * math.pi / omega / dt)
    mid = k + 1 + np.array([n_turn // 4, n_turn // 2, 3 * n_turn // 4])
    pts = np.stack([xs[mid, 0], ys[mid, 0]], axis=1)
    assert circumradius(*pts) == pytest.approx(r, rel=0.01)
    # the corner is cut (fly-by): closest approach about r (sqrt 2 - 1), never the waypoint
    closest = np.min(np.hypot(xs[:, 0] - cx, ys[:, 0] - cy))
    assert closest == pytest.approx(r * (math.sqrt(2.0) - 1.0), rel=0.05)


def test_right_angle_corner_in_the_simulator():
    # the whole simulator in 0.1 s decisions: the corner's waypoint switches at r
    _, net, sim = corner(config=SimConfig(decision_interval_s=0.1, substeps=1))
    st = sim.state
    _, into_c, out = corner_legs(net)
    cx, cy = net.leg_end_xy_m[into_c]
    prev = None
    hold = np.ones((1, sim.max_aircraft), dtype=int)
    while not st.finished[0]:
        sim.step(hold)
        if st.used[0, 0] and st.leg[0, 0] == out and prev is not None and prev[0] == into_c:
            break
        if st.used[0, 0]:
            prev = (st.leg[0, 0], st.gs_mps[0, 0])
    assert st.alt_m[0, 0] == 1000 * FT_TO_M  # level at cruise speed well before the corner
    v = float(st.gs_mps[0, 0])
    r = radius_formula(v)
    d_switch = math.hypot(cx - st.x_m[0, 0], cy - st.y_m[0, 0])
    assert r * sim.antic_factor[into_c] - v * 0.1 <= d_switch < r * sim.antic_factor[into_c]
    assert d_switch == pytest.approx(r, rel=0.01)
    hdg0 = st.hdg_rad[0, 0]
    sim.step(hold)  # 0.1 s of turn at the bank-limited rate
    assert lateral.wrap_pi(hdg0 - st.hdg_rad[0, 0]) == pytest.approx(
        G * math.tan(math.radians(25.0)) / v * 0.1, rel=1e-3
    )  # a left turn: the heading decreases


def random_route(data):
    """2-5 legs between random vertiports at least 2 km apart, each leg 2-8 km."""
    n = data.draw(st_.integers(2, 5), label="legs")
    pts = [(0.0, 0.0)]
    for _ in range(n):
        length = data.draw(st_.floats(2_000.0, 8_000.0), label="length")
        ang = data.draw(st_.floats(0.0, 2 * math.pi), label="bearing")
        x, y = pts[-1][0] + length * math.sin(ang), pts[-1][1] + length * math.cos(ang)
        if min(math.hypot(x - px, y - py) for px, py in pts) < 2_000.0:
            continue
        pts.append((x, y))
    names = [f"V{i}" for i in range(len(pts))]
    vports = dict(zip(names, pts, strict=True))
    links = {f"L{i}": (names[i], names[i + 1], pts[i], pts[i + 1]) for i in range(len(pts) - 1)}
    return vports, links, {"R": list(links)}


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st_.data())
def test_heading_change_per_step_never_exceeds_the_bank_limit(data):
    vports, links, routes = random_route(data)
    if len(links) < 1:
        return
    bank = data.draw(st_.sampled_from([15.0, 25.0, 40.0]), label="bank")
    config = data.draw(st_.sampled_from([PAPER, SimConfig()]), label="config")
    deps = [("R", 0.0), ("R", 30.0)]
    _, _, sim = build(vports, links, routes, deps, bank_deg=bank, config=config)
    st = sim.state
    rng = np.random.default_rng(0)
    T = config.decision_interval_s
    g_tan = G * math.tan(math.radians(bank))
    while not st.finished[0]:
        before = (st.used & st.airborne).copy()
        hdg, gs, north = st.hdg_rad.copy(), st.gs_mps.copy(), st.north_step.copy()
        sim.step(rng.integers(0, 3, size=(1, sim.max_aircraft)))
        keep = before & st.used & ~st.done_now & (gs > 0.0)
        if not keep.any():
            continue
        turned = np.abs(lateral.wrap_pi(st.hdg_rad - hdg))[keep]
        slow = np.minimum(gs, st.gs_mps)[keep]  # the speed never drops below this in a step
        assert np.all(turned <= g_tan / slow * T * (1 + 1e-9) + 1e-12)
        assert np.all(turned[north[keep]] == 0.0)  # the north step keeps heading 0


def test_north_take_off_step():
    # the route heads east; the reference's aircraft first fly one step due north (spec 2.6)
    _, net, sim = straight(20_000.0, config=PAPER, h_accel=3.5)
    st = sim.state
    hold = np.ones((1, sim.max_aircraft), dtype=int)
    sim.step(hold)  # t = 4: created at the spawn point, heading 0, at rest
    x0, y0 = st.x_m[0, 0], st.y_m[0, 0]
    assert st.hdg_rad[0, 0] == 0.0 and st.gs_mps[0, 0] == 0.0 and st.north_step[0, 0]
    sim.step(hold)  # the north step: 3.5 m/s^2 for 4 s, moved with the new speed
    assert st.x_m[0, 0] == pytest.approx(x0, abs=1e-9)
    assert st.y_m[0, 0] - y0 == pytest.approx(14.0 * 4.0, rel=1e-9)
    assert st.hdg_rad[0, 0] == 0.0 and st.alt_m[0, 0] == pytest.approx(80 * FT_TO_M, abs=0.01)
    sim.step(hold)  # then it turns toward the end of the first link (east), bank-limited
    limit = G * math.tan(math.radians(25.0)) / st.gs_mps[0, 0] * 4.0  # 37 deg at 28 m/s
    assert st.hdg_rad[0, 0] == pytest.approx(limit, rel=1e-9)  # the east bearing is further
    assert not st.north_step[0, 0]
    # the default timing starts aligned with the first leg
    _, _, sim = straight(20_000.0)
    assert sim.state.hdg_rad[0, 0] == pytest.approx(math.pi / 2)


def test_t0_departures_created_at_4s_in_paper_timing():
    deps = [("AB", 0.0), ("AB", 0.0), ("AB", 60.0)]
    _, net, sim = straight(20_000.0, departures=deps, config=PAPER)
    st = sim.state
    assert st.t_s[0] == 0.0 and not st.used.any()  # nothing exists at reset
    hold = np.ones((1, sim.max_aircraft), dtype=int)
    sim.step(hold)
    assert st.t_s[0] == 4.0 and st.used[0].sum() == 2  # the t = 0 departures, at 4 s
    assert np.all(st.t_spawn_s[0][st.used[0]] == 4.0)
    while st.t_s[0] < 60.0:
        assert st.used[0].sum() == 2
        sim.step(hold)
    assert st.used[0].sum() == 3 and st.t_spawn_s[0][st.ac[0] == 2] == 60.0  # later ones on time
    _, _, sim = straight(20_000.0, departures=deps)  # default: created at their time
    assert sim.state.used[0].sum() == 2 and sim.state.t_s[0] == 0.0


def test_first_altitude_sample_is_a_ground_key():
    # spec 6.3: no sample at creation; the first (after the creation step) is the "80" key
    _, net, sim = straight(20_000.0, config=PAPER)
    counts = sim.metrics.paper_alt_counts
    hold = np.ones((1, sim.max_aircraft), dtype=int)
    sim.step(hold)  # the creation step
    assert counts.sum() == 0
    sim.step(hold)  # the north step: sampled at 80 ft, keyed on the ground
    assert list(counts[0]) == [1, 0, 0, 0, 0, 0]
    sim.step(hold)  # the first decision locks 1000 ft: climbing counts as the target layer
    assert list(counts[0]) == [1, 1, 0, 0, 0, 0]
    n = run(sim, 1)
    assert n > 10 and counts[0, 0] == 1  # never on the ground again


def test_remaining_route_uses_position_and_active_waypoint():
    # cutting the corner shortens the flown path: progress = route length - remaining route
    # through the active waypoint, so the goal test and observations agree on it
    _, net, sim = corner()
    st = sim.state
    hold = np.ones((1, sim.max_aircraft), dtype=int)
    while not st.finished[0] and not st.done_now[0, 0]:
        sim.step(hold)
        if st.used[0, 0]:
            leg = st.leg[0, 0]
            ex, ey = net.leg_end_xy_m[leg]
            rest = net.leg_rest_m[leg] + math.hypot(ex - st.x_m[0, 0], ey - st.y_m[0, 0])
            assert st.s_m[0, 0] == pytest.approx(net.route_length_m[0] - rest, abs=1e-6)

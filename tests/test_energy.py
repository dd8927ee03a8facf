"""Rotorcraft power model (issue 18 item 1): golden values of the NASA six-passenger quadrotor."""

import numpy as np
import pytest

from quietsky.atmosphere import isa_density_kgm3
from quietsky.energy import (
    J_PER_KWH,
    POWER_PRESETS,
    climb_energy_j,
    electrical_energy_j,
    electrical_power_w,
    hover_induced_velocity_mps,
    induced_velocity_mps,
    level_power_w,
    shaft_power_w,
)
from quietsky.units import FT_TO_M, KT_TO_MPS

P = POWER_PRESETS["nasa-quad-6pax-electric"]


def test_hover_power_is_341_kw_shaft_at_sea_level():
    assert level_power_w(0.0, 0.0, P) == pytest.approx(341.4e3, abs=0.5e3)


def test_level_flight_at_60_kt_and_1000_ft_is_183_kw():
    assert level_power_w(60 * KT_TO_MPS, 1000 * FT_TO_M, P) == pytest.approx(182.7e3, abs=0.5e3)


def test_lift_to_equivalent_drag_is_5_8_at_98_kt():
    v = 98 * KT_TO_MPS
    assert P.weight_n * v / level_power_w(v, 0.0, P) == pytest.approx(5.8, abs=0.02)


def test_glauert_relation_in_its_textbook_form():
    v = np.array([0.0, 5.0, 30.0, 60.0])
    vh = hover_induced_velocity_mps(P.disk_loading_pa, isa_density_kgm3(0.0))
    textbook = np.sqrt(-(v**2) / 2 + np.sqrt(v**4 / 4 + vh**4))
    np.testing.assert_allclose(induced_velocity_mps(v, vh), textbook, rtol=1e-12)
    assert induced_velocity_mps(0.0, vh) == pytest.approx(vh)
    # momentum balance v_i (V^2 + v_i^2)^(1/2) = v_h^2 at zero disk incidence
    vi = induced_velocity_mps(v, vh)
    np.testing.assert_allclose(vi * np.sqrt(v**2 + vi**2), vh**2, rtol=1e-12)


@pytest.mark.parametrize("climb_fpm", [300.0, 750.0, 1500.0])
def test_a_500_ft_climb_costs_m_g_dh_over_eta_whatever_the_rate(climb_fpm):
    """Integrate a climb at 60 kt in 4 s steps: the increment over level flight at the same
    altitudes is m g dh / eta exactly (1.36 kWh), independent of the climb rate."""
    vs = climb_fpm * FT_TO_M / 60.0
    dt = 0.5
    n = int(round(500 * FT_TO_M / vs / dt))
    dt = 500 * FT_TO_M / vs / n  # a whole number of steps
    alt = 1000 * FT_TO_M + vs * dt * (np.arange(n) + 0.5)  # midpoints
    v = np.full(n, 60 * KT_TO_MPS)
    climb = electrical_energy_j(v, np.full(n, vs), alt, dt, P).sum()
    level = electrical_energy_j(v, np.zeros(n), alt, dt, P).sum()
    increment = climb - level
    assert increment == pytest.approx(P.mass_kg * 9.80665 * 500 * FT_TO_M / P.efficiency, rel=1e-12)
    assert increment / J_PER_KWH == pytest.approx(1.36, abs=0.005)
    assert climb_energy_j(500 * FT_TO_M, P) == pytest.approx(increment, rel=1e-12)


def test_descent_power_has_a_floor_unless_regenerating():
    v, alt = 60 * KT_TO_MPS, 500.0
    level = level_power_w(v, alt, P)
    slow = shaft_power_w(v, -1.0, alt, P)
    assert slow == pytest.approx(level - P.weight_n * 1.0)
    fast = shaft_power_w(v, -10.0, alt, P)  # W |V_c| = 288 kW > level power
    assert fast == pytest.approx(0.25 * level)
    regen = P.with_(regeneration=True)
    recovered = shaft_power_w(v, -10.0, alt, regen)
    assert recovered == pytest.approx(level - P.weight_n * 10.0) and recovered < 0
    assert electrical_power_w(recovered, regen) == pytest.approx(recovered * P.efficiency)
    assert electrical_power_w(level, P) == pytest.approx(level / 0.9)


def test_shapes_broadcast_over_env_and_aircraft_axes():
    v = np.full((3, 4), 30.0)
    vs = np.zeros((3, 4))
    vs[0, 1] = 7.62
    alt = np.full((3, 4), 600.0)
    out = shaft_power_w(v, vs, alt, P)
    assert out.shape == (3, 4)
    assert out[0, 1] - out[0, 0] == pytest.approx(P.weight_n * 7.62)


@pytest.mark.parametrize(
    "field, value", [("mass_kg", 0.0), ("efficiency", 1.5), ("solidity", float("nan")),
                     ("descent_floor", -0.1), ("tip_speed_mps", True)],
)  # fmt: skip
def test_bad_parameters_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        P.with_(**{field: value})


def test_step_energy_matches_the_instantaneous_model_at_constant_vertical_speed():
    from quietsky.energy import step_energy_j

    v, vs, dt, h0 = 30.0, 2.0, 4.0, 400.0
    n = 4000  # fine midpoint integration of the instantaneous power over the step
    t = (np.arange(n) + 0.5) * dt / n
    fine = electrical_energy_j(v, vs, h0 + vs * t, dt / n, P).sum()
    total, change = step_energy_j(v, h0, h0 + vs * dt, dt, P)
    assert total == pytest.approx(fine, rel=1e-6)
    assert change == pytest.approx(P.weight_n * vs * dt / P.efficiency, rel=1e-6)
    level_total, level_change = step_energy_j(v, h0, h0, dt, P)
    assert level_change == 0.0 and level_total == pytest.approx(level_power_w(v, h0, P) * dt / 0.9)
    # a steep descent saves at most 75 % of the level energy
    _, saved = step_energy_j(v, h0, h0 - 60.0, dt, P)
    assert saved == pytest.approx(-0.75 * level_power_w(v, h0 - 30.0, P) * dt / 0.9)


# -- in the simulator and the scenario (issue 18 item 2) -----------------------------------------


def _fly(path, action):
    from quietsky.network import build_network
    from quietsky.scenario import load_scenario
    from quietsky.sim.core import Simulator

    net = build_network(load_scenario(str(path)))
    sim = Simulator(net, 2)
    while not sim.state.finished.all():
        sim.step(np.full((2, sim.max_aircraft), action))
    return net, sim


@pytest.mark.parametrize("action, layer", [(1, 0), (2, -1)])
def test_vertical_energy_is_m_g_h_over_eta_per_aircraft(crossing_scenario, action, layer):
    """hold-lowest (1) climbs only from the ground to the lowest layer, always-climb (2) to the
    top one: the energy above level flight of every aircraft is exactly W h / eta."""
    net, sim = _fly(crossing_scenario, action)
    ms = sim.metrics
    expected = P.weight_n * net.layers_m[layer] / P.efficiency
    np.testing.assert_allclose(ms.energy_change_j, expected, rtol=1e-9)
    s = sim.episode_result(0)["scalars"]
    n = net.num_aircraft
    assert s["altitude_changes"] == (0 if action == 1 else n * (net.num_layers - 1))
    assert s["energy_kwh"] == pytest.approx(ms.energy_j[0].sum() / J_PER_KWH)
    assert s["energy_per_flight_kwh"] == pytest.approx(s["energy_kwh"] / n)
    assert s["energy_altitude_share"] == pytest.approx(n * expected / ms.energy_j[0].sum())
    # level flight at ~60 kt for the whole flight time is the bulk of it
    ft = ms.flight_time_s[0]
    level_kwh = (ms.energy_j[0] - ms.energy_change_j[0]) / J_PER_KWH
    cruise = level_power_w(60 * KT_TO_MPS, net.layers_m[layer], P) / P.efficiency * ft / J_PER_KWH
    np.testing.assert_allclose(level_kwh, cruise, rtol=0.1)


def test_a_checkpointed_env_without_energy_fields_restores_them_empty(crossing_scenario):
    from quietsky.env.vector import EnvConfig, VectorEnv
    from quietsky.metrics import LATER_METRICS

    env = VectorEnv(EnvConfig(scenario=str(crossing_scenario)), 2)
    env.reset(seed=0)
    for _ in range(30):
        env.step(np.full((2, env.max_aircraft), 2))
    state = env.get_state()
    assert env.sim.metrics.energy_j.sum() > 0
    old = {k: v for k, v in state.items() if k.removeprefix("metrics.") not in LATER_METRICS}
    env.set_state(old)
    assert env.sim.metrics.energy_j.sum() == 0 and env.sim.metrics.altitude_changes.sum() == 0
    env.step(np.full((2, env.max_aircraft), 1))
    assert env.sim.metrics.energy_j.sum() > 0


def test_the_scenario_names_its_power_model(tmp_path, crossing_scenario):
    from quietsky.scenario import ScenarioError, load_scenario

    text = crossing_scenario.read_text()
    assert (
        load_scenario(str(crossing_scenario)).performance.power_model == "nasa-quad-6pax-electric"
    )
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("[aircraft]\n", '[aircraft]\npower_model = "jetpack"\n'))
    with pytest.raises(ScenarioError, match=r"power_model.*nasa-quad-6pax-electric.*jetpack"):
        load_scenario(str(bad))
    named = tmp_path / "named.toml"
    named.write_text(
        text.replace("[aircraft]\n", '[aircraft]\npower_model = "nasa-quad-6pax-electric"\n')
    )
    # naming the default keeps the content hash that older runs recorded
    assert (
        load_scenario(str(named)).content_hash()
        == load_scenario(str(crossing_scenario)).content_hash()
    )


# -- the energy reward term (issue 18 item 3) ------------------------------------------------------


def _episode_terms(crossing_scenario, action, **env):
    from quietsky.env.vector import EnvConfig, VectorEnv

    v = VectorEnv(EnvConfig(scenario=str(crossing_scenario), **env), 1)
    v.reset(seed=0)
    totals, out = [], {"noise": [], "sep": [], "energy": [], "acted": []}
    for _ in range(60):
        _, rew, _, _, info = v.step(np.full((1, v.max_aircraft), action))
        totals.append(rew.copy())
        out["noise"].append(info["reward_noise"].copy())
        out["sep"].append(info["reward_separation"].copy())
        out["energy"].append(info["reward_energy"].copy())
        out["acted"].append(info["acted"].copy())
    return np.array(totals), {k: np.array(x) for k, x in out.items()}, v


def test_zero_energy_weight_is_the_two_weight_reward_bit_for_bit(crossing_scenario):
    a, ta, _ = _episode_terms(crossing_scenario, 2, rho=0.3)
    b, tb, _ = _episode_terms(crossing_scenario, 2, rho=0.3, energy_weight=0.0)
    assert a.tobytes() == b.tobytes()
    assert (ta["energy"] > 0).any()  # the term is measured, just not weighted


def test_the_power_term_on_the_simplex(crossing_scenario):
    rho, we = 0.3, 0.2
    total, t, v = _episode_terms(crossing_scenario, 2, rho=rho, energy_weight=we)
    acted = t["acted"]
    expect = np.where(
        acted, -rho * t["noise"] - we * t["energy"] - (1 - rho - we) * t["sep"], 0.0
    ).astype(np.float32)
    np.testing.assert_array_equal(total, expect)
    # a full-rate climb step reads about 1 (the scale is W vs_max T / eta), level flight 0
    e = t["energy"][acted]
    assert 0.9 < e.max() <= 1.0 + 1e-9 and (np.abs(e) < 1e-12).any()


def test_the_per_climb_term_counts_climbs_begun(crossing_scenario):
    total, t, v = _episode_terms(
        crossing_scenario, 2, rho=0.3, energy_weight=0.05, energy_term="per-climb"
    )
    climbs = t["energy"].sum()
    assert climbs == v.sim.metrics.altitude_changes.sum() > 0  # always-climb only climbs
    expect = np.where(
        t["acted"], -0.3 * t["noise"] - 0.05 * t["energy"] - 0.7 * t["sep"], 0.0
    ).astype(np.float32)
    np.testing.assert_array_equal(total, expect)


@pytest.mark.parametrize(
    "env, match",
    [({"rho": 0.9, "energy_weight": 0.2}, "<= 1"), ({"energy_weight": -0.1}, "energy_weight"),
     ({"energy_term": "per-climb", "energy_weight": 0.3}, "0.05"),
     ({"energy_term": "watts"}, "energy_term"), ({"reward": "paper", "energy_weight": 0.1}, "paper"),
     ({"rho_input": True, "rho_range": (0.0, 0.9), "energy_weight": 0.2}, "<= 1")],
)  # fmt: skip
def test_energy_weights_off_the_simplex_are_refused(env, match):
    from quietsky.env.vector import EnvConfig
    from quietsky.errors import ConfigError

    with pytest.raises(ConfigError, match=match):
        EnvConfig(**env)

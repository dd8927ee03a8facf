import json

import numpy as np
import pytest

from quietsky.compose import resolve_policy, run_episodes
from quietsky.env.vector import EnvConfig
from quietsky.errors import ConfigError
from quietsky.network import build_network
from quietsky.planning.plan import PlanPolicy, load_plan, make_plan, plan_text
from quietsky.planning.problem import Problem, build_problem, synthetic_problem, windows_of
from quietsky.planning.solve import components, evaluate, solve_greedy, solve_milp
from quietsky.scenario import load_scenario
from tests.builders import scenario_toml


def test_three_flights_in_one_window_get_three_layers():
    cost = np.tile(np.linspace(3.0, 1.0, 5), (3, 1))  # the top layer is the cheapest
    p = Problem(cost, (np.array([0, 1, 2]),), 1000.0, 10.0)
    for sol in (solve_milp(p), solve_greedy(p)):
        assert sorted(sol.layer.tolist()) == [2, 3, 4] and sol.slack == 0


def test_windows_are_the_runs_within_the_headway():
    t = np.array([0.0, 5.0, 9.0, 30.0, 31.0, 60.0])
    ws = windows_of(t, np.arange(6), 10.0)
    assert [w.tolist() for w in ws] == [[0, 1, 2], [3, 4]]


def test_milp_never_worse_than_greedy_and_objectives_check_out(rng):
    for _ in range(100):
        p = synthetic_problem(rng, int(rng.integers(3, 15)), 3, int(rng.integers(1, 12)))
        m, g = solve_milp(p), solve_greedy(p)
        assert m.status == "optimal"
        for sol in (m, g):  # the independent check agrees with the solver's report
            assert evaluate(p, sol.layer) == (pytest.approx(sol.objective), sol.slack)
        assert m.objective <= g.objective + 1e-6 * abs(g.objective)


def test_a_solve_cut_by_the_time_limit_says_so(rng):
    p = synthetic_problem(rng, 400, 5, 600, size=6)
    sol = solve_milp(p, time_limit_s=1e-4)
    assert sol.status == "time_limit"
    assert evaluate(p, sol.layer) == (pytest.approx(sol.objective), sol.slack)


def test_components_are_solved_apart_exactly(rng):
    # two independent halves: their separate optima make the joint optimum
    a = synthetic_problem(rng, 12, 3, 10)
    b = synthetic_problem(rng, 12, 3, 10)
    joint = Problem(
        np.vstack([a.cost, b.cost]),
        a.windows + tuple(w + 12 for w in b.windows),
        max(a.penalty, b.penalty),
        10.0,
    )
    label = components(24, joint.windows)
    assert not set(label[:12]) & set(label[12:])
    m = solve_milp(joint)
    assert m.status == "optimal"
    for part, lo in ((a, 0), (b, 12)):
        sub = solve_milp(Problem(part.cost, part.windows, joint.penalty, 10.0))
        assert evaluate(part, m.layer[lo : lo + 12])[0] == pytest.approx(
            evaluate(part, sub.layer)[0]
        )


def banded_problem(rng, flights, layers=3):
    """Flights in time order, each window a few consecutive flights (like a busy node)."""
    cost = rng.uniform(1, 5, (flights, 1)) * np.linspace(3.0, 1.0, layers)[None, :]
    starts = np.sort(rng.integers(0, flights - 3, flights))
    ws = tuple(np.arange(s, s + int(rng.integers(2, 5))) for s in starts)
    return Problem(cost, ws, 1000.0 * float(cost.max()), 10.0, np.arange(flights, dtype=float))


def test_blocks_keep_the_fixed_flights_slack_and_never_lose_to_greedy(rng):
    for _ in range(20):
        p = banded_problem(rng, int(rng.integers(30, 90)))
        whole = solve_milp(p)
        blocks = solve_milp(p, block_flights=10)
        greedy = solve_greedy(p)
        assert whole.status == "optimal" and blocks.status == "blocks"
        for sol in (whole, blocks):
            assert evaluate(p, sol.layer) == (pytest.approx(sol.objective), sol.slack)
        assert whole.objective <= blocks.objective + 1e-6 * abs(blocks.objective)
        assert blocks.objective <= greedy.objective + 1e-6 * abs(greedy.objective)


def test_a_node_limited_solve_is_deterministic_and_says_so(rng):
    p = synthetic_problem(rng, 30, 5, 60, size=6)  # a root node far from optimal
    a = solve_milp(p, node_limit=1)
    b = solve_milp(p, node_limit=1)
    assert a.status == "node_limit" and np.array_equal(a.layer, b.layer)


def test_plans_are_byte_identical(sa_net):
    a, _ = make_plan(sa_net, "milp")
    b, _ = make_plan(sa_net, "milp")
    assert plan_text(a) == plan_text(b)
    assert a["status"] == "optimal" and a["slack"] == 0


def test_without_separation_the_plan_flies_like_always_climb(sa_net):
    plan, _ = make_plan(sa_net, "milp", headway_s=0.0)
    assert plan["windows"] == 0 and set(plan["layer"].values()) == {sa_net.num_layers - 1}
    cfg = EnvConfig()
    climb = run_episodes(sa_net, resolve_policy("always-climb", sa_net), 1, 0, 1, cfg)
    path = "plan-top.json"
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / path
        p.write_text(plan_text(plan))
        flown = run_episodes(sa_net, PlanPolicy(p, sa_net), 1, 0, 1, cfg)
    assert flown[0].scalars == climb[0].scalars


def three_way_toml() -> str:
    """Three 20 km routes through one point at 60 degrees, all departing at t = 0: they reach
    the crossing together, long after their climbs."""
    ends, links, routes = {}, {}, {}
    for k, ang in enumerate((0.0, 60.0, 120.0)):
        c, s = float(np.cos(np.radians(ang))), float(np.sin(np.radians(ang)))
        a, b = f"A{k}", f"B{k}"
        ends[a], ends[b] = (-10_000.0 * c, -10_000.0 * s), (10_000.0 * c, 10_000.0 * s)
        links[a + b] = (a, b, (-9_800.0 * c, -9_800.0 * s), (9_800.0 * c, 9_800.0 * s))
        routes[a + b] = [a + b]
    return scenario_toml(ends, links, routes, [(r, 0.0) for r in routes], h_accel=3.5)


def test_three_flights_meeting_at_a_node_planned_apart_never_lose_separation(tmp_path):
    scen = tmp_path / "three-way.toml"
    scen.write_text(three_way_toml())
    net = build_network(load_scenario(scen))
    problem = build_problem(net)
    # they meet at the crossing (three crossing points, metres apart after the projection)
    pairs = {tuple(w.tolist()) for w in problem.windows}
    assert {(0, 1), (0, 2), (1, 2)} <= pairs or (0, 1, 2) in pairs
    plan, _ = make_plan(net, "milp")
    assert len(set(plan["layer"].values())) == 3
    path = tmp_path / "plan.json"
    path.write_text(plan_text(plan))
    cfg = EnvConfig(scenario=str(scen))
    (flown,) = run_episodes(net, PlanPolicy(path, net), 1, 0, 1, cfg)
    (climb,) = run_episodes(net, resolve_policy("always-climb", net), 1, 0, 1, cfg)
    assert climb.scalars["clean_los_events"] > 0
    assert flown.scalars["clean_los_events"] == 0 and flown.scalars["paper_los_events"] == 0


def test_load_plan_names_the_bad_field(sa_net, tmp_path):
    plan, _ = make_plan(sa_net, "greedy")
    bad = dict(plan, scenario_sha256="0" * 64)
    p = tmp_path / "p.json"
    p.write_text(json.dumps(bad))
    with pytest.raises(ConfigError, match="scenario_sha256"):
        load_plan(p, sa_net)
    short = dict(plan, layer={k: v for k, v in list(plan["layer"].items())[1:]})
    p.write_text(json.dumps(short))
    with pytest.raises(ConfigError, match="no layer for aircraft"):
        load_plan(p, sa_net)


def test_cli_plan_then_simulate(tmp_path, run_cli):
    out = tmp_path / "plan.json"
    r = run_cli("plan", "--method", "greedy", "--out", out)
    assert r.returncode == 0
    assert "status heuristic" in r.stdout
    r = run_cli(
        "simulate", "--policy", f"plan:{out}", "--episodes", "1", "--num-envs", "1", "--quiet"
    )
    assert r.returncode == 0
    assert f"plan:{out}" in r.stdout


def test_plan_after_dcb_uses_the_delayed_schedule(sa_net):
    plain, _ = make_plan(sa_net, "greedy")
    spaced, _ = make_plan(sa_net, "greedy", dcb_headway_s=10.0)
    # DCB at 10 s spaces every node passage by more than the 9.7 s planning headway
    assert plain["windows"] > 0 and spaced["windows"] == 0
    assert spaced["dcb_headway_s"] == 10.0


def test_receding_horizon_global_and_local(tmp_path):
    from quietsky.env.vector import VectorEnv
    from quietsky.planning.receding import RecedingHorizonPolicy

    scen = tmp_path / "three-way.toml"
    scen.write_text(three_way_toml())
    net = build_network(load_scenario(scen))
    cfg = EnvConfig(scenario=str(scen))
    first = {}
    for info in ("global", "local"):
        pol = RecedingHorizonPolicy(net, info=info)
        env = VectorEnv(cfg, 1, network=net, autoreset=False)
        pol.bind(env)
        obs, _ = env.reset()
        pol.reset(np.ones(1, dtype=bool), [0])
        # the plan at 120 s: the crossing within the horizon, no level change under way
        while env.sim.state.t_s[0] <= 120.0:
            obs, *_ = env.step(pol.act(obs))
        first[info] = pol.target[0].tolist()
    # globally the three get three layers; kilometres apart, none hears another: no separation
    assert len(set(first["global"])) == 3
    assert first["local"] == [net.num_layers - 1] * 3
    for name in ("rh-plan", "rh-plan:info=local"):
        (r,) = run_episodes(net, resolve_policy(name, net), 1, 0, 1, cfg)
        assert r.scalars["clean_los_events"] == 0, name


def test_receding_horizon_keeps_level_changes_under_way(sa_net):
    from quietsky.planning.receding import RecedingHorizonPolicy

    class Watch(RecedingHorizonPolicy):
        checked = 0

        def _plan(self, e):
            st = self.sim.state
            fly = np.flatnonzero(st.airborne[e])
            moving = fly[
                (st.alt_m[e, fly] != st.target_alt_m[e, fly])
                & (st.alt_m[e, fly] >= self.net.layers_m[0])
            ]
            super()._plan(e)
            for s in moving:
                assert self.target[e, st.ac[e, s]] == st.layer[e, s]
                Watch.checked += 1

    pol = Watch(sa_net, method="greedy")
    run_episodes(sa_net, pol, 1, 0, 1, EnvConfig())
    assert Watch.checked > 0


def test_receding_horizon_needs_the_world_state(sa_net):
    from quietsky.planning.receding import RecedingHorizonPolicy

    with pytest.raises(RuntimeError, match="bind"):
        RecedingHorizonPolicy(sa_net).reset(np.ones(1, dtype=bool), [0])
    with pytest.raises(ConfigError, match="rh-plan"):
        resolve_policy("rh-plan:info=everything", sa_net)


def test_energy_weight_pulls_flights_down(sa_net):
    from quietsky.planning.problem import energy_cost_kwh

    e = energy_cost_kwh(sa_net)
    assert e[0, 0] == 0.0 and (np.diff(e[0]) > 0).all()  # climbing higher costs more
    quiet, _ = make_plan(sa_net, "greedy", headway_s=0.0)
    frugal, _ = make_plan(sa_net, "greedy", headway_s=0.0, energy_weight=1e3)
    assert set(quiet["layer"].values()) == {sa_net.num_layers - 1}
    assert set(frugal["layer"].values()) == {0}


def test_population_weights_from_a_generated_city(tmp_path, sa_net):
    from quietsky.experiments.scaling import generated_scenario
    from quietsky.planning.problem import noise_cost, route_zones, zone_population

    net = build_network(load_scenario(generated_scenario(12, 1.0, 2, tmp_path)))
    people = zone_population(net)
    assert people.shape == (net.num_zones,) and (people > 0).all()
    assert people.mean() == pytest.approx(1.0)
    cost = noise_cost(net, "population")
    ones = noise_cost(net, "ones")
    zones = route_zones(net)
    f = 0
    want = people[zones[net.ac_route[f]]].sum() / zones[net.ac_route[f]].size
    np.testing.assert_allclose(cost[f], ones[f] * want)
    plan, _ = make_plan(net, "greedy", weights="population")
    assert plan["weights"] == "population"
    with pytest.raises(ConfigError, match="weights 'population' need a population"):
        noise_cost(sa_net, "population")

"""The batched env: API checker, hand-built states with known answers, arguments (issue 3)."""

import json
from dataclasses import fields

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from quietsky import noise
from quietsky.compose import resolve_policy, run_episodes
from quietsky.env import ENV_ID, ENV_PRESETS, EnvConfig, VectorEnv, make
from quietsky.env.observation import build_observation
from quietsky.errors import ConfigError
from quietsky.network import build_network
from quietsky.scenario import ScenarioError, parse_scenario
from quietsky.units import FT_TO_M
from tests.builders import scenario_toml


def check_obs(obs, K):
    E, A = obs.active.shape
    assert obs.own.shape == (E, A, 5) and obs.own.dtype == np.float32
    assert obs.intr.shape == (E, A, K, 3) and obs.intr.dtype == np.float32
    for arr in (obs.own, obs.intr):
        assert np.isfinite(arr).all() and arr.min() >= 0.0 and arr.max() <= 1.0
    assert not obs.intr[~obs.intr_mask].any()
    assert obs.action_mask[..., 1].all()
    assert not obs.action_mask[~obs.active][:, [0, 2]].any()


def test_the_shipped_checker_passes_on_whole_episodes():
    from quietsky.testing import check_vector_env

    res = check_vector_env(lambda: make(ENV_ID, num_envs=2, rho=0.3), steps=1400)
    assert res.episodes >= 2


def test_checker_full_episodes_with_random_actions():
    env = make(ENV_ID, num_envs=2, rho=0.3)
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    ended, steps = [], 0
    while len(ended) < 2:
        check_obs(obs, 16)
        acts = rng.integers(0, 3, obs.active.shape)
        obs, rew, term, trunc, info = env.step(acts)
        acted = info["acted"]
        assert rew.dtype == np.float32 and np.isfinite(rew).all()
        assert not rew[~acted].any() and (rew[acted] <= 0).all() and (rew >= -1.0).all()
        assert not (term & ~acted).any() and not trunc.any()
        assert np.allclose(
            rew,
            np.where(acted, -0.3 * info["reward_noise"] - 0.7 * info["reward_separation"], 0.0),
            atol=1e-6,
        )
        ended += info["episodes"]
        steps += 1
    assert sorted(e["episode"] for e in ended[:2]) == [0, 1]
    assert all(e["scalars"]["aircraft_done"] == 136 for e in ended)
    assert sorted(env.episode.tolist()) == [2, 3]  # same-step autoreset numbered the next ones


@settings(max_examples=10, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    steps=st.integers(1, 60),
    reset_seed=st.none() | st.integers(0, 2**16),
)
@example(seed=1, steps=200, reset_seed=None)  # the original case
def test_inactive_slots_and_masked_rows_carry_no_information(seed, steps, reset_seed):
    """Whatever is sent to inactive slots, the step's outputs are those of valid actions."""
    env_a = make(num_envs=1)
    env_b = make(num_envs=1)
    obs_a, _ = env_a.reset(seed=reset_seed)
    obs_b, _ = env_b.reset(seed=reset_seed)
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        acts = rng.integers(0, 3, obs_a.active.shape)
        junk = np.where(obs_a.active, acts, rng.integers(-50, 50, acts.shape))  # any value
        out_a = env_a.step(acts)
        out_b = env_b.step(junk)
        obs_a, obs_b = out_a[0], out_b[0]
        for x, y in zip(out_a[1:4], out_b[1:4]):
            assert np.array_equal(x, y)
        for f in ("own", "intr", "intr_mask", "action_mask", "active"):
            assert np.array_equal(getattr(obs_a, f), getattr(obs_b, f))
        assert not obs_a.own[~obs_a.active & ~env_a.sim.state.done_now].any()


@settings(max_examples=10, deadline=None)
@given(
    steps=st.integers(0, 200),
    x_m=st.floats(-1e6, 1e6),
    alt_m=st.floats(-1e4, 1e4),
    action=st.integers(0, 2),
)
@example(steps=150, x_m=1e4, alt_m=777.0, action=2)  # the original case
def test_observation_is_identical_after_garbage_in_free_slots(steps, x_m, alt_m, action):
    env = make(num_envs=1)
    env.reset()
    for _ in range(steps):
        env.step(np.full((1, env.max_aircraft), 2))
    state = env.sim.state
    ref = build_observation(env.sim, env.config.observation)
    free = ~state.used
    state.x_m[free], state.alt_m[free], state.last_action[free] = x_m, alt_m, action
    got = build_observation(env.sim, env.config.observation)
    for f in ("own", "intr", "intr_mask", "action_mask"):
        assert np.array_equal(getattr(ref, f), getattr(got, f))


# -- hand-built states with known answers --------------------------------------------------------


def parallel_lanes(env_kwargs=None):
    """Three aircraft on parallel corridors: AB at y = 0, CD 1 km north, EF 3 km north."""
    L = 12_000.0
    text = scenario_toml(
        {
            "A": (0.0, 0.0),
            "B": (L, 0.0),
            "C": (0.0, 1000.0),
            "D": (L, 1000.0),
            "E": (0.0, 3000.0),
            "F": (L, 3000.0),
            "G": (6000.0, -1500.0),
            "H": (6000.0, 1500.0),
        },
        {
            "AB": ("A", "B", (0.0, 0.0), (L, 0.0)),
            "CD": ("C", "D", (0.0, 1000.0), (L, 1000.0)),
            "EF": ("E", "F", (0.0, 3000.0), (L, 3000.0)),
            "GH": ("G", "H", (6000.0, -1500.0), (6000.0, 1500.0)),
        },
        {"AB": ["AB"], "CD": ["CD"], "EF": ["EF"], "GH": ["GH"]},
        [("AB", 0.0), ("CD", 0.0), ("EF", 0.0), ("GH", 152.0)],
        radius_m=100.0,
    )
    net = build_network(parse_scenario(text, "lanes.toml"))
    return VectorEnv(EnvConfig(**(env_kwargs or {})), 1, network=net), net


def slot_of(env, ac):
    return int(np.flatnonzero(env.sim.state.ac[0] == ac)[0])


def run_until_level(env, climb_ac=None):
    """Hold everyone (the aircraft ``climb_ac`` climbs once it can) until all are level."""
    st = env.sim.state
    while True:
        acts = np.ones((1, env.max_aircraft), dtype=np.int64)
        if climb_ac is not None and (st.ac[0] == climb_ac).any():
            s = slot_of(env, climb_ac)
            if st.alt_m[0, s] == st.target_alt_m[0, s] and st.layer[0, s] == 0:
                acts[0, s] = 2
        out = env.step(acts)
        busy = st.airborne[0] & (st.alt_m[0] != st.target_alt_m[0])
        climbed = climb_ac is None or st.layer[0, slot_of(env, climb_ac)] == 1
        if st.airborne[0].sum() >= 3 and not busy.any() and climbed:
            return out


N1000, N1500, N3000 = (float(noise.sel_db(z)) for z in (1000.0, 1500.0, 3000.0))


@pytest.mark.parametrize("rho", [0.0, 0.5, 1.0])
def test_n_same_and_reward_same_layer(rho):
    env, _ = parallel_lanes({"rho": rho})
    env.reset()
    _, rew, _, _, info = run_until_level(env)
    a, c, e = (slot_of(env, k) for k in (0, 1, 2))
    # AB and CD are 1 km apart at 1000 ft: one same-layer neighbour each; EF is 2 km from CD
    assert info["n_same"][0, [a, c, e]].tolist() == [1, 2, 1]
    assert info["reward_noise"][0, a] == pytest.approx(1.0)  # lowest layer
    assert rew[0, a] == pytest.approx(-rho * 1.0 - (1 - rho) * 0.1, abs=1e-6)
    assert rew[0, c] == pytest.approx(-rho * 1.0 - (1 - rho) * 0.2, abs=1e-6)


@pytest.mark.parametrize("rho", [0.0, 0.5, 1.0])
def test_reward_after_climbing_to_adjacent_layer(rho):
    env, _ = parallel_lanes({"rho": rho})
    env.reset()
    _, rew, _, _, info = run_until_level(env, climb_ac=1)
    a, c = slot_of(env, 0), slot_of(env, 1)
    assert env.sim.state.alt_m[0, c] == pytest.approx(1500 * FT_TO_M)
    assert info["n_same"][0, a] == 0 and info["n_same"][0, c] == 0  # 152.4 m apart
    r_noise = (N1500 - N3000) / (N1000 - N3000)
    assert r_noise == pytest.approx((71.856 - 67.5748) / (74.140 - 67.5748), abs=1e-4)
    assert info["reward_noise"][0, c] == pytest.approx(r_noise)
    assert rew[0, c] == pytest.approx(-rho * r_noise, abs=1e-6)
    assert rew[0, a] == pytest.approx(-rho, abs=1e-6)


def test_reward_noise_clipped_during_take_off():
    env, _ = parallel_lanes()
    env.reset()
    _, _, _, _, info = env.step(np.ones((1, env.max_aircraft), dtype=np.int64))
    a = slot_of(env, 0)
    assert env.sim.state.alt_m[0, a] < 100 * FT_TO_M
    assert info["reward_noise"][0, a] == 1.0
    assert info["n_same"][0, a] == 0  # not counted below the lowest layer
    paper, _ = parallel_lanes({"reward": "paper"})
    paper.reset()
    _, _, _, _, pinfo = paper.step(np.ones((1, paper.max_aircraft), dtype=np.int64))
    z_ft = paper.sim.state.alt_m[0, a] * 3.28084
    n = float(noise.sel_raw_db(z_ft))
    assert pinfo["reward_noise"][0, a] == pytest.approx(
        (n - 67.57481) / (82.26 - 67.57481), abs=1e-4
    )
    assert pinfo["reward_noise"][0, a] > 1.0  # unclipped, as the reference


def intruder_ids(env, obs, ac):
    st = env.sim.state
    s = slot_of(env, ac)
    d = obs.intr[0, s, obs.intr_mask[0, s], 0] * 2500.0
    others = [k for k in range(st.max_aircraft) if st.airborne[0, k] and k != s]
    found = set()
    for dist in d:
        for k in others:
            dd = np.hypot(st.x_m[0, k] - st.x_m[0, s], st.y_m[0, k] - st.y_m[0, s])
            if abs(dd - dist) < 1e-3:
                found.add(int(st.ac[0, k]))
    return found


def test_intruder_sets_all_and_paper_modes():
    for mode, expect_ab, expect_cd in (("all", {1}, {0, 2}), ("paper", set(), set())):
        env, _ = parallel_lanes({"intruder_mode": mode})
        obs, _ = env.reset()
        obs = run_until_level(env)[0]
        assert intruder_ids(env, obs, 0) == expect_ab, mode
        assert intruder_ids(env, obs, 1) == expect_cd, mode
    # a crossing corridor: GH's remaining path crosses AB and CD ahead of both
    env, net = parallel_lanes({"intruder_mode": "paper"})
    obs, _ = env.reset()
    st = env.sim.state
    while not ((st.ac[0] == 3).any() and st.t_s[0] >= 184.0):
        obs = env.step(np.ones((1, env.max_aircraft), dtype=np.int64))[0]
    gh_x = net.vport_xy_m[6, 0]  # the crossing corridor's x
    assert st.x_m[0, slot_of(env, 0)] < gh_x and st.x_m[0, slot_of(env, 1)] < gh_x
    assert intruder_ids(env, obs, 0) == {3}  # AB sees the crossing GH, not the parallel CD
    assert intruder_ids(env, obs, 1) == {3}
    assert intruder_ids(env, obs, 2) == set()  # EF: parallel to CD, GH out of range
    env_all, _ = parallel_lanes({"intruder_mode": "all"})
    obs, _ = env_all.reset()
    while env_all.sim.state.t_s[0] < st.t_s[0]:
        obs = env_all.step(np.ones((1, env_all.max_aircraft), dtype=np.int64))[0]
    assert intruder_ids(env_all, obs, 0) == {1, 3} and intruder_ids(env_all, obs, 1) == {0, 2, 3}


def test_action_mask_during_and_after_level_change():
    env, _ = parallel_lanes()
    env.reset()
    run_until_level(env)
    s = slot_of(env, 0)
    obs = env.obs
    assert obs.action_mask[0, s].tolist() == [False, True, True]  # lowest layer: no descent
    acts = np.ones((1, env.max_aircraft), dtype=np.int64)
    acts[0, s] = 2
    obs = env.step(acts)[0]
    n = 1
    while env.sim.state.alt_m[0, s] != env.sim.state.target_alt_m[0, s]:
        assert obs.action_mask[0, s].tolist() == [False, True, False]
        assert obs.own[0, s, 1] == 1.0
        obs = env.step(acts)[0]  # climb commands during the change have no effect
        n += 1
    assert n == 6 and obs.action_mask[0, s].tolist() == [True, True, True]
    assert env.sim.state.layer[0, s] == 1


def test_masked_actions_error_mode():
    env, _ = parallel_lanes({"masked_actions": "error"})
    env.reset()
    env.step(np.ones((1, env.max_aircraft), dtype=np.int64))
    with pytest.raises(ValueError, match="masked action 2"):
        env.step(np.full((1, env.max_aircraft), 2))


def test_truncation_keeps_final_observation():
    env, _ = parallel_lanes({"max_episode_s": 200.0})
    env.reset()
    while True:
        obs, rew, term, trunc, info = env.step(np.ones((1, env.max_aircraft), dtype=np.int64))
        if info["episodes"]:
            break
    assert trunc[0].sum() == 4 and not term.any()
    fin = info["final_observation"]
    assert fin.own[0, trunc[0], 0].min() > 0.3  # the truncated aircraft, still in flight
    assert info["episodes"][0]["scalars"]["truncated"]
    assert obs.active.sum() == 3  # the new episode's first take-offs


def test_env_matches_simulate_for_baseline(sa_net):
    env = VectorEnv(EnvConfig(), 1, network=sa_net)
    env.reset()
    while True:
        _, _, _, _, info = env.step(np.full((1, env.max_aircraft), 2))
        if info["episodes"]:
            break
    (rec,) = run_episodes(sa_net, resolve_policy("always-climb", sa_net), 1, seed=0)
    ref = {k: v for k, v in rec.scalars.items() if k in info["episodes"][0]["scalars"]}
    assert json.dumps(info["episodes"][0]["scalars"]) == json.dumps(ref)


# -- arguments -------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"rho": 1.5}, r"rho must be a number in \[0, 1\], got 1.5"),
        ({"rho": -0.1}, r"rho must be a number in \[0, 1\]"),
        ({"intruder_mode": "near"}, "intruder_mode must be one of all, paper"),
        ({"num_intruders": 0}, "num_intruders must be >= 1"),
        ({"reward": "sparse"}, "reward must be one of default, paper"),
        ({"masked_actions": "ignore"}, "masked_actions must be one of hold, error"),
        ({"timing": "fast"}, "timing must be one of default, paper"),
    ],
)
def test_invalid_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        EnvConfig(**kwargs)


def test_unknown_scenario_id_and_keyword():
    with pytest.raises(ScenarioError, match="no such built-in scenario"):
        make(scenario="north-dallas")
    with pytest.raises(ValueError, match="unknown env id"):
        make("quietsky/Mars-v0")
    for old in ("quietsky/SouthAustin-v0", "quietsky/SouthAustin-v1"):
        with pytest.warns(UserWarning, match="alias of quietsky/SouthAustin-v2.*motion"):
            env = make(old)  # its motion changed: never silently the new one
        assert env.net.scenario.name == "south-austin"
    with pytest.warns(UserWarning, match="alias of quietsky/Network-v2"):
        assert make("quietsky/Network-v1", scenario="lakeside").net.scenario.name == "lakeside"
    with pytest.raises(TypeError, match="unknown env argument"):
        make(rhoo=0.3)
    with pytest.raises(ValueError, match="num_envs"):
        VectorEnv(EnvConfig(), 0)


def test_presets_load():
    assert set(ENV_PRESETS) == {
        "default", "paper", "rich", "risk", "rich-risk", "rich-route-risk",
        "rich-risk-priority", "rich-route-risk-priority", "rich-risk-plan",
        "rich-route-risk-plan", "rich-risk-los-plan", "rich-risk-jitter",
    }  # fmt: skip
    assert ENV_PRESETS["rich-risk-jitter"].departure_jitter_s == 60.0
    paper = make(num_envs=1, preset="paper")
    assert paper.config.num_intruders == 50 and paper.sim.config.substeps == 1
    obs, _ = paper.reset()
    check_obs(obs, 50)


def test_memory_grows_with_aircraft_not_their_square():
    """100,000 scheduled aircraft in two envs: the state held a [E, A, A] pair array (18.6 GiB);
    now every array is linear in A (issue 11)."""
    import tracemalloc

    from tests.builders import scenario_toml

    text = scenario_toml(
        {"A": (0.0, 0.0), "B": (10000.0, 0.0)},
        {"AB": ("A", "B", (0.0, 0.0), (10000.0, 0.0))},
        {"AB": ["AB"]},
        [("AB", 0.0)],
    )
    text = text.replace(
        'rule = "explicit"\ndepartures = [\n  { route = "AB", time_s = 0.0 },\n]',
        'rule = "round-robin-by-first-link"\nspacing_s = 1.0',
    ).replace("links = ['AB'] }", "links = ['AB'], demand = 100000 }")
    net = build_network(parse_scenario(text, "big.toml"))
    assert net.num_aircraft == 100_000
    tracemalloc.start()
    try:
        env = VectorEnv(EnvConfig(), 2, network=net)
        obs, _ = env.reset()
        for _ in range(30):
            obs, *_ = env.step(np.full((2, env.max_aircraft), 2))
        assert obs.active.sum() > 0
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 400e6, f"{peak / 1e6:.0f} MB"
    for f in fields(env.sim.state):  # no array of the state is [E, A, A]
        v = getattr(env.sim.state, f.name)
        assert not (isinstance(v, np.ndarray) and v.ndim >= 3), f.name


@pytest.mark.parametrize("preset", ["paper", "default"])
def test_state_restored_into_a_fresh_env_continues_bit_for_bit(preset):
    # a checkpoint taken mid-episode (more slots filled than at reset) and restored into a
    # freshly reset env continues exactly as the original (nothing cached survives the restore)
    kw = {"num_envs": 2, "rho": 0.5, "preset": preset}
    a = make(ENV_ID, **kw)
    a.reset(seed=3)
    rng = np.random.default_rng(1)
    for _ in range(120):
        obs, *_ = a.step(rng.integers(0, 3, a.obs.active.shape))
    saved = {k: np.copy(v) for k, v in a.get_state().items()}
    b = make(ENV_ID, **kw)
    b.reset(seed=99)
    obs_b = b.set_state(saved)
    assert np.array_equal(obs_b.own, a.obs.own) and np.array_equal(obs_b.intr, a.obs.intr)
    for _ in range(60):
        acts = rng.integers(0, 3, a.obs.active.shape)
        oa, ra, *_ = a.step(acts)
        ob, rb, *_ = b.step(acts)
        assert np.array_equal(oa.own, ob.own) and np.array_equal(oa.intr, ob.intr)
        assert np.array_equal(ra, rb)


@pytest.mark.parametrize("offset_m, risky", [(0.0, True), (300.0, False)])
def test_risk_term_counts_predicted_conflicts_only(offset_m, risky):
    # head-on at one layer: the count term sees a neighbour either way; the risk term only when
    # the straight-line closest approach falls below d_LOS (same lane), not 300 m apart
    from quietsky.env.observation import pair_table
    from quietsky.env.reward import conflict_counts, same_layer_counts
    from tests.env.test_observation import head_on_sim

    sim = head_on_sim(offset_m)
    st = sim.state
    hold = np.ones((1, sim.max_aircraft), dtype=int)
    while np.hypot(st.x_m[0, 0] - st.x_m[0, 1], st.y_m[0, 0] - st.y_m[0, 1]) > 1500.0:
        sim.step(hold)  # within 60 s of the closest approach (closing at ~62 m/s)
    pairs = pair_table(sim, 2500.0)
    assert same_layer_counts(sim, pairs, 150.0)[0, :2].tolist() == [1, 1]
    assert conflict_counts(sim, pairs, 150.0)[0, :2].tolist() == ([1, 1] if risky else [0, 0])


def test_options_beyond_the_paper_keep_the_paper_preset():
    assert ENV_PRESETS["paper"].obs_features == "base"
    assert ENV_PRESETS["paper"].separation_term == "count"
    with pytest.raises(ValueError, match="separation_term 'risk' needs reward 'default'"):
        ENV_PRESETS["paper"].with_(separation_term="risk")
    env = make(ENV_ID, preset="rich-risk", num_envs=1)
    obs, _ = env.reset(seed=0)
    assert obs.own.shape[-1] == 9 and obs.intr.shape[-1] == 8


def test_departure_jitter_draws_one_schedule_per_episode(sa_net):
    cfg = EnvConfig(departure_jitter_s=60.0)
    two = VectorEnv(cfg, 2, network=sa_net)
    two.reset(seed=3)
    st, base = two.sim.state, two.sim.dep_time_s
    assert not np.array_equal(st.dep_time_s[0], st.dep_time_s[1])
    for e in range(2):
        moved = st.dep_time_s[e] - base
        assert np.all(np.abs(moved) <= 60.0 + 1e-9) and np.any(np.abs(moved) > 30.0)
    one = VectorEnv(cfg, 1, network=sa_net)
    one.reset(seed=3)  # episode 0 of seed 3: the same schedule however many envs run
    assert np.array_equal(one.sim.state.dep_time_s[0], st.dep_time_s[0])
    two.reset(episode_seeds=[7, 7])  # an episode's own seed decides
    assert np.array_equal(st.dep_time_s[0], st.dep_time_s[1])
    plain = VectorEnv(EnvConfig(), 1, network=sa_net)
    plain.reset(seed=3)
    assert np.array_equal(plain.sim.state.dep_time_s[0], base)  # no jitter: the scenario's


def test_departure_jitter_episodes_do_not_depend_on_num_envs(sa_net):
    cfg = EnvConfig(departure_jitter_s=60.0)
    p = resolve_policy("always-climb", sa_net)
    a = run_episodes(sa_net, p, 3, seed=5, num_envs=1, env_config=cfg)
    b = run_episodes(sa_net, p, 3, seed=5, num_envs=2, env_config=cfg)
    for ra, rb in zip(a, b):
        assert ra.scalars == rb.scalars
    assert a[0].scalars != a[1].scalars  # episodes differ (always-climb's would not)


@pytest.mark.parametrize("bad", [-1.0, float("inf"), float("nan"), True, "60"])
def test_departure_jitter_must_be_a_finite_number(bad):
    with pytest.raises(ConfigError, match="departure_jitter_s must be a number >= 0"):
        EnvConfig(departure_jitter_s=bad)


def test_departure_jitter_needs_dcb_off():
    with pytest.raises(ConfigError, match="departure_jitter_s needs DCB off"):
        EnvConfig(departure_jitter_s=30.0, dcb_headway_s=60.0)

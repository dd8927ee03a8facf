"""The second built-in scenario, ``lakeside``: nothing may assume South Austin (issue 13).

Lakeside differs from South Austin in every parameter a shortcut could hard-code: 4 layers from
800 ft (below the reference's 1,000 ft), 80 kt, a 120 m LOS distance, a 2 km communication
range, 400 m goal distance, ambient levels up to 68 dB. Each metric and CLI path runs on it.
"""

import json

import numpy as np
import pytest

from quietsky.compose import resolve_policy, run_episodes
from quietsky.env import ENV_ID, ENV_PRESETS, make, parallel_env
from quietsky.env.observation import ambient_scale_db
from quietsky.env.reward import default_vertical_threshold_m
from quietsky.metrics import paper_gate_ft
from quietsky.network import build_network
from quietsky.scenario import builtin_scenarios, load_scenario
from quietsky.units import FT_TO_M


@pytest.fixture(scope="module")
def lk():
    return build_network(load_scenario("lakeside"))


def scalars(net, policy, n=2, preset="default", **kw):
    cfg = ENV_PRESETS[preset].with_(scenario="lakeside", **kw)
    return [r.scalars for r in run_episodes(net, resolve_policy(policy, net), n, 0, n, cfg)]


def test_it_is_built_in_and_unlike_south_austin(lk):
    assert builtin_scenarios() == ["lakeside", "south-austin"]
    sc = lk.scenario
    assert sc.layers_ft == (800.0, 1300.0, 1800.0, 2300.0)
    assert sc.performance.cruise_cas_kt == 80.0 and sc.separation.los_distance_m == 120.0
    assert sc.num_aircraft == 64 and lk.zone_ambient_db.max() > 60.0


def test_scenario_derived_gates_and_scales(lk):
    # everything that was 1,000 ft, 3,000 ft, 150 m or 40-60 dB comes from the scenario
    assert paper_gate_ft(lk.scenario.layers_ft) == pytest.approx(800.0, abs=0.01)
    assert default_vertical_threshold_m(lk) == 120.0  # the LOS distance, below the spacing
    lo, hi = ambient_scale_db(lk.zone_ambient_db)
    assert lo == 40.0 and hi == 70.0  # zones of 61-68 dB no longer all read 1.0
    sa = build_network(load_scenario("south-austin"))
    assert paper_gate_ft(sa.scenario.layers_ft) == pytest.approx(1000.0, abs=0.01)
    assert default_vertical_threshold_m(sa) == 150.0 and ambient_scale_db(sa.zone_ambient_db) == (
        40.0,
        60.0,
    )  # South Austin keeps the reference's values (bit-identical results)


@pytest.mark.parametrize("preset", ["default", "paper"])
def test_the_loudest_policy_reads_loudest_in_both_protocols(lk, preset):
    # issue 13: with a 1,000 ft gate, aircraft at 800 ft were silent and hold-lowest read 0 dB
    low = scalars(lk, "hold-lowest", preset=preset)[0]
    high = scalars(lk, "always-climb", preset=preset)[0]
    for k in ("paper_median_noise_increase_db", "clean_median_noise_increase_db"):
        assert low[k] > high[k] > 0.0, k
    assert low["paper_zones_with_values"] > 0
    assert high["paper_top_layer_fraction"] > 0.5 > low["paper_top_layer_fraction"]
    assert low["aircraft_done"] == 64 and not low["truncated"]


def test_paper_reward_on_lakeside(lk):
    env = make(ENV_ID, scenario="lakeside", preset="paper", rho=1.0)
    obs, _ = env.reset(seed=0)
    seen = []
    for _ in range(60):
        obs, rew, *_, info = env.step(np.full(obs.active.shape, 1))
        lvl = env.sim.state.alt_m == 800 * FT_TO_M
        if (lvl & obs.active).any():
            # the lowest layer is the noisiest: R_noise normalised to the top layer (2300 ft)
            seen.append(info["reward_noise"][lvl & obs.active])
    assert seen and np.all(np.concatenate(seen) > 0.0)


def test_pettingzoo_and_ids(lk):
    pz = parallel_env(scenario="lakeside")
    assert pz.metadata["name"] == "quietsky_lakeside_v2"
    obs, _ = pz.reset(seed=1)
    while pz.agents:
        obs, *_ = pz.step({a: 2 for a in pz.agents})
    assert pz.last_episode["scalars"]["aircraft_done"] == 64


def test_a_south_austin_policy_is_at_least_as_safe_as_random_here(lk):
    # observation scaling transfers: the shipped rho = 0 policy (trained on South Austin) flown
    # greedily on Lakeside has no more losses of separation than random there
    from quietsky.agent.policy import load_policy
    from quietsky.pretrained import resolve

    policy, cfg = load_policy(resolve("pretrained:rho=0"), greedy=True, max_threads=1)
    env_cfg = cfg.env.with_(scenario="lakeside")
    learned = [r.scalars for r in run_episodes(lk, policy, 2, 0, 2, env_cfg)]
    rand = [r.scalars for r in run_episodes(lk, resolve_policy("random", lk), 16, 0, 16, env_cfg)]
    mean = lambda rows, k: float(np.mean([r[k] for r in rows]))  # noqa: E731
    for k in ("clean_los_events", "paper_los_events"):
        assert mean(learned, k) <= mean(rand, k), k


@pytest.mark.slow
def test_every_cli_path_runs_on_lakeside(tmp_path, run_cli):
    def cli(*args):
        return run_cli(*args, via="script", check=True).stdout

    out = cli("scenario", "show", "lakeside")
    assert "4: 800, 1300, 1800, 2300 ft" in out
    out = cli("simulate", "--scenario", "lakeside", "--policy", "always-climb", "--episodes", "1")
    assert "lakeside · always-climb" in out and "share at 800 ft" in out
    cli("simulate", "--scenario", "lakeside", "--episodes", "1", "--timing", "paper")
    cli(
        "train", "--rho", "0.5", "--scenario", "lakeside", "--updates", "1", "--threads", "1",
        "--out", str(tmp_path / "run"), "--quiet",
    )  # fmt: skip
    out = cli(
        "evaluate", "--policy", str(tmp_path / "run" / "last.pt"), "--episodes", "1",
        "--threads", "1",
    )  # fmt: skip
    assert "lakeside" in out
    cli(
        "sweep", "--rho", "0", "--seeds", "1", "--updates", "1", "--episodes", "1",
        "--scenario", "lakeside", "--out", str(tmp_path / "sweep"), "--workers", "1", "--quiet",
    )  # fmt: skip
    rows = (tmp_path / "sweep" / "results.csv").read_text().splitlines()
    assert len(rows) > 1 and "lakeside" in json.dumps(
        json.loads((tmp_path / "sweep" / "sweep.json").read_text())
    )
    cli(
        "replay", "--scenario", "lakeside", "--policy", "layer-by-route", "--no-gif",
        "--out", str(tmp_path / "replay"),
    )  # fmt: skip
    cli(
        "noise-map", "--scenario", "lakeside", "--policy", "always-climb", "--grid-m", "500",
        "--out", str(tmp_path / "map"),
    )  # fmt: skip
    cli("export", "bluesky", "lakeside", "--out", str(tmp_path / "lk.scn"))
    assert "CRE" in (tmp_path / "lk.scn").read_text()

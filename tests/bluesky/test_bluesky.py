"""The BlueSky backend (issue 6). Needs the extra quietsky[bluesky]; CI installs it and sets
QUIETSKY_REQUIRE_BLUESKY=1 so these tests cannot be skipped there."""

import contextlib
import io
import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest

from quietsky.network import build_network
from quietsky.scenario import load_scenario
from tests.builders import crossing_toml

try:
    import bluesky  # noqa: F401

    HAVE = True
except ImportError:
    HAVE = False

if not HAVE and os.environ.get("QUIETSKY_REQUIRE_BLUESKY") == "1":
    pytest.fail("bluesky-simulator is required here but not installed", pytrace=False)
need = pytest.mark.skipif(not HAVE, reason="bluesky-simulator not installed (quietsky[bluesky])")


@pytest.fixture(scope="module")
def sess():
    from quietsky.bluesky.session import session

    with contextlib.redirect_stdout(io.StringIO()):
        s = session(1.0)
    yield s
    s.reset()


@need
@pytest.mark.slow
def test_exported_south_austin_loads_and_creates_all_aircraft(sess, sa_net, tmp_path):
    from quietsky.bluesky.export import export_scenario

    path = export_scenario(sa_net, tmp_path / "sa.scn")
    words = {ln.split(">", 1)[1].split()[0] for ln in path.read_text().splitlines() if ">" in ln}
    assert words <= sess.commands
    sess.command("IC", str(path))
    created, routes = set(), {}
    t = sess.bs.traf
    for _ in range(1805):
        sess.step()
        for i, acid in enumerate(t.id):
            if acid not in routes:
                routes[acid] = list(t.ap.route[i].wpname)
        created |= set(t.id)
    replies = sess.check_replies()
    assert all("Opened" in r for r in replies), replies
    assert created == set(sa_net.ac_ids)
    sc = sa_net.scenario
    for k, acid in enumerate(sa_net.ac_ids):
        route = sc.routes[sa_net.ac_route[k]]
        expect = [f"{route.links[0]}2"] + [f"{lid}{e}" for lid in route.links[1:] for e in "12"]
        assert routes[acid] == expect, acid
    sess.reset()
    sess.command("IC", "")  # leave the scenario
    sess.check_replies(allow=("ic", "scenario", "file"))


@need
def test_unknown_and_rejected_commands_are_reported(sess):
    from quietsky.bluesky.session import BlueSkyError

    with pytest.raises(BlueSkyError, match="no command 'FOOBAR'"):
        sess.command("FOOBAR", "1")
    sess.command("ADDWPT", "NOSUCHAC", "30.2", "-97.7", now=True)
    with pytest.raises(BlueSkyError, match="rejected a command: .*NOSUCHAC"):
        sess.check_replies()


@need
@pytest.mark.parametrize("policy", ["always-climb", "layer-by-route"])
@pytest.mark.slow
def test_validate_sim_within_tolerances(sess, sa_net, policy):
    from quietsky.bluesky.validate import compare_episode, comparison_rows, format_rows
    from quietsky.compose import resolve_policy

    with contextlib.redirect_stdout(io.StringIO()):
        run = compare_episode(sa_net, lambda: resolve_policy(policy, sa_net), 0, None, policy)
    rows, ok = comparison_rows([run])
    assert ok, format_rows(rows)
    by = {r.quantity: r for r in rows}
    assert by["altitude-profile RMSE"].ok and by["median per-aircraft flight time"].ok


def test_replay_flies_the_first_runs_commands(sa_net):
    # no BlueSky needed: the second run on the built-in backend too. Its policy (hold-lowest)
    # only decides what is counted; the commands flown are the first run's (random's)
    from quietsky.bluesky.validate import compare_episode, comparison_rows
    from quietsky.compose import resolve_policy

    def pair():
        it = iter([resolve_policy("random", sa_net), resolve_policy("hold-lowest", sa_net)])
        return lambda: next(it)

    run = compare_episode(sa_net, pair(), 0, None, "x", "replay", backend="builtin")
    (tq, rq), (tb, rb) = run["builtin"], run["bluesky"]
    assert json.dumps(rq["scalars"]) == json.dumps(rb["scalars"])
    assert np.array_equal(tq.alt_m, tb.alt_m)
    st = run["decisions"]
    assert st.unmatched == 0 and 0 < st.differ < st.compared
    assert run["against"] > 0  # random reverses level changes right after captures
    rows, ok = comparison_rows([run])
    assert ok and any(r.quantity.startswith("commands replayed") for r in rows)
    closed = compare_episode(sa_net, pair(), 0, None, "x", "closed-loop", backend="builtin")
    assert "decisions" not in closed
    assert closed["bluesky"][1]["scalars"] != closed["builtin"][1]["scalars"]
    with pytest.raises(ValueError, match="decisions must be one of replay, closed-loop"):
        compare_episode(sa_net, pair(), 0, None, "x", "open")


@need
def test_one_bluesky_per_process(sess, sa_net):
    from quietsky.bluesky.backend import BlueSkySimulator
    from quietsky.bluesky.session import BlueSkyError

    with pytest.raises(BlueSkyError, match="num_envs must be 1"):
        BlueSkySimulator(sa_net, 2)
    a = BlueSkySimulator(sa_net, 1)
    with pytest.raises(BlueSkyError, match="already in use"):
        BlueSkySimulator(sa_net, 1)
    a.close()
    BlueSkySimulator(sa_net, 1).close()


@need
@pytest.mark.slow
def test_several_envs_run_as_processes_with_identical_results(crossing_scenario):
    from quietsky.compose import resolve_policy, run_episodes
    from quietsky.env.vector import EnvConfig

    p = crossing_scenario
    net = build_network(load_scenario(str(p)))
    cfg = EnvConfig(scenario=str(p), backend="bluesky")
    with contextlib.redirect_stdout(io.StringIO()):
        seq = run_episodes(
            net, resolve_policy("random", net), 3, seed=5, num_envs=1, env_config=cfg
        )
        par = run_episodes(
            net, resolve_policy("random", net), 3, seed=5, num_envs=2, env_config=cfg
        )
    assert [json.dumps(r.scalars) for r in seq] == [json.dumps(r.scalars) for r in par]


@need
@pytest.mark.slow
def test_learned_policy_runs_in_bluesky_end_to_end(tmp_path, tiny_checkpoint, run_cli):
    res = {}
    for backend in ("builtin", "bluesky"):
        r = run_cli(
            "evaluate", "--policy", tiny_checkpoint, "--episodes", "2", "--greedy",
            "--sim-backend", backend, "--out", tmp_path / backend, "--quiet",
            via="script", timeout=600,
        )  # fmt: skip
        assert r.returncode == 0, r.stderr
        res[backend] = json.loads((tmp_path / backend / "summary.json").read_text())["metrics"]
    for key in ("aircraft_done", "flight_time_mean_s", "clean_median_noise_increase_db"):
        a, b = res["builtin"][key]["mean"], res["bluesky"][key]["mean"]
        assert b == pytest.approx(a, rel=0.03, abs=0.3), key


def test_missing_extra_gives_a_clear_message(tmp_path, run_cli):
    fake = tmp_path / "fake"
    fake.mkdir()
    (fake / "bluesky.py").write_text("raise ImportError('not installed')\n")
    env = {**os.environ, "PYTHONPATH": f"{fake}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    r = run_cli(
        "simulate",
        "--backend",  # the hidden old spelling of --sim-backend still works
        "bluesky",
        "--episodes",
        "1",
        "--quiet",
        via="module",
        env=env,
    )
    assert r.returncode == 2
    assert "pip install 'quietsky[bluesky]'" in r.stderr, r.stderr
    r = run_cli("validate-sim", via="module", env=env)
    assert r.returncode == 2 and "quietsky[bluesky]" in r.stderr


@need
def test_export_replays_a_recorded_episode(sess, tmp_path, crossing_scenario):
    from quietsky.bluesky.export import export_scenario
    from quietsky.compose import record_episode, resolve_policy

    p = crossing_scenario
    net = build_network(load_scenario(str(p)))
    traj, _ = record_episode(
        net, resolve_policy("always-climb", net), 0, policy_name="always-climb"
    )
    scn = export_scenario(net, tmp_path / "x.scn", traj)
    lines = scn.read_text().splitlines()
    alts = [ln for ln in lines if ">ALT " in ln]
    assert len(alts) == net.num_aircraft * 5  # to 1000 ft at creation, then 4 climbs each
    sess.reset()
    sess.command("IC", str(scn))
    seen = set()
    for _ in range(700):
        sess.step()
        seen |= set(sess.bs.traf.id)
    assert seen == set(net.ac_ids)
    assert all("Opened" in r for r in sess.check_replies())
    traf = sess.bs.traf  # every aircraft was sent up to the top layer, as recorded
    assert traf.ntraf == net.num_aircraft
    assert np.allclose(traf.selalt[: traf.ntraf], 3000 * 0.3048)
    sess.reset()


@need
@pytest.mark.slow
def test_validate_sim_paper_timing_within_tolerances(run_cli):
    # the paper timing against BlueSky in paper mode (4 s steps: its own process), for a
    # baseline and a shipped learned policy
    r = run_cli(
        "validate-sim", "--timing", "paper", "--policy", "always-climb", "--policy",
        "pretrained:rho=0", via="module", timeout=600,
    )  # fmt: skip
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stdout.count("all within tolerance") == 2
    assert "LOS events, paper" in r.stdout and "paper altitude share, 3000ft" in r.stdout


@need
@pytest.mark.parametrize(
    "old, new, match",
    [
        ('type = "EC35"', 'type = "XX99"', "no performance model for aircraft type 'XX99'"),
        ('type = "EC35"', 'type = "B738"', "'B738' is a fixed-wing type"),
        ("horizontal_accel_mps2 = 3.5", "horizontal_accel_mps2 = 1.5", "is 1.5 m/s\\^2: BlueSky"),
        ("vertical_accel_mps2 = 1.524", "vertical_accel_mps2 = 2.0", "= 2: BlueSky changes"),
        ("cruise_cas_kt = 60.0", "cruise_cas_kt = 200.0", "exceeds 'EC35''s maximum"),
    ],
    ids=["unknown-type", "fixed-wing", "h-accel", "v-accel", "too-fast"],
)
def test_bluesky_refuses_aircraft_it_cannot_fly(sess, tmp_path, old, new, match):
    from quietsky.bluesky.backend import BlueSkySimulator
    from quietsky.bluesky.session import BlueSkyError

    text = crossing_toml()
    assert old in text
    p = tmp_path / "x.toml"
    p.write_text(text.replace(old, new))
    net = build_network(load_scenario(str(p)))
    with pytest.raises(BlueSkyError, match="BlueSky cannot fly this scenario's aircraft") as e:
        BlueSkySimulator(net, 1)
    assert re.search(match, str(e.value)), str(e.value)
    assert sess.bs.traf.ntraf == 0  # the probe aircraft is gone


@need
def test_bluesky_flies_the_scenarios_vertical_speed(sess, tmp_path):
    # a slower climb than EC35's 7.62 m/s: BlueSky's envelope follows the scenario
    from quietsky.bluesky.backend import BlueSkySimulator

    p = tmp_path / "x.toml"
    p.write_text(
        crossing_toml().replace("max_vertical_speed_mps = 7.62", "max_vertical_speed_mps = 3.0")
    )
    net = build_network(load_scenario(str(p)))
    sim = BlueSkySimulator(net, 1)
    try:
        for _ in range(30):
            sim.step(np.ones((1, sim.max_aircraft), dtype=int))
        vs = sim.state.vs_mps[sim.state.airborne]
        assert vs.size and vs.max() <= 3.0 + 1e-9
    finally:
        sim.close()


@need
@pytest.mark.parametrize("timing", ["default", "paper"])
@pytest.mark.slow
def test_validate_sim_on_the_second_built_in_scenario(timing, run_cli):
    # 80 kt, 800-2300 ft, 120 m LOS: BlueSky flies the scenario's aircraft, not South Austin's
    r = run_cli(
        "validate-sim", "--scenario", "lakeside", "--timing", timing, "--policy", "always-climb",
        via="module", timeout=600,
    )  # fmt: skip
    assert r.returncode == 0, r.stdout + r.stderr
    assert "validate-sim · lakeside · always-climb" in r.stdout
    assert "all within tolerance" in r.stdout


@need
@pytest.mark.slow
def test_bluesky_work_directory_is_removed_at_exit():
    code = (
        "import contextlib, io\n"
        "from quietsky.bluesky.session import session\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    s = session(1.0)\n"
        "assert s.workdir.exists()\n"
        "print(s.workdir)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    from pathlib import Path

    workdir = Path(res.stdout.strip().splitlines()[-1])
    assert workdir.name.startswith("quietsky-bluesky-") and not workdir.exists()

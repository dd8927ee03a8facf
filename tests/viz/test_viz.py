"""Replays and noise maps (issue 7)."""

import json
import os
import shutil
import subprocess

import numpy as np
import pytest

from quietsky import noise
from quietsky.compose import record_episode, resolve_policy
from quietsky.network import build_network
from quietsky.scenario import parse_scenario
from quietsky.viz.noise_map import compute_grid
from quietsky.viz.trajectory import Trajectory
from tests.builders import quietsky_process, scenario_toml

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
REQUIRE_BROWSER = os.environ.get("QUIETSKY_REQUIRE_BROWSER") == "1"
C = noise.BUILTIN_NPD["L-centreline"]


# -- noise-map golden tests ------------------------------------------------------------------------


def test_overhead_at_1000ft_gives_the_npd_value():
    a, b = noise.flight_segments([np.array([[-8000.0, 0, 304.8], [8000.0, 0, 304.8]])])
    slant, elev = noise.closest_approach(np.array([[0.0, 0.0]]), a, b)
    assert slant[0, 0] == pytest.approx(304.8)
    assert elev[0, 0] == pytest.approx(np.pi / 2)
    sel = noise.event_levels_db(slant, elev, C)
    assert sel[0, 0] == pytest.approx(74.140, abs=5e-4)
    assert noise.hourly_leq_db(sel)[0] == pytest.approx(74.140 - 35.563, abs=1e-3)


def test_levels_fall_with_distance_from_the_track():
    a, b = noise.flight_segments([np.array([[-8000.0, 0, 304.8], [8000.0, 0, 304.8]])])
    rec = np.stack([np.zeros(8), np.array([0, 100, 300, 600, 1200, 2500, 5000, 9000.0])], axis=1)
    slant, elev = noise.closest_approach(rec, a, b)
    sel = noise.event_levels_db(slant, elev, C)[:, 0]
    assert np.all(np.diff(sel) < 0)
    assert np.allclose(slant[:, 0], np.hypot(rec[:, 1], 304.8))


def test_two_identical_passages_add_3_01_db():
    track = np.array([[-8000.0, 0, 304.8], [8000.0, 0, 304.8]])
    a, b = noise.flight_segments([track, track.copy()])
    rec = np.array([[0.0, 0.0], [0.0, 700.0]])
    one = noise.hourly_leq_db(noise.event_levels_db(*noise.closest_approach(rec, a[:1], b[:1]), C))
    two = noise.hourly_leq_db(noise.event_levels_db(*noise.closest_approach(rec, a, b), C))
    assert np.allclose(two - one, 10 * np.log10(2), atol=1e-9)
    assert 10 * np.log10(2) == pytest.approx(3.0103, abs=1e-4)


def test_side_curve_blending():
    from quietsky.scenario import NPDCurve

    side = NPDCurve("L-side", 80.0, 3.21, -2.62)
    d = np.array([[1000.0], [1000.0]])
    e = np.array([[np.pi / 2], [0.0]])
    lv = noise.event_levels_db(d, e, C, side)
    assert lv[0, 0] == pytest.approx(noise.sel_db(1000 / 0.3048, C))
    assert lv[1, 0] == pytest.approx(noise.sel_db(1000 / 0.3048, side))


def test_simplify_path_keeps_shape():
    t = np.linspace(0, 1, 200)[:, None]
    straight = np.hstack([t * 1e4, 0 * t, 300 + 0 * t])
    assert len(noise.simplify_path(straight)) == 2
    bent = np.vstack([straight, straight[-1] + np.hstack([0 * t, t * 5e3, 0 * t])])
    assert len(noise.simplify_path(bent)) == 3


def test_grid_over_a_hand_built_scenario():
    text = scenario_toml(
        {"A": (0.0, 0.0), "B": (12000.0, 0.0)},
        {"AB": ("A", "B", (0.0, 0.0), (12000.0, 0.0))},
        {"AB": ["AB"]},
        [("AB", 0.0)],
    )
    net = build_network(parse_scenario(text, "one.toml"))
    traj, _ = record_episode(net, resolve_policy("hold-lowest", net), 0, policy_name="hold-lowest")
    grid = compute_grid(traj, net, 250.0)
    assert grid.flights == 1
    # on the track, away from take-off and arrival: the level-flight value at 1000 ft
    ix = np.argmin(np.abs(grid.x_m - (net.leg_start_xy_m[0, 0] + 6000)))
    iy = np.argmin(np.abs(grid.y_m - net.leg_start_xy_m[0, 1]))
    assert grid.leq_db[iy, ix] == pytest.approx(74.14 - 35.563, abs=0.6)
    col = grid.leq_db[:, ix]
    assert np.all(np.diff(col[iy:]) < 1e-9) and np.all(np.diff(col[: iy + 1]) > -1e-9)


# -- trajectories and replays ------------------------------------------------------------------


def _replay(out, *extra):
    # the run_cli fixture's subprocess (a module-scoped fixture cannot use run_cli itself)
    p = quietsky_process("replay", "--policy", "always-climb", "--out", out, *extra, timeout=600)
    assert p.returncode == 0, p.stderr
    return out


@pytest.fixture(scope="module")
def city_replay(tmp_path_factory, city):
    return _replay(tmp_path_factory.mktemp("replay") / "city", "--scenario", str(city))


def _check_replay(stem, scenario: str, aircraft: int, min_gif_bytes: int) -> None:
    for suffix in (".gif", ".html", ".traj.npz"):
        assert stem.with_name(stem.name + suffix).exists(), suffix
    gif = stem.with_name(stem.name + ".gif").read_bytes()
    assert gif[:6] in (b"GIF87a", b"GIF89a") and len(gif) > min_gif_bytes
    html = stem.with_name(stem.name + ".html").read_text()
    assert "http://" not in html and "https://" not in html  # nothing fetched from the network
    traj = Trajectory.load(stem.with_name(stem.name + ".traj.npz"))
    assert traj.meta["scenario"] == scenario and len(set(traj.ac.tolist())) == aircraft
    assert traj.los_step.size > 0


@pytest.mark.slow
def test_replay_writes_gif_html_and_trajectory(city_replay):
    _check_replay(city_replay, "test", 24, 10_000)


@pytest.mark.slow
def test_replay_of_south_austin(tmp_path):
    _check_replay(_replay(tmp_path / "sa"), "south-austin", 136, 50_000)


def _chromium(args, tmp_path):
    return subprocess.run(
        [
            CHROMIUM,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--no-first-run",
            "--disable-extensions",
            f"--user-data-dir={tmp_path}",
            *args,
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )


@pytest.mark.slow
def test_html_replay_loads_and_draws_in_headless_chromium(city_replay, tmp_path):
    if CHROMIUM is None:
        if REQUIRE_BROWSER:
            pytest.fail("chromium is required here (QUIETSKY_REQUIRE_BROWSER=1) but not found")
        pytest.skip("chromium not installed")
    page = city_replay.with_name(city_replay.name + ".html").resolve().as_uri()
    dom = _chromium(["--dump-dom", page], tmp_path / "a").stdout
    assert "<title>quietsky replay: ready (" in dom, dom[:300]
    shot = tmp_path / "shot.png"
    _chromium(["--window-size=1150,880", f"--screenshot={shot}", page], tmp_path / "b")
    import matplotlib.image as mpimg

    img = (mpimg.imread(shot)[..., :3] * 255).astype(int)
    top = np.array([0xD6, 0x27, 0x28])  # the 3000 ft colour: always-climb aircraft
    aircraft = (np.abs(img - top).sum(axis=-1) < 40).sum()
    corridors = (np.abs(img - np.array([0xB0, 0xB0, 0xB0])).sum(axis=-1) < 20).sum()
    zones = (np.abs(img - np.array([0xE8, 0xE8, 0xE8])).sum(axis=-1) < 6).sum()
    assert aircraft > 200, aircraft  # a dozen aircraft dots (~600 pixels when written)
    assert corridors > 500 and zones > 20000, (corridors, zones)


def test_trajectory_round_trip_and_bad_files(tmp_path):
    text = scenario_toml(
        {"A": (0.0, 0.0), "B": (6000.0, 0.0)},
        {"AB": ("A", "B", (0.0, 0.0), (6000.0, 0.0))},
        {"AB": ["AB"]},
        [("AB", 0.0), ("AB", 30.0)],
    )
    net = build_network(parse_scenario(text, "t.toml"))
    traj, res = record_episode(net, resolve_policy("always-climb", net), 3, policy_name="ac")
    p = traj.save(tmp_path / "t.traj.npz")
    back = Trajectory.load(p)
    assert back.meta == traj.meta
    assert all(np.array_equal(getattr(back, k), getattr(traj, k)) for k in ("step", "ac", "x_m"))
    assert res["scalars"]["aircraft_done"] == 2
    (tmp_path / "bad.npz").write_bytes(b"nope")
    with pytest.raises(ValueError, match="not a readable quietsky trajectory"):
        Trajectory.load(tmp_path / "bad.npz")
    # readable but edited into values no recording has: refused, not mapped
    z = dict(np.load(p))
    for key, change, match in (
        ("alt_m", lambda v: v * np.nan, "'alt_m' holds non-finite"),
        ("ac", lambda v: v + 10**6, "'ac' names aircraft beyond the 2"),
        ("step", lambda v: v - 5, "'step' holds values a recording cannot have"),
    ):
        np.savez(tmp_path / "edited.traj.npz", **{**z, key: change(z[key])})
        with pytest.raises(ValueError, match=match):
            Trajectory.load(tmp_path / "edited.traj.npz")


def test_noise_map_compare_cli(tmp_path, city, run_cli):
    out = tmp_path / "nm"
    p = run_cli(
        "noise-map", "--policy", "hold-lowest", "--compare", "always-climb", "--scenario", city,
        "--grid-m", "200", "--out", out, via="script", timeout=600,
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    for name in (
        "noise_map.png",
        "noise_map_compare.png",
        "noise_map_difference.png",
        "noise_grid.csv",
        "noise_grid_compare.csv",
        "noise_map.json",
        "areas.md",
    ):
        assert (out / name).exists(), name
    summary = json.loads((out / "noise_map.json").read_text())
    a, b = summary["map"]["area_above_km2"], summary["compare"]["area_above_km2"]
    assert b["50"] < a["50"]  # climbing quietens the city
    table = (out / "areas.md").read_text()
    assert "> 45 dB(A)" in table and "> 55 dB(A)" in table
    header = (out / "noise_grid.csv").read_text().splitlines()[0]
    assert header == "lat_deg,lon_deg,x_m,y_m,leq_db"
    p = run_cli("noise-map", "--policy", "hold-lowest", "--grid-m", "0", "--out", out, via="script")
    assert p.returncode == 2 and "argument --grid-m: expected a finite number in (0" in p.stderr

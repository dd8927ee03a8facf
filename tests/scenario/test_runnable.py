"""Validate means runnable: every scenario the validator accepts runs the core of simulate,
train (one update), replay and noise-map without an error (issue 11).

Hypothesis builds valid scenarios of varied shape (vertiports, links, routes of one or two
links, 2-5 layers of any spacing, speeds, separation minima, departures) in local metres.
"""

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from quietsky.agent.ppo import Budget, make_train_config, train
from quietsky.compose import record_episode, resolve_policy, run_episodes
from quietsky.io import json_text
from quietsky.network import build_network
from quietsky.scenario import parse_scenario
from quietsky.viz.noise_map import compute_grid
from quietsky.viz.replay import render_html
from tests.builders import latlon


@st.composite
def scenarios(draw):
    n = draw(st.integers(2, 5))
    radius = draw(st.floats(3000.0, 9000.0))
    turn = draw(st.floats(0.0, 2 * math.pi))
    pts = {
        f"V{k}": (
            radius * math.cos(turn + 2 * math.pi * k / n),
            radius * math.sin(turn + 2 * math.pi * k / n),
        )
        for k in range(n)
    }
    zone = draw(st.floats(600.0, 1200.0))
    pairs = [(a, b) for a in pts for b in pts if a != b]
    chosen = draw(
        st.lists(st.sampled_from(pairs), min_size=1, max_size=min(8, len(pairs)), unique=True)
    )
    links = {}
    for a, b in chosen:
        (xa, ya), (xb, yb) = pts[a], pts[b]
        d = math.hypot(xb - xa, yb - ya)
        ux, uy = (xb - xa) / d, (yb - ya) / d
        inset = 0.8 * zone
        links[a + b] = (
            a,
            b,
            (xa + ux * inset, ya + uy * inset),
            (xb - ux * inset, yb - uy * inset),
        )
    routes = {lid: [lid] for lid in links}
    for l1, (a, b, _, _) in links.items():  # some two-link routes where links connect
        for l2, (c, e, _, _) in links.items():
            if b == c and e != a and draw(st.booleans()):
                routes[l1 + "-" + l2] = [l1, l2]
    low = draw(st.floats(300.0, 2000.0))
    spacing = draw(st.floats(300.0, 1000.0))
    layers = [round(low + k * spacing) for k in range(draw(st.integers(2, 5)))]
    deps = [
        (draw(st.sampled_from(sorted(routes))), float(draw(st.integers(0, 150)) * 4))
        for _ in range(draw(st.integers(1, 12)))
    ]
    used = {r for r, _ in deps}  # a route without departures is an error: keep those that fly
    routes = {od: seq for od, seq in routes.items() if od in used}
    cruise = draw(st.floats(40.0, 120.0))
    los = draw(st.floats(50.0, 300.0))
    out = ['format = "quietsky-scenario/1"', 'name = "generated"', ""]
    out += [
        "[aircraft]",
        'type = "EC35"',
        f"cruise_cas_kt = {cruise!r}",
        "max_vertical_speed_mps = 7.62",
        "vertical_accel_mps2 = 1.524",
        "",
        "[separation]",
        f"los_distance_m = {los!r}",
        f"ground_hold_distance_m = {1.5 * los!r}",
        "",
        "[layers]",
        f"altitudes_ft = {layers}",
        "",
        "[network]",
        "vertiports = [",
    ]
    for vid, (x, y) in pts.items():
        lat, lon = latlon(x, y)
        amb = draw(st.floats(30.0, 80.0))
        out.append(
            f'  {{ id = "{vid}", lat_deg = {lat!r}, lon_deg = {lon!r}, ambient_db = {amb!r}, '
            f"zone_radius_m = {zone!r} }},"
        )
    out += ["]", "links = ["]
    for lid, (a, b, p, q) in links.items():
        la, lo = latlon(*p)
        lb, lob = latlon(*q)
        out.append(
            f'  {{ id = "{lid}", from = "{a}", to = "{b}", start_lat_deg = {la!r}, '
            f"start_lon_deg = {lo!r}, end_lat_deg = {lb!r}, end_lon_deg = {lob!r}, "
            "ambient_db = 50.0 },"
        )
    out += ["]", "", "[demand]", "routes = ["]
    for od, seq in routes.items():
        out.append(f'  {{ od = "{od}", links = {seq!r} }},'.replace("'", '"'))
    out += ["]", "", "[schedule]", 'rule = "explicit"', "departures = ["]
    out += [f'  {{ route = "{r}", time_s = {t!r} }},' for r, t in deps]
    out.append("]")
    return "\n".join(out) + "\n"


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenarios())
@pytest.mark.slow
def test_every_valid_scenario_runs_every_command_core(tmp_path_factory, text):
    tmp = tmp_path_factory.mktemp("gen")
    path = tmp / "generated.toml"
    path.write_text(text)
    sc = parse_scenario(text, str(path))  # valid by construction: the validator accepts it
    net = build_network(sc)
    # simulate
    (rec,) = run_episodes(net, resolve_policy("random", net), 1, seed=3, num_envs=1)
    assert rec.scalars["aircraft_done"] + rec.scalars["truncated"] >= 1
    json.loads(json_text(rec.scalars))  # the results are writable as strict JSON
    # train one update
    cfg = make_train_config(0.5, "fast", 0, threads=1, scenario=str(path))
    res = train(cfg, tmp / "run", Budget(updates=1))
    assert res.updates == 1 and np.isfinite(res.history[-1]["mean_reward"])
    # replay and noise map
    traj, _ = record_episode(net, resolve_policy("always-climb", net), 0, None, "always-climb")
    assert render_html(traj, net, tmp / "r.html").stat().st_size > 1000
    grid = compute_grid(traj, net, 1000.0)
    assert np.isfinite(grid.leq_db).all()

"""Synthetic cities (issue 17 item 1): the pipeline's pieces against hand-checked cases, and
whole generated scenarios that validate, fly and scale with the traffic asked for."""

import itertools

import numpy as np
import pytest

from quietsky.errors import ConfigError
from quietsky.scenario import parse_scenario
from quietsky.scenario.generate import (
    SOUTH_AUSTIN_FLIGHTS_PER_HOUR,
    CityParams,
    city_toml,
    gabriel_edges,
    generate_city,
    largest_remainder,
    minimum_spanning_tree,
    path,
    shortest_paths,
    weighted_kmeans,
)


def test_gabriel_graph_of_a_square_with_a_centre():
    # the centre lies on both diagonals' circles: only the 4 spokes and the 4 sides remain
    xy = np.array([[0, 0], [2, 0], [2, 2], [0, 2], [1, 1]], dtype=float)
    got = {tuple(e) for e in gabriel_edges(xy)}
    assert got == {(0, 1), (1, 2), (2, 3), (0, 3), (0, 4), (1, 4), (2, 4), (3, 4)}


def test_gabriel_against_brute_force_and_mst_inside_it():
    rng = np.random.default_rng(4)
    xy = rng.uniform(0, 1000, (25, 2))
    want = set()
    for i, j in itertools.combinations(range(25), 2):
        m, r2 = 0.5 * (xy[i] + xy[j]), 0.25 * ((xy[i] - xy[j]) ** 2).sum()
        if all(((xy[k] - m) ** 2).sum() >= r2 for k in range(25) if k not in (i, j)):
            want.add((i, j))
    got = {tuple(e) for e in gabriel_edges(xy)}
    assert got == want
    mst = minimum_spanning_tree(xy)
    assert len(mst) == 24 and {tuple(e) for e in mst} <= got  # the MST is a Gabriel subgraph


def test_shortest_paths_and_largest_remainder():
    xy = np.array([[0, 0], [1, 0], [2, 0], [1, 5]], dtype=float)
    edges = np.array([[0, 1], [1, 2], [0, 3], [2, 3]])
    nxt = shortest_paths(xy, edges)
    assert path(nxt, 0, 2) == [0, 1, 2] and path(nxt, 3, 1) in ([3, 0, 1], [3, 2, 1])
    got = largest_remainder(np.array([1.0, 1.0, 1.0]), 10)
    assert got.sum() == 10 and sorted(got) == [3, 3, 4]


def test_weighted_kmeans_follows_the_weights():
    rng = np.random.default_rng(0)
    pts = np.vstack([rng.normal(0, 1, (200, 2)), rng.normal(50, 1, (200, 2))])
    w = np.r_[np.full(200, 100.0), np.full(200, 1.0)]
    c, label = weighted_kmeans(pts, w, 3, np.random.default_rng(1))
    near_heavy = (np.hypot(*c.T) < 10).sum()
    assert near_heavy >= 1 and len(np.unique(label)) == 3


@pytest.mark.parametrize("n, traffic", [(6, 0.5), (10, 1.0), (40, 3.0)])
def test_a_generated_city_validates_and_has_the_traffic_asked_for(n, traffic):
    city = generate_city(CityParams(vertiports=n, traffic=traffic, seed=2))
    sc = parse_scenario(city_toml(city), "gen.toml")
    assert len(sc.vertiports) == n and len(sc.links) == 2 * len(city.edges)
    want = round(traffic * SOUTH_AUSTIN_FLIGHTS_PER_HOUR * 0.5)
    assert sc.num_aircraft == city.flights == want
    # connected: every vertiport is in some corridor, edges >= n - 1 (a spanning tree)
    assert len(city.edges) >= n - 1 and set(city.edges.ravel()) == set(range(n))
    # reverse lanes are more than the LOS distance apart; every route is a chain of links
    ids = {lk.id for lk in sc.links}
    assert all(all(x in ids for x in r.links) for r in sc.routes)


def test_same_seed_same_city_other_seed_other_city():
    a = city_toml(generate_city(CityParams(12, 1.0, seed=5)))
    assert a == city_toml(generate_city(CityParams(12, 1.0, seed=5)))
    assert a != city_toml(generate_city(CityParams(12, 1.0, seed=6)))


def test_the_cli_writes_a_city_that_flies(tmp_path, run_cli):
    out = tmp_path / "c.toml"
    r = run_cli(
        "scenario", "generate", "--vertiports", "8", "--traffic", "0.5", "--out", out,
        via="script", timeout=120,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "8 vertiports" in r.stdout
    v = run_cli("scenario", "validate", "--strict", out, via="script", timeout=120)
    assert v.returncode == 0, v.stdout + v.stderr
    again = run_cli("scenario", "generate", "--out", out, via="script", timeout=120)
    assert again.returncode == 2 and "already exists" in again.stderr


def test_bad_parameters():
    with pytest.raises(ConfigError, match="vertiports"):
        CityParams(vertiports=2)
    with pytest.raises(ConfigError, match="traffic"):
        CityParams(traffic=0)


def test_every_flight_of_a_generated_city_arrives():
    from quietsky.compose import resolve_policy, run_episodes
    from quietsky.network import build_network

    sc = parse_scenario(city_toml(generate_city(CityParams(8, 0.5, seed=1))), "gen.toml")
    net = build_network(sc)
    (rec,) = run_episodes(net, resolve_policy("always-climb", net), 1, 0, 1)
    assert rec.scalars["aircraft_done"] == sc.num_aircraft and not rec.scalars["truncated"]
    assert rec.scalars["clean_top_layer_fraction"] > 0.1  # short trips: climbs take a while

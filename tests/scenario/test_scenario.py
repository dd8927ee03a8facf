"""Built-in scenario content and the schedule rule (issue 2 acceptance 2 and 5)."""

import collections

import pytest

from quietsky.scenario import builtin_scenarios, load_scenario, parse_scenario
from quietsky.scenario.schedule import round_robin_by_first_link

# The departure table of the issue, by time: routes in aircraft-index order.
ISSUE_SCHEDULE = {
    0: "AABC AAHP SAHL SAWL PPHP MKBC BCHL HPAA PPAA WLAA HLSA WLSA BCSA HPPP HLBC",
    120: "AAPP AAWL SAHP SABC PPHL MKPP BCAA HPSA HLPP PPAA WLAA WLSA BCSA HPPP HLBC",
    240: "PPMK BCMK AABC AAHP SAHL SAWL MKBC HPAA HLSA PPAA WLAA WLSA BCSA HPPP HLBC",
    360: "AAPP AAWL SAHP SABC PPHP MKPP BCHL HPSA HLPP PPAA WLAA WLSA BCSA HPPP HLBC",
    480: "PPHL BCAA AABC AAHP SAHL SAWL MKBC HPAA HLSA WLSA BCSA HPPP",
    600: "PPMK BCMK AAPP AAWL SAHP SABC MKPP HPSA HLPP WLSA BCSA HPPP",
    720: "PPHP BCHL AABC AAHP SAHL SAWL MKBC HPAA HLSA",
    840: "PPHL BCAA AAPP AAWL SAHP SABC MKPP HPSA HLPP",
    960: "PPMK BCMK AABC AAHP SAHL SAWL HPAA HLSA",
    1080: "PPHP BCHL SAHP SABC HPSA AABC AAHP HLSA",
    1200: "PPHL BCAA SAHL SAWL HPAA AABC",
    1320: "PPMK BCMK SAHP SABC HPSA AABC",
    1440: "PPHP BCAA",
    1560: "PPHP BCAA",
    1680: "BCAA",
    1800: "BCAA",
}


def test_builtin_listed():
    assert "south-austin" in builtin_scenarios()


def test_south_austin_counts(south_austin):
    sc = south_austin
    assert len(sc.vertiports) == 10
    assert len(sc.links) == 38
    assert sc.layers_ft == (1000.0, 1500.0, 2000.0, 2500.0, 3000.0)
    assert len(sc.routes) == 26
    assert sc.num_aircraft == 136
    times = sorted({d.time_s for d in sc.departures})
    assert len(times) == 16 and times[0] == 0 and times[-1] == 1800


def test_schedule_matches_issue_table_exactly(south_austin):
    by_time = collections.defaultdict(list)
    for d in sorted(south_austin.departures, key=lambda d: (d.time_s, d.index)):
        by_time[int(d.time_s)].append(d.route)
    assert {t: " ".join(r) for t, r in by_time.items()} == ISSUE_SCHEDULE


def test_schedule_ids_and_first_link_spacing(south_austin):
    sc = south_austin
    assert sorted(d.index for d in sc.departures) == list(range(136))
    assert all(d.id == f"P{d.route}{d.index}" for d in sc.departures)
    first = {r.od: r.links[0] for r in sc.routes}
    groups = collections.defaultdict(list)
    for d in sc.departures:
        groups[first[d.route]].append((d.index, d.time_s))
    sizes = {k: len(v) for k, v in groups.items()}
    assert sizes["BCWL"] == 16 and sizes["PPSV"] == 14 and sizes["HLHP"] == 4
    for members in groups.values():
        times = [t for _, t in sorted(members)]
        assert times == [120.0 * k for k in range(len(times))]


def test_round_robin_rule_small():
    from quietsky.scenario import Route

    deps = round_robin_by_first_link(
        [Route("X1", ("L1",), 2), Route("X2", ("L1",), 1), Route("Y", ("L2",), 2)], 60.0, 10.0
    )
    assert [(d.id, d.time_s) for d in deps] == [
        ("PX10", 10.0),
        ("PY2", 10.0),
        ("PX21", 70.0),
        ("PY4", 70.0),
        ("PX13", 130.0),
    ]


def test_load_by_path_equals_by_name(tmp_path, south_austin):
    from importlib import resources

    text = (resources.files("quietsky.scenario") / "data" / "south-austin.toml").read_text()
    p = tmp_path / "copy.toml"
    p.write_text(text)
    sc = load_scenario(str(p))
    assert sc.content_hash() == south_austin.content_hash()
    assert sc.source == str(p)


def test_content_hash_changes_with_content(south_austin):
    from importlib import resources

    text = (resources.files("quietsky.scenario") / "data" / "south-austin.toml").read_text()
    assert parse_scenario(text).content_hash() == south_austin.content_hash()
    changed = text.replace("spacing_s = 120.0", "spacing_s = 60.0")
    assert parse_scenario(changed).content_hash() != south_austin.content_hash()


def test_route_vertiports(south_austin):
    sc = south_austin
    r = sc.routes[sc.route_index["AABC"]]
    assert sc.route_vertiports(r) == ("AA", "SA", "PP", "BC")


def test_unknown_scenario_name():
    from quietsky.scenario import ScenarioError

    with pytest.raises(ScenarioError, match="no such built-in scenario"):
        load_scenario("south-boston")


def test_population_keys_keep_the_scenario_hash_and_are_checked(tmp_path):
    from quietsky.scenario import ScenarioError, load_scenario
    from tests.builders import crossing_toml

    text = crossing_toml()
    p = tmp_path / "a.toml"
    p.write_text(text)
    base = load_scenario(str(p))
    assert all(z.population is None for z in (*base.vertiports, *base.links))
    p.write_text(text.replace("zone_radius_m = ", "population = 1200, zone_radius_m = ", 1))
    sc = load_scenario(str(p))
    assert sc.vertiports[0].population == 1200.0 and sc.vertiports[1].population is None
    assert sc.content_hash() != base.content_hash()  # a key without a value changes nothing:
    assert load_scenario("south-austin").content_hash().startswith("3e83fccf1aaa7b20")
    p.write_text(text.replace("zone_radius_m = ", "population = -5, zone_radius_m = ", 1))
    with pytest.raises(ScenarioError, match="'population': expected a number of people"):
        load_scenario(str(p))

"""Bad scenario files fail with a message naming the file, the table row and the key (acceptance 6)."""

import re

import pytest

from quietsky.scenario import (
    ScenarioError,
    ScenarioWarning,
    load_scenario_file,
    parse_scenario,
    parse_scenario_with_warnings,
)

BASE = """\
format = "quietsky-scenario/1"
name = "mini"

[aircraft]
type = "EC35"
cruise_cas_kt = 60.0
max_vertical_speed_mps = 7.62
vertical_accel_mps2 = 1.524

[layers]
altitudes_ft = [1000, 1500, 2000]

[network]
vertiports = [
  { id = "AA", lat_deg = 30.20, lon_deg = -97.70, ambient_db = 50, zone_radius_m = 1200.0 },
  { id = "BB", lat_deg = 30.30, lon_deg = -97.70, ambient_db = 45, zone_radius_m = 1200.0 },
  { id = "CC", lat_deg = 30.30, lon_deg = -97.80, ambient_db = 45, zone_radius_m = 1200.0 },
]
links = [
  { id = "AABB", from = "AA", to = "BB", start_lat_deg = 30.21, start_lon_deg = -97.70, end_lat_deg = 30.29, end_lon_deg = -97.70, ambient_db = 50 },
  { id = "BBCC", from = "BB", to = "CC", start_lat_deg = 30.30, start_lon_deg = -97.71, end_lat_deg = 30.30, end_lon_deg = -97.79, ambient_db = 50 },
  { id = "CCAA", from = "CC", to = "AA", start_lat_deg = 30.29, start_lon_deg = -97.79, end_lat_deg = 30.21, end_lon_deg = -97.71, ambient_db = 50 },
]

[demand]
routes = [
  { od = "AACC", links = ["AABB", "BBCC"], demand = 2 },
  { od = "CCAA", links = ["CCAA"], demand = 1 },
]

[schedule]
rule = "round-robin-by-first-link"
spacing_s = 120.0
"""


def load(text: str, tmp_path, name: str = "bad.toml"):
    p = tmp_path / name
    p.write_text(text)
    return load_scenario_file(p)


def fails(text: str, tmp_path, *fragments: str) -> ScenarioError:
    with pytest.raises(ScenarioError) as info:
        load(text, tmp_path)
    msg = str(info.value)
    assert "bad.toml" in msg, msg
    for f in fragments:
        assert re.search(f, msg), f"{f!r} not in {msg!r}"
    return info.value


def test_base_is_valid(tmp_path):
    sc = load(BASE, tmp_path)
    assert sc.num_aircraft == 3 and len(sc.routes) == 2


def test_unknown_vertiport(tmp_path):
    text = BASE.replace('from = "BB", to = "CC"', 'from = "BB", to = "XX"')
    fails(
        text,
        tmp_path,
        r"\[network\] links\[1\] \('BBCC'\), line 21",
        "key 'to'",
        "unknown vertiport 'XX'",
    )


def test_unknown_link(tmp_path):
    text = BASE.replace('links = ["CCAA"]', 'links = ["CCAB"]')
    fails(
        text,
        tmp_path,
        r"\[demand\] routes\[1\] \('CCAA'\), line 28",
        "key 'links'",
        "unknown link 'CCAB'",
    )


def test_route_links_must_connect(tmp_path):
    text = BASE.replace('links = ["AABB", "BBCC"]', 'links = ["AABB", "CCAA"]')
    fails(
        text,
        tmp_path,
        r"routes\[0\] \('AACC'\)",
        "key 'links'",
        "ends at 'BB'",
        "starts at 'CC'",
        "must connect",
    )


@pytest.mark.parametrize(
    "old,new,where,what",
    [
        (
            '{ id = "BB", lat_deg = 30.30',
            '{ id = "AA", lat_deg = 30.30',
            r"vertiports\[1\]",
            "duplicate vertiport id 'AA'",
        ),
        ('{ id = "BBCC"', '{ id = "AABB"', r"links\[1\]", "duplicate link id 'AABB'"),
        ('{ od = "CCAA"', '{ od = "AACC"', r"routes\[1\]", "duplicate route od 'AACC'"),
    ],
)
def test_duplicate_ids(tmp_path, old, new, where, what):
    fails(BASE.replace(old, new, 1), tmp_path, where, what, "first defined at")


@pytest.mark.parametrize("value", ["-1", "2.5", "true", '"two"'])
def test_bad_demand(tmp_path, value):
    text = BASE.replace("demand = 2 }", f"demand = {value} }}")
    fails(text, tmp_path, r"routes\[0\] \('AACC'\)", "key 'demand'", "non-negative integer")


def test_integral_float_demand_is_accepted(tmp_path):
    assert load(BASE.replace("demand = 2 }", "demand = 2.0 }"), tmp_path).num_aircraft == 3


@pytest.mark.parametrize(
    "old,new,key",
    [
        ("lat_deg = 30.30, lon_deg = -97.80", "lat_deg = 95.0, lon_deg = -97.80", "lat_deg"),
        ("lat_deg = 30.30, lon_deg = -97.80", "lat_deg = 30.30, lon_deg = -197.80", "lon_deg"),
    ],
)
def test_coordinates_out_of_range(tmp_path, old, new, key):
    fails(
        BASE.replace(old, new),
        tmp_path,
        r"vertiports\[2\] \('CC'\), line 17",
        f"key '{key}'",
        r"expected a (latitude|longitude) in degrees in \[-",
    )


def test_link_coordinates_out_of_range(tmp_path):
    fails(
        BASE.replace("end_lat_deg = 30.29", "end_lat_deg = -91"),
        tmp_path,
        r"links\[0\] \('AABB'\)",
        "key 'end_lat_deg'",
        "latitude",
    )


@pytest.mark.parametrize("layers", ["[1000, 1000, 2000]", "[1500, 1000]", "[0, 1000]"])
def test_layers_not_strictly_increasing(tmp_path, layers):
    text = BASE.replace("altitudes_ft = [1000, 1500, 2000]", f"altitudes_ft = {layers}")
    fails(
        text,
        tmp_path,
        r"\[layers\]",
        "key 'altitudes_ft'",
        "(strictly increasing|altitudes in \\(0)",
    )


def test_missing_row_key(tmp_path):
    text = BASE.replace("lat_deg = 30.20, ", "")
    fails(text, tmp_path, r"vertiports\[0\] \('AA'\), line 15", "missing required key 'lat_deg'")


def test_missing_table(tmp_path):
    text = BASE.replace("[aircraft]", "[aircraftt]")
    fails(text, tmp_path, "top level", "unknown key 'aircraftt'")
    text = BASE.split("[aircraft]")[0] + "[layers]" + BASE.split("[layers]")[1]
    fails(text, tmp_path, "top level", "missing required key 'aircraft'")


def test_unknown_row_key(tmp_path):
    text = BASE.replace(
        "ambient_db = 45, zone_radius_m", "ambient_db = 45, height_m = 3, zone_radius_m", 1
    )
    fails(
        text, tmp_path, r"vertiports\[1\] \('BB'\)", "unknown key 'height_m'", "expected keys: id"
    )


def test_unknown_table_key(tmp_path):
    text = BASE.replace("cruise_cas_kt = 60.0", "cruise_cas_kt = 60.0\ncruise_tas_kt = 61.0")
    fails(text, tmp_path, r"\[aircraft\]", "unknown key 'cruise_tas_kt'")


def test_schedule_names_unknown_route(tmp_path):
    text = (
        BASE.replace(
            'rule = "round-robin-by-first-link"\nspacing_s = 120.0\n',
            'rule = "explicit"\ndepartures = [\n  { route = "AACC", time_s = 0 },\n'
            '  { route = "ZZZZ", time_s = 60 },\n]\n',
        )
        .replace(", demand = 2 }", " }")
        .replace(", demand = 1 }", " }")
    )
    fails(
        text,
        tmp_path,
        r"\[schedule\] departures\[1\] \('ZZZZ'\), line \d+",
        "key 'route'",
        "unknown route 'ZZZZ'",
    )


def test_explicit_schedule_valid_and_demand_mismatch(tmp_path):
    text = BASE.replace(
        'rule = "round-robin-by-first-link"\nspacing_s = 120.0\n',
        'rule = "explicit"\ndepartures = [\n  { route = "AACC", time_s = 30 },\n'
        '  { route = "CCAA", time_s = 0, id = "X1" },\n]\n',
    )
    fails(text, tmp_path, r"routes\[0\] \('AACC'\)", "key 'demand'", "does not match the 1")
    ok = text.replace(", demand = 2 }", " }").replace(", demand = 1 }", " }")
    sc = load(ok, tmp_path)
    assert [(d.id, d.time_s) for d in sc.departures] == [("X1", 0.0), ("PAACC0", 30.0)]


def test_unknown_schedule_rule(tmp_path):
    fails(
        BASE.replace('"round-robin-by-first-link"', '"poisson"'),
        tmp_path,
        r"\[schedule\]",
        "key 'rule'",
        "expected one of",
    )


def test_syntax_error_has_line_number(tmp_path):
    text = BASE.replace("cruise_cas_kt = 60.0", "cruise_cas_kt = = 60.0")
    fails(text, tmp_path, "TOML syntax error", "line 6")


def test_wrong_type(tmp_path):
    fails(
        BASE.replace("cruise_cas_kt = 60.0", 'cruise_cas_kt = "fast"'),
        tmp_path,
        r"\[aircraft\]",
        "key 'cruise_cas_kt'",
        "expected a finite number",
    )


def test_wrong_format_id(tmp_path):
    fails(BASE.replace("quietsky-scenario/1", "quietsky-scenario/9"), tmp_path, "key 'format'")


def test_file_not_found(tmp_path):
    with pytest.raises(ScenarioError, match="nope.toml: file not found"):
        load_scenario_file(tmp_path / "nope.toml")


def test_errors_from_text_name_the_given_file():
    with pytest.raises(ScenarioError, match="^given.toml: "):
        parse_scenario(BASE.replace("[layers]", "[layer]"), "given.toml")


# -- values that used to validate and then crash a command (issue 11) ----------------------------


@pytest.mark.parametrize(
    "old,new,fragments",
    [
        ("[1000, 1500, 2000]", "[1000, nan, 2000]", ["key 'altitudes_ft'", "finite numbers"]),
        ("[1000, 1500, 2000]", "[1000, inf]", ["key 'altitudes_ft'", "finite numbers"]),
        ("[1000, 1500, 2000]", "[1000, 200000]", ["altitudes in \\(0, 20,000\\] ft"]),
        ("[1000, 1500, 2000]", "[1000]", ["at least 2 layers"]),
        ("demand = 2 }", "demand = 0 }", ["key 'demand'", r"demand in \[1, 200000\]"]),
        ("demand = 2 }", "demand = 1000000000000 }", ["key 'demand'", r"\[1, 200000\]"]),
        ("spacing_s = 120.0", "spacing_s = 120.0\nstart_s = 1e15", ["key 'start_s'", "time"]),
        ("cruise_cas_kt = 60.0", "cruise_cas_kt = 6000.0", ["key 'cruise_cas_kt'", "kt"]),
        ("zone_radius_m = 1200.0 }", "zone_radius_m = 1e9 }", ["key 'zone_radius_m'"]),
    ],
)
def test_values_that_would_crash_later_are_rejected(tmp_path, old, new, fragments):
    fails(BASE.replace(old, new, 1), tmp_path, *fragments)


def test_total_demand_limit_fails_fast(tmp_path):
    text = BASE.replace("demand = 2 }", "demand = 150000 }").replace(
        "demand = 1 }", "demand = 150000 }"
    )
    fails(text, tmp_path, r"\[demand\]", "300,000 aircraft, more than the limit of 200,000")


def test_an_empty_explicit_schedule_is_rejected(tmp_path):
    text = (
        BASE.replace(
            'rule = "round-robin-by-first-link"\nspacing_s = 120.0',
            'rule = "explicit"\ndepartures = []',
        )
        .replace(", demand = 2 }", " }")
        .replace(", demand = 1 }", " }")
    )
    fails(text, tmp_path, r"\[schedule\]", "at least one departure")


def test_deeply_nested_arrays_are_a_located_error(tmp_path):
    fails(BASE + "junk = " + "[" * 5000 + "]" * 5000 + "\n", tmp_path, "nested too deeply")


def test_scenario_errors_survive_pickling():
    import pickle

    e = ScenarioError("f.toml", "[layers]", "bad")
    back = pickle.loads(pickle.dumps(e))
    assert str(back) == str(e) and back.where == "[layers]"


# -- semantic checks: geometry and meaning, located like the type checks ------------------------

EXPLICIT = (
    BASE.replace(
        'rule = "round-robin-by-first-link"\nspacing_s = 120.0\n',
        'rule = "explicit"\ndepartures = [\n  { route = "AACC", time_s = 0 },\n'
        '  { route = "CCAA", time_s = 60 },\n]\n',
    )
    .replace(", demand = 2 }", " }")
    .replace(", demand = 1 }", " }")
)
# BASE moved to longitude +47.7 (near Basra): a swapped latitude/longitude there is in range
EAST = BASE.replace("lon_deg = -97.", "lon_deg = 47.")
REVERSE = BASE.replace(  # AABB's reverse lane, 100 m east of it (BASE's los_distance_m: 150 m)
    "]\n\n[demand]",
    '  { id = "BBAA", from = "BB", to = "AA", start_lat_deg = 30.29, '
    "start_lon_deg = -97.698959, end_lat_deg = 30.21, end_lon_deg = -97.698959, "
    "ambient_db = 50 },\n]\n\n[demand]",
)


def warnings_of(text: str, file: str = "w.toml") -> list[ScenarioWarning]:
    return parse_scenario_with_warnings(text, file)[1]


def test_base_scenarios_of_these_tests_are_valid_without_warnings(tmp_path):
    for text in (BASE, EXPLICIT, EAST):
        assert warnings_of(text) == []
    assert load(EXPLICIT, tmp_path).num_aircraft == 2


def test_swapped_vertiport_coordinates_in_the_americas(tmp_path):
    e = fails(
        BASE.replace("lat_deg = 30.30, lon_deg = -97.80", "lat_deg = -97.80, lon_deg = 30.30"),
        tmp_path,
        r"\[network\] vertiports\[2\] \('CC'\), line 17",
        "key 'lat_deg'",
        r"latitude in degrees in \[-90, 90\], got -97.8",
        "latitude and longitude look swapped",
    )
    assert e.where == "[network] vertiports[2] ('CC'), line 17"


def test_swapped_vertiport_coordinates_both_valid_latitudes(tmp_path):
    fails(
        EAST.replace("lat_deg = 30.30, lon_deg = 47.80", "lat_deg = 47.80, lon_deg = 30.30"),
        tmp_path,
        r"\[network\] vertiports\[2\] \('CC'\), line 17",
        "keys 'lat_deg'/'lon_deg'",
        r"\(47.8, 30.3\) is 2,4[0-9]{2} km from the network centre",
        r"at most 500 km \(MAX_NETWORK_RADIUS_KM\)",
        "latitude and longitude look swapped",
    )


def test_swapped_link_waypoint(tmp_path):
    fails(
        BASE.replace(
            "start_lat_deg = 30.21, start_lon_deg = -97.70",
            "start_lat_deg = -97.70, start_lon_deg = 30.21",
        ),
        tmp_path,
        r"\[network\] links\[0\] \('AABB'\), line 20",
        "key 'start_lat_deg'",
        "look swapped",
    )


def test_vertiport_600_km_away_is_not_called_swapped(tmp_path):
    e = fails(
        BASE.replace("lat_deg = 30.30, lon_deg = -97.80", "lat_deg = 35.70, lon_deg = -97.80"),
        tmp_path,
        r"\[network\] vertiports\[2\] \('CC'\), line 17",
        "keys 'lat_deg'/'lon_deg'",
        r"\(35.7, -97.8\) is 60[0-9] km from the network centre \(30.3000, -97.7000",
        "median of the vertiports' coordinates",
        "expected at most 500 km",
    )
    assert "swapped" not in str(e)


def test_link_waypoint_600_km_away(tmp_path):
    fails(
        BASE.replace("end_lat_deg = 30.29", "end_lat_deg = 35.75"),
        tmp_path,
        r"\[network\] links\[0\] \('AABB'\), line 20",
        "keys 'end_lat_deg'/'end_lon_deg'",
        r"\(35.75, -97.7\) is 60[0-9] km from the network centre",
        "at most 500 km",
    )


def test_link_start_5_5_km_from_its_vertiport(tmp_path):
    e = fails(
        BASE.replace("start_lat_deg = 30.21,", "start_lat_deg = 30.2495,"),
        tmp_path,
        r"\[network\] links\[0\] \('AABB'\), line 20",
        "keys 'start_lat_deg'/'start_lon_deg'",
        r"the start waypoint is 5,50\d m from the centre of its 'from' vertiport 'AA'",
        r"at most zone_radius_m \+ 1,000 m = 2,200 m \(LINK_END_TOLERANCE_M = 1,000 m\)",
    )
    assert e.where == "[network] links[0] ('AABB'), line 20"


def test_link_end_far_from_its_vertiport(tmp_path):
    fails(
        BASE.replace(
            "end_lat_deg = 30.30, end_lon_deg = -97.79", "end_lat_deg = 30.30, end_lon_deg = -97.75"
        ),
        tmp_path,
        r"\[network\] links\[1\] \('BBCC'\), line 21",
        "keys 'end_lat_deg'/'end_lon_deg'",
        r"the end waypoint is 4,80\d m from the centre of its 'to' vertiport 'CC'",
        "2,200 m",
    )


def test_link_waypoints_just_inside_the_tolerance_are_accepted(tmp_path):
    # 2,190 m north of AA: outside its 1,200 m zone, inside zone + 1,000 m
    assert load(BASE.replace("start_lat_deg = 30.21,", "start_lat_deg = 30.2197,"), tmp_path)


@pytest.mark.parametrize(
    "end",
    ["end_lat_deg = 30.21, end_lon_deg = -97.70", "end_lat_deg = 30.210004, end_lon_deg = -97.70"],
)
def test_zero_length_link(tmp_path, end):
    fails(
        BASE.replace("end_lat_deg = 30.29, end_lon_deg = -97.70", end),
        tmp_path,
        r"\[network\] links\[0\] \('AABB'\), line 20",
        "keys 'start_lat_deg'/'start_lon_deg'/'end_lat_deg'/'end_lon_deg'",
        r"the link is 0.\d\d m long",
        r"at least 1 m apart \(MIN_LINK_LENGTH_M\)",
    )


def test_unknown_npd_condition(tmp_path):
    npd = '\n[noise]\nnpd = [\n  { condition = "mode-L-side", a = 88.0, b = 3.0, c = -2.6 },\n]\n'
    fails(
        BASE + npd,
        tmp_path,
        r"\[noise\] npd\[0\] \('mode-L-side'\), line 37",
        "key 'condition'",
        "unknown NPD condition 'mode-L-side'",
        "expected one of L-centreline, L-side, D-centreline",
    )
    sc = load(BASE + npd.replace("mode-L-side", "D-side"), tmp_path)  # a known condition
    assert [c.condition for c in sc.npd] == ["D-side"]


def test_layers_closer_than_the_hard_minimum(tmp_path):
    fails(
        BASE.replace("[1000, 1500, 2000]", "[1000, 1500, 1590]"),
        tmp_path,
        r"\[layers\]: key 'altitudes_ft'",
        r"layers 1500 ft and 1590 ft are 90 ft \(27.4 m\) apart",
        r"at least 30 m \(about 98 ft\) apart \(MIN_LAYER_SPACING_M\)",
    )


def test_layers_100_ft_apart_are_legal_but_warned(tmp_path):
    text = BASE.replace("[1000, 1500, 2000]", "[1000, 1100, 1200]")
    assert load(text, tmp_path).layers_ft == (1000.0, 1100.0, 1200.0)  # 30.48 m >= 30 m
    (w,) = warnings_of(text)
    assert w.kind == "layer-spacing" and w.where == "[layers]"
    assert "layers 1000 ft and 1100 ft are 30.5 m apart" in w.message
    assert "los_distance_m = 150 m" in w.message and "loss of separation" in w.message
    assert (
        warnings_of(text.replace("[aircraft]", "[separation]\nlos_distance_m = 25.0\n\n[aircraft]"))
        == []
    )


def test_round_robin_route_with_zero_demand(tmp_path):
    fails(
        BASE.replace("demand = 1 }", "demand = 0 }"),
        tmp_path,
        r"\[demand\] routes\[1\] \('CCAA'\), line 28",
        "key 'demand'",
        r"expected a demand in \[1, 200000\], got 0",
    )


def test_explicit_route_with_zero_demand(tmp_path):
    fails(
        EXPLICIT.replace('links = ["CCAA"] }', 'links = ["CCAA"], demand = 0 }'),
        tmp_path,
        r"\[demand\] routes\[1\] \('CCAA'\), line 28",
        "key 'demand'",
        "got 0",
    )


def test_explicit_route_without_departures(tmp_path):
    fails(
        EXPLICIT.replace('  { route = "CCAA", time_s = 60 },\n', ""),
        tmp_path,
        r"\[demand\] routes\[1\] \('CCAA'\), line 28",
        "route 'CCAA' has no departures",
        r"expected at least one in \[schedule\] departures",
    )


def test_negative_departure_time(tmp_path):
    fails(
        EXPLICIT.replace("time_s = 60", "time_s = -5"),
        tmp_path,
        r"\[schedule\] departures\[1\] \('CCAA'\), line 35",
        "key 'time_s'",
        r"expected a time in seconds in \[0, 1e\+07\], got -5.0",
    )


@pytest.mark.parametrize(
    "separation,key",
    [
        ("los_distance_m = 2500.0", "los_distance_m"),
        ("los_distance_m = 3000.0", "los_distance_m"),
        ("communication_distance_m = 200.0", "ground_hold_distance_m"),
        ("goal_distance_m = 4000.0", "goal_distance_m"),
    ],
)
def test_separation_distances_not_less_than_communication(tmp_path, separation, key):
    fails(
        BASE.replace("[layers]", f"[separation]\n{separation}\n\n[layers]"),
        tmp_path,
        r"bad.toml: \[separation\]: ",
        f"key '{key}'",
        r"is not less than communication_distance_m = (2500|200) m",
        f"expected {key} < communication_distance_m",
    )


@pytest.mark.parametrize(
    "old,new,key,expected",
    [
        ("cruise_cas_kt = 60.0", "cruise_cas_kt = 5.0", "cruise_cas_kt", r"\[10, 300\] kt"),
        ("cruise_cas_kt = 60.0", "cruise_cas_kt = 301", "cruise_cas_kt", r"\[10, 300\] kt"),
        (
            "max_vertical_speed_mps = 7.62",
            "max_vertical_speed_mps = 40.0",
            "max_vertical_speed_mps",
            r"\(0, 30\] m/s, got 40.0",
        ),
    ],
)
def test_aircraft_performance_beyond_physical_bounds(tmp_path, old, new, key, expected):
    fails(BASE.replace(old, new), tmp_path, r"\[aircraft\]: ", f"key '{key}'", expected)
    assert load(BASE.replace("cruise_cas_kt = 60.0", "cruise_cas_kt = 10"), tmp_path)


# -- warnings: legal but suspicious ------------------------------------------------------------


def test_reverse_lanes_closer_than_los_warn(tmp_path):
    sc, ws = parse_scenario_with_warnings(REVERSE, "rev.toml")
    assert len(sc.links) == 4
    (w,) = ws
    assert w.kind == "reverse-lanes"
    assert w.where == "[network] links[3] ('BBAA'), line 23"
    assert re.search(
        r"link 'BBAA' comes within 10\d m of its reverse link 'AABB' "
        r"\(\[network\] links\[0\] \('AABB'\), line 20\)",
        w.message,
    )
    assert "aircraft on reverse lanes at one layer pass within d_LOS" in w.message
    assert str(w) == f"rev.toml: {w.where}: {w.message}"
    sep = "[separation]\nlos_distance_m = 90.0\n\n[layers]"
    assert warnings_of(REVERSE.replace("[layers]", sep)) == []  # 100 m apart > 90 m


def test_crossing_reverse_lanes_warn_at_distance_zero():
    text = REVERSE.replace("start_lon_deg = -97.698959", "start_lon_deg = -97.701")
    (w,) = warnings_of(text)
    assert "comes within 0 m of its reverse link 'AABB'" in w.message


@pytest.fixture
def validate_cli(run_cli):
    """``python -m quietsky.cli scenario validate [EXTRA] PATH``."""
    return lambda path, *extra: run_cli(
        "scenario", "validate", *extra, path, via="module", timeout=120
    )


def test_validate_prints_warnings_and_strict_fails(tmp_path, validate_cli):
    p = tmp_path / "rev.toml"
    p.write_text(REVERSE)
    ok = validate_cli(p)
    assert ok.returncode == 0, ok.stderr
    lines = ok.stdout.splitlines()
    assert lines[0].startswith(f"warning: {p}: [network] links[3] ('BBAA'), line 23: link 'BBAA'")
    assert lines[1].startswith(f"OK: {p}: 3 vertiports, 4 links")
    strict = validate_cli(p, "--strict")
    assert strict.returncode == 2
    assert strict.stdout.startswith(f"warning: {p}: [network] links[3]")
    assert "OK:" not in strict.stdout
    assert strict.stderr.strip() == f"error: {p}: 1 warning(s) and --strict"
    clean = tmp_path / "clean.toml"
    clean.write_text(BASE)
    p = validate_cli(clean, "--strict")
    assert p.returncode == 0 and p.stdout.startswith("OK:") and "warning: " not in p.stdout


def test_overlapping_zones_warn(tmp_path):
    text = BASE.replace(
        "]\nlinks = [",
        '  { id = "DD", lat_deg = 30.21, lon_deg = -97.70, ambient_db = 50, '
        "zone_radius_m = 1200.0 },\n]\nlinks = [",
    )
    sc, (w,) = parse_scenario_with_warnings(text, "z.toml")
    assert len(sc.vertiports) == 4
    assert w.kind == "zone-overlap" and w.where == "[network] vertiports[3] ('DD'), line 18"
    assert re.search(
        r"key 'zone_radius_m': the zone of 'DD' \(1,200 m\) overlaps the zone of vertiport 'AA' "
        r"\(1,200 m, \[network\] vertiports\[0\] \('AA'\), line 15\): the centres are 1,11\d m",
        w.message,
    )
    far = text.replace(
        "lat_deg = 30.21, lon_deg = -97.70, ambient_db = 50",
        "lat_deg = 30.25, lon_deg = -97.70, ambient_db = 50",
    )
    assert warnings_of(far) == []  # 5.6 km from AA and BB: zones apart


def test_implausible_ambient_levels_warn():
    text = BASE.replace("ambient_db = 45, zone_radius_m", "ambient_db = 25, zone_radius_m", 1)
    text = text.replace(
        "end_lon_deg = -97.79, ambient_db = 50", "end_lon_deg = -97.79, ambient_db = 85"
    )
    ws = warnings_of(text)
    assert [(w.kind, w.where) for w in ws] == [
        ("ambient", "[network] vertiports[1] ('BB'), line 16"),
        ("ambient", "[network] links[1] ('BBCC'), line 21"),
    ]
    assert "key 'ambient_db': 25 dB(A) is outside [30, 80] dB(A)" in ws[0].message
    assert "85 dB(A)" in ws[1].message and "for a link" in ws[1].message


def test_south_austin_loads_and_warns_only_about_reverse_lanes():
    from importlib import resources

    from quietsky.scenario import load_scenario

    sc = load_scenario("south-austin")
    assert sc.num_aircraft == 136 and len(sc.links) == 38
    text = (resources.files("quietsky.scenario") / "data" / "south-austin.toml").read_text()
    back, ws = parse_scenario_with_warnings(text, "sa.toml")
    assert back.content_hash() == sc.content_hash()
    assert ws and {w.kind for w in ws} == {"reverse-lanes"}
    assert len(ws) == 19  # every reverse pair of corridors is ~100 m apart, d_LOS = 150 m
    assert all("pass within d_LOS" in w.message for w in ws)


def test_south_austin_validates_with_warnings_and_fails_strict(tmp_path, validate_cli):
    from importlib import resources

    p = tmp_path / "sa.toml"
    p.write_text((resources.files("quietsky.scenario") / "data" / "south-austin.toml").read_text())
    ok = validate_cli(p)
    assert ok.returncode == 0 and ok.stdout.count("warning: ") == 19
    assert ok.stdout.splitlines()[-1].startswith("OK: ")
    strict = validate_cli(p, "--strict")
    assert strict.returncode == 2 and "19 warning(s) and --strict" in strict.stderr


def test_scenario_warning_str_and_equality():
    w = ScenarioWarning("f.toml", "[layers]", "close", "layer-spacing")
    assert str(w) == "f.toml: [layers]: close"
    assert str(ScenarioWarning("f.toml", "", "m")) == "f.toml: m"
    assert w == ScenarioWarning("f.toml", "[layers]", "close", "layer-spacing")

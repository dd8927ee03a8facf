"""Bad scenario files fail with a message naming the file, the table row and the key (acceptance 6)."""

import re

import pytest

from quietsky.scenario import ScenarioError, load_scenario_file, parse_scenario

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

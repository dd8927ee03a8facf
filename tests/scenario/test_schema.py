"""`quietsky scenario new` (the commented template) and `quietsky scenario schema` (JSON Schema)."""

from __future__ import annotations

import copy
import itertools
import json
import math
import re
import sys
from importlib import resources

import numpy as np
import pytest

from quietsky.errors import ConfigError
from quietsky.geometry import LocalProjection
from quietsky.network import build_network
from quietsky.scenario import (
    ScenarioError,
    builtin_scenarios,
    parse_scenario,
    parse_scenario_with_warnings,
)
from quietsky.scenario import reader as L
from quietsky.scenario.schema import json_schema
from quietsky.scenario.template import template
from quietsky.sim.core import Simulator

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

try:
    import jsonschema
except ImportError:  # pragma: no cover - the tiny validator below stands in
    jsonschema = None

NAMES = ["mycity", "Ghent_2", "a-b-c"]


def south_austin_text() -> str:
    return (resources.files("quietsky.scenario") / "data" / "south-austin.toml").read_text()


# -- a validator for the subset of JSON Schema the generator emits (without jsonschema) -------


def _tiny_errors(schema: dict, doc, path: str = "$") -> list[str]:
    errs: list[str] = []
    t = schema.get("type")
    kinds = {
        "object": lambda v: isinstance(v, dict),
        "array": lambda v: isinstance(v, list),
        "string": lambda v: isinstance(v, str),
        "number": lambda v: isinstance(v, (int, float)) and not isinstance(v, bool),
        "integer": lambda v: (
            (isinstance(v, int) and not isinstance(v, bool))
            or (isinstance(v, float) and v.is_integer())
        ),
    }
    if t is not None and not kinds[t](doc):
        return [f"{path}: not of type {t}"]
    if "const" in schema and doc != schema["const"]:
        errs.append(f"{path}: not {schema['const']!r}")
    if "enum" in schema and doc not in schema["enum"]:
        errs.append(f"{path}: not one of {schema['enum']}")
    if "pattern" in schema and isinstance(doc, str) and not re.search(schema["pattern"], doc):
        errs.append(f"{path}: does not match {schema['pattern']}")
    if isinstance(doc, (int, float)) and not isinstance(doc, bool):
        if "minimum" in schema and doc < schema["minimum"]:
            errs.append(f"{path}: below the minimum")
        if "exclusiveMinimum" in schema and doc <= schema["exclusiveMinimum"]:
            errs.append(f"{path}: not above the exclusive minimum")
        if "maximum" in schema and doc > schema["maximum"]:
            errs.append(f"{path}: above the maximum")
        if "exclusiveMaximum" in schema and doc >= schema["exclusiveMaximum"]:
            errs.append(f"{path}: not below the exclusive maximum")
    if isinstance(doc, dict):
        props = schema.get("properties", {})
        for key in schema.get("required", []):
            if key not in doc:
                errs.append(f"{path}: missing required {key!r}")
        for key, v in doc.items():
            if key in props:
                errs += _tiny_errors(props[key], v, f"{path}.{key}")
            elif schema.get("additionalProperties") is False:
                errs.append(f"{path}: unknown key {key!r}")
        if "if" in schema and not _tiny_errors(schema["if"], doc, path):
            errs += _tiny_errors(schema.get("then", {}), doc, path)
        elif "if" in schema:
            errs += _tiny_errors(schema.get("else", {}), doc, path)
        if "not" in schema and not _tiny_errors(schema["not"], doc, path):
            errs.append(f"{path}: matches a forbidden schema")
    if isinstance(doc, list):
        if len(doc) < schema.get("minItems", 0):
            errs.append(f"{path}: fewer than {schema['minItems']} items")
        if len(doc) > schema.get("maxItems", math.inf):
            errs.append(f"{path}: more than {schema['maxItems']} items")
        if "items" in schema:
            for i, v in enumerate(doc):
                errs += _tiny_errors(schema["items"], v, f"{path}[{i}]")
    return errs


def schema_errors(doc) -> list[str]:
    schema = json_schema()
    if jsonschema is not None:
        v = jsonschema.Draft202012Validator(schema)
        return [f"{list(e.absolute_path)}: {e.message}" for e in v.iter_errors(doc)]
    return _tiny_errors(schema, doc)


# -- the template ---------------------------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_template_parses_and_every_aircraft_arrives(name):
    sc = parse_scenario(template(name), f"{name}.toml")
    assert sc.name == name and name in sc.description
    assert len(sc.vertiports) == 4 and len(sc.layers_ft) == 3
    assert 15 <= sc.num_aircraft <= 25 and sc.schedule_rule.kind == "round-robin-by-first-link"
    assert parse_scenario_with_warnings(template(name))[1] == []  # nothing suspicious either
    sim = Simulator(build_network(sc), 1)
    hold = np.ones((1, sim.max_aircraft), dtype=int)
    for _ in range(100_000):
        if sim.state.finished.all():
            break
        sim.step(hold)
    assert sim.state.finished.all()
    result = sim.episode_result(0)
    assert not result["scalars"]["truncated"]
    assert result["scalars"]["aircraft_done"] == sc.num_aircraft


def _segment_distance(p, q, r, s) -> float:
    """Shortest distance between the 2-D segments pq and rs (no intersection assumed away)."""

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    if (cross(p, q, r) * cross(p, q, s) < 0) and (cross(r, s, p) * cross(r, s, q) < 0):
        return 0.0

    def point_seg(x, a, b):
        ab, ax = b - a, x - a
        t = np.clip(ax @ ab / (ab @ ab), 0.0, 1.0)
        return float(np.hypot(*(ax - t * ab)))

    return min(point_seg(p, r, s), point_seg(q, r, s), point_seg(r, p, q), point_seg(s, p, q))


def test_template_geometry_is_sane():
    sc = parse_scenario(template("geo"))
    lats = [v.lat_deg for v in sc.vertiports]
    lons = [v.lon_deg for v in sc.vertiports]
    proj = LocalProjection(float(np.mean(lats)), float(np.mean(lons)))

    def xy(lat, lon):
        return np.array([float(c) for c in proj.to_xy(lat, lon)])

    centre = {v.id: xy(v.lat_deg, v.lon_deg) for v in sc.vertiports}
    radius = {v.id: v.zone_radius_m for v in sc.vertiports}
    assert all(600 <= r <= 800 for r in radius.values())
    for a, b in itertools.combinations(centre, 2):  # a few km apart
        assert 2_000 <= np.hypot(*(centre[a] - centre[b])) <= 8_000
    seg = {}
    for lk in sc.links:
        s, e = xy(lk.start_lat_deg, lk.start_lon_deg), xy(lk.end_lat_deg, lk.end_lon_deg)
        seg[lk.id] = (lk, s, e)
        d_start = np.hypot(*(s - centre[lk.from_id]))
        d_end = np.hypot(*(e - centre[lk.to_id]))
        assert 300 <= d_start <= 400 and d_start < radius[lk.from_id]
        assert 300 <= d_end <= 400 and d_end < radius[lk.to_id]
        # the start lies toward the destination, the end on the side of the origin
        toward = centre[lk.to_id] - centre[lk.from_id]
        assert (s - centre[lk.from_id]) @ toward > 0 > (e - centre[lk.to_id]) @ toward
    pairs = 0
    for (la, pa, qa), (lb, pb, qb) in itertools.combinations(seg.values(), 2):
        if (la.from_id, la.to_id) == (lb.to_id, lb.from_id):  # reverse lanes
            pairs += 1
            gap = _segment_distance(pa, qa, pb, qb)
            assert gap >= 200 and gap > sc.separation.los_distance_m
    assert pairs == len(sc.links) // 2
    spacing = np.diff(sc.layers_ft)
    assert np.all(spacing == 500)
    for p in (*centre.values(), *(x for _, s, e in seg.values() for x in (s, e))):
        assert np.hypot(*p) < 500_000


def _uncomment(block: str) -> str:
    return "\n".join(line[2:] if line.startswith("# ") else line.lstrip("#") for line in block)


def test_the_commented_alternatives_of_the_template_are_valid():
    text = template("alt")
    lines = text.splitlines()
    # [noise] npd: uncomment the block at the end
    start = lines.index("# [noise]")
    noise = "\n".join(lines[:start]) + "\n" + _uncomment(lines[start:]) + "\n"
    sc = parse_scenario(noise)
    assert [c.condition for c in sc.npd] == ["L-centreline"]
    assert not schema_errors(tomllib.loads(noise))
    # rule = "explicit": replace the round-robin [schedule] by the commented one
    head, rest = text.split("\n[schedule]\n", 1)
    rest_lines = rest.splitlines()
    i = rest_lines.index("# [schedule]")
    j = rest_lines.index("# ]", i)
    explicit = re.sub(r", demand = \d+", "", head) + "\n" + _uncomment(rest_lines[i : j + 1]) + "\n"
    sc = parse_scenario(explicit)
    assert sc.schedule_rule.kind == "explicit" and sc.num_aircraft == len(sc.routes) == 6
    assert "FLIGHT-2" in {d.id for d in sc.departures}
    assert not schema_errors(tomllib.loads(explicit))


@pytest.mark.parametrize("bad", ["", "bad name", "a/b", "x.toml", "caf\u00e9", "tab\t"])
def test_template_refuses_a_name_that_is_not_an_id(bad):
    with pytest.raises(ConfigError, match="letters, digits"):
        template(bad)


# -- the schema -----------------------------------------------------------------------------------


def test_schema_is_a_valid_draft_2020_12_schema_and_json():
    schema = json_schema()
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    assert json.loads(json.dumps(schema, allow_nan=False)) == schema
    if jsonschema is not None:
        jsonschema.Draft202012Validator.check_schema(schema)
    props = schema["properties"]
    assert props["format"]["const"] == L.FORMAT_ID
    assert props["schedule"]["properties"]["rule"]["enum"] == list(L.SCHEDULE_RULES)
    condition = props["noise"]["properties"]["npd"]["items"]["properties"]["condition"]
    assert "L-centreline" in condition["enum"] and "A-side" in condition["enum"]
    for key, f in L._TOP.items():
        if f.kind == "table":
            assert props[key]["description"]
    assert "unique" in schema["description"]


@pytest.mark.parametrize("which", ["template", *builtin_scenarios()])
def test_schema_accepts_the_template_and_the_builtin_scenarios(which):
    if which == "template":
        text = template("mycity")
    else:
        text = (resources.files("quietsky.scenario") / "data" / f"{which}.toml").read_text()
    assert schema_errors(tomllib.loads(text)) == []


def _mutations():
    """(label, edit of the document) pairs the schema (and the loader) must reject."""

    def setter(*path, value):
        def edit(d):
            for k in path[:-1]:
                d = d[k]
            d[path[-1]] = value

        return edit

    def deleter(*path):
        def edit(d):
            for k in path[:-1]:
                d = d[k]
            del d[path[-1]]

        return edit

    return [
        ("unknown top-level key", setter("colour", value="blue")),
        ("unknown key in a table", setter("aircraft", "wingspan_m", value=10.0)),
        ("unknown key in a row", setter("network", "vertiports", 0, "height_m", value=3.0)),
        ("missing required table", deleter("network")),
        ("missing required key", deleter("aircraft", "cruise_cas_kt")),
        ("missing required row key", deleter("network", "links", 0, "to")),
        ("wrong type: string for number", setter("aircraft", "cruise_cas_kt", value="fast")),
        ("wrong type: number for string", setter("name", value=7)),
        ("wrong type: table for list", setter("layers", "altitudes_ft", value={"a": 1})),
        ("wrong type: float demand", setter("demand", "routes", 0, "demand", value=2.5)),
        (
            "out of range: above the maximum",
            setter("network", "vertiports", 0, "lat_deg", value=91.0),
        ),
        ("out of range: exclusive minimum", setter("aircraft", "bank_deg", value=0.0)),
        ("out of range: below the minimum speed", setter("aircraft", "cruise_cas_kt", value=5.0)),
        ("out of range: below the minimum", setter("separation", "goal_distance_m", value=-1.0)),
        ("out of range: demand below 1", setter("demand", "routes", 0, "demand", value=0)),
        ("out of range: layer altitude", setter("layers", "altitudes_ft", value=[0, 1000])),
        ("bad format id", setter("format", value="quietsky-scenario/2")),
        ("bad schedule rule", setter("schedule", "rule", value="first-come")),
        ("bad id", setter("network", "vertiports", 0, "id", value="A B")),
        (
            "unknown NPD condition",
            setter("noise", value={"npd": [{"condition": "X", "a": 1.0, "b": 0.0, "c": 0.0}]}),
        ),
        ("empty link list", setter("network", "links", value=[])),
        ("round robin without spacing", deleter("schedule", "spacing_s")),
    ]


@pytest.mark.parametrize("label, edit", _mutations(), ids=[label for label, _ in _mutations()])
def test_schema_rejects_what_the_loader_rejects(label, edit):
    doc = tomllib.loads(template("mycity"))
    bad = copy.deepcopy(doc)
    edit(bad)
    assert schema_errors(bad), label
    assert schema_errors(doc) == []
    parse_scenario(_toml(doc))  # the round trip through _toml loses nothing
    with pytest.raises(ScenarioError):
        parse_scenario(_toml(bad))


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return "{ " + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items()) + " }"


def _toml(doc: dict) -> str:
    """TOML text of a scenario document: top-level values, then one [table] per table."""
    out = [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    for key, table in doc.items():
        if isinstance(table, dict):
            out.append(f"[{json.dumps(key)}]")
            out += [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in table.items()]
    return "\n".join(out) + "\n"


def test_schema_explicit_rule_needs_departures_and_forbids_spacing():
    doc = tomllib.loads(template("mycity"))
    doc["schedule"]["rule"] = "explicit"
    errs = schema_errors(doc)  # no departures, and spacing_s is set
    assert errs
    with pytest.raises(ScenarioError):
        parse_scenario(template("mycity").replace('"round-robin-by-first-link"', '"explicit"'))


def _schema_field(schema: dict, path: tuple[str, ...]) -> dict:
    node = schema
    for key in path:
        node = node["items"] if node.get("type") == "array" else node
        node = node["properties"][key]
    return node


def _loader_tables():
    """(path, loader field dict) for every table of the format, found by walking the loader's
    dicts: a table's fields are ``_<KEY>``, a row's are named below."""
    rows = {
        "vertiports": L._VERTIPORT,
        "links": L._LINK,
        "routes": L._ROUTE,
        "departures": L._DEPARTURE,
        "npd": L._NPD,
    }
    out = [((), L._TOP)]
    for key, f in L._TOP.items():
        if f.kind == "table":
            sub = getattr(L, f"_{key.upper()}")
            out.append(((key,), sub))
            for k2, f2 in sub.items():
                if f2.kind == "table_list":
                    out.append(((key, k2), rows[k2]))
    return out


def test_every_loader_field_appears_in_the_schema_with_its_rules():
    schema = json_schema()
    types = {
        "str": "string",
        "num": "number",
        "int": "integer",
        "str_list": "array",
        "num_list": "array",
        "table": "object",
        "table_list": "array",
    }
    tables = _loader_tables()
    assert len(tables) == 1 + 7 + 5
    seen = 0
    for path, fields in tables:
        node = _schema_field(schema, path) if path else schema
        obj = node["items"] if node.get("type") == "array" else node
        assert obj["type"] == "object" and obj["additionalProperties"] is False
        assert set(obj["properties"]) == set(fields), path
        assert set(obj["required"]) == {k for k, f in fields.items() if f.required}, path
        for key, f in fields.items():
            seen += 1
            p = obj["properties"][key]
            assert p["type"] == types[f.kind], (path, key)
            if f.default is not None:
                assert p["default"] == f.default, (path, key)
            else:
                assert "default" not in p, (path, key)
            bounds = getattr(f.check, "bounds", None)
            if bounds is not None:
                lo, hi, lo_in, hi_in = bounds
                assert p["minimum" if lo_in else "exclusiveMinimum"] == lo, (path, key)
                assert p["maximum" if hi_in else "exclusiveMaximum"] == hi, (path, key)
            if f.check is L._id_text:
                assert p["pattern"] == r"^[A-Za-z0-9_\-]+$"
            if f.kind in ("str_list", "num_list"):
                assert p["minItems"] >= 1
    assert seen == sum(len(fields) for _, fields in tables)


def test_loader_range_checks_record_their_bounds():
    assert L._within(0, 300, "kt").bounds == (0, 300, False, True)
    assert L._in_range(-90.0, 90.0).bounds == (-90.0, 90.0, True, True)
    check = L._AIRCRAFT["cruise_cas_kt"].check
    assert check(300.0) is None and check(0.0) is not None  # the checks themselves unchanged


# -- the command line -----------------------------------------------------------------------------


def test_cli_new_writes_a_file_that_validate_accepts(tmp_path, run_cli):
    path = tmp_path / "sub" / "mycity.toml"
    p = run_cli("scenario", "new", "mycity", "--out", str(path), via="module")
    assert p.returncode == 0, p.stderr
    assert str(path) in p.stdout
    assert f"quietsky scenario validate {path}" in p.stdout
    assert f"quietsky simulate --scenario {path}" in p.stdout
    assert path.read_text() == template("mycity")
    v = run_cli("scenario", "validate", str(path), via="module")
    assert v.returncode == 0, v.stderr
    assert v.stdout.startswith("OK:") and "20 aircraft" in v.stdout
    strict = run_cli(
        "scenario", "validate", "--strict", str(path), via="module"
    )  # no warnings either
    assert strict.returncode == 0 and "warning" not in strict.stdout, strict.stdout + strict.stderr


def test_cli_new_defaults_to_name_toml_in_the_current_directory(tmp_path, run_cli):
    p = run_cli("scenario", "new", "town", cwd=tmp_path, via="module")
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "town.toml").read_text() == template("town")


def test_cli_new_refuses_to_overwrite_without_force(tmp_path, run_cli):
    path = tmp_path / "mine.toml"
    path.write_text("# my work\n")
    p = run_cli("scenario", "new", "mycity", "--out", str(path), via="module")
    assert p.returncode == 2
    assert "--force" in p.stderr and str(path) in p.stderr and "Traceback" not in p.stderr
    assert path.read_text() == "# my work\n"
    p = run_cli("scenario", "new", "mycity", "--out", str(path), "--force", via="module")
    assert p.returncode == 0, p.stderr
    assert path.read_text() == template("mycity")


def test_cli_new_refuses_a_bad_name(tmp_path, run_cli):
    p = run_cli("scenario", "new", "my city", cwd=tmp_path, via="module")
    assert p.returncode == 2
    assert p.stderr.startswith("error: ") and "letters, digits" in p.stderr
    assert list(tmp_path.iterdir()) == []


def test_cli_schema_prints_and_writes_valid_json(tmp_path, run_cli):
    p = run_cli("scenario", "schema", via="module")
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout) == json_schema()
    assert p.stdout.startswith('{\n  "$schema"')  # indent 2
    out = tmp_path / "schemas" / "quietsky-scenario.json"
    p = run_cli("scenario", "schema", "--out", str(out), via="module")
    assert p.returncode == 0, p.stderr
    assert str(out) in p.stdout
    assert json.loads(out.read_text()) == json_schema()


@pytest.mark.skipif(jsonschema is None, reason="needs the jsonschema package")
def test_schema_reads_the_same_as_draft_07():
    """Editors with an older validator (draft 07) accept and reject the same documents."""
    schema = json_schema()
    d7 = jsonschema.Draft7Validator(
        {**schema, "$schema": "http://json-schema.org/draft-07/schema#"}
    )
    d2020 = jsonschema.Draft202012Validator(schema)
    doc = tomllib.loads(template("mycity"))
    assert d7.is_valid(doc) and d7.is_valid(tomllib.loads(south_austin_text()))
    for label, edit in _mutations():
        bad = copy.deepcopy(doc)
        edit(bad)
        assert not d7.is_valid(bad) and not d2020.is_valid(bad), label

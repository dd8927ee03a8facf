"""Read and validate quietsky scenario files (TOML).

Every check runs before a :class:`~quietsky.scenario.model.Scenario` is built, so a bad file never
yields a half-loaded scenario. Errors are :class:`ScenarioError`: they name the file, the table or
row (with its line number where it can be found) and the key, and say what was expected.

File layout (``format = "quietsky-scenario/1"``)::

    format, name, description           top-level strings
    [aircraft]    type, cruise_cas_kt (in [10, 300]), max_vertical_speed_mps (in (0, 30]),
                  vertical_accel_mps2 (in (0, 50]),
                  level_capture_factor (optional, default 1.05),
                  horizontal_accel_mps2 (optional; default: at cruise speed from take-off),
                  bank_deg (optional, default 25: bank angle of the turns at waypoints),
                  power_model (optional, default "nasa-quad-6pax-electric": the preset of
                  quietsky.energy.POWER_PRESETS whose power and energy are reported)
    [separation]  los_distance_m, communication_distance_m, ground_hold_distance_m,
                  goal_distance_m (each optional, defaults 150 / 2500 / 225 / 500);
                  los, ground-hold and goal distances each less than communication_distance_m
    [layers]      altitudes_ft = [...]  at least 2, strictly increasing, in (0, 20,000],
                  consecutive layers at least MIN_LAYER_SPACING_M = 30 m (~100 ft) apart
    [network]     vertiports = [{id, lat_deg, lon_deg, ambient_db, zone_radius_m, population?}, ...]
                  links = [{id, from, to, start_lat_deg, start_lon_deg, end_lat_deg,
                            end_lon_deg, ambient_db, population?}, ...]
    [demand]      routes = [{od, links = [...], demand}, ...]
    [schedule]    rule = "round-robin-by-first-link", spacing_s, start_s (default 0), id_prefix
                  or rule = "explicit", departures = [{route, time_s, id (optional)}, ...]
    [noise]       optional: npd = [{condition, a, b, c}, ...] overriding the built-in curves

Geometry. A link is one straight corridor from its start waypoint to its end waypoint (the same
on every layer), at least MIN_LINK_LENGTH_M = 1 m long. Its start waypoint must lie within the
zone of its ``from`` vertiport and its end waypoint within the zone of its ``to`` vertiport:
at most ``zone_radius_m`` + LINK_END_TOLERANCE_M = 1,000 m (great circle) from that
vertiport's centre. Waypoints at the vertiport centres are fine. Every vertiport and waypoint
lies within MAX_NETWORK_RADIUS_KM = 500 km of the network centre, the median of the
vertiports' latitudes and longitudes; a point out of range whose latitude and longitude read
right swapped is reported as swapped. The limits are in :mod:`quietsky.limits`.

Routes and schedules. A route's links must connect (each ends at the vertiport the next starts
from). ``round-robin-by-first-link`` (:mod:`quietsky.scenario.schedule`) needs ``demand`` >= 1
on every route and: (1) sweeps the routes in file order, again and again; on each sweep every
route with demand left gets the next global aircraft index (0, 1, ...) and uses up one unit of
its demand; (2) names the aircraft ``id_prefix + od + index`` (e.g. ``PAABC0``); (3) groups the
aircraft by their route's first link: the k-th aircraft (by index) of a group departs at
``start_s + k * spacing_s``, so routes sharing a first link alternate until their demand runs
out, and routes with different first links depart side by side. ``explicit`` lists the
departures; every route needs at least one, ``demand`` (optional) must equal that count, and
ids default to ``id_prefix + route + position in the list``. Times are >= 0 s.

Noise. ``[noise] npd`` conditions are named ``<mode>-<position>``: L-centreline, L-side,
D-centreline, D-side, A-centreline, A-side (``quietsky.noise.NPD_CONDITIONS``); only
L-centreline has built-in coefficients (``quietsky.noise.BUILTIN_NPD``), the others must be
given here before they are used. Any other name is an error.

Warnings. Legal but suspicious input does not stop a load; :func:`parse_scenario_with_warnings`
and :func:`load_scenario_file_with_warnings` return it as :class:`ScenarioWarning` s (located
like the errors; ``quietsky scenario validate`` prints them, and ``--strict`` makes them exit
2): the two directions of a corridor closer than ``los_distance_m`` (aircraft on reverse lanes at
one layer pass within d_LOS: South Austin's reverse corridors are ~100 m apart, so it warns),
consecutive layers not more than ``los_distance_m`` apart, overlapping vertiport zones, and an
ambient level outside [30, 80] dB(A). The semantic checks live in
:mod:`quietsky.scenario.semantic`.
"""

from __future__ import annotations

import math
import re
import sys
from collections import Counter
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from quietsky.energy import DEFAULT_POWER_MODEL, POWER_PRESETS
from quietsky.errors import QuietskyError
from quietsky.limits import MAX_AIRCRAFT, MAX_ALTITUDE_FT, MAX_ROWS, MAX_TIME_S
from quietsky.scenario.model import (
    Departure,
    Link,
    NPDCurve,
    Performance,
    Route,
    Scenario,
    ScheduleRule,
    Separation,
    Vertiport,
)
from quietsky.scenario.schedule import round_robin_by_first_link
from quietsky.scenario.semantic import (
    LINK_POINTS,
    VERTIPORT_POINTS,
    ScenarioWarning,
    check_semantics,
    check_swapped_latitudes,
    raw_centre,
)

FORMAT_ID = "quietsky-scenario/1"
SCHEDULE_RULES = ("round-robin-by-first-link", "explicit")


class ScenarioError(QuietskyError, ValueError):
    """A scenario file failed to parse or validate."""

    def __init__(self, file: str, where: str, message: str) -> None:
        self.file = file
        self.where = where
        self.message = message
        super().__init__(f"{file}: {where}: {message}" if where else f"{file}: {message}")

    def __reduce__(self):  # picklable: a worker's error reaches the sweep driver intact
        return (type(self), (self.file, self.where, self.message))


# ---------------------------------------------------------------------------------------------
# Field schema
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Field:
    kind: str  # "str" | "num" | "int" | "str_list" | "num_list" | "table_list" | "table"
    required: bool = True
    default: Any = None
    check: Callable[[Any], str | None] | None = None  # returns an error text or None


def _in_range(lo: float, hi: float, what: str = "a number") -> Callable[[Any], str | None]:
    def check(v: Any) -> str | None:
        return None if lo <= v <= hi else f"expected {what} in [{lo:g}, {hi:g}], got {v!r}"

    check.bounds = (lo, hi, True, True)  # (lo, hi, lo_inclusive, hi_inclusive): for the schema
    return check


def _power_model(v: Any) -> str | None:
    if v in POWER_PRESETS:
        return None
    return f"expected one of the power models {', '.join(POWER_PRESETS)}, got {v!r}"


def _positive(v: Any) -> str | None:
    return None if v > 0 else f"expected a number > 0, got {v!r}"


def _non_negative(v: Any) -> str | None:
    return None if v >= 0 else f"expected a number >= 0, got {v!r}"


def _id_text(v: Any) -> str | None:
    return (
        None
        if re.fullmatch(r"[A-Za-z0-9_\-]+", v)
        else (f"expected an id of letters, digits, '_' or '-', got {v!r}")
    )


_TOP = {
    "format": _Field("str"),
    "name": _Field("str", check=_id_text),
    "description": _Field("str", required=False, default=""),
    "aircraft": _Field("table"),
    "separation": _Field("table", required=False, default={}),
    "layers": _Field("table"),
    "network": _Field("table"),
    "demand": _Field("table"),
    "schedule": _Field("table"),
    "noise": _Field("table", required=False, default={}),
}


def _within(lo: float, hi: float, unit: str) -> Callable[[Any], str | None]:
    """lo < v <= hi: physical bounds (lo excluded)."""

    def check(v: Any) -> str | None:
        return None if lo < v <= hi else f"expected a value in ({lo:g}, {hi:g}] {unit}, got {v!r}"

    check.bounds = (lo, hi, False, True)  # (lo, hi, lo_inclusive, hi_inclusive): for the schema
    return check


def _between(lo: float, hi: float, unit: str) -> Callable[[Any], str | None]:
    """lo <= v <= hi: physical bounds (both included)."""

    def check(v: Any) -> str | None:
        return None if lo <= v <= hi else f"expected a value in [{lo:g}, {hi:g}] {unit}, got {v!r}"

    check.bounds = (lo, hi, True, True)  # (lo, hi, lo_inclusive, hi_inclusive): for the schema
    return check


_AIRCRAFT = {
    "type": _Field("str"),
    "cruise_cas_kt": _Field("num", check=_between(10, 300, "kt")),
    "max_vertical_speed_mps": _Field("num", check=_within(0, 30, "m/s")),
    "vertical_accel_mps2": _Field("num", check=_within(0, 50, "m/s^2")),
    "level_capture_factor": _Field("num", required=False, default=1.05, check=_in_range(0, 10)),
    "horizontal_accel_mps2": _Field("num", required=False, check=_within(0, 50, "m/s^2")),
    "bank_deg": _Field("num", required=False, default=25.0, check=_within(0, 60, "deg")),
    "power_model": _Field("str", required=False, default=DEFAULT_POWER_MODEL, check=_power_model),
}
_DIST = _in_range(0.0, 100_000.0, "a distance in metres")
_SEPARATION = {
    "los_distance_m": _Field("num", required=False, default=150.0, check=_within(0, 10_000, "m")),
    "communication_distance_m": _Field(
        "num", required=False, default=2500.0, check=_within(0, 100_000, "m")
    ),
    "ground_hold_distance_m": _Field("num", required=False, default=225.0, check=_DIST),
    "goal_distance_m": _Field("num", required=False, default=500.0, check=_DIST),
}
_LAYERS = {"altitudes_ft": _Field("num_list")}
_NETWORK = {"vertiports": _Field("table_list"), "links": _Field("table_list")}
_DEMAND = {"routes": _Field("table_list")}
_TIME = _in_range(0.0, MAX_TIME_S, "a time in seconds")
_SCHEDULE = {
    "rule": _Field("str"),
    "spacing_s": _Field("num", required=False, check=_within(0, MAX_TIME_S, "s")),
    "start_s": _Field("num", required=False, default=0.0, check=_TIME),
    "id_prefix": _Field("str", required=False, default="P"),
    "departures": _Field("table_list", required=False),
}
_NOISE = {"npd": _Field("table_list", required=False, default=[])}
_LAT = _in_range(-90.0, 90.0, "a latitude in degrees")
_LON = _in_range(-180.0, 180.0, "a longitude in degrees")
_DB = _in_range(0.0, 200.0, "a level in dB")
_VERTIPORT = {
    "id": _Field("str", check=_id_text),
    "lat_deg": _Field("num", check=_LAT),
    "lon_deg": _Field("num", check=_LON),
    "ambient_db": _Field("num", check=_DB),
    "zone_radius_m": _Field("num", check=_within(0, 50_000, "m")),
    "population": _Field("num", required=False, check=_in_range(0.0, 1e9, "a number of people")),
}
_LINK = {
    "id": _Field("str", check=_id_text),
    "from": _Field("str"),
    "to": _Field("str"),
    "start_lat_deg": _Field("num", check=_LAT),
    "start_lon_deg": _Field("num", check=_LON),
    "end_lat_deg": _Field("num", check=_LAT),
    "end_lon_deg": _Field("num", check=_LON),
    "ambient_db": _Field("num", check=_DB),
    "population": _Field("num", required=False, check=_in_range(0.0, 1e9, "a number of people")),
}
_ROUTE = {
    "od": _Field("str", check=_id_text),
    "links": _Field("str_list"),
    "demand": _Field("int", required=False, check=_in_range(1, MAX_AIRCRAFT, "a demand")),
}
_DEPARTURE = {
    "route": _Field("str"),
    "time_s": _Field("num", check=_TIME),
    "id": _Field("str", required=False, check=_id_text),
}
_NPD = {
    "condition": _Field("str"),
    "a": _Field("num"),
    "b": _Field("num"),
    "c": _Field("num"),
}


# ---------------------------------------------------------------------------------------------
# Reader: typed access with file / row / line context
# ---------------------------------------------------------------------------------------------


class _Reader:
    def __init__(self, file: str, text: str) -> None:
        self.file = file
        self.lines = text.splitlines()
        self._row_lines: dict[tuple[str, str], list[int]] = {}

    def fail(self, where: str, message: str) -> ScenarioError:
        return ScenarioError(self.file, where, message)

    def row_where(self, table: str, key: str, k: int, row: Mapping[str, Any]) -> str:
        ident = next((row[f] for f in ("id", "od", "route", "condition") if f in row), None)
        label = f"[{table}] {key}[{k}]" + (f" ({ident!r})" if isinstance(ident, str) else "")
        line = self._row_line(table, key, k)
        return f"{label}, line {line}" if line else label

    def _row_line(self, table: str, key: str, k: int) -> int | None:
        """Line number of row ``k`` of ``table.key`` (inline or [[...]] style), from an index
        built once per (table, key): validation stays linear in the file's size."""
        if (table, key) not in self._row_lines:
            self._row_lines[(table, key)] = self._index_rows(table, key)
        rows = self._row_lines[(table, key)]
        return rows[k] if k < len(rows) else None

    def _index_rows(self, table: str, key: str) -> list[int]:
        header = re.compile(rf"^\s*\[\[\s*{re.escape(table)}\.{re.escape(key)}\s*\]\]")
        hits = [i + 1 for i, ln in enumerate(self.lines) if header.match(ln)]
        if hits:
            return hits
        start = re.compile(rf"^\s*{re.escape(key)}\s*=\s*\[")
        in_table = False
        for i, ln in enumerate(self.lines):
            s = ln.strip()
            if s.startswith("["):
                in_table = s.strip("[] ") == table
                continue
            if in_table and start.match(ln):
                rows = []
                for j in range(i + 1, len(self.lines)):
                    t = self.lines[j].strip()
                    if t.startswith("]"):
                        break
                    if t.startswith("{"):
                        rows.append(j + 1)
                return rows
        return []

    def table(self, data: Mapping[str, Any], schema: Mapping[str, _Field], where: str) -> dict:
        """Check keys and types of one table; return a dict with defaults filled in."""
        unknown = sorted(set(data) - set(schema))
        if unknown:
            raise self.fail(
                where,
                f"unknown key {unknown[0]!r}; expected keys: {', '.join(schema)}",
            )
        out = {}
        for key, f in schema.items():
            if key not in data:
                if f.required:
                    raise self.fail(where, f"missing required key {key!r}")
                out[key] = f.default
                continue
            out[key] = self._value(data[key], f, where, key)
        return out

    def _value(self, v: Any, f: _Field, where: str, key: str) -> Any:
        loc = f"key {key!r}"

        def bad(expected: str) -> ScenarioError:
            return self.fail(where, f"{loc}: expected {expected}, got {v!r}")

        if f.kind == "str":
            if not isinstance(v, str):
                raise bad("a string")
        elif f.kind == "num":
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise bad("a finite number")
            v = float(v)
        elif f.kind == "int":
            if isinstance(v, bool) or not isinstance(v, int):
                if isinstance(v, float) and v.is_integer():
                    v = int(v)
                else:
                    raise bad("a non-negative integer")
            if v < 0:
                raise bad("a non-negative integer")
        elif f.kind == "str_list":
            if not isinstance(v, list) or not v or not all(isinstance(x, str) for x in v):
                raise bad("a non-empty list of strings")
            v = tuple(v)
        elif f.kind == "num_list":
            if (
                not isinstance(v, list)
                or not v
                or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
                or not all(math.isfinite(x) for x in v)
            ):
                raise bad("a non-empty list of finite numbers")
            v = tuple(float(x) for x in v)
        elif f.kind == "table_list":
            if not isinstance(v, list) or not all(isinstance(x, dict) for x in v):
                raise bad("a list of tables ({ key = value, ... })")
            if len(v) > MAX_ROWS:
                raise self.fail(
                    where, f"{loc}: {len(v):,} rows, more than the limit of {MAX_ROWS:,}"
                )
        elif f.kind == "table":
            if not isinstance(v, dict):
                raise bad("a table")
        if f.check is not None and f.kind in ("str", "num", "int"):
            err = f.check(v)
            if err:
                raise self.fail(where, f"{loc}: {err}")
        return v

    def rows(
        self, data: list, schema: Mapping[str, _Field], table: str, key: str
    ) -> list[tuple[str, dict]]:
        out = []
        for k, row in enumerate(data):
            where = self.row_where(table, key, k, row)
            out.append((where, self.table(row, schema, where)))
        return out

    def unique(self, rows: list[tuple[str, dict]], field: str, what: str) -> None:
        seen: dict[str, str] = {}
        for where, row in rows:
            v = row[field]
            if v in seen:
                raise self.fail(where, f"duplicate {what} {v!r} (first defined at {seen[v]})")
            seen[v] = where


# ---------------------------------------------------------------------------------------------
# Public API
# ---------------------------------------------------------------------------------------------


def load_scenario_file(path: str | Path) -> Scenario:
    """Load and validate a scenario file. Raises :class:`ScenarioError` on any problem."""
    return load_scenario_file_with_warnings(path)[0]


def load_scenario_file_with_warnings(
    path: str | Path,
) -> tuple[Scenario, list[ScenarioWarning]]:
    """:func:`load_scenario_file`, and the warnings about legal but suspicious input."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(str(path), "", "file not found") from None
    except (OSError, UnicodeDecodeError) as e:
        raise ScenarioError(str(path), "", f"cannot read file: {e}") from None
    return parse_scenario_with_warnings(text, str(path))


def parse_scenario(text: str, file: str = "<string>") -> Scenario:
    """Parse and validate scenario TOML ``text``; ``file`` names it in error messages."""
    return parse_scenario_with_warnings(text, file)[0]


def parse_scenario_with_warnings(
    text: str, file: str = "<string>"
) -> tuple[Scenario, list[ScenarioWarning]]:
    """:func:`parse_scenario`, and the warnings (:class:`ScenarioWarning`, in file order by
    kind) about legal but suspicious input; errors raise :class:`ScenarioError` as there."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(file, "", f"TOML syntax error: {e}") from None
    except RecursionError:
        raise ScenarioError(
            file, "", "arrays or tables nested too deeply to be a scenario"
        ) from None
    r = _Reader(file, text)
    top = r.table(data, _TOP, "top level")
    if top["format"] != FORMAT_ID:
        raise r.fail("top level", f"key 'format': expected {FORMAT_ID!r}, got {top['format']!r}")

    aircraft = r.table(top["aircraft"], _AIRCRAFT, "[aircraft]")
    sep = r.table(top["separation"], _SEPARATION, "[separation]")
    layers = r.table(top["layers"], _LAYERS, "[layers]")["altitudes_ft"]
    _check_layers(r, layers)

    network = r.table(top["network"], _NETWORK, "[network]")
    check_swapped_latitudes(
        r, network["vertiports"], "network", "vertiports", VERTIPORT_POINTS, None
    )
    vrows = r.rows(network["vertiports"], _VERTIPORT, "network", "vertiports")
    if not vrows:
        raise r.fail("[network]", "key 'vertiports': expected at least one vertiport")
    r.unique(vrows, "id", "vertiport id")
    vertiports = tuple(
        Vertiport(
            d["id"],
            d["lat_deg"],
            d["lon_deg"],
            d["ambient_db"],
            d["zone_radius_m"],
            d["population"],
        )
        for _, d in vrows
    )
    vids = {v.id for v in vertiports}

    check_swapped_latitudes(
        r, network["links"], "network", "links", LINK_POINTS, raw_centre(network["vertiports"])
    )
    lrows = r.rows(network["links"], _LINK, "network", "links")
    if not lrows:
        raise r.fail("[network]", "key 'links': expected at least one link")
    r.unique(lrows, "id", "link id")
    for where, d in lrows:
        for k in ("from", "to"):
            if d[k] not in vids:
                raise r.fail(
                    where,
                    f"key {k!r}: unknown vertiport {d[k]!r}; defined: {', '.join(sorted(vids))}",
                )
        if d["from"] == d["to"]:
            raise r.fail(
                where,
                f"keys 'from'/'to': a link must join two different vertiports, "
                f"got {d['from']!r} twice",
            )
    links = tuple(
        Link(
            d["id"],
            d["from"],
            d["to"],
            d["start_lat_deg"],
            d["start_lon_deg"],
            d["end_lat_deg"],
            d["end_lon_deg"],
            d["ambient_db"],
            d["population"],
        )
        for _, d in lrows
    )
    link_by_id = {lk.id: lk for lk in links}

    demand = r.table(top["demand"], _DEMAND, "[demand]")
    rrows = r.rows(demand["routes"], _ROUTE, "demand", "routes")
    if not rrows:
        raise r.fail("[demand]", "key 'routes': expected at least one route")
    r.unique(rrows, "od", "route od")
    for where, d in rrows:
        _check_route_links(r, where, d["links"], link_by_id)
    schedule = r.table(top["schedule"], _SCHEDULE, "[schedule]")
    routes, rule, departures = _schedule(r, schedule, rrows, link_by_id)

    noise = r.table(top["noise"], _NOISE, "[noise]")
    nrows = r.rows(noise["npd"], _NPD, "noise", "npd")
    r.unique(nrows, "condition", "NPD condition")
    npd = tuple(NPDCurve(d["condition"], d["a"], d["b"], d["c"]) for _, d in nrows)

    warnings = check_semantics(
        r,
        sep=sep,
        layers_ft=layers,
        vrows=vrows,
        lrows=lrows,
        rrows=rrows,
        routes=routes,
        nrows=nrows,
    )
    scenario = Scenario(
        name=top["name"],
        description=top["description"],
        vertiports=vertiports,
        links=links,
        layers_ft=layers,
        routes=routes,
        schedule_rule=rule,
        departures=departures,
        performance=Performance(
            aircraft["type"],
            aircraft["cruise_cas_kt"],
            aircraft["max_vertical_speed_mps"],
            aircraft["vertical_accel_mps2"],
            aircraft["level_capture_factor"],
            aircraft["horizontal_accel_mps2"],
            aircraft["bank_deg"],
            aircraft["power_model"],
        ),
        separation=Separation(
            sep["los_distance_m"],
            sep["communication_distance_m"],
            sep["ground_hold_distance_m"],
            sep["goal_distance_m"],
        ),
        npd=npd,
        source=file,
    )
    return scenario, warnings


def _check_layers(r: _Reader, layers: tuple[float, ...]) -> None:
    if len(layers) < 2:
        raise r.fail(
            "[layers]",
            f"key 'altitudes_ft': expected at least 2 layers (the policy chooses between them), "
            f"got {len(layers)}",
        )
    for i, z in enumerate(layers):
        if not 0 < z <= MAX_ALTITUDE_FT:
            raise r.fail(
                "[layers]",
                f"key 'altitudes_ft': expected altitudes in (0, {MAX_ALTITUDE_FT:,.0f}] ft, got "
                f"{z:g} at position {i}",
            )
        if i and z <= layers[i - 1]:
            raise r.fail(
                "[layers]",
                f"key 'altitudes_ft': expected strictly increasing "
                f"altitudes, got {layers[i - 1]:g} then {z:g} at position {i}",
            )


def _check_route_links(
    r: _Reader, where: str, seq: tuple[str, ...], link_by_id: Mapping[str, Link]
) -> None:
    for lid in seq:
        if lid not in link_by_id:
            raise r.fail(
                where, f"key 'links': unknown link {lid!r}; expected ids from [network] links"
            )
    for a, b in zip(seq, seq[1:]):
        la, lb = link_by_id[a], link_by_id[b]
        if la.to_id != lb.from_id:
            raise r.fail(
                where,
                f"key 'links': {a!r} ends at {la.to_id!r} but the next link "
                f"{b!r} starts at {lb.from_id!r}; consecutive links must connect",
            )


def _schedule(
    r: _Reader, sched: dict, rrows: list[tuple[str, dict]], link_by_id: Mapping[str, Link]
) -> tuple[tuple[Route, ...], ScheduleRule, tuple[Departure, ...]]:
    rule_kind = sched["rule"]
    if rule_kind not in SCHEDULE_RULES:
        raise r.fail(
            "[schedule]",
            f"key 'rule': expected one of {', '.join(SCHEDULE_RULES)}, got {rule_kind!r}",
        )
    ods = [d["od"] for _, d in rrows]
    if rule_kind == "round-robin-by-first-link":
        if sched["departures"] is not None:
            raise r.fail("[schedule]", "key 'departures': only allowed with rule = 'explicit'")
        if sched["spacing_s"] is None:
            raise r.fail("[schedule]", "missing required key 'spacing_s' for the round-robin rule")
        for where, d in rrows:
            if d["demand"] is None:
                raise r.fail(
                    where,
                    "missing required key 'demand' (the round-robin rule "
                    "schedules each route's demand)",
                )
        total = sum(d["demand"] for _, d in rrows)
        if total > MAX_AIRCRAFT:
            raise r.fail(
                "[demand]",
                f"the routes' demand adds up to {total:,} aircraft, more than the limit of "
                f"{MAX_AIRCRAFT:,} per scenario",
            )
        routes = tuple(Route(d["od"], d["links"], d["demand"]) for _, d in rrows)
        rule = ScheduleRule(rule_kind, sched["spacing_s"], sched["start_s"], sched["id_prefix"])
        departures = round_robin_by_first_link(
            routes, sched["spacing_s"], sched["start_s"], sched["id_prefix"]
        )
        return routes, rule, departures

    if sched["departures"] is None:
        raise r.fail("[schedule]", "missing required key 'departures' for rule = 'explicit'")
    if sched["spacing_s"] is not None:
        raise r.fail("[schedule]", "key 'spacing_s': only used by the round-robin rule")
    if not sched["departures"]:
        raise r.fail("[schedule]", "key 'departures': expected at least one departure")
    if len(sched["departures"]) > MAX_AIRCRAFT:
        raise r.fail(
            "[schedule]",
            f"key 'departures': {len(sched['departures']):,} aircraft, more than the limit of "
            f"{MAX_AIRCRAFT:,} per scenario",
        )
    drows = r.rows(sched["departures"], _DEPARTURE, "schedule", "departures")
    known = set(ods)
    counts: Counter[str] = Counter()
    deps = []
    for k, (where, d) in enumerate(drows):
        if d["route"] not in known:
            raise r.fail(
                where,
                f"key 'route': unknown route {d['route']!r}; defined routes: {', '.join(ods)}",
            )
        counts[d["route"]] += 1
        aid = d["id"] if d["id"] is not None else f"{sched['id_prefix']}{d['route']}{k}"
        deps.append(Departure(aid, d["route"], d["time_s"], k))
    seen: dict[str, str] = {}
    for (where, _), dep in zip(drows, deps):
        if dep.id in seen:
            raise r.fail(where, f"duplicate aircraft id {dep.id!r} (first used at {seen[dep.id]})")
        seen[dep.id] = where
    routes = []
    for where, d in rrows:
        n = counts[d["od"]]
        if d["demand"] is not None and d["demand"] != n:
            raise r.fail(
                where,
                f"key 'demand': {d['demand']} does not match the {n} explicit "
                "departures of this route",
            )
        routes.append(Route(d["od"], d["links"], n))
    rule = ScheduleRule(rule_kind, None, None, sched["id_prefix"])
    departures = tuple(sorted(deps, key=lambda dep: (dep.time_s, dep.index)))
    return tuple(routes), rule, departures

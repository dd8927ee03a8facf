"""Reading a scenario file's tables: the field specifications of every table (type, default,
range check) and :class:`_Reader`, which walks the parsed TOML against them and collects every
problem with its file, table path and field (a :class:`ScenarioError`). The cross-table checks
and the model are built in :mod:`quietsky.scenario.loader`."""

from __future__ import annotations

import math
import re
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

if sys.version_info >= (3, 11):
    pass
else:  # pragma: no cover
    pass

from quietsky.energy import DEFAULT_POWER_MODEL, POWER_PRESETS
from quietsky.errors import QuietskyError
from quietsky.limits import MAX_AIRCRAFT, MAX_ROWS, MAX_TIME_S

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

    # (lo, hi, lo_inclusive, hi_inclusive): for the schema
    check.bounds = (lo, hi, True, True)  # type: ignore[attr-defined]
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

    # (lo, hi, lo_inclusive, hi_inclusive): for the schema
    check.bounds = (lo, hi, False, True)  # type: ignore[attr-defined]
    return check


def _between(lo: float, hi: float, unit: str) -> Callable[[Any], str | None]:
    """lo <= v <= hi: physical bounds (both included)."""

    def check(v: Any) -> str | None:
        return None if lo <= v <= hi else f"expected a value in [{lo:g}, {hi:g}] {unit}, got {v!r}"

    # (lo, hi, lo_inclusive, hi_inclusive): for the schema
    check.bounds = (lo, hi, True, True)  # type: ignore[attr-defined]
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

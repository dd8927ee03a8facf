"""A JSON Schema (draft 2020-12) of the scenario format, for editors (``quietsky scenario schema``).

Generated from the loader's own field tables (:mod:`quietsky.scenario.reader`), so it lists
exactly the keys the loader accepts: types, required keys, defaults, unknown keys rejected
(``additionalProperties: false``) and the numeric bounds its range checks record. Rules that
span several keys or tables (references between ids, connected routes, ...) cannot be written
in a schema; the schema's top-level ``description`` lists them, and ``quietsky scenario
validate`` checks them all.

The schema declares draft 2020-12 but uses only keywords that mean the same in draft 07
(``type``, ``properties``, ``required``, ``additionalProperties``, ``items`` as one schema,
``enum``, ``const``, numeric ``minimum`` / ``exclusiveMinimum`` / ``maximum``, ``pattern``,
``minItems`` / ``maxItems``, ``if`` / ``then`` / ``else``, ``not``), so editors whose validator is
older (Taplo, Even Better TOML) read it as intended.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from quietsky.energy import POWER_PRESETS
from quietsky.limits import (
    LINK_END_TOLERANCE_M,
    MAX_AIRCRAFT,
    MAX_ALTITUDE_FT,
    MAX_NETWORK_RADIUS_KM,
    MAX_ROWS,
    MIN_LAYER_SPACING_M,
    MIN_LINK_LENGTH_M,
)
from quietsky.npd import BUILTIN_NPD, NPD_CONDITIONS
from quietsky.scenario import reader as L
from quietsky.scenario.semantic import PLAUSIBLE_AMBIENT_DB

__all__ = ["SCHEMA_DIALECT", "json_schema"]

SCHEMA_DIALECT = "https://json-schema.org/draft/2020-12/schema"
ID_PATTERN = r"^[A-Za-z0-9_\-]+$"  # what the loader's _id_text accepts

# which field table describes each table (kind "table") or row (kind "table_list")
_TABLES: dict[str, Mapping[str, L._Field]] = {
    "aircraft": L._AIRCRAFT,
    "separation": L._SEPARATION,
    "layers": L._LAYERS,
    "network": L._NETWORK,
    "demand": L._DEMAND,
    "schedule": L._SCHEDULE,
    "noise": L._NOISE,
}
_ROWS: dict[tuple[str, ...], Mapping[str, L._Field]] = {
    ("network", "vertiports"): L._VERTIPORT,
    ("network", "links"): L._LINK,
    ("demand", "routes"): L._ROUTE,
    ("schedule", "departures"): L._DEPARTURE,
    ("noise", "npd"): L._NPD,
}
# row counts the loader enforces beyond the kind's own rules (at least one row; at most
# MAX_ROWS rows per table, MAX_AIRCRAFT explicit departures)
_MIN_ROWS = {
    ("network", "vertiports"): 1,
    ("network", "links"): 1,
    ("demand", "routes"): 1,
    ("schedule", "departures"): 1,
}
_MAX_ROWS: dict[tuple[str, ...], int] = {("schedule", "departures"): min(MAX_ROWS, MAX_AIRCRAFT)}

_DESCRIPTIONS = {
    "format": f"The file format and its version: {L.FORMAT_ID!r}.",
    "name": "The scenario's id (letters, digits, '_' and '-').",
    "description": "Free text shown by `quietsky scenario show`.",
    "aircraft": "The performance envelope flown by every aircraft (speeds, accelerations, bank).",
    "separation": "Separation distances in metres: loss of separation, communication range, "
    "ground hold and goal distance (every key optional).",
    "layers": "Cruise altitude layers in feet: at least 2, strictly increasing, "
    f"at most {MAX_ALTITUDE_FT:,.0f} ft.",
    "network": "Vertiports (zone centres and radii) and one-way links (straight corridors from "
    "a start waypoint in the `from` vertiport's zone to an end waypoint in the `to` zone).",
    "demand": "Routes: an OD id, the link ids flown in order, and the aircraft per episode.",
    "schedule": "Departure times: rule 'round-robin-by-first-link' (spacing_s, start_s, "
    "id_prefix) or 'explicit' (a departures list).",
    "noise": "Optional noise-power-distance curves overriding the built-in ones: "
    "SEL = a + b*log10(d_ft) + c*log10(d_ft)^2, dB(A), per condition such as 'L-centreline'.",
}

# units by key suffix (the format names units in its keys), for editors' hover text
_UNITS = {
    "_deg": "degrees",
    "_kt": "knots (calibrated airspeed)",
    "_mps": "m/s",
    "_mps2": "m/s^2",
    "_m": "metres",
    "_ft": "feet",
    "_s": "seconds",
    "_db": "dB(A)",
}

_SEMANTIC_RULES = (
    "vertiport ids, link ids, route ods, explicit aircraft ids and NPD conditions are unique",
    "a link's `from` and `to` name two different defined vertiports",
    "a route's links are defined link ids, each ending at the vertiport where the next starts",
    f"layers.altitudes_ft has at least 2 strictly increasing values in (0, "
    f"{MAX_ALTITUDE_FT:,.0f}] ft, consecutive layers at least {MIN_LAYER_SPACING_M:g} m apart",
    "los_distance_m, ground_hold_distance_m and goal_distance_m are each less than "
    "communication_distance_m",
    f"every vertiport and waypoint lies within {MAX_NETWORK_RADIUS_KM:g} km of the network "
    "centre (the median of the vertiports' coordinates)",
    "a link's start waypoint lies within its `from` vertiport's zone and its end waypoint within "
    f"its `to` vertiport's zone (at most zone_radius_m + {LINK_END_TOLERANCE_M:g} m from the "
    f"centre); a link is at least {MIN_LINK_LENGTH_M:g} m long",
    "rule 'round-robin-by-first-link' needs spacing_s and every route's demand, and allows no "
    f"departures; the demand adds up to at most {MAX_AIRCRAFT:,} aircraft",
    "rule 'explicit' needs a non-empty departures list and allows no spacing_s; each "
    "departure's route is a defined route od; every route has at least one departure, and its "
    "demand, if given, equals its number of departures",
    "warnings (not errors): reverse lanes closer than los_distance_m, layers not more than "
    "los_distance_m apart, overlapping vertiport zones, ambient levels outside "
    f"[{PLAUSIBLE_AMBIENT_DB[0]:g}, {PLAUSIBLE_AMBIENT_DB[1]:g}] dB(A)",
)


def json_schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of ``quietsky-scenario/1`` files, as a dict."""
    schema: dict[str, Any] = {
        "$schema": SCHEMA_DIALECT,
        "title": f"quietsky scenario ({L.FORMAT_ID})",
        "description": (
            "A quietsky UAM traffic scenario (TOML). Checked by `quietsky scenario validate`, "
            "which also enforces what this schema cannot express: "
            + "; ".join(_SEMANTIC_RULES)
            + "."
        ),
    }
    schema.update(_object(L._TOP, path=()))
    return schema


def _object(fields: Mapping[str, L._Field], path: tuple[str, ...]) -> dict[str, Any]:
    props = {key: _property(f, (*path, key)) for key, f in fields.items()}
    out: dict[str, Any] = {
        "type": "object",
        "properties": props,
        "required": [key for key, f in fields.items() if f.required],
        "additionalProperties": False,
    }
    if path == ("schedule",):
        out.update(_schedule_rule_conditions())
    return out


def _property(f: L._Field, path: tuple[str, ...]) -> dict[str, Any]:
    key = path[-1]
    p: dict[str, Any] = {}
    if len(path) == 1 and key in _DESCRIPTIONS:
        p["description"] = _DESCRIPTIONS[key]
    elif (unit := next((u for sfx, u in _UNITS.items() if key.endswith(sfx)), None)) is not None:
        p["description"] = f"Unit: {unit}."
    if f.kind == "str":
        p["type"] = "string"
    elif f.kind == "num":
        p["type"] = "number"
    elif f.kind == "int":
        p.update(type="integer", minimum=0)
    elif f.kind == "str_list":
        p.update(type="array", items={"type": "string"}, minItems=1)
    elif f.kind == "num_list":
        p.update(type="array", items={"type": "number"}, minItems=1)
        if path == ("layers", "altitudes_ft"):  # the loader's _check_layers
            p["items"].update(exclusiveMinimum=0, maximum=_number(MAX_ALTITUDE_FT))
            p["minItems"] = 2
    elif f.kind == "table":
        p.update(_object(_TABLES[key], path))
    elif f.kind == "table_list":
        row = _ROWS[path[-2:]]
        p.update(type="array", items=_object(row, path), maxItems=_MAX_ROWS.get(path, MAX_ROWS))
        if path in _MIN_ROWS:
            p["minItems"] = _MIN_ROWS[path]
    else:  # pragma: no cover - a new kind in the loader must be mapped here
        raise AssertionError(f"unknown field kind {f.kind!r} at {'.'.join(path)}")
    if f.check is not None:
        p.update(_check_keywords(f.check))
    if f.default is not None:
        p["default"] = list(f.default) if isinstance(f.default, tuple) else f.default
    if path == ("format",):
        p["const"] = L.FORMAT_ID
    elif path == ("schedule", "rule"):
        p["enum"] = list(L.SCHEDULE_RULES)
    elif path == ("aircraft", "power_model"):
        p["enum"] = list(POWER_PRESETS)
    elif path == ("noise", "npd", "condition"):
        p["enum"] = _npd_conditions()
    return p


def _check_keywords(check) -> dict[str, Any]:
    """The schema keywords of one of the loader's checks (the ones it can express)."""
    if check is L._id_text:
        return {"pattern": ID_PATTERN}
    if check is L._positive:
        return {"exclusiveMinimum": 0}
    if check is L._non_negative:
        return {"minimum": 0}
    bounds = getattr(check, "bounds", None)
    if bounds is None:
        return {}
    lo, hi, lo_inclusive, hi_inclusive = bounds
    out: dict[str, Any] = {
        ("minimum" if lo_inclusive else "exclusiveMinimum"): _number(lo),
        ("maximum" if hi_inclusive else "exclusiveMaximum"): _number(hi),
    }
    return out


def _npd_conditions() -> list[str]:
    """The NPD condition names the loader accepts (built-in ones first)."""

    return list(dict.fromkeys((*BUILTIN_NPD, *NPD_CONDITIONS)))


def _number(v: float) -> int | float:
    """Integral bounds as JSON integers (``0`` rather than ``0.0``)."""
    return int(v) if float(v).is_integer() else v


def _schedule_rule_conditions() -> dict[str, Any]:
    """What each schedule rule needs and forbids (``if`` / ``then`` / ``else``)."""
    return {
        "if": {"properties": {"rule": {"const": "explicit"}}, "required": ["rule"]},
        "then": {"required": ["departures"], "not": {"required": ["spacing_s"]}},
        "else": {"required": ["spacing_s"], "not": {"required": ["departures"]}},
    }

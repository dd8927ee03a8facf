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

import sys
from collections import Counter
from collections.abc import Mapping
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from quietsky.limits import MAX_AIRCRAFT, MAX_ALTITUDE_FT
from quietsky.scenario.coords import (
    LINK_POINTS,
    VERTIPORT_POINTS,
    check_swapped_latitudes,
    raw_centre,
)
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
from quietsky.scenario.reader import (  # noqa: F401 (ScenarioError, FORMAT_ID are re-exported)
    _AIRCRAFT,
    _DEMAND,
    _DEPARTURE,
    _LAYERS,
    _LINK,
    _NETWORK,
    _NOISE,
    _NPD,
    _ROUTE,
    _SCHEDULE,
    _SEPARATION,
    _TIME,
    _TOP,
    _VERTIPORT,
    FORMAT_ID,
    SCHEDULE_RULES,
    ScenarioError,
    _Reader,
)
from quietsky.scenario.schedule import round_robin_by_first_link
from quietsky.scenario.semantic import ScenarioWarning, check_semantics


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
    listed: list[Route] = []
    for where, d in rrows:
        n = counts[d["od"]]
        if d["demand"] is not None and d["demand"] != n:
            raise r.fail(
                where,
                f"key 'demand': {d['demand']} does not match the {n} explicit "
                "departures of this route",
            )
        listed.append(Route(d["od"], d["links"], n))
    rule = ScheduleRule(rule_kind, None, None, sched["id_prefix"])
    departures = tuple(sorted(deps, key=lambda dep: (dep.time_s, dep.index)))
    return tuple(listed), rule, departures

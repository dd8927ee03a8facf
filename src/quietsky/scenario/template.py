"""A commented starting point for a new scenario file (``quietsky scenario new NAME``).

:func:`template` returns a complete scenario that validates and simulates as it is: a small
hub-and-spoke network around the centre of Ghent (Belgium), with a comment on every key. Its
geometry follows the rules the loader and ``quietsky scenario validate`` check, so editing it
keeps a file that works:

* 4 vertiports 2.8 to 4.6 km from the hub, zone radius 700 m;
* each link's start waypoint 350 m from its ``from`` vertiport's centre toward the destination
  (and its end waypoint 350 m short of the ``to`` centre), both 120 m to the right of the line
  between the centres: 370 m from the centre, well inside the 700 m zones;
* so the two directions of a spoke fly 240 m apart, more than the 150 m loss-of-separation
  distance, and the waypoints at one vertiport are at least 240 m apart;
* 3 layers 500 ft apart; a round-robin schedule of 20 aircraft on 6 routes.
"""

from __future__ import annotations

import re

from quietsky.errors import ConfigError
from quietsky.limits import LINK_END_TOLERANCE_M, MAX_ALTITUDE_FT
from quietsky.npd import BUILTIN_NPD, NPD_CONDITIONS
from quietsky.scenario import loader
from quietsky.scenario.reader import FORMAT_ID, _id_text

__all__ = ["template"]

_TEMPLATE = """\
# quietsky scenario "@NAME@", made by `quietsky scenario new`.
#
# A small hub-and-spoke network around the centre of Ghent (Belgium): a hub vertiport at the
# Korenmarkt (CTR) and three vertiports 2.8 to 4.6 km away (NTH, EST, STH), joined by a pair of
# one-way links per spoke. Check it with `quietsky scenario validate FILE` and run it with
# `quietsky simulate --scenario FILE`. Every key is explained below; units are in the key names
# (_deg degrees WGS84, _m metres, _ft feet, _kt knots, _s seconds, _db dB(A)).
# Ambient levels are illustrative, not measured.

format = "@FORMAT@"  # the file format and its version: must be exactly this
name = "@NAME@"  # the scenario's id: letters, digits, '_' and '-'
description = "@NAME@: 4 vertiports around Ghent, 6 links, 3 layers, 6 routes, 20 aircraft"

# ---------------------------------------------------------------------------------------------
# The aircraft type flown by every flight (one performance envelope per scenario).
[aircraft]
type = "EC35"  # a label only (here: the Eurocopter EC135 envelope of BlueSky's OpenAP)
cruise_cas_kt = 60.0  # calibrated airspeed in cruise, knots, in @aircraft.cruise_cas_kt@
# climb / descent rate limit, m/s, in @aircraft.max_vertical_speed_mps@ (here 1500 ft/min)
max_vertical_speed_mps = 7.62
# vertical acceleration limit, m/s^2, in @aircraft.vertical_accel_mps2@ (here 300 ft/min per s)
vertical_accel_mps2 = 1.524
# Optional: snap to the target layer once the altitude left is <= factor * dt * vs_max
# (default 1.05, in @aircraft.level_capture_factor@).
level_capture_factor = 1.05
# Optional: acceleration from rest after take-off, m/s^2, in @aircraft.horizontal_accel_mps2@;
# leave it out to fly at cruise speed from take-off.
horizontal_accel_mps2 = 3.5
bank_deg = 25.0  # optional: bank angle of turns at waypoints, degrees, in @aircraft.bank_deg@
# Optional: the rotorcraft power model whose energy is reported (quietsky.energy.POWER_PRESETS).
power_model = "nasa-quad-6pax-electric"

# ---------------------------------------------------------------------------------------------
# Separation distances; every key is optional (the defaults are the values written here). The
# loss-of-separation, ground-hold and goal distances must each be less than the communication
# distance.
[separation]
los_distance_m = 150.0  # loss of separation: two aircraft closer than this (3-D), metres
communication_distance_m = 2500.0  # horizontal range in which a policy sees intruders, metres
ground_hold_distance_m = 225.0  # a departure waits while an airborne aircraft is this close
goal_distance_m = 500.0  # a flight is done when less than this much of its route is left

# ---------------------------------------------------------------------------------------------
# Cruise altitude layers, feet: at least 2, strictly increasing, at most @MAXALT@ ft. Aircraft
# take off to the lowest layer; the policy then climbs or descends one layer at a time.
# Keep them at least 500 ft apart (more than the 150 m loss-of-separation distance).
[layers]
altitudes_ft = [1000, 1500, 2000]

# ---------------------------------------------------------------------------------------------
# The network: vertiports (take-off and landing sites, each the centre of a circular zone) and
# one-way links (straight corridors, the same on every layer).
[network]
# id: unique, letters, digits, '_' or '-'; lat_deg / lon_deg: the zone's centre (WGS84);
# ambient_db: the zone's ambient noise level, dB(A), in @vertiport.ambient_db@ (noise above it
# counts); zone_radius_m: the radius of the vertiport's noise / traffic zone, metres, in
# @vertiport.zone_radius_m@. Zones should not overlap. Optional on vertiports and links:
# population, the people living in the zone (the planner's `--weights population`).
vertiports = [
  { id = "CTR", lat_deg = 51.0545, lon_deg = 3.7216, ambient_db = 58, zone_radius_m = 700 },
  { id = "NTH", lat_deg = 51.0790, lon_deg = 3.7335, ambient_db = 52, zone_radius_m = 700 },
  { id = "EST", lat_deg = 51.0455, lon_deg = 3.7660, ambient_db = 50, zone_radius_m = 700 },
  { id = "STH", lat_deg = 51.0135, lon_deg = 3.7105, ambient_db = 48, zone_radius_m = 700 },
]

# Links, one [[network.links]] table each: a straight segment from a start waypoint to an end
# waypoint. The start waypoint lies inside the `from` vertiport's zone (aircraft take off
# there) and the end waypoint inside the `to` vertiport's zone (they land there); keep both
# within the zone (the validator accepts up to zone_radius_m + @TOLERANCE@ m from the centre). Here
# each waypoint is 350 m from its vertiport's centre along the spoke and 120 m to the right of
# it, so the two directions of a spoke are 240 m apart: keep opposite lanes at least
# los_distance_m apart, or aircraft flying them meet head-on. Link ids must be unique;
# `from` and `to` name two different vertiports; ambient_db is the link zone's ambient level.
[[network.links]]
id = "CTRNTH"
from = "CTR"
to = "NTH"
start_lat_deg = 51.057196  # inside CTR's zone: 370 m from its centre, toward NTH
start_lon_deg = 3.724704
end_lat_deg = 51.075674  # inside NTH's zone: 370 m from its centre
end_lon_deg = 3.73368
ambient_db = 55

[[network.links]]
id = "NTHCTR"  # the reverse lane of CTRNTH, 240 m to the side of it
from = "NTH"
to = "CTR"
start_lat_deg = 51.076305
start_lon_deg = 3.730394
end_lat_deg = 51.057826
end_lon_deg = 3.721419
ambient_db = 55

[[network.links]]
id = "CTREST"
from = "CTR"
to = "EST"
start_lat_deg = 51.052508
start_lon_deg = 3.72584
end_lat_deg = 51.04544
end_lon_deg = 3.760708
ambient_db = 53

[[network.links]]
id = "ESTCTR"
from = "EST"
to = "CTR"
start_lat_deg = 51.047494
start_lon_deg = 3.761763
end_lat_deg = 51.054562
end_lon_deg = 3.726893
ambient_db = 53

[[network.links]]
id = "CTRSTH"
from = "CTR"
to = "STH"
start_lat_deg = 51.051578
start_lon_deg = 3.719067
end_lat_deg = 51.016784
end_lon_deg = 3.709648
ambient_db = 50

[[network.links]]
id = "STHCTR"
from = "STH"
to = "CTR"
start_lat_deg = 51.016422
start_lon_deg = 3.713031
end_lat_deg = 51.051216
end_lon_deg = 3.722452
ambient_db = 50

# ---------------------------------------------------------------------------------------------
# Demand: the routes flown. od: a unique route id; links: the link ids flown in order, each
# ending at the vertiport where the next one starts; demand: aircraft per episode (>= 1,
# required by the round-robin rule). Route order matters: the round-robin rule sweeps the
# routes in this order.
[demand]
routes = [
  { od = "NTHSTH", links = ["NTHCTR", "CTRSTH"], demand = 4 },
  { od = "STHNTH", links = ["STHCTR", "CTRNTH"], demand = 4 },
  { od = "ESTSTH", links = ["ESTCTR", "CTRSTH"], demand = 3 },
  { od = "NTHEST", links = ["NTHCTR", "CTREST"], demand = 3 },
  { od = "STHEST", links = ["STHCTR", "CTREST"], demand = 3 },
  { od = "ESTNTH", links = ["ESTCTR", "CTRNTH"], demand = 3 },
]

# ---------------------------------------------------------------------------------------------
# The departure schedule, by one of two rules.
#
# rule = "round-robin-by-first-link": sweep the routes in file order, one aircraft per route
# with demand left per sweep; aircraft whose routes share a first link depart from it one
# after another, spacing_s apart, from start_s on (routes sharing a first link alternate).
# Aircraft ids are id_prefix + od + index (e.g. "PNTHSTH0").
[schedule]
rule = "round-robin-by-first-link"
spacing_s = 120.0  # seconds between departures on the same first link, in @schedule.spacing_s@
start_s = 0.0  # optional: time of the first departures, seconds (default 0)
id_prefix = "P"  # optional: prefix of the aircraft ids (default "P")
#
# rule = "explicit": list every departure instead (spacing_s is not allowed, start_s not used).
# Every route needs at least one departure; a route's demand may then be left out, and when
# given must equal its number of departures. time_s: seconds from the episode's start, >= 0.
#
# [schedule]
# rule = "explicit"
# departures = [
#   { route = "NTHSTH", time_s = 0.0 },  # id optional: id_prefix + route + row number
#   { route = "STHNTH", time_s = 0.0, id = "FLIGHT-2" },
#   { route = "ESTSTH", time_s = 0.0 },
#   { route = "NTHEST", time_s = 120.0 },
#   { route = "STHEST", time_s = 120.0 },
#   { route = "ESTNTH", time_s = 120.0 },
# ]

# ---------------------------------------------------------------------------------------------
# Optional: noise-power-distance (NPD) curves overriding the built-in ones,
# SEL(d) = a + b * log10(d_ft) + c * log10(d_ft)^2 in dB(A). A condition is <mode>-<position>:
# mode L (level flight), D (descent) or A (ascent), position centreline or side:
# @CONDITIONS@.
# Built in: @BUILTIN@; the simulator's noise metrics use L-centreline.
#
# [noise]
# npd = [
@NPD_ROWS@
# ]
"""


def template(name: str) -> str:
    """A complete, commented scenario named ``name`` that validates and simulates as it is.

    Raises :class:`~quietsky.errors.ConfigError` if ``name`` is not an id (letters, digits,
    ``_`` and ``-``).
    """
    if not isinstance(name, str) or not name or _id_text(name) is not None:
        raise ConfigError(
            f"scenario name {name!r}: expected an id of letters, digits, '_' or '-' (e.g. my-city)"
        )
    rows = "\n".join(
        f'#   {{ condition = "{c.condition}", a = {c.a!r}, b = {c.b!r}, c = {c.c!r} }},'
        for c in BUILTIN_NPD.values()
    )
    text = re.sub(r"@(\w+)\.(\w+)@", lambda m: _range(m[1], m[2]), _TEMPLATE)
    return (
        text.replace("@FORMAT@", FORMAT_ID)
        .replace("@TOLERANCE@", f"{LINK_END_TOLERANCE_M:,.0f}")
        .replace("@MAXALT@", f"{MAX_ALTITUDE_FT:,.0f}")
        .replace("@CONDITIONS@", ", ".join(NPD_CONDITIONS))
        .replace("@BUILTIN@", ", ".join(BUILTIN_NPD))
        .replace("@NPD_ROWS@", rows)
        .replace("@NAME@", name)
    )


def _range(table: str, key: str) -> str:
    """The interval the loader accepts for ``table.key`` (``@aircraft.bank_deg@`` -> ``(0, 60]``),
    from the bounds its range checks record, so the comments cannot drift from the checks."""
    lo, hi, lo_inclusive, hi_inclusive = getattr(loader, f"_{table.upper()}")[key].check.bounds
    return f"{'[' if lo_inclusive else '('}{lo:,g}, {hi:,g}{']' if hi_inclusive else ')'}"

"""Scenario data model: immutable, validated, in the units named by each field.

A :class:`Scenario` is what :func:`quietsky.scenario.load_scenario` returns once a file has passed
every check; nothing here is ever half-built. Geometry stays in WGS84 degrees; the projection to
local metres lives in :mod:`quietsky.network`.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field

from quietsky.npd import NPDCurve


@dataclass(frozen=True)
class Vertiport:
    id: str
    lat_deg: float
    lon_deg: float
    ambient_db: float  # dB(A), ambient level of the vertiport's noise zone
    zone_radius_m: float  # radius of the circular noise / traffic zone
    population: float | None = None  # people living in the noise zone (optional)


@dataclass(frozen=True)
class Link:
    """A directional corridor: one straight segment, the same on every altitude layer."""

    id: str
    from_id: str
    to_id: str
    start_lat_deg: float
    start_lon_deg: float
    end_lat_deg: float
    end_lon_deg: float
    ambient_db: float  # dB(A), ambient level of the link's noise zone
    population: float | None = None  # people living in the noise zone (optional)


@dataclass(frozen=True)
class Route:
    od: str  # origin-destination id, e.g. "AABC"
    links: tuple[str, ...]  # link ids flown in order
    demand: int  # aircraft per episode


@dataclass(frozen=True)
class Departure:
    id: str  # aircraft id, e.g. "PAABC0"
    route: str  # route OD id
    time_s: float  # scheduled departure (creation on the ground), s from episode start
    index: int  # global aircraft index used by the round-robin rule (or file order)


@dataclass(frozen=True)
class Performance:
    aircraft_type: str
    cruise_cas_kt: float  # calibrated airspeed flown in cruise, kt
    max_vertical_speed_mps: float  # |vs| limit, m/s
    vertical_accel_mps2: float  # |dvs/dt| limit, m/s^2
    level_capture_factor: float = 1.05  # snap to target once |remaining| <= factor * dt * vs_max
    horizontal_accel_mps2: float | None = None  # from rest at take-off; None = instantly at TAS
    bank_deg: float = 25.0  # bank angle of turns at waypoints (turn rate g tan(bank) / TAS)
    power_model: str = "nasa-quad-6pax-electric"  # a preset of quietsky.energy.POWER_PRESETS


@dataclass(frozen=True)
class Separation:
    los_distance_m: float = 150.0  # 3-D loss-of-separation distance
    communication_distance_m: float = 2500.0  # horizontal range of intruder observations
    ground_hold_distance_m: float = 225.0  # departures wait while an airborne aircraft is closer
    goal_distance_m: float = 500.0  # an aircraft is done when less route than this remains


@dataclass(frozen=True)
class ScheduleRule:
    """How the departure list was produced: ``explicit`` or ``round-robin-by-first-link``."""

    kind: str
    spacing_s: float | None = None
    start_s: float | None = None
    id_prefix: str = "P"


#: Keys added after the 0.2 scenario format, left out of :meth:`Scenario.content_hash` while they
#: hold their default: a scenario that does not use them keeps the hash that runs, sweeps and
#: shipped checkpoints recorded before the key existed.
HASH_OMITS_DEFAULT = {("performance", "power_model"): "nasa-quad-6pax-electric"}


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    vertiports: tuple[Vertiport, ...]
    links: tuple[Link, ...]
    layers_ft: tuple[float, ...]
    routes: tuple[Route, ...]
    schedule_rule: ScheduleRule
    departures: tuple[Departure, ...]  # sorted by (time_s, index)
    performance: Performance
    separation: Separation
    npd: tuple[NPDCurve, ...] = field(default=())
    source: str = "<memory>"  # file the scenario was read from

    # -- lookups -------------------------------------------------------------------------------
    def vertiport(self, vid: str) -> Vertiport:
        return self.vertiports[self.vertiport_index[vid]]

    def link(self, lid: str) -> Link:
        return self.links[self.link_index[lid]]

    @property
    def vertiport_index(self) -> dict[str, int]:
        return {v.id: i for i, v in enumerate(self.vertiports)}

    @property
    def link_index(self) -> dict[str, int]:
        return {lk.id: i for i, lk in enumerate(self.links)}

    @property
    def route_index(self) -> dict[str, int]:
        return {r.od: i for i, r in enumerate(self.routes)}

    def route_vertiports(self, route: Route) -> tuple[str, ...]:
        """Vertiports visited by ``route``: the origin, then each link's destination."""
        first = self.link(route.links[0]).from_id
        return (first, *(self.link(lid).to_id for lid in route.links))

    @property
    def num_aircraft(self) -> int:
        return len(self.departures)

    def content_hash(self) -> str:
        """SHA-256 of the canonical content (independent of file formatting and of ``source``)."""
        d = asdict(self)
        d.pop("source")
        for (table, key), default in HASH_OMITS_DEFAULT.items():
            if d[table].get(key) == default:  # a key added later: scenarios keep their hash
                del d[table][key]
        for table in ("vertiports", "links"):  # so is an unset zone population
            for item in d[table]:
                if item.get("population") is None:
                    item.pop("population", None)
        blob = json.dumps(d, sort_keys=True, separators=(",", ":")).encode()
        return hashlib.sha256(blob).hexdigest()

"""Hand-built scenarios for tests: small TOML documents with known geometry.

Coordinates are given in local metres east/north of a reference point near Austin and converted
to degrees, so tests can reason in metres.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from quietsky.network import build_network
from quietsky.scenario import parse_scenario
from quietsky.sim.core import SimConfig, Simulator

LAT0, LON0 = 30.25, -97.75
_M_PER_DEG_LAT = math.pi * 6_371_000.0 / 180.0


def latlon(x_m: float, y_m: float) -> tuple[float, float]:
    """Approximate (lat, lon) of a point x_m east, y_m north of the reference."""
    lat = LAT0 + y_m / _M_PER_DEG_LAT
    lon = LON0 + x_m / (_M_PER_DEG_LAT * math.cos(math.radians(LAT0)))
    return lat, lon


def scenario_toml(
    vertiports: dict[str, tuple[float, float]],
    links: dict[str, tuple[str, str, tuple[float, float], tuple[float, float]]],
    routes: dict[str, list[str]],
    departures: list[tuple[str, float]],
    *,
    radius_m: float = 300.0,
    ambient_db: float = 45.0,
    h_accel: float | None = None,
    bank_deg: float | None = None,
    layers_ft=(1000, 1500, 2000, 2500, 3000),
) -> str:
    """TOML text; vertiports and link waypoints in local metres; an explicit schedule."""
    out = ['format = "quietsky-scenario/1"', 'name = "test"', ""]
    out += [
        "[aircraft]",
        'type = "EC35"',
        "cruise_cas_kt = 60.0",
        "max_vertical_speed_mps = 7.62",
        "vertical_accel_mps2 = 1.524",
    ]
    if h_accel:
        out.append(f"horizontal_accel_mps2 = {h_accel}")
    if bank_deg:
        out.append(f"bank_deg = {bank_deg}")
    out += ["", "[layers]", f"altitudes_ft = [{', '.join(str(z) for z in layers_ft)}]", ""]
    out += ["[network]", "vertiports = ["]
    for vid, (x, y) in vertiports.items():
        lat, lon = latlon(x, y)
        out.append(
            f'  {{ id = "{vid}", lat_deg = {lat!r}, lon_deg = {lon!r}, '
            f"ambient_db = {ambient_db}, zone_radius_m = {radius_m} }},"
        )
    out += ["]", "links = ["]
    for lid, (a, b, p, q) in links.items():
        la, lo = latlon(*p)
        lb, lob = latlon(*q)
        out.append(
            f'  {{ id = "{lid}", from = "{a}", to = "{b}", start_lat_deg = {la!r}, '
            f"start_lon_deg = {lo!r}, end_lat_deg = {lb!r}, end_lon_deg = {lob!r}, "
            f"ambient_db = {ambient_db} }},"
        )
    out += ["]", "", "[demand]", "routes = ["]
    for od, seq in routes.items():
        out.append(f'  {{ od = "{od}", links = [{", ".join(repr(x) for x in seq)}] }},')
    out += ["]", "", "[schedule]", 'rule = "explicit"', "departures = ["]
    for route, t in departures:
        out.append(f'  {{ route = "{route}", time_s = {t} }},')
    out.append("]")
    return "\n".join(out) + "\n"


def build(*args, config: SimConfig | None = None, num_envs: int = 1, **kw):
    """(scenario, network, simulator) for a hand-built scenario."""
    sc = parse_scenario(scenario_toml(*args, **kw), "test.toml")
    net = build_network(sc)
    return sc, net, Simulator(net, num_envs, config)


def straight(length_m: float = 10_000.0, **kw):
    """One link from A (0, 0) to B (length, 0), waypoints at the vertiport centres."""
    return build(
        {"A": (0.0, 0.0), "B": (length_m, 0.0)},
        {"AB": ("A", "B", (0.0, 0.0), (length_m, 0.0))},
        {"AB": ["AB"]},
        kw.pop("departures", [("AB", 0.0)]),
        **kw,
    )


def run(sim: Simulator, actions, max_steps: int = 100_000) -> int:
    """Step until every env finishes; ``actions`` is an int or a callable(sim) -> [E, A]."""
    n = 0
    while not sim.state.finished.all() and n < max_steps:
        a = (
            actions(sim)
            if callable(actions)
            else np.full((sim.num_envs, sim.max_aircraft), actions)
        )
        sim.step(a)
        n += 1
    return n


def crossing_toml(per_route: int = 4, spacing_s: float = 60.0, h_accel: float = 3.5) -> str:
    """Two 8 km routes crossing at right angles, ``per_route`` aircraft each, timed to meet
    (EC35 with its envelope's 3.5 m/s^2, so BlueSky can fly it as specified)."""
    deps = [(r, k * spacing_s) for k in range(per_route) for r in ("AB", "CD")]
    return scenario_toml(
        {"A": (-4000.0, 0.0), "B": (4000.0, 0.0), "C": (0.0, -4000.0), "D": (0.0, 4000.0)},
        {
            "AB": ("A", "B", (-3800.0, 0.0), (3800.0, 0.0)),
            "CD": ("C", "D", (0.0, -3800.0), (0.0, 3800.0)),
        },
        {"AB": ["AB"], "CD": ["CD"]},
        deps,
        h_accel=h_accel,
    )


def quietsky_cmd() -> list[str]:
    """The installed console script of the running interpreter's environment."""
    import shutil
    import sys
    from pathlib import Path

    exe = Path(sys.executable).parent / "quietsky"
    if exe.exists():
        return [str(exe)]
    found = shutil.which("quietsky")
    return [found] if found else [sys.executable, "-m", "quietsky.cli"]


class CliResult(NamedTuple):
    """A CLI run: exit status and output (named as in ``subprocess.CompletedProcess``)."""

    returncode: int
    stdout: str
    stderr: str


def quietsky_process(
    *args, via: str = "script", timeout: float = 300, env=None, cwd=None
) -> CliResult:
    """``quietsky ARGS`` in a subprocess: the console script (``via="script"``) or
    ``python -m quietsky.cli`` (``via="module"``). The ``run_cli`` fixture wraps it."""
    import subprocess
    import sys

    cmd = quietsky_cmd() if via == "script" else [sys.executable, "-m", "quietsky.cli"]
    p = subprocess.run(
        [*cmd, *map(str, args)], capture_output=True, text=True, timeout=timeout, env=env, cwd=cwd
    )
    return CliResult(p.returncode, p.stdout, p.stderr)


def train_args(scenario, out, updates: int = 2, rho: float = 0.5) -> list[str]:
    """``quietsky train`` arguments for a tiny, quiet CLI run (after :func:`quietsky_cmd`)."""
    return [
        "train",
        "--rho",
        f"{rho:g}",
        "--scenario",
        str(scenario),
        "--updates",
        str(updates),
        "--out",
        str(out),
        "--threads",
        "1",  # one thread: fast on a loaded machine too
        "--quiet",
    ]


def small_city_toml(per_route: int = 4, spacing_s: float = 60.0) -> str:
    """Five vertiports around a hub H, eight links, four routes through the hub and two around
    it, ``per_route`` aircraft each: a small network with merges, crossings and reverse lanes
    100 m apart, for CLI smoke tests that must not fly all of South Austin."""
    V = {"H": (0.0, 0.0), "W": (-5000.0, 0.0), "E": (5000.0, 0.0), "S": (0.0, -5000.0)}
    V["N"] = (0.0, 5000.0)
    off = 50.0  # reverse lanes 100 m apart
    links = {
        "WH": ("W", "H", (-4000.0, off), (-1000.0, off)),
        "HW": ("H", "W", (-1000.0, -off), (-4000.0, -off)),
        "HE": ("H", "E", (1000.0, off), (4000.0, off)),
        "EH": ("E", "H", (4000.0, -off), (1000.0, -off)),
        "SH": ("S", "H", (off, -4000.0), (off, -1000.0)),
        "HS": ("H", "S", (-off, -1000.0), (-off, -4000.0)),
        "HN": ("H", "N", (off, 1000.0), (off, 4000.0)),
        "NH": ("N", "H", (-off, 4000.0), (-off, 1000.0)),
    }
    routes = {
        "WE": ["WH", "HE"],
        "EW": ["EH", "HW"],
        "SN": ["SH", "HN"],
        "NS": ["NH", "HS"],
        "WN": ["WH", "HN"],
        "SE": ["SH", "HE"],
    }
    deps = [(r, k * spacing_s + 8.0 * i) for k in range(per_route) for i, r in enumerate(routes)]
    return scenario_toml(V, links, routes, deps, radius_m=1000.0)

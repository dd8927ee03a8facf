"""Scenario (and recorded episode) -> BlueSky scenario file (``quietsky export bluesky``).

The file defines every link waypoint (``DEFWPT <link>1 / <link>2``), then creates each aircraft
at its departure on the ground at its first waypoint heading along the first leg (``CRE``),
gives it its remaining waypoints (``ADDWPT``), switches VNAV off and sends it to the lowest
layer at 1500 ft/min and the cruise CAS (``ALT``, ``SPD``). From a recorded trajectory the
creation times are the recorded take-offs (ground holds included) and every later level change
becomes an ``ALT`` command at the time it was ordered, so BlueSky flies the recorded policy.
Only commands BlueSky 1.1.1 knows are written (checked against its command table when BlueSky is
installed).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from quietsky.io import atomic_write_text

COMMANDS = ("DEFWPT", "CRE", "ADDWPT", "VNAV", "ALT", "SPD", "LNAV")


def _time(t_s: float) -> str:
    h, rem = divmod(float(t_s), 3600.0)
    m, s = divmod(rem, 60.0)
    return f"{int(h):02d}:{int(m):02d}:{s:05.2f}"


def scenario_lines(net, trajectory=None) -> list[str]:
    """The lines of the BlueSky scenario file of ``net`` (the commands of the module doc); with
    ``trajectory``, a recorded episode, its take-off times and level changes."""
    sc = net.scenario
    perf = sc.performance
    vs_fpm = perf.max_vertical_speed_mps / 0.3048 * 60.0
    lines = [
        f"# quietsky export of scenario {sc.name!r} (sha256 {sc.content_hash()[:16]})",
        "# waypoints",
    ]
    for lk in sc.links:
        lines.append(f"{_time(0)}>DEFWPT {lk.id}1 {lk.start_lat_deg:.8f} {lk.start_lon_deg:.8f}")
        lines.append(f"{_time(0)}>DEFWPT {lk.id}2 {lk.end_lat_deg:.8f} {lk.end_lon_deg:.8f}")
    takeoff = net.ac_dep_time_s.copy()
    changes: list[tuple[float, int, float]] = []
    if trajectory is not None:
        dt = trajectory.dt_s
        for k in range(net.num_aircraft):
            m = (trajectory.ac == k) & trajectory.airborne
            if not m.any():
                continue
            steps = trajectory.step[m]
            order = np.argsort(steps, kind="stable")
            steps, layers = steps[order], trajectory.layer[m][order]
            takeoff[k] = (steps[0] - 1) * dt if steps[0] > 0 else 0.0
            for i in np.flatnonzero(np.diff(layers) != 0):
                # ordered at the start of the step whose end shows the new target
                changes.append((float(steps[i] * dt), k, sc.layers_ft[int(layers[i + 1])]))
    lines.append("# aircraft")
    events = []
    for k in range(net.num_aircraft):
        r = net.ac_route[k]
        route = sc.routes[r]
        first = sc.link(route.links[0])
        acid = net.ac_ids[k]
        g0 = net.route_leg_first[r]
        d = net.leg_end_xy_m[g0] - net.leg_start_xy_m[g0]
        hdg = float(np.degrees(np.arctan2(d[0], d[1])) % 360.0)
        t = _time(takeoff[k])
        cmds = [
            f"{t}>CRE {acid} {perf.aircraft_type} {first.start_lat_deg:.8f} "
            f"{first.start_lon_deg:.8f} {hdg:.2f} 0 0"
        ]
        names = [f"{route.links[0]}2"] + [
            f"{lid}{end}" for lid in route.links[1:] for end in ("1", "2")
        ]
        cmds += [f"{t}>ADDWPT {acid} {w}" for w in names]
        cmds += [
            f"{t}>VNAV {acid} OFF",
            f"{t}>ALT {acid} {sc.layers_ft[0]:g} {vs_fpm:.0f}",
            f"{t}>SPD {acid} {perf.cruise_cas_kt:g}",
        ]
        events.append((float(takeoff[k]), k, cmds))
    for t_s, k, alt_ft in changes:
        events.append((t_s, k, [f"{_time(t_s)}>ALT {net.ac_ids[k]} {alt_ft:g} {vs_fpm:.0f}"]))
    for _, _, cmds in sorted(events, key=lambda ev: (ev[0], ev[1])):
        lines += cmds
    return lines


def export_scenario(net, path: str | Path, trajectory=None) -> Path:
    """Write the BlueSky scenario file of ``net`` (optionally replaying ``trajectory``)."""
    return atomic_write_text(path, "\n".join(scenario_lines(net, trajectory)) + "\n")

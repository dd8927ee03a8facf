"""Text tables the commands print (no logic beyond formatting)."""

from __future__ import annotations


def scenario_summary(sc, net) -> list[tuple[str, str]]:
    times = sorted({d.time_s for d in sc.departures})
    rule = sc.schedule_rule
    how = rule.kind + (f", {rule.spacing_s:g} s spacing" if rule.spacing_s else "")
    flown = float(sum(net.route_length_m[net.ac_route]))
    return [
        ("scenario", f"{sc.name}  ({sc.source})"),
        ("description", sc.description),
        ("vertiports", str(len(sc.vertiports))),
        ("links", f"{len(sc.links)} directional"),
        ("layers", f"{len(sc.layers_ft)}: " + ", ".join(f"{z:g}" for z in sc.layers_ft) + " ft"),
        ("OD pairs", str(len(sc.routes))),
        ("aircraft", str(sc.num_aircraft)),
        (
            "departure times",
            f"{len(times)} from {times[0]:g} to {times[-1]:g} s ({how})" if times else "none",
        ),
        (
            "route length",
            f"{net.route_length_m.sum() / 1000:.1f} km over {len(sc.routes)} routes "
            f"({net.route_length_m.min() / 1000:.1f} to {net.route_length_m.max() / 1000:.1f} km "
            f"each); {flown / 1000:.1f} km flown by the schedule",
        ),
        (
            "aircraft type",
            f"{sc.performance.aircraft_type}, {sc.performance.cruise_cas_kt:g} kt CAS",
        ),
        (
            "vertical",
            f"{sc.performance.max_vertical_speed_mps:g} m/s max, "
            f"{sc.performance.vertical_accel_mps2:g} m/s² acceleration; bank "
            f"{sc.performance.bank_deg:g}°",
        ),
        (
            "separation",
            f"LOS {sc.separation.los_distance_m:g} m, communication "
            f"{sc.separation.communication_distance_m:g} m, ground hold "
            f"{sc.separation.ground_hold_distance_m:g} m, goal {sc.separation.goal_distance_m:g} m",
        ),
        ("sha256", sc.content_hash()),
    ]


def print_rows(rows: list[tuple[str, str]]) -> None:
    w = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"{k:<{w}}  {v}")


def print_summary(title: str, summary: dict, layers_ft, truncated: int = 0, limit_s=None) -> None:
    """The two-protocol table of a run (mean ± 95 % CI over episodes); episodes cut at the
    time limit are announced under it."""

    def cell(key: str, fmt: str) -> str:
        s = summary.get(key)
        if s is None or not s["n"] or s["mean"] is None:
            return "-"
        v = format(s["mean"], fmt)
        return v if s["n"] < 2 else f"{v} ± {format(s['ci95'], fmt)}"

    rows = [
        ("LOS events / episode", "clean_los_events", "paper_los_events", ".1f"),
        ("LOS seconds / episode", "clean_los_seconds", "paper_los_seconds", ".0f"),
        ("min separation, m", "clean_min_separation_m", None, ".1f"),
        (
            "median zone noise increase, dB",
            "clean_median_noise_increase_db",
            "paper_median_noise_increase_db",
            ".2f",
        ),
        ("top-layer fraction", "clean_top_layer_fraction", "paper_top_layer_fraction", ".3f"),
    ]
    rows += [
        (f"  share at {z:g} ft", f"clean_alt_frac_{z:g}ft", f"paper_alt_frac_{z:g}ft", ".3f")
        for z in layers_ft
    ]
    # energy does not depend on the protocol: both columns show the same value
    rows += [
        (name, key, key, fmt)
        for name, key, fmt in (
            ("energy per flight, kWh", "energy_per_flight_kwh", ".2f"),
            ("  share on altitude changes", "energy_altitude_share", ".3f"),
            ("altitude changes / episode", "altitude_changes", ".1f"),
        )
    ]
    table = [("metric (mean ± 95% CI)", "clean", "paper")]
    table += [(name, cell(c, f), cell(p, f) if p else "-") for name, c, p, f in rows]
    w0 = max(len(r[0]) for r in table)
    w1 = max(len(r[1]) for r in table)
    w2 = max(len(r[2]) for r in table)
    print(title)
    for i, (a, b, c) in enumerate(table):
        print(f"  {a:<{w0}}  {b:>{w1}}  {c:>{w2}}")
        if i == 0:
            print("  " + "-" * (w0 + w1 + w2 + 4))
    extra = [
        ("flight time, s", "flight_time_mean_s", ".0f"),
        ("ground holds (count)", "ground_holds", ".1f"),
        ("episode duration, s", "episode_duration_s", ".0f"),
        ("throughput, aircraft/h", "throughput_per_h", ".1f"),
    ]
    print("  " + "; ".join(f"{name} {cell(k, f)}" for name, k, f in extra))
    if "dcb_delay_total_s" in summary:
        dcb = [
            ("DCB ground delay: total, s", "dcb_delay_total_s", ".0f"),
            ("max, s", "dcb_delay_max_s", ".0f"),
            ("flights delayed (count)", "dcb_delayed_flights", ".0f"),
        ]
        print("  " + "; ".join(f"{name} {cell(k, f)}" for name, k, f in dcb))
    if truncated:
        n = summary.get("episode_duration_s", {}).get("n", truncated)
        print(
            f"  WARNING: {truncated} of {n} episode(s) were cut at the time limit"
            + (f" of {limit_s:g} s" if limit_s else "")
            + " with aircraft still flying: their metrics cover only part of the schedule"
        )

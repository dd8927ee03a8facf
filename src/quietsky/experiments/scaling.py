"""City scale: the cost curve of generated cities and the physics checks that go with it.

``quietsky bench scale`` is the shell. Two parts:

* **Cost** (:func:`quietsky.bench.bench_scale`): the full env step (simulation, observations,
  rewards, every metric) of one env over one whole episode of a generated city at each level
  of :data:`SCALE_LEVELS` (traffic x1 to x100 of South Austin's flights per hour, 10 to 200
  vertiports); :func:`fit_exponent` fits ``cost per step ~ airborne^k`` on a log-log scale.
* **Physics** (:func:`physics_checks`): one generated network flown by ``hold-lowest`` (no
  avoidance, everyone at one layer) at traffic x1, x2, x4, ...: LOS events should grow close to
  quadratically with traffic (pairs of aircraft meet in proportion to the product of their
  densities), and each zone's hourly equivalent level by ``10 log10(2) = 3.01`` dB per
  doubling of its passages (energy adds).
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np

#: (traffic x South Austin's flights per hour, vertiports) of ``bench scale``
SCALE_LEVELS: tuple[tuple[float, int], ...] = (
    (1.0, 10),
    (3.0, 20),
    (10.0, 50),
    (30.0, 100),
    (100.0, 200),
)


def generated_scenario(vertiports: int, traffic: float, seed: int, directory: Path) -> Path:
    """Write the generated city ``(vertiports, traffic, seed)`` into ``directory``; its path."""
    from quietsky.scenario.generate import CityParams, city_name, city_toml, generate_city

    params = CityParams(vertiports=vertiports, traffic=traffic, seed=seed)
    path = Path(directory) / f"{city_name(params)}.toml"
    path.write_text(city_toml(generate_city(params)))
    return path


def benchmark_networks(levels, directory: Path, seed: int = 0):
    """``(label, scenario path)``: South Austin, then the generated city of each
    ``(traffic, vertiports)`` level written into ``directory`` (the planning benchmarks)."""
    cases = [("south-austin", "south-austin")]
    for traffic, vertiports in levels:
        path = generated_scenario(int(vertiports), float(traffic), seed, Path(directory))
        cases.append((f"x{float(traffic):g}, {int(vertiports)} vertiports", str(path)))
    return cases


def fit_exponent(x, y) -> float:
    """Least-squares slope of ``log y`` on ``log x`` (positive values); NaN with fewer than
    two distinct x."""
    lx, ly = np.log(np.asarray(x, dtype=float)), np.log(np.asarray(y, dtype=float))
    if np.unique(lx).size < 2:
        return math.nan
    return float(np.polyfit(lx, ly, 1)[0])


def physics_checks(
    vertiports: int = 10, traffic: tuple[float, ...] = (1.0, 2.0, 4.0, 8.0), seed: int = 1
) -> dict:
    """Fly one generated network with ``hold-lowest`` at each traffic level (one episode).

    Returns ``rows`` (per level: flights, clean and paper LOS events, median hourly zone level
    over the zones with passages), ``los_exponent`` (clean LOS events vs traffic, log-log) and
    ``doubling_db`` (per consecutive pair of levels: the median over zones with passages at
    both of the rise in hourly level, scaled to one doubling of the zone's passages).
    """
    from quietsky.compose import load_network, resolve_policy, run_episodes
    from quietsky.env.vector import EnvConfig

    rows, zones = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for x in traffic:
            path = generated_scenario(vertiports, x, seed, Path(tmp))
            net = load_network(path)
            (rec,) = run_episodes(
                net,
                resolve_policy("hold-lowest", net),
                1,
                seed=0,
                env_config=EnvConfig(scenario=str(path)),
            )
            events = np.asarray(rec.zones["clean_events"])
            leq = np.asarray(rec.zones["clean_leq_1h_db"])
            zones.append((events, leq))
            rows.append(
                {
                    "traffic": x,
                    "flights": net.num_aircraft,
                    "clean_los_events": int(rec.scalars["clean_los_events"]),
                    "paper_los_events": int(rec.scalars["paper_los_events"]),
                    "median_leq_1h_db": float(np.median(leq[events > 0])),
                    "zone_passages": int(events.sum()),
                }
            )
    doubling = []
    for (e0, l0), (e1, l1) in zip(zones[:-1], zones[1:]):
        both = (e0 > 0) & (e1 > 0)
        doublings = np.log2(e1[both] / e0[both])
        ok = doublings > 0.5  # zones whose passages at least grew by half a doubling
        doubling.append(float(np.median((l1[both] - l0[both])[ok] / doublings[ok])))
    return {
        "vertiports": vertiports,
        "seed": seed,
        "rows": rows,
        "los_exponent": fit_exponent(traffic, [max(r["clean_los_events"], 1) for r in rows]),
        "doubling_db": doubling,
    }


def scale_markdown(rows: list[dict], exponent: float, physics: dict | None = None) -> str:
    """The ``bench scale`` tables (cost, then the physics checks)."""
    base = rows[0]["s_per_aircraft_step"]
    out = [
        "| traffic | vertiports | flights | airborne (mean / peak) | aircraft-steps/s "
        "| cost per aircraft-step vs x1 | s per episode | network build, s | peak RSS, MB |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        out.append(
            f"| x{r['traffic']:g} | {r['vertiports']} | {r['flights']:,} "
            f"| {r['mean_airborne']:,.0f} / {r['peak_airborne']:,} | {r['rate']:,.0f} "
            f"| {r['s_per_aircraft_step'] / base:.2f} | {r['episode_s']:.1f} "
            f"| {r['build_s']:.1f} | {r['peak_rss_mb']:,.0f} |"
        )
    out.append("")
    if math.isfinite(exponent):
        local = []
        for a, b in zip(rows[:-1], rows[1:]):
            n = (a["mean_airborne"], b["mean_airborne"])
            local.append(f"{fit_exponent(n, (a['s_per_step'], b['s_per_step'])):.2f}")
        local_s = ", ".join(local)
        out.append(
            f"Fitted cost per env step ~ (mean airborne)^k: **k = {exponent:.2f}** over all "
            f"levels (1 = linear in traffic); between consecutive levels k = {local_s}."
        )
    if physics:
        out += [
            "",
            f"Physics checks: {physics['vertiports']}-vertiport generated city (seed "
            f"{physics['seed']}), hold-lowest, one episode per level.",
            "",
            "| traffic | flights | clean LOS events | paper LOS events | zone passages "
            "| median hourly zone level, dB |",
            "|---:|---:|---:|---:|---:|---:|",
        ]
        for r in physics["rows"]:
            out.append(
                f"| x{r['traffic']:g} | {r['flights']:,} | {r['clean_los_events']:,} "
                f"| {r['paper_los_events']:,} | {r['zone_passages']:,} "
                f"| {r['median_leq_1h_db']:.2f} |"
            )
        rise = ", ".join(f"{d:.2f}" for d in physics["doubling_db"])
        out += [
            "",
            f"LOS events ~ traffic^k: **k = {physics['los_exponent']:.2f}** (2 = quadratic); "
            f"hourly zone level per doubling of a zone's passages: **{rise} dB** "
            f"(10 log10 2 = {10 * math.log10(2):.2f}).",
        ]
    return "\n".join(out)


def plot_scale(rows: list[dict], exponent: float, out: Path) -> list[Path]:
    """Log-log figure ``scale.png``/``.svg`` in ``out``: milliseconds per env step and
    microseconds per aircraft-step against mean airborne, with the fitted power law."""
    from quietsky.experiments.plotting import pyplot, save_figure

    plt = pyplot()
    n = np.array([r["mean_airborne"] for r in rows])
    step = np.array([r["s_per_step"] for r in rows])
    per = np.array([r["s_per_aircraft_step"] for r in rows])
    fig, ax = plt.subplots(figsize=(6.0, 4.2))
    ax.loglog(n, step * 1e3, "o-", label="ms per env step")
    ax.loglog(n, per * 1e6, "s--", label="µs per aircraft-step")
    if math.isfinite(exponent):
        c = np.exp(np.mean(np.log(step) - exponent * np.log(n)))
        fit = f"fit: step ~ airborne^{exponent:.2f}"
        ax.loglog(n, c * n**exponent * 1e3, ":", color="grey", label=fit)
    for r, x, y in zip(rows, n, step * 1e3):
        ax.annotate(f"x{r['traffic']:g}", (x, y), textcoords="offset points", xytext=(4, -12))
    ax.set_xlabel("mean airborne aircraft (one env)")
    ax.set_ylabel("cost")
    ax.set_title("Env step cost of generated cities (always-climb, every metric on)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    paths = save_figure(fig, Path(out), "scale")
    plt.close(fig)
    return paths

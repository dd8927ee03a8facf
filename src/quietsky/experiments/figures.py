"""The trade-off figures of a sweep, as PNG and SVG (``quietsky plot``).

1. ``fig1_altitude_<protocol>``: altitude distribution over the layers, one panel per ρ
   (the paper's histogram grid), learned policies (sampled and greedy).
2. ``fig2_noise_box_<protocol>``: noise increase per zone and episode, one box per ρ
   (whiskers at the minimum and maximum, as the paper draws them).
3. ``fig3_top_vs_noise_<protocol>``: top-layer fraction against median noise increase, points
   labelled by ρ, baselines marked.
4. ``fig4_los_vs_noise_<protocol>``: LOS events against median noise increase, 95 % CI bars.
5. ``fig5_pareto``: every learned and baseline policy on (median noise increase, LOS events),
   clean protocol, 95 % CI bars; the non-dominated ones joined.

``protocol`` is ``clean`` or ``paper``; the paper protocol is the one comparable with the
published figures.
"""

from __future__ import annotations

from pathlib import Path
from typing import cast

import numpy as np

from quietsky.experiments.plotting import (
    clusters,
    label_point,
    pyplot,
    rho_label,
    right_fifth,
    save_figure,
)
from quietsky.experiments.stats import summarize
from quietsky.experiments.sweep import SweepResults

PROTOCOLS = ("clean", "paper")
LEARNED = ("learned-sampled", "learned-greedy")
CONDITIONED = ("conditioned-sampled", "conditioned-greedy")  # one policy for every rho
_FAMILY_COLORS = dict(
    zip(LEARNED + CONDITIONED, ("tab:blue", "tab:orange", "tab:green", "tab:red"), strict=True)
)
_MARKERS = {
    "hold-lowest": "v",
    "always-climb": "^",
    "random": "x",
    "layer-by-route": "s",
    "climb-avoid": "D",
}


def _groups(rows: list[dict]) -> dict[tuple[str, str | float], list[dict]]:
    g: dict[tuple[str, str | float], list[dict]] = {}
    for r in rows:
        g.setdefault((r["policy"], r["rho"]), []).append(r)
    return g


def _stat(rs: list[dict], key: str) -> dict:
    return summarize(float(r[key]) for r in rs)


def _rhos(groups, policy: str) -> list[float]:
    return sorted(float(r) for p, r in groups if p == policy and r != "")


def _layers(rows: list[dict], protocol: str) -> list[str]:
    pre = f"{protocol}_alt_frac_"
    return sorted(
        (k[len(pre) :] for k in rows[0] if k.startswith(pre)), key=lambda s: float(s.rstrip("ft"))
    )


def fig_altitude(
    res: SweepResults, protocol: str, out: Path, plt, family: str = "learned"
) -> list[Path]:
    """Figure 1: the altitude distribution over the layers, one panel per rho, learned
    policies (of ``family``: learned, per rho, or conditioned) sampled and greedy; the files
    written."""
    groups = _groups(res.rows)
    rhos = _rhos(groups, f"{family}-sampled")
    layers = _layers(res.rows, protocol)
    n = len(rhos)
    cols = min(n, 4)
    nrows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(
        nrows,
        cols,
        figsize=(2.6 * cols + 0.4, 2.2 * nrows + 0.6),
        sharex=True,
        sharey=True,
        squeeze=False,
    )
    x = np.arange(len(layers))
    pols = LEARNED if family == "learned" else CONDITIONED
    for ax, rho in zip(axes.flat, rhos):
        for k, (pol, color) in enumerate(zip(pols, ("tab:blue", "tab:orange"))):
            rs = groups.get((pol, rho))
            if not rs:
                continue
            st = [_stat(rs, f"{protocol}_alt_frac_{z}") for z in layers]
            ax.bar(
                x + (k - 0.5) * 0.38,
                [s["mean"] for s in st],
                0.38,
                yerr=[s["ci95"] for s in st],
                color=color,
                capsize=2,
                label=pol.replace(f"{family}-", ""),
            )
        ax.set_title(f"ρ = {rho:g}")
        ax.set_xticks(x, [z.replace("ft", "") for z in layers], rotation=0)
        ax.grid(axis="y", alpha=0.3)
    for ax in axes.flat[n:]:
        ax.axis("off")
    for ax in axes[:, 0]:
        ax.set_ylabel("share of airborne time" if protocol == "clean" else "share of samples")
    for ax in axes[-1]:
        ax.set_xlabel("layer, ft")
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(f"Altitude distribution by ρ ({protocol} protocol; mean and 95 % CI)")
    fig.tight_layout()
    paths = save_figure(fig, out, f"fig1_altitude_{protocol}")
    plt.close(fig)
    return paths


def fig_noise_box(
    res: SweepResults, protocol: str, out: Path, plt, family: str = "learned"
) -> list[Path]:
    """Figure 2: noise increase per zone and episode of the sampled policies of ``family``,
    one box per rho (whiskers at the extremes); the files written."""
    sampled = f"{family}-sampled"
    rhos = _rhos(_groups(res.rows), sampled)
    key = "clean_increase_energy_db" if protocol == "clean" else "paper_mean_increase_db"
    data = []
    for rho in rhos:
        vals = [
            float(z[key])
            for z in res.zones
            if z["policy"] == sampled
            and z["rho"] != ""
            and float(z["rho"]) == rho
            and (
                float(z["clean_events"]) > 0 if protocol == "clean" else np.isfinite(float(z[key]))
            )
        ]
        data.append(vals)
    fig, ax = plt.subplots(figsize=(max(4.5, 0.55 * len(rhos) + 2), 3.4))
    ax.boxplot(data, whis=(0, 100), widths=0.6)
    ax.set_xticks(np.arange(1, len(rhos) + 1), [f"{r:g}" for r in rhos])
    ax.set_xlabel("ρ (noise weight)")
    ax.set_ylabel("noise increase over ambient, dB")
    what = (
        "energy-sum increase of the zone's 1-h Leq"
        if protocol == "clean"
        else "per-zone mean of the per-step increase"
    )
    ax.set_title(f"Noise increase per zone and episode ({protocol}: {what})")
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    paths = save_figure(fig, out, f"fig2_noise_box_{protocol}")
    plt.close(fig)
    return paths


def _scatter(
    res: SweepResults,
    protocol: str,
    ykey: str,
    ylabel: str,
    out: Path,
    stem: str,
    title: str,
    plt,
    errorbars: bool,
) -> list[Path]:
    groups = _groups(res.rows)
    xkey = f"{protocol}_median_noise_increase_db"
    fig, ax = plt.subplots(figsize=(7.0, 3.8))
    for k, (pol, color) in enumerate(_FAMILY_COLORS.items()):  # conditioned: where swept
        rhos = _rhos(groups, pol)
        if not rhos:
            continue
        sx = [_stat(groups[(pol, r)], xkey) for r in rhos]
        sy = [_stat(groups[(pol, r)], ykey) for r in rhos]
        xs, ys = [s["mean"] for s in sx], [s["mean"] for s in sy]
        if errorbars:
            ax.errorbar(
                xs,
                ys,
                xerr=[s["ci95"] for s in sx],
                yerr=[s["ci95"] for s in sy],
                fmt="o-",
                ms=4,
                lw=1,
                capsize=2,
                color=color,
                label=pol,
            )
        else:
            ax.plot(xs, ys, "o-", ms=4, lw=1, color=color, label=pol)
        right = right_fifth([_stat(rs, xkey)["mean"] for rs in groups.values()])
        for g in clusters(xs, ys):
            label_point(
                ax,
                rho_label([rhos[i] for i in g]),
                xs[g[0]],
                ys[g[0]],
                right,
                dy=3 - 9 * k,  # one family under the other where their points coincide
                fontsize=7,
                color=color,
            )
    for (pol, rho), rs in groups.items():
        if rho != "":
            continue
        bx, by = _stat(rs, xkey), _stat(rs, ykey)
        ax.errorbar(
            [bx["mean"]],
            [by["mean"]],
            xerr=[bx["ci95"]] if errorbars else None,
            yerr=[by["ci95"]] if errorbars else None,
            fmt=_MARKERS.get(pol, "o"),
            color="0.3",
            ms=6,
            capsize=2,
            label=pol,
        )
    ax.set_xlabel(f"median zone noise increase, dB ({protocol})")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))  # never over a point
    fig.tight_layout()
    paths = save_figure(fig, out, stem)
    plt.close(fig)
    return paths


def fig_top_vs_noise(res, protocol, out, plt):
    """Figure 3: top-layer fraction against median noise increase; the files written."""
    return _scatter(
        res,
        protocol,
        f"{protocol}_top_layer_fraction",
        "top-layer fraction",
        out,
        f"fig3_top_vs_noise_{protocol}",
        f"Top-layer fraction vs noise ({protocol}; labels: ρ)",
        plt,
        False,
    )


def fig_los_vs_noise(res, protocol, out, plt):
    """Figure 4: LOS events per episode against median noise increase, 95 % CI bars; the
    files written."""
    return _scatter(
        res,
        protocol,
        f"{protocol}_los_events",
        "LOS events per episode",
        out,
        f"fig4_los_vs_noise_{protocol}",
        f"Losses of separation vs noise ({protocol}; 95 % CI; labels: ρ)",
        plt,
        True,
    )


def pareto_front(points: list[tuple[float, float]]) -> list[int]:
    """Indices of the points no other point beats on both coordinates (both minimised)."""
    keep = []
    for i, (x, y) in enumerate(points):
        dominated = any(
            (x2 <= x and y2 <= y) and (x2 < x or y2 < y)
            for j, (x2, y2) in enumerate(points)
            if j != i
        )
        if not dominated:
            keep.append(i)
    return sorted(keep, key=lambda i: points[i][0])


def fig_pareto(res: SweepResults, out: Path, plt) -> list[Path]:
    """Clean noise vs clean LOS: every policy with its 95 % CI, the non-dominated set as a
    step line; learned points labelled by ρ (coinciding points once: "ρ=0.3–1"), baselines by
    name; a legend for every colour and marker."""
    from matplotlib.lines import Line2D

    groups = _groups(res.rows)
    xkey, ykey = "clean_median_noise_increase_db", "clean_los_events"
    pols, pts, errs, rhos = [], [], [], []
    for (pol, rho), rs in groups.items():
        sx, sy = _stat(rs, xkey), _stat(rs, ykey)
        pols.append(pol)
        rhos.append(None if rho == "" else float(rho))
        pts.append((sx["mean"], sy["mean"]))
        errs.append((sx["ci95"], sy["ci95"]))
    front = pareto_front(pts)
    fig, ax = plt.subplots(figsize=(8.2, 4.4))
    for i, ((x, y), (ex, ey), pol) in enumerate(zip(pts, errs, pols)):
        base = rhos[i] is None
        ax.errorbar(
            [x],
            [y],
            xerr=[ex],
            yerr=[ey],
            fmt=_MARKERS.get(pol, "o") if base else "o",
            ms=6 if base else 4,
            color="0.3" if base else _FAMILY_COLORS.get(pol, "tab:purple"),
            capsize=2,
            alpha=1.0 if i in front else 0.55,
        )
    right = right_fifth([p[0] for p in pts])
    # one label per cluster of coinciding points: baselines by name, learned families by ρ
    for g in clusters([p[0] for p in pts], [p[1] for p in pts]):
        names = [pols[i] for i in g if rhos[i] is None]
        fams = [pol for pol in _FAMILY_COLORS if any(pols[i] == pol for i in g)]
        for pol in fams:
            fam_rhos = cast(list[float], [rhos[i] for i in g if pols[i] == pol])
            names.append(f"{pol.split('-')[-1]} ρ={rho_label(fam_rhos)}")
        on_front = any(i in front for i in g)
        x, y = pts[g[0]]
        label_point(ax, ", ".join(names), x, y, right, fontsize=6.5, alpha=1.0 if on_front else 0.7)
    fx = [pts[i][0] for i in front]
    fy = [pts[i][1] for i in front]
    ax.step(fx, fy, where="post", color="tab:red", lw=1)
    handles = [Line2D([], [], color="tab:red", lw=1, label="Pareto front (non-dominated)")]
    for pol, color in _FAMILY_COLORS.items():
        if pol in pols:
            handles.append(
                Line2D([], [], ls="", marker="o", ms=4, color=color, label=f"{pol} (label: ρ)")
            )
    for pol, mk in _MARKERS.items():
        if pol in pols:
            handles.append(Line2D([], [], ls="", marker=mk, ms=6, color="0.3", label=pol))
    handles.append(
        Line2D([], [], ls="", marker="o", ms=4, color="0.5", alpha=0.55, label="faded: dominated")
    )
    ax.set_xlabel("median zone noise increase, dB (clean)")
    ax.set_ylabel("LOS events per episode (clean)")
    ax.set_title("Noise vs separation, learned policies and baselines (95 % CI)")
    ax.grid(alpha=0.3)
    # outside the axes: it never covers a point
    ax.legend(handles=handles, fontsize=6.5, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    paths = save_figure(fig, out, "fig5_pareto")
    plt.close(fig)
    return paths


def plot_all(results: str | Path | SweepResults, out_dir: str | Path) -> list[Path]:
    """Every figure of a sweep into ``out_dir``; returns the files written: figures 1-5 of the
    per-rho policies without an energy term (a sweep of energy cells only has none; a
    conditioned-only sweep: of its conditioned policies), and the energy fronts of a 2-D weight
    sweep."""
    res = results if isinstance(results, SweepResults) else SweepResults.load(results)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    plt = pyplot()
    paths: list[Path] = []
    pols = {r["policy"] for r in res.rows}
    # the per-rho figures: of the per-rho policies, else (a conditioned-only sweep) of the
    # conditioned one at the grid's rho
    family = next((f for f in ("learned", "conditioned") if f"{f}-sampled" in pols), None)
    if family is not None:
        for protocol in PROTOCOLS:
            paths += fig_altitude(res, protocol, out, plt, family)
            paths += fig_noise_box(res, protocol, out, plt, family)
            paths += fig_top_vs_noise(res, protocol, out, plt)
            paths += fig_los_vs_noise(res, protocol, out, plt)
        paths += fig_pareto(res, out, plt)
    from quietsky.experiments.energy_study import fig_energy_fronts, has_energy_cells

    if has_energy_cells(res.config):  # a 2-D weight sweep: the noise-energy-LOS fronts
        paths += fig_energy_fronts(res.rows, out, plt)
    return paths

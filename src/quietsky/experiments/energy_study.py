"""The energy study of a 2-D weight sweep: noise, energy and LOS fronts.

A sweep with ``energy_weights`` (``quietsky sweep --energy-weights 0,0.25,0.5``) trains one
policy per (rho, w_E) on the simplex; its learned policies are labelled
``learned-<mode>-we<w_E>`` (``learned-<mode>`` at w_E = 0). Every policy, learned or baseline,
is a point of three objectives, all minimised, in each protocol: the median zone noise
increase (dB), the battery energy per flight (kWh) and the LOS events per episode.

* :func:`energy_points`: the points with 95 % CIs;
* :func:`non_dominated_nd`: the non-dominated set in any number of objectives;
* :func:`hypervolume_3d`: the volume the points dominate, objectives normalised between anchors
  measured in the same sweep (noise: always-climb -> hold-lowest; energy: hold-lowest ->
  always-climb; LOS: 0 -> hold-lowest), bounded by the reference point (1, 1, 1);
* :func:`interior_optima`: learned policies at 0 < w_E on the 3-D front whose top-layer
  fraction lies strictly between hold-lowest's and always-climb's, CIs not overlapping either;
* :func:`fig_energy_fronts` (three pairwise fronts per protocol) and :func:`energy_markdown`
  (the 3-D front table, hypervolumes, interior optima).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import cast

import numpy as np

from quietsky.experiments.front import hypervolume
from quietsky.experiments.stats import summarize

PROTOCOLS = ("clean", "paper")
AXES = ("noise", "energy", "los")
AXIS_LABELS = {
    "noise": "median zone noise increase, dB",
    "energy": "energy per flight, kWh",
    "los": "LOS events / episode",
}


@dataclass(frozen=True)
class EnergyPoint:
    policy: str  # the label of the sweep's tables
    rho: float | None  # None for a baseline
    energy_weight: float | None  # None for a baseline
    learned: bool
    mean: dict  # axis -> mean, and "top" (top-layer fraction)
    ci: dict  # axis -> 95 % CI half-width

    @property
    def name(self) -> str:
        if not self.learned:
            return self.policy
        mode = self.policy.split("-")[1]
        return f"{mode} rho={self.rho:g}, w_E={self.energy_weight:g}"

    def xyz(self) -> np.ndarray:
        return np.array([self.mean[a] for a in AXES])


def _energy_weight(policy: str) -> float | None:
    if not policy.startswith("learned-"):
        return None
    _, _, w = policy.partition("-we")
    return float(w) if w else 0.0


def energy_points(rows: list[dict], protocol: str) -> list[EnergyPoint]:
    """Per (policy, rho) of a sweep's ``results.csv`` rows: the three objectives and the
    top-layer fraction, mean and 95 % CI over seeds x episodes."""
    keys = {
        "noise": f"{protocol}_median_noise_increase_db",
        "energy": "energy_per_flight_kwh",
        "los": f"{protocol}_los_events",
        "top": f"{protocol}_top_layer_fraction",
    }
    groups: dict[tuple[str, str | float], list[dict]] = {}
    for r in rows:
        if str(r["policy"]).startswith("conditioned-"):
            continue
        groups.setdefault((r["policy"], r["rho"]), []).append(r)
    out = []
    for (policy, rho), rs in groups.items():
        stats = {a: summarize(float(r[k]) for r in rs) for a, k in keys.items()}
        w = _energy_weight(policy)
        out.append(
            EnergyPoint(
                policy,
                None if rho == "" else float(rho),
                w,
                w is not None,
                {a: s["mean"] for a, s in stats.items()},
                {a: s["ci95"] for a, s in stats.items()},
            )
        )
    return sorted(out, key=lambda p: (not p.learned, p.policy, p.rho or 0.0))


def non_dominated_nd(x: np.ndarray) -> np.ndarray:
    """Mask of the non-dominated rows of ``x`` [n, d] (every column minimised)."""
    x = np.asarray(x, dtype=np.float64)
    le = cast(np.ndarray, (x[None, :, :] <= x[:, None, :]).all(axis=2))  # [i, j]: j <= i everywhere
    lt = cast(np.ndarray, (x[None, :, :] < x[:, None, :]).any(axis=2))
    return ~(le & lt).any(axis=1)


def anchors(points: list[EnergyPoint]) -> dict:
    """Normalisation anchors from the sweep's own baselines (module doc)."""
    by = {p.policy: p for p in points if not p.learned}
    missing = [b for b in ("always-climb", "hold-lowest") if b not in by]
    if missing:
        raise ValueError(f"the energy fronts need the baselines {', '.join(missing)}")
    climb, low = by["always-climb"].mean, by["hold-lowest"].mean
    return {
        "noise": (climb["noise"], low["noise"]),
        "energy": (low["energy"], climb["energy"]),
        "los": (0.0, low["los"]),
    }


def normalised(points: list[EnergyPoint], anc: dict) -> np.ndarray:
    """[n, 3] objectives scaled to [0, 1] between the anchors (may fall outside)."""
    x = np.array([p.xyz() for p in points]).reshape(-1, 3)
    for k, a in enumerate(AXES):
        lo, hi = anc[a]
        if not hi > lo:
            raise ValueError(f"degenerate {a} anchors: {lo:g} -> {hi:g}")
        x[:, k] = (x[:, k] - lo) / (hi - lo)
    return x


def hypervolume_3d(x: np.ndarray, ref=(1.0, 1.0, 1.0)) -> float:
    """Volume dominated by the points ``x`` [n, 3] within ``ref`` (all minimised): the area of
    the (x, y) front of the points at or below each z level, integrated over z."""
    x = np.asarray(x, dtype=np.float64).reshape(-1, 3)
    x = x[(x < np.asarray(ref)).all(axis=1)]
    if not x.size:
        return 0.0
    levels = np.unique(x[:, 2])
    bounds = np.append(levels, ref[2])
    vol = 0.0
    for z, z_next in zip(levels, bounds[1:]):
        vol += (z_next - z) * hypervolume(x[x[:, 2] <= z][:, :2], ref[:2])
    return float(vol)


def interior_optima(points: list[EnergyPoint]) -> list[EnergyPoint]:
    """Learned policies at 0 < w_E on the 3-D front (non-dominated among every policy of the
    sweep) whose top-layer fraction CI lies strictly between hold-lowest's and
    always-climb's CIs."""
    by = {p.policy: p for p in points if not p.learned}
    low, climb = by["hold-lowest"], by["always-climb"]
    lo = low.mean["top"] + low.ci["top"]
    hi = climb.mean["top"] - climb.ci["top"]
    front = non_dominated_nd(np.array([p.xyz() for p in points]))
    return [
        p
        for p, on in zip(points, front)
        if on
        and p.learned
        and p.energy_weight
        and p.mean["top"] - p.ci["top"] > lo
        and p.mean["top"] + p.ci["top"] < hi
    ]


def front_summary(points: list[EnergyPoint], anc: dict) -> dict:
    """Hypervolumes of the learned, baseline and union 3-D fronts (normalised)."""
    x = normalised(points, anc)
    learned = np.array([p.learned for p in points])
    return {
        "learned": hypervolume_3d(x[learned]),
        "baselines": hypervolume_3d(x[~learned]),
        "union": hypervolume_3d(x),
    }


def energy_markdown(rows: list[dict], compare: list[dict] | None = None, label="") -> str:
    """The 3-D front table per protocol, its hypervolumes, the interior optima, and with
    ``compare`` (another sweep's rows, e.g. the per-climb penalty) its learned hypervolume on
    the same anchors."""
    lines = []
    for protocol in PROTOCOLS:
        pts = energy_points(rows, protocol)
        anc = anchors(pts)
        mask = non_dominated_nd(np.array([p.xyz() for p in pts]))
        hv = front_summary(pts, anc)
        lines += [
            f"**{protocol} protocol**: 3-D front (noise, energy, LOS; all minimised); "
            f"hypervolume learned {hv['learned']:.3f}, baselines {hv['baselines']:.3f}, union "
            f"{hv['union']:.3f} (normalised; reference point hold-lowest's LOS, always-climb's "
            "energy, hold-lowest's noise)",
            "",
            "| policy | noise, dB | energy, kWh/flight | LOS / episode | top-layer fraction "
            "| non-dominated |",
            "|---|---:|---:|---:|---:|---|",
        ]
        for p, nd in zip(pts, mask):
            cells = " | ".join(
                f"{p.mean[a]:.2f} ± {p.ci[a]:.2f}"
                if a != "los"
                else f"{p.mean[a]:.1f} ± {p.ci[a]:.1f}"
                for a in (*AXES, "top")
            )
            lines.append(f"| {p.name} | {cells} | {'yes' if nd else ''} |")
        if compare is not None:
            other = [q for q in energy_points(compare, protocol) if q.learned]
            hv_o = hypervolume_3d(normalised(other, anc)) if other else 0.0
            mine = [p for p in pts if p.learned and p.energy_weight]
            hv_e = hypervolume_3d(normalised(mine, anc)) if mine else 0.0
            lines += [
                "",
                f"{label or 'the other sweep'}: learned hypervolume {hv_o:.3f} on the same "
                f"anchors ({len(other)} policies), against {hv['learned']:.3f} here (all "
                f"learned) and {hv_e:.3f} from the policies with an energy term only "
                f"({len(mine)})",
            ]
        found = interior_optima(pts)
        named = ", ".join(f"{p.name} ({p.mean['top']:.3f} ± {p.ci['top']:.3f})" for p in found)
        lines += [
            "",
            "interior optima (0 < w_E, on the 3-D front, top-layer fraction strictly between "
            f"hold-lowest's and always-climb's, CIs apart): {named or 'none'}",
            "",
        ]
    return "\n".join(lines)


def fig_energy_fronts(rows: list[dict], out: Path, plt) -> list[Path]:
    """Three pairwise fronts (noise-energy, noise-LOS, energy-LOS) per protocol."""
    from quietsky.experiments.plotting import save_figure

    pairs = (("noise", "energy"), ("noise", "los"), ("energy", "los"))
    fig, axes = plt.subplots(len(PROTOCOLS), 3, figsize=(13, 7.5))
    for i, protocol in enumerate(PROTOCOLS):
        pts = energy_points(rows, protocol)
        weights = sorted(cast(set[float], {p.energy_weight for p in pts if p.learned}))
        cmap = plt.get_cmap("viridis")
        for j, (a, b) in enumerate(pairs):
            ax = axes[i, j]
            xy = np.array([[p.mean[a], p.mean[b]] for p in pts])
            nd = non_dominated_nd(xy)
            for p, (x, y), on in zip(pts, xy, nd):
                if p.learned:
                    k = weights.index(cast(float, p.energy_weight)) / max(len(weights) - 1, 1)
                    marker = "o" if "greedy" in p.policy else "^"
                    ax.errorbar(x, y, xerr=p.ci[a], yerr=p.ci[b], fmt=marker, ms=5,
                                color=cmap(0.85 * k), mec="k" if on else "none")  # fmt: skip
                else:
                    ax.errorbar(x, y, xerr=p.ci[a], yerr=p.ci[b], fmt="s", ms=5,
                                color="0.5", mec="k" if on else "none")  # fmt: skip
                    ax.annotate(p.policy, (x, y), fontsize=6, xytext=(3, 3),
                                textcoords="offset points")  # fmt: skip
            front = xy[nd]
            front = front[np.argsort(front[:, 0])]
            ax.step(front[:, 0], front[:, 1], where="post", color="k", lw=0.8, alpha=0.6)
            ax.set_xlabel(AXIS_LABELS[a])
            ax.set_ylabel(AXIS_LABELS[b])
            ax.set_title(f"{protocol}: {a} vs {b}")
            ax.grid(alpha=0.3)
    shade = [cmap(0.85 * k / max(len(weights) - 1, 1)) for k in range(len(weights))]
    handles = [
        plt.Line2D([], [], ls="", marker="o", color=c, label=f"learned, w_E={w:g}")
        for c, w in zip(shade, weights)
    ] + [
        plt.Line2D([], [], ls="", marker="s", color="0.5", label="baselines"),
        plt.Line2D([], [], ls="", marker="o", mfc="w", mec="k", label="non-dominated (edge)"),
    ]
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8,
               bbox_to_anchor=(0.5, -0.02))  # fmt: skip
    fig.suptitle("noise, energy and LOS: pairwise fronts (circles greedy, triangles sampled)")
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    paths = save_figure(fig, out, "energy-fronts")
    plt.close(fig)
    return paths


def has_energy_cells(config: dict) -> bool:
    """Whether a sweep record trained any cell with an energy term."""
    return any(float(w) for w in config.get("energy_weights", (0.0,)))

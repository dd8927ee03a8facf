"""Trade-off fronts in the (median noise increase, LOS events per episode) plane.

Pure functions over policy summaries, both objectives minimised:

* :func:`non_dominated`: the Pareto set (a point is dominated when another is no worse on both
  objectives and better on one).
* :func:`normalise`: both objectives scaled between anchors measured in the same run: noise
  from ``always-climb`` (0) to ``hold-lowest`` (1), LOS from 0 (0) to ``hold-lowest`` (1).
* :func:`hypervolume`: the area dominated by a set of normalised points up to the reference
  point (1, 1), i.e. ``hold-lowest``; points beyond the reference add nothing.
* :func:`dominated_beyond_ci`: whether one policy beats another on both objectives by more than
  their 95 % confidence intervals (``a.mean + a.ci95 < b.mean - b.ci95`` on each objective).
* :func:`selection_score`: one policy's place on a rho's scalarisation of the normalised
  objectives (what ``select_by="front"`` keeps ``best.pt`` by).
* :func:`front_report`: the fronts of the learned policies, the baselines and their union, per
  protocol, from sweep rows (:class:`quietsky.experiments.sweep.SweepResults`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from quietsky.experiments.stats import summarize

PROTOCOLS = ("clean", "paper")
NOISE_ANCHORS = ("always-climb", "hold-lowest")  # normalised noise 0 and 1
LOS_ANCHOR = "hold-lowest"  # normalised LOS 1 (0 LOS is 0)


@dataclass(frozen=True)
class Point:
    """One policy's summary in one protocol: means and 95 % CI half-widths."""

    label: str
    noise: float
    los: float
    noise_ci: float = 0.0
    los_ci: float = 0.0
    learned: bool = False
    family: str = ""  # "learned" (one policy per rho), "conditioned" or "" (a baseline)


def non_dominated(xy: np.ndarray) -> np.ndarray:
    """Mask of the non-dominated rows of ``xy`` [n, 2] (both minimised); duplicates all stay."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    le: np.ndarray = (xy[None, :, 0] <= xy[:, None, 0]) & (xy[None, :, 1] <= xy[:, None, 1])
    lt: np.ndarray = (xy[None, :, 0] < xy[:, None, 0]) | (xy[None, :, 1] < xy[:, None, 1])
    return ~(le & lt).any(axis=1)  # row i is dominated when some j is <= on both and < on one


def normalise(
    xy: np.ndarray | Sequence[tuple[float, float]], noise_lo: float, noise_hi: float, los_hi: float
) -> np.ndarray:
    """Scale noise to [0, 1] between ``noise_lo`` and ``noise_hi`` and LOS by ``los_hi``."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    if not (noise_hi > noise_lo and los_hi > 0):
        raise ValueError(
            f"degenerate anchors: noise {noise_lo:g} -> {noise_hi:g}, LOS 0 -> {los_hi:g} "
            "(the normalisation needs hold-lowest louder than always-climb and with LOS > 0)"
        )
    return np.stack([(xy[:, 0] - noise_lo) / (noise_hi - noise_lo), xy[:, 1] / los_hi], axis=1)


def hypervolume(xy: np.ndarray, ref: tuple[float, float] = (1.0, 1.0)) -> float:
    """Area dominated by the points ``xy`` [n, 2] and bounded by ``ref`` (both minimised)."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    rx, ry = ref
    xy = xy[(xy[:, 0] < rx) & (xy[:, 1] < ry)]
    if not xy.size:
        return 0.0
    xy = xy[non_dominated(xy)]
    xy = xy[np.lexsort((xy[:, 1], xy[:, 0]))]  # by noise, then LOS
    area, y_prev = 0.0, ry
    for x, y in xy:  # a staircase: each point adds the strip below the previous step
        if y < y_prev:
            area += (rx - x) * (y_prev - y)
            y_prev = y
    return float(area)


def selection_score(metrics: dict, anchors: dict[str, dict], rho: float) -> float:
    """``-(rho * noise + (1 - rho) * LOS)`` with both objectives normalised as the fronts are
    (:func:`normalise`: noise from ``always-climb`` to ``hold-lowest``, LOS from 0 to
    ``hold-lowest``), averaged over the two protocols; higher is better.

    ``metrics`` and each of ``anchors[name]`` hold ``{protocol}_median_noise_increase_db`` and
    ``{protocol}_los_events`` (an evaluation's means; the anchors measured on the same
    episodes). On a network where an anchor is degenerate the term stays defined: a
    ``hold-lowest`` with 0 LOS counts as 1 event, equal noise anchors leave the noise out.
    """
    total = 0.0
    for p in PROTOCOLS:
        nk, lk = f"{p}_median_noise_increase_db", f"{p}_los_events"
        lo, hi = anchors[NOISE_ANCHORS[0]][nk], anchors[NOISE_ANCHORS[1]][nk]
        noise = (metrics[nk] - lo) / (hi - lo) if hi > lo else 0.0
        los = metrics[lk] / max(anchors[LOS_ANCHOR][lk], 1.0)
        total += rho * noise + (1.0 - rho) * los
    return -total / len(PROTOCOLS)


def dominated_beyond_ci(a: Point, b: Point) -> bool:
    """``a`` beats ``b`` on both objectives beyond both 95 % CIs."""
    return (a.noise + a.noise_ci < b.noise - b.noise_ci) and (a.los + a.los_ci < b.los - b.los_ci)


def covers(a: Point, b: Point) -> bool:
    """``a`` dominates ``b`` or matches it, within the 95 % CIs: on each objective ``a`` is
    better beyond both CIs or the two CIs overlap (a baseline at 0 LOS can be matched on LOS,
    never beaten)."""
    return all(
        x - cx <= y + cy
        for x, cx, y, cy in (
            (a.noise, a.noise_ci, b.noise, b.noise_ci),
            (a.los, a.los_ci, b.los, b.los_ci),
        )
    )


@dataclass(frozen=True)
class Front:
    protocol: str
    anchors: dict  # noise_lo, noise_hi, los_hi
    points: tuple[Point, ...]
    normalised: np.ndarray  # [n, 2]
    hv_learned: float  # the per-rho policies (every learned one if none or all are conditioned)
    hv_baselines: float
    hv_union: float
    front_learned: tuple[str, ...]  # by noise; policies at one point are all listed
    front_union: tuple[str, ...]
    dominated_baselines: dict  # baseline -> learned labels beating it beyond the CIs
    covered_baselines: dict = field(default_factory=dict)  # ... covering it (covers)
    hv_conditioned: float | None = None  # the rho-conditioned policy's front, if any

    @property
    def distinct_learned(self) -> int:
        """Distinct points of the learned front (policies flying alike count once)."""
        at = {p.label: (p.noise, p.los) for p in self.points}
        return len({at[k] for k in self.front_learned})

    @property
    def ratio(self) -> float:
        return self.hv_learned / self.hv_baselines if self.hv_baselines > 0 else float("inf")


def points_from_rows(rows: Sequence[dict], protocol: str) -> list[Point]:
    """One :class:`Point` per (policy, ρ) group of sweep result rows."""
    groups: dict[tuple[str, str | float], list[dict]] = {}
    for r in rows:
        groups.setdefault((r["policy"], r["rho"]), []).append(r)
    out = []
    nk, lk = f"{protocol}_median_noise_increase_db", f"{protocol}_los_events"
    for (pol, rho), rs in groups.items():
        sn = summarize(float(r[nk]) for r in rs)
        sl = summarize(float(r[lk]) for r in rs)
        learned = rho != ""
        label = f"{pol} ρ={float(rho):g}" if learned else pol
        family = pol.split("-")[0] if learned else ""
        out.append(Point(label, sn["mean"], sl["mean"], sn["ci95"], sl["ci95"], learned, family))
    return out


def front_of(points: Sequence[Point], protocol: str) -> Front:
    """Fronts, hypervolumes and dominated baselines of ``points`` (which must include the
    anchor baselines ``always-climb`` and ``hold-lowest``)."""
    by = {p.label: p for p in points}
    missing = [a for a in (*NOISE_ANCHORS, LOS_ANCHOR) if a not in by]
    if missing:
        raise ValueError(f"front metrics need the anchor baselines; missing: {', '.join(missing)}")
    anchors = {
        "noise_lo": by[NOISE_ANCHORS[0]].noise,
        "noise_hi": by[NOISE_ANCHORS[1]].noise,
        "los_hi": by[LOS_ANCHOR].los,
    }
    xy = normalise(
        [(p.noise, p.los) for p in points],
        anchors["noise_lo"],
        anchors["noise_hi"],
        anchors["los_hi"],
    )
    learned = np.array([p.learned for p in points])
    cond = np.array([p.family == "conditioned" for p in points])
    per_rho = learned & ~cond
    if not per_rho.any():  # a conditioned-only study: its policies are the learned front
        per_rho = learned

    def hv(mask):
        return hypervolume(xy[mask]) if mask.any() else 0.0

    def names(mask):
        idx = np.flatnonzero(mask)
        nd = idx[non_dominated(xy[idx])] if idx.size else idx
        return tuple(points[i].label for i in sorted(nd, key=lambda i: (xy[i, 0], xy[i, 1])))

    dominated = {
        b.label: [a.label for a in points if a.learned and dominated_beyond_ci(a, b)]
        for b in points
        if not b.learned
    }
    covered = {
        b.label: [a.label for a in points if a.learned and covers(a, b)]
        for b in points
        if not b.learned
    }
    return Front(
        protocol=protocol,
        anchors=anchors,
        points=tuple(points),
        normalised=xy,
        hv_learned=hv(per_rho),
        hv_conditioned=hv(cond) if cond.any() else None,
        hv_baselines=hv(~learned),
        hv_union=hv(np.ones_like(learned)),
        front_learned=names(per_rho),
        front_union=names(np.ones_like(learned)),
        dominated_baselines={k: v for k, v in dominated.items() if v},
        covered_baselines={k: v for k, v in covered.items() if v},
    )


def front_report(rows: Sequence[dict]) -> list[Front]:
    """The two protocols' fronts of a sweep's rows (learned policies and baselines)."""
    return [front_of(points_from_rows(rows, p), p) for p in PROTOCOLS]


def front_markdown(fronts: Sequence[Front]) -> str:
    """The report's front section: hypervolumes, fronts and dominated baselines."""
    lines = [
        "Objectives: median zone noise increase and LOS events per episode (both minimised),",
        "normalised in this run (noise: always-climb 0, hold-lowest 1; LOS: 0 and hold-lowest 1);",
        "hypervolume up to the reference point (1, 1), hold-lowest.",
        "",
        "| protocol | HV learned | HV conditioned | HV baselines | HV union | "
        "learned / baselines | distinct learned front points | learned front | "
        "baselines dominated beyond CI |",
        "|---|---:|---:|---:|---:|---:|---:|---|---|",
    ]
    for f in fronts:
        dom = "; ".join(
            f"{b} (by {v[0]}" + (f" and {len(v) - 1} more)" if len(v) > 1 else ")")
            for b, v in f.dominated_baselines.items()
        )
        lines.append(
            f"| {f.protocol} | {f.hv_learned:.3f} | "
            f"{'–' if f.hv_conditioned is None else format(f.hv_conditioned, '.3f')} | "
            f"{f.hv_baselines:.3f} | {f.hv_union:.3f} | "
            f"{f.ratio:.2f} | {f.distinct_learned} | {_grouped(f) or '–'} | {dom or 'none'} |"
        )
    not_dominated = sorted(
        {p.label for p in fronts[0].points if not p.learned}
        - set().union(*(set(f.dominated_baselines) for f in fronts))
    )
    uncovered = {
        f.protocol: sorted({p.label for p in f.points if not p.learned} - set(f.covered_baselines))
        for f in fronts
    }
    lines += [
        "",
        f"Baselines no learned policy dominates beyond the CIs in some protocol: "
        f"{', '.join(not_dominated) or 'none'}.",
        "Baselines no learned policy dominates or matches within the CIs (on each objective "
        "better, or the CIs overlap): "
        + "; ".join(f"{k}: {', '.join(v) or 'none'}" for k, v in uncovered.items())
        + ".",
    ]
    return "\n".join(lines)


def _grouped(f: Front) -> str:
    """The learned front's labels, policies at one point joined by '='."""
    at = {p.label: (p.noise, p.los) for p in f.points}
    groups: dict[tuple, list[str]] = {}
    for k in f.front_learned:
        groups.setdefault(at[k], []).append(k)
    return ", ".join(
        " = ".join(v) if len(v) < 4 else f"{v[0]} = … ({len(v)})" for v in groups.values()
    )

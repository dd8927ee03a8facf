"""Plotting helpers every study's figures share: the matplotlib backend, atomic PNG + SVG
output, and point labels that stay readable (coinciding points labelled once, labels kept
inside the axes)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def pyplot():
    """matplotlib.pyplot on the Agg backend with the figures' font sizes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"font.size": 9, "axes.titlesize": 10, "figure.dpi": 110})
    return plt


def save_figure(fig, out: Path, stem: str) -> list[Path]:
    """``fig`` as ``out/stem.png`` and ``.svg``, each written atomically; the paths."""
    paths = []
    for ext in ("png", "svg"):
        p = out / f"{stem}.{ext}"
        tmp = out / f".{stem}.{ext}.tmp"
        fig.savefig(tmp, format=ext, bbox_inches="tight")
        tmp.replace(p)
        paths.append(p)
    return paths


def clusters(xs, ys, tol: float = 0.015) -> list[list[int]]:
    """Groups of indices whose points coincide within ``tol`` of the data span (label once)."""
    xs, ys = np.asarray(xs, dtype=float), np.asarray(ys, dtype=float)
    sx = max(float(np.ptp(xs)), 1e-9) if xs.size else 1.0
    sy = max(float(np.ptp(ys)), 1e-9) if ys.size else 1.0
    groups: list[list[int]] = []
    for i in range(xs.size):
        for g in groups:
            j = g[0]
            if abs(xs[i] - xs[j]) <= tol * sx and abs(ys[i] - ys[j]) <= tol * sy:
                g.append(i)
                break
        else:
            groups.append([i])
    return groups


def rho_label(rhos: list[float]) -> str:
    """A label for points at these rho values: "0.3–1" for more than two, else "0.1, 0.2"."""
    rhos = sorted(rhos)
    if len(rhos) > 2:
        return f"{rhos[0]:g}–{rhos[-1]:g}"
    return ", ".join(f"{r:g}" for r in rhos)


def label_point(ax, text: str, x: float, y: float, right_x: float, dy: float = 3, **kw) -> None:
    """Annotate a point; a point in the right fifth of the data gets its label on its left, so
    no label runs past the right edge (``dy``: vertical offset, points)."""
    left = x >= right_x
    ax.annotate(
        text,
        (x, y),
        textcoords="offset points",
        xytext=(-5 if left else 4, dy),
        ha="right" if left else "left",
        **kw,
    )


def right_fifth(xs) -> float:
    """The x from which a point lies in the right fifth of the finite ``xs`` (inf: none)."""
    xs = np.asarray([x for x in xs if x is not None and np.isfinite(x)], dtype=float)
    if not xs.size:
        return np.inf
    return float(xs.min() + 0.8 * max(np.ptp(xs), 1e-9))

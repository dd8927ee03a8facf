"""Summary statistics: means with Student-t 95 % confidence intervals."""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

_T975 = (
    12.706,
    4.303,
    3.182,
    2.776,
    2.571,
    2.447,
    2.365,
    2.306,
    2.262,
    2.228,
    2.201,
    2.179,
    2.160,
    2.145,
    2.131,
    2.120,
    2.110,
    2.101,
    2.093,
    2.086,
    2.080,
    2.074,
    2.069,
    2.064,
    2.060,
    2.056,
    2.052,
    2.048,
    2.045,
    2.042,
)
_Z975 = 1.959963984540054


def t975(df: int) -> float:
    """Two-sided 95 % Student-t quantile (table to 30 degrees of freedom, Cornish-Fisher beyond)."""
    if df < 1:
        return math.nan
    if df <= len(_T975):
        return _T975[df - 1]
    z = _Z975
    return z + (z**3 + z) / (4 * df) + (5 * z**5 + 16 * z**3 + 3 * z) / (96 * df**2)


def summarize(values: Iterable[float]) -> dict:
    """n, mean, std (ddof 1), 95 % CI half-width and bounds of the finite values."""
    x = np.asarray([v for v in values if v is not None], dtype=np.float64)
    x = x[np.isfinite(x)]
    n = int(x.size)
    if n == 0:
        return {
            "n": 0,
            "mean": math.nan,
            "std": math.nan,
            "ci95": math.nan,
            "lo": math.nan,
            "hi": math.nan,
        }
    if x.min() == x.max():  # identical values: exactly that mean, exactly no spread
        mean, std = float(x[0]), 0.0  # (x.mean() of equal values can be off by 1 ulp)
    else:
        mean = float(x.mean())
        std = float(x.std(ddof=1))
    half = t975(n - 1) * std / math.sqrt(n) if n > 1 else 0.0
    return {"n": n, "mean": mean, "std": std, "ci95": half, "lo": mean - half, "hi": mean + half}

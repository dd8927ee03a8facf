"""Noise-power-distance curves as data: the curve type, the conditions, the regression's
validity range and the built-in coefficients (a leaf module: the scenario format and the noise
model both read it, neither through the other).

The coefficients built in are the ones the specification gives: **Mode L centreline**
(a, b, c) = (88.09, 3.21, -2.62); a scenario may supply any other condition in its
``[noise] npd`` table (:func:`quietsky.noise.npd_curve`).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class NPDCurve:
    """SEL(d) = a + b*log10(d_ft) + c*log10(d_ft)^2, dB(A), for one operating condition."""

    condition: str
    a: float
    b: float
    c: float


NPD_VALID_RANGE_FT = (200.0, 20_000.0)
NPD_MODES = ("L", "D", "A")
NPD_POSITIONS = ("centreline", "side")
NPD_CONDITIONS = tuple(f"{m}-{p}" for m in NPD_MODES for p in NPD_POSITIONS)

BUILTIN_NPD: dict[str, NPDCurve] = {
    "L-centreline": NPDCurve("L-centreline", 88.09, 3.21, -2.62),
}

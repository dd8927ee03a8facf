"""Noise-power-distance (NPD) model and decibel arithmetic.

NPD regression (paper, spec section 5.1): the A-weighted sound exposure level of one flyover at
slant distance d is

    SEL(d) = a + b * log10(d_ft) + c * log10(d_ft)^2      [dB(A)],  d in ft.

Conditions are ``<mode>-<position>`` with mode L (level flight), D (descent) or A (ascent) and
position ``centreline`` (receiver under the track) or ``side`` (receiver off the track). The
coefficients built in are the ones the specification gives: **Mode L centreline**
(a, b, c) = (88.09, 3.21, -2.62). The paper's table of the five other conditions is not in the
specification this project is built from, so they are not shipped as data; a scenario may supply
any condition in its ``[noise] npd`` table, and :func:`npd_curve` says plainly when one is
missing instead of guessing.

Validity range
--------------
The regression is fitted over slant distances of 200 ft to 20,000 ft (``NPD_VALID_RANGE_FT``).
:func:`sel_db` (what every corrected metric uses) handles the outside as follows:

* below 200 ft the level is held at SEL(200 ft): the quadratic is not extrapolated towards the
  source, where it would keep rising to a spurious peak of 89.07 dB at 4.1 ft and then fall;
* above 20,000 ft it continues along the tangent in log10(d) at 20,000 ft (about -19.3 dB per
  decade for Mode L centreline), so levels keep falling with distance and stay continuous.

:func:`sel_raw_db` evaluates the regression as written for any d > 0, which the paper protocol
needs (the reference normalises by SEL(0.1 ft) and reads 84.71 dB at 80 ft).
"""

from __future__ import annotations

import numpy as np

from quietsky.errors import QuietskyError
from quietsky.npd import (
    BUILTIN_NPD,
    NPD_CONDITIONS,
    NPD_MODES,
    NPD_POSITIONS,
    NPD_VALID_RANGE_FT,
    NPDCurve,
)

__all__ = [
    "BUILTIN_NPD",
    "NPD_CONDITIONS",
    "NPD_MODES",
    "NPD_POSITIONS",
    "NPD_VALID_RANGE_FT",
    "TEN_LOG10_HOUR",
    "NPDCurve",
    "NPDUnavailableError",
    "closest_approach",
    "energy",
    "energy_sum_increase_db",
    "event_levels_db",
    "flight_segments",
    "hourly_leq_db",
    "level_db",
    "npd_curve",
    "sel_db",
    "sel_raw_db",
    "simplify_path",
]

TEN_LOG10_HOUR = 10.0 * np.log10(3600.0)  # 35.563 dB: sum of SELs -> one-hour Leq


class NPDUnavailableError(QuietskyError, KeyError):
    """An NPD condition whose coefficients are neither built in nor given by the scenario."""

    def __str__(self) -> str:  # KeyError would quote the message
        return self.args[0]


def npd_curve(condition: str = "L-centreline", extra: tuple[NPDCurve, ...] = ()) -> NPDCurve:
    """The NPD curve for ``condition``; ``extra`` (e.g. ``scenario.npd``) overrides built-ins."""
    for c in extra:
        if c.condition == condition:
            return c
    if condition in BUILTIN_NPD:
        return BUILTIN_NPD[condition]
    if condition in NPD_CONDITIONS:
        raise NPDUnavailableError(
            f"NPD condition {condition!r} has no built-in coefficients (the specification gives "
            f"only {', '.join(BUILTIN_NPD)}); add it to the scenario's [noise] npd table as "
            f"{{ condition = {condition!r}, a = ..., b = ..., c = ... }}"
        )
    raise NPDUnavailableError(
        f"unknown NPD condition {condition!r}; expected one of {', '.join(NPD_CONDITIONS)}"
    )


def sel_raw_db(distance_ft, curve: NPDCurve = BUILTIN_NPD["L-centreline"]) -> np.ndarray:
    """The regression as written, for distance_ft > 0 (no range handling), dB(A)."""
    lg = np.log10(np.asarray(distance_ft, dtype=np.float64))
    return curve.a + curve.b * lg + curve.c * lg * lg


def sel_db(distance_ft, curve: NPDCurve = BUILTIN_NPD["L-centreline"]) -> np.ndarray:
    """SEL at slant distance ``distance_ft`` with the documented range handling, dB(A)."""
    lo, hi = NPD_VALID_RANGE_FT
    d = np.asarray(distance_ft, dtype=np.float64)
    lg = np.log10(np.minimum(np.maximum(d, lo), hi))
    level = curve.a + curve.b * lg + curve.c * lg * lg
    far = d > hi
    if far.any():  # beyond the range: along the tangent (the extension is 0 inside it)
        lg_hi = np.log10(hi)
        slope = curve.b + 2.0 * curve.c * lg_hi  # dB per decade at the upper bound
        level = level + slope * (np.log10(np.maximum(d, hi)) - lg_hi)
    return level


def energy(level_db) -> np.ndarray:
    """dB -> relative energy 10^(L/10)."""
    return np.power(10.0, np.asarray(level_db, dtype=np.float64) / 10.0)


def level_db(energy_sum) -> np.ndarray:
    """Relative energy -> dB; zero energy gives -inf."""
    e = np.asarray(energy_sum, dtype=np.float64)
    with np.errstate(divide="ignore"):
        return 10.0 * np.log10(e)


def energy_sum_increase_db(level, ambient_db) -> np.ndarray:
    """How much a level raises the ambient when both add as energies: 10log10(10^L/10+10^A/10)-A."""
    level = np.asarray(level, dtype=np.float64)
    ambient_db = np.asarray(ambient_db, dtype=np.float64)
    return 10.0 * np.log10(1.0 + np.power(10.0, (level - ambient_db) / 10.0))


# ---------------------------------------------------------------------------------------------
# Receiver grids: the noise at ground points from whole flights
# ---------------------------------------------------------------------------------------------


def simplify_path(points: np.ndarray, tol_m: float = 1.0) -> np.ndarray:
    """Douglas-Peucker: the subset of ``points`` [n, 3] that keeps the 3-D polyline within
    ``tol_m`` of the original (straight legs at constant climb rate collapse to their ends)."""
    n = len(points)
    if n <= 2:
        return points
    keep = np.zeros(n, dtype=bool)
    keep[[0, -1]] = True
    stack = [(0, n - 1)]
    while stack:
        i, j = stack.pop()
        if j <= i + 1:
            continue
        a, b = points[i], points[j]
        ab = b - a
        ll = float(ab @ ab)
        seg = points[i + 1 : j] - a
        t = np.clip(seg @ ab / ll, 0.0, 1.0) if ll > 0 else np.zeros(j - i - 1)
        d = np.linalg.norm(seg - t[:, None] * ab, axis=1)
        k = int(np.argmax(d))
        if d[k] > tol_m:
            m = i + 1 + k
            keep[m] = True
            stack += [(i, m), (m, j)]
    return points[keep]


def flight_segments(tracks: list[np.ndarray], tol_m: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Padded 3-D segments of each flight: ``(a, b)`` each [F, S, 3] metres, NaN padding."""
    simple = [simplify_path(t, tol_m) if len(t) > 1 else np.repeat(t, 2, axis=0) for t in tracks]
    S = max((len(p) - 1 for p in simple), default=1) or 1
    a = np.full((len(simple), S, 3), np.nan)
    b = np.full((len(simple), S, 3), np.nan)
    for f, p in enumerate(simple):
        a[f, : len(p) - 1] = p[:-1]
        b[f, : len(p) - 1] = p[1:]
    return a, b


def closest_approach(
    receivers_xy: np.ndarray, seg_a: np.ndarray, seg_b: np.ndarray, chunk: int = 2048
) -> tuple[np.ndarray, np.ndarray]:
    """Slant distance and elevation of each flight's closest approach to each ground receiver.

    ``receivers_xy`` [R, 2] m (on the ground, z = 0); segments [F, S, 3] m, NaN padded.
    Returns ``(slant_m [R, F], elevation_rad [R, F])``; vectorised over receivers (in chunks),
    flights and segments.
    """
    R = receivers_xy.shape[0]
    F = seg_a.shape[0]
    # a chunk's working arrays are [chunk, F, S, 3]: keep them near 2e7 elements
    chunk = max(1, min(chunk, int(2e7 // max(1, F * seg_a.shape[1] * 3))))
    slant = np.empty((R, F))
    elev = np.empty((R, F))
    d = seg_b - seg_a  # [F, S, 3]
    dd = np.einsum("fsk,fsk->fs", d, d)
    safe = np.where(dd > 0, dd, 1.0)
    for start in range(0, R, chunk):
        p = np.zeros((min(chunk, R - start), 1, 1, 3))
        p[..., :2] = receivers_xy[start : start + chunk, None, None, :]
        w = p - seg_a[None]  # [r, F, S, 3]
        t = np.clip(np.einsum("rfsk,fsk->rfs", w, d) / safe, 0.0, 1.0)
        c = seg_a[None] + t[..., None] * d[None]  # closest points
        diff = p - c
        dist = np.sqrt(np.einsum("rfsk,rfsk->rfs", diff, diff))
        dist = np.where(np.isnan(dist), np.inf, dist)
        k = np.argmin(dist, axis=2)  # [r, F]
        best = np.take_along_axis(dist, k[..., None], 2)[..., 0]
        cz = np.take_along_axis(c[..., 2], k[..., None], 2)[..., 0]
        dh = np.sqrt(np.maximum(best * best - cz * cz, 0.0))
        slant[start : start + chunk] = best
        elev[start : start + chunk] = np.arctan2(np.nan_to_num(cz), dh)
    return slant, elev


def event_levels_db(slant_m, elevation_rad, centreline: NPDCurve, side: NPDCurve | None = None):
    """SEL of each flyover from its closest approach.

    Directly under the track the centreline curve applies, towards the horizon the side curve;
    in between the two levels (dB) are blended with weight sin(elevation) on the centreline:
    ``SEL = w SEL_c(d) + (1 - w) SEL_s(d)``, ``w = sin(elevation)``. Without side coefficients
    (the specification gives none) the centreline curve is used everywhere.
    """
    d_ft = np.asarray(slant_m, dtype=np.float64) / 0.3048
    c = sel_db(d_ft, centreline)
    if side is None:
        return c
    w = np.sin(np.clip(np.asarray(elevation_rad), 0.0, np.pi / 2))
    return w * c + (1.0 - w) * sel_db(d_ft, side)


def hourly_leq_db(sel_db_events: np.ndarray, axis: int = -1) -> np.ndarray:
    """One-hour equivalent level of the events along ``axis``: 10 log10(sum 10^(SEL/10)) - 35.56."""
    with np.errstate(divide="ignore"):
        return level_db(energy(sel_db_events).sum(axis=axis)) - TEN_LOG10_HOUR

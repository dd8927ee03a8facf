"""Scalar versions of the numpy operations the compiled kernels mirror, with numpy's semantics
(nan propagation, signed zeros, numpy's float remainder, ``np.interp``'s branches,
``np.searchsorted``'s sides), so a kernel's arithmetic is the numpy reference's."""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, inline="always")
def np_sign(x):  # np.sign
    """``np.sign`` of one float (nan stays nan)."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    if x == 0.0:
        return 0.0
    return x  # nan


@numba.njit(cache=True, inline="always")
def np_min(a, b):  # np.minimum: nan propagates
    """``np.minimum`` of two floats: a nan propagates."""
    if a != a:
        return a
    return a if a <= b else b


@numba.njit(cache=True, inline="always")
def np_max(a, b):  # np.maximum: nan propagates
    """``np.maximum`` of two floats: a nan propagates."""
    if a != a:
        return a
    return a if a >= b else b


@numba.njit(cache=True, inline="always")
def np_mod(a, b):  # np.remainder / np.mod for floats (numpy's npy_divmod)
    """``np.remainder`` of two floats: the sign of ``b``, a zero signed like ``b`` (numpy's
    ``npy_divmod``)."""
    m = np.fmod(a, b)
    if m != 0.0:
        if (b < 0.0) != (m < 0.0):
            m += b
    else:
        m = math.copysign(0.0, b)
    return m


@numba.njit(cache=True, inline="always")
def np_interp(x, xp, fp, slopes):  # np.interp on an ascending grid (its branches and formula)
    """``np.interp(x, xp, fp)`` on the ascending grid ``xp`` with its segment ``slopes``
    precomputed: numpy's branches and formula, so the same result."""
    n = xp.size
    if x > xp[n - 1]:
        return fp[n - 1]
    if x < xp[0]:
        return fp[0]
    lo, hi = 0, n - 1  # xp[lo] <= x; find the last such index
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if xp[mid] <= x:
            lo = mid
        else:
            hi = mid
    if x >= xp[n - 1]:
        return fp[n - 1]
    j = lo
    if xp[j] == x:
        return fp[j]
    r = slopes[j] * (x - xp[j]) + fp[j]
    if r != r:
        r = slopes[j] * (x - xp[j + 1]) + fp[j + 1]
        if r != r and fp[j] == fp[j + 1]:
            r = fp[j]
    return r


@numba.njit(cache=True, inline="always")
def search_right(v, x):  # np.searchsorted(v, x, side="right")
    """``np.searchsorted(v, x, side="right")`` on the sorted ``v``."""
    lo, hi = 0, v.size
    while lo < hi:
        mid = (lo + hi) // 2
        if v[mid] <= x:
            lo = mid + 1
        else:
            hi = mid
    return lo


@numba.njit(cache=True, inline="always")
def search_left(v, x):  # np.searchsorted(v, x, side="left")
    """``np.searchsorted(v, x, side="left")`` on the sorted ``v``."""
    lo, hi = 0, v.size
    while lo < hi:
        mid = (lo + hi) // 2
        if v[mid] < x:
            lo = mid + 1
        else:
            hi = mid
    return lo


@numba.njit(cache=True, inline="always")
def clip01(x):  # np.clip(x, 0.0, 1.0)
    """``np.clip(x, 0.0, 1.0)`` of one float (nan stays nan)."""
    return np_min(np_max(x, 0.0), 1.0)

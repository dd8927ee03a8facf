"""The neighbour list: a Verlet list of the pairs of airborne aircraft that can come within the
list radius before its next rebuild (batched over envs, ``WorldState.cand_*``).

Pure functions on the state: :func:`update` ages the list, adds new take-offs or rebuilds it
(:func:`quietsky.sim.separation.close_pairs`, a uniform grid) and records every listed pair's
current separation; :func:`drop_freed` removes the pairs of freed slots; :func:`near_pairs`
selects the pairs that can come within d_los during a step. ``kernels`` is the simulator's
:class:`quietsky.sim.kernels.CompiledKernels` or None (the numpy reference; the same lists).
"""

from __future__ import annotations

import numpy as np

from quietsky.sim.separation import close_pairs, pairs_with
from quietsky.sim.state import WorldState

#: The neighbour list's per-pair arrays (filtered together when slots are freed).
CAND_FIELDS = (
    "cand_e",
    "cand_i",
    "cand_j",
    "cand_fi",
    "cand_fj",
    "cand_d2_m2",
    "cand_dz_m",
    "cand_los",
)


def drop_freed(state: WorldState, gone: np.ndarray, kernels=None) -> None:
    """Remove every pair with an end in ``gone`` (flat [E * A] bool) from the list."""
    st = state
    if kernels:
        kept = kernels.drop_pairs(gone, *(getattr(st, name) for name in CAND_FIELDS))
        for name, v in zip(CAND_FIELDS, kept):
            setattr(st, name, v)
        return
    keep = ~(gone[st.cand_fi] | gone[st.cand_fj])
    for name in CAND_FIELDS:
        setattr(st, name, getattr(st, name)[keep])


def near_pairs(state: WorldState, radius_h_m: float, radius_v_m: float):
    """Listed pairs, both ends acting this step, closer than ``radius_h_m`` horizontally and
    ``radius_v_m`` vertically at its start: ``(e, i, j, index into the list)``."""
    st = state
    acted = st.acted.reshape(-1)
    near = np.flatnonzero(
        (st.cand_d2_m2 < radius_h_m**2)
        & (np.abs(st.cand_dz_m) < radius_v_m)
        & acted[st.cand_fi]
        & acted[st.cand_fj]
    )
    return st.cand_e[near], st.cand_i[near], st.cand_j[near], near


def update(
    state: WorldState,
    hi: int,
    released: tuple[np.ndarray, np.ndarray] | None,
    radius_h_m: float,
    radius_v_m: float,
    rebuild_every: int,
    kernels=None,
) -> None:
    """Age the list, adding the new take-offs ``released`` (slots ``(e, a)``); rebuild it every
    ``rebuild_every`` calls (``released=None`` forces it: after a reset); then record every
    listed pair's current separation. ``hi``: the slots that hold any aircraft."""
    st = state
    st.cand_age += 1
    A = st.max_aircraft
    if hi == 0:
        st.cand_age = 0
        st.cand_e = st.cand_i = st.cand_j = np.zeros(0, dtype=np.int64)
        st.cand_fi = st.cand_fj = st.cand_e
        st.cand_los = np.zeros(0, dtype=bool)
    elif released is None or st.cand_age >= rebuild_every:
        st.cand_age = 0
        in_los = np.flatnonzero(st.cand_los)
        los_keys = (st.cand_e[in_los] * A + st.cand_i[in_los]) * A + st.cand_j[in_los]
        find = kernels.close_pairs if kernels else close_pairs
        st.cand_e, st.cand_i, st.cand_j = find(
            st.x_m[:, :hi], st.y_m[:, :hi], st.alt_m[:, :hi], st.airborne[:, :hi], radius_h_m,
            radius_v_m,
        )  # fmt: skip
        # a pair in LOS is within d_los, so the rebuilt list holds it: carry its flag
        keys = (st.cand_e * A + st.cand_i) * A + st.cand_j
        st.cand_los = np.isin(keys, los_keys) if los_keys.size else np.zeros(keys.size, bool)
    elif released[0].size:
        ne, ni, nj = pairs_with(
            st.x_m[:, :hi], st.y_m[:, :hi], st.alt_m[:, :hi], st.airborne[:, :hi], released[0],
            released[1], radius_h_m, radius_v_m,
        )  # fmt: skip
        st.cand_e = np.concatenate([st.cand_e, ne])
        st.cand_i = np.concatenate([st.cand_i, ni])
        st.cand_j = np.concatenate([st.cand_j, nj])
        st.cand_los = np.concatenate([st.cand_los, np.zeros(ne.size, dtype=bool)])
    x, y, alt = st.x_m.reshape(-1), st.y_m.reshape(-1), st.alt_m.reshape(-1)
    if kernels:
        st.cand_fi, st.cand_fj, st.cand_d2_m2, st.cand_dz_m = kernels.refresh_pairs(
            st.cand_e, st.cand_i, st.cand_j, A, x, y, alt
        )
        return
    st.cand_fi = st.cand_e * A + st.cand_i
    st.cand_fj = st.cand_e * A + st.cand_j
    fi, fj = st.cand_fi, st.cand_fj
    dx = x[fi] - x[fj]
    dy = y[fi] - y[fj]
    st.cand_d2_m2 = dx * dx + dy * dy
    st.cand_dz_m = alt[fi] - alt[fj]

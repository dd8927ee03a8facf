"""Directed aircraft pairs within a radius at a decision time (the pair table the observation,
the reward and the paper intruder filter share), from the simulator's neighbour list."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from quietsky.sim.separation import paper_link_filter, remaining_paths_intersect


@dataclass(frozen=True)
class PairTable:
    """Directed pairs (own, other) of aircraft present at a decision time, within ``radius_m``.

    ``present`` = airborne or arrived during the last step. Every unordered pair appears twice.
    Slots are flat indices ``e * A + slot`` into the ``[E, A]`` arrays.
    """

    f_own: np.ndarray  # [P] flat index of the ownship
    f_other: np.ndarray  # [P] flat index of the other aircraft
    d_m: np.ndarray  # [P] horizontal distance
    dz_m: np.ndarray  # [P] own altitude minus other altitude
    num_slots: int  # A

    @property
    def e(self) -> np.ndarray:
        return self.f_own // self.num_slots

    @property
    def own(self) -> np.ndarray:
        return self.f_own % self.num_slots

    @property
    def other(self) -> np.ndarray:
        return self.f_other % self.num_slots

    def subset(self, idx: np.ndarray) -> PairTable:
        return PairTable(
            self.f_own[idx], self.f_other[idx], self.d_m[idx], self.dz_m[idx], self.num_slots
        )


def pair_table(sim, radius_m: float) -> PairTable:
    """Directed pairs closer than ``radius_m`` horizontally, from the simulator's neighbour list.

    The neighbour list must cover ``radius_m`` (create the simulator with
    ``neighbour_radius_m >= radius_m``).
    """
    st = sim.state
    if sim.neighbour_radius_m < radius_m - 1e-9:
        raise ValueError(
            f"the simulator's neighbour list covers {sim.neighbour_radius_m:g} m, less than the "
            f"{radius_m:g} m asked for; create it with neighbour_radius_m={radius_m:g}"
        )
    present = (st.airborne | st.done_now).reshape(-1)
    if sim.compiled:  # the same table, compiled (quietsky.env.kernels)
        from quietsky.env import kernels

        arrays: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] = kernels.pair_table(
            st.cand_fi, st.cand_fj, st.cand_d2_m2, st.cand_dz_m, present, radius_m * radius_m
        )
        return PairTable(*arrays, st.max_aircraft)
    keep = (st.cand_d2_m2 < radius_m * radius_m) & present[st.cand_fi] & present[st.cand_fj]
    fi, fj = st.cand_fi[keep], st.cand_fj[keep]
    d = np.sqrt(st.cand_d2_m2[keep])
    dz = st.cand_dz_m[keep]
    return PairTable(
        np.concatenate([fi, fj]),
        np.concatenate([fj, fi]),
        np.concatenate([d, d]),
        np.concatenate([dz, -dz]),
        st.max_aircraft,
    )


def paper_intruder_filter(sim, pairs: PairTable) -> np.ndarray:
    """[P] bool: pairs kept by the reference filter (b), (e), (f), (g) of spec 3.3."""
    st, net = sim.state, sim.net
    sep = net.scenario.separation
    if sim.compiled:  # the same filter, compiled (quietsky.sim.kernels)
        from quietsky.sim.kernels import separation

        return separation.paper_intruder_keep(
            pairs.f_own, pairs.f_other, pairs.d_m, st.max_aircraft, st.route.reshape(-1),
            st.s_m.reshape(-1), st.leg.reshape(-1), st.x_m.reshape(-1), st.y_m.reshape(-1),
            st.zone_iv.reshape(-1), net.zb_link_paper, net.link_reverse, net.route_length_m,
            float(sep.goal_distance_m), float(sep.los_distance_m), net.suffix_hits,
            net.route_segs, net.route_leg_first, net.leg_last, net.leg_end_xy_m,
            net.route_legs_xy_m,
        )  # fmt: skip
    e, i, j = pairs.e, pairs.own, pairs.other
    remaining = net.route_length_m[st.route[e, j]] - st.s_m[e, j]
    keep = ~((remaining < sep.goal_distance_m) & (pairs.d_m > sep.los_distance_m))
    link = net.zb_link_paper[st.zone_iv]
    keep &= paper_link_filter(link[e, i], link[e, j], net.link_reverse)
    idx = np.flatnonzero(keep)
    keep[idx] = remaining_paths_intersect(
        net,
        st.route[e[idx], i[idx]],
        st.leg[e[idx], i[idx]],
        st.x_m[e[idx], i[idx]],
        st.y_m[e[idx], i[idx]],
        st.route[e[idx], j[idx]],
        st.leg[e[idx], j[idx]],
        st.x_m[e[idx], j[idx]],
        st.y_m[e[idx], j[idx]],
    )
    return keep

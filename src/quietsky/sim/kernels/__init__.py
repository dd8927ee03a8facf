"""Compiled simulator kernels (numba): the step's hot loops, each one loop over slots.

The numpy code is the reference: :func:`quietsky.sim.motion.advance` (with
:mod:`quietsky.sim.kinematics` and :func:`quietsky.sim.lateral.fly`), the pieces of
:class:`quietsky.sim.core.Simulator` and :mod:`quietsky.metrics`, the filters of
:mod:`quietsky.sim.separation`. Each kernel performs the same floating-point operations in the
same order for every slot, so the simulator's state and metrics are the same bit for bit (tests
compare both after every step of whole episodes). The transcendental functions (``atan2``,
``sin``, ``cos``, ``hypot``, ``pow``, ``log10``) are the C library's in both (numpy's float64
loops call it on this build; the tests would catch one that does not).

Why kernels: the numpy step is ~40 array passes over the slots plus ~20 per substep for the
aircraft that climb or turn, and as many over the neighbour pairs; a slot loop touches each
slot once. numba is optional (the ``fast`` extra): importing this package fails without it.
Compiled on first use and cached on disk for later processes.

Modules: :mod:`~quietsky.sim.kernels.npmath` (numpy's scalar semantics), ``motion``,
``exposure`` (clean exposure, energy), ``separation`` (clean LOS, neighbour list, paper LOS
flags), ``paper`` (paper samples); :class:`CompiledKernels` holds a network's tables and
calls them with a simulator's arrays.
"""

from __future__ import annotations

import numpy as np

from quietsky.noise import NPD_VALID_RANGE_FT
from quietsky.sim.kernels import exposure, motion, paper, separation
from quietsky.sim.lateral import MIN_SPEED_MPS
from quietsky.sim.motion import StepMotion, step_motion
from quietsky.units import ISA_G0_MPS2, M_TO_FT, PAPER_M_TO_FT


class CompiledKernels:
    """The tables the kernel reads, prepared once per simulator."""

    def __init__(self, net, tas) -> None:
        self.net = net
        self.alt_grid = np.ascontiguousarray(tas.alt_grid_m, dtype=np.float64)
        self.tas_grid = np.ascontiguousarray(tas.tas_grid_mps, dtype=np.float64)
        xp, fp = self.alt_grid, self.tas_grid
        self.tas_slopes = (fp[1:] - fp[:-1]) / (xp[1:] - xp[:-1])  # np.interp's slopes
        self.leg_end_xy = np.ascontiguousarray(net.leg_end_xy_m, dtype=np.float64)
        self.leg_next = np.ascontiguousarray(net.leg_next, dtype=np.int64)
        self.mids = 0.5 * (net.layers_m[1:] + net.layers_m[:-1])  # metrics.altitude_bins
        self._npd: np.ndarray | None = None
        self._power: np.ndarray | None = None
        self._paper_npd: np.ndarray | None = None

    def _npd_params(self, curve) -> np.ndarray:
        if self._npd is None:
            lo, hi = NPD_VALID_RANGE_FT
            lg_hi = np.log10(hi)
            slope = curve.b + 2.0 * curve.c * lg_hi
            self._npd = np.array([M_TO_FT, lo, hi, curve.a, curve.b, curve.c, lg_hi, slope])
        return self._npd

    def energy(self, sim, mo: StepMotion, hi: int) -> None:
        """``recorder.record_energy``, compiled: the battery energy of the step per aircraft."""
        if self._power is None:
            self._power = exposure.power_params(sim.power)
        st, ms = sim.state, sim.metrics
        exposure.step_energies(
            mo.act, mo.row, mo.k_last, st.gs_mps[:, :hi], mo.gs_mps, mo.alt0_m, mo.alt_m,
            st.layer[:, :hi], st.ac[:, :hi], sim.layer_step_energy_j[0],
            sim.layer_step_energy_j[1], ms.energy_j, ms.energy_change_j,
            sim.step_energy_change_j[:, :hi], float(mo.dt_s), int(mo.substeps), self._power,
        )  # fmt: skip

    def apply_commands(self, sim, a, act, hi: int) -> None:
        """``Simulator._apply_commands``, compiled."""
        st = sim.state
        motion.apply_commands(
            a, act, st.alt_m[:, :hi], st.target_alt_m[:, :hi], st.layer[:, :hi],
            st.last_action[:, :hi], st.last_effective[:, :hi], sim.began_climb[:, :hi],
            sim.metrics.altitude_changes, sim.net.layers_m,
        )  # fmt: skip

    @staticmethod
    def close_pairs(x_m, y_m, alt_m, mask, radius_h_m, radius_v_m=np.inf):
        """:func:`quietsky.sim.separation.close_pairs`, compiled (the same pairs, in order)."""
        fe, fa = np.nonzero(mask)
        if fe.size < 2:
            empty = np.zeros(0, dtype=np.int64)
            return empty, empty, empty
        x, y = x_m[fe, fa], y_m[fe, fa]
        span = float(np.ptp(x)) + 2.0 * radius_h_m + 1.0
        rank_key = fe * span + (x - x.min())
        return separation.close_pairs(
            fe, fa, x, y, alt_m[fe, fa], float(radius_h_m), float(radius_v_m), rank_key
        )

    @staticmethod
    def drop_pairs(gone, *pairs):
        """The neighbour list's ``CAND_FIELDS`` arrays without the pairs of freed slots."""
        return separation.drop_pairs(gone, *pairs)

    @staticmethod
    def refresh_pairs(ce, ci, cj, A, x, y, alt):
        """The neighbour list's flat indices and separations (``Simulator._update_neighbours``)."""
        return separation.refresh_pairs(ce, ci, cj, int(A), x, y, alt)

    def cruise_inputs(self, sim, hi: int):
        """``level_tas_mps`` and ``limit_m`` of ``Simulator._move`` (the same values)."""
        st, net = sim.state, sim.net
        return motion.cruise_inputs(
            st.layer[:, :hi], sim.layer_tas_mps, st.route[:, :hi], net.route_length_m,
            float(sim.goal_m),
        )  # fmt: skip

    def paper_los_sample(self, sim, hi: int, flag, acted) -> None:
        """:func:`quietsky.metrics.sample_paper_los`, compiled."""
        ms = sim.metrics
        paper.paper_los_sample(
            flag, acted, ms.paper_flag[:, :hi], ms.paper_los_events, ms.paper_los_seconds,
            float(sim.config.decision_interval_s),
        )  # fmt: skip

    def paper_altitude_sample(self, sim, first_step, hi: int) -> None:
        """``recorder.record_paper_altitude``, compiled."""
        st = sim.state
        paper.paper_altitude_sample(
            st.used, st.finished, st.t_spawn_s, st.t_s, st.acted, first_step, st.layer,
            sim.metrics.paper_alt_counts, int(hi),
        )  # fmt: skip

    def paper_los_flags(self, sim, hi: int, near, zi, own):
        """The LOS flags of ``recorder.record_paper_samples``, compiled."""
        st, net = sim.state, sim.net
        ce, ci, cj, _ = near
        return separation.paper_los_flags(
            ce, ci, cj, st.x_m[:, :hi], st.y_m[:, :hi], st.alt_m[:, :hi], zi, net.zb_link_paper,
            net.link_reverse, st.route[:, :hi], st.leg[:, :hi], own, float(sim.d_los_m**2),
            net.suffix_hits, net.route_segs, net.route_leg_first, net.leg_last,
            self.leg_end_xy, net.route_legs_xy_m,
        )  # fmt: skip

    def clean_los(self, sim, mo: StepMotion, near) -> None:
        """``recorder.record_clean_los``, compiled: continuous LOS over the substeps of the pairs
        ``near`` that can reach d_los (into ``sim.metrics`` and the neighbour list's flags)."""
        pe, pi, pj, idx = near
        ms = sim.metrics
        separation.clean_los(
            pe, pi, pj, idx, mo.act, mo.row, mo.k_last, mo.x0_m, mo.y0_m, mo.alt0_m, mo.ux,
            mo.uy, mo.tas0_mps, mo.x_prof_m, mo.y_prof_m, mo.alt_prof_m, sim.state.cand_los,
            ms.los_events, ms.los_seconds, ms.min_sep_m, float(mo.dt_s), int(mo.substeps),
            float(sim.d_los_m),
        )  # fmt: skip

    def paper_noise(self, sim, hi: int, act, zi) -> None:
        """The zone-noise sample of ``recorder.record_paper_samples``, compiled (each aircraft's
        :func:`quietsky.metrics.paper_energy`, then :func:`quietsky.metrics.sample_paper_noise`)."""
        st, ms, net = sim.state, sim.metrics, sim.net
        if self._paper_npd is None:
            c = sim.curve
            self._paper_npd = np.array([PAPER_M_TO_FT, sim.paper_gate_ft, c.a, c.b, c.c])
        npd = self._paper_npd
        paper.paper_noise(
            act, st.alt_m[:, :hi], st.target_alt_m[:, :hi], st.layer[:, :hi], zi, net.zb_vport,
            net.zb_link_paper, int(net.num_vertiports), sim.layer_paper_energy,
            net.zone_ambient_db, ms.paper_zone_sum, ms.paper_zone_count, npd,
        )  # fmt: skip

    def clean_exposure(self, sim, mo: StepMotion, hi: int) -> np.ndarray:
        """``recorder.record_clean_exposure``, compiled: the clean altitude time and noise passages
        of the step (into ``sim.metrics``); returns the final zone intervals [E, W]."""
        st, ms, net = sim.state, sim.metrics, sim.net
        return exposure.clean_exposure(
            mo.act, mo.row, mo.k_last, mo.route, mo.s_m, mo.s0_m, mo.tas0_mps, mo.alt_prof_m,
            mo.s_prof_m, st.layer[:, :hi], st.zone_iv[:, :hi], ms.visit_zone, ms.visit_energy,
            ms.visit_dur_s, ms.alt_seconds, ms.zone_event_energy, ms.zone_events, net.zb_key_m,
            float(net.route_key_spacing_m), net.zb_zone, sim.layer_exposure, self.mids,
            float(net.layers_m[0]), self._npd_params(sim.curve), float(mo.dt_s), int(mo.substeps),
        )  # fmt: skip

    def advance(
        self, *, act, route, leg, s_m, x_m, y_m, hdg_rad, ux, uy, aimed, switch_s_m,
        hold_heading, alt_m, vs_mps, gs_mps, target_m, level_tas_mps, limit_m, net, tas,
        dt_s, substeps, vs_max_mps, vz_accel_mps2, capture, residual_vs, h_accel_mps2,
        tan_bank, antic_factor,
    ) -> StepMotion:  # fmt: skip
        """:func:`quietsky.sim.motion.advance`, compiled (same arguments, same result)."""
        (o_s, o_x, o_y, o_alt, o_vs, o_gs, arrived, k_last, row, ce, ca, p_s, p_alt, p_x, p_y,
         t_e, t_a, t_h, t_leg, t_aimed, t_switch, t_ux, t_uy) = motion.advance(
            act, route, leg, s_m, x_m, y_m, hdg_rad, ux, uy, aimed, switch_s_m, hold_heading,
            alt_m, vs_mps, gs_mps, target_m, level_tas_mps, limit_m,
            self.leg_end_xy, self.leg_next, net.leg_s1_m, net.leg_rest_m, net.route_length_m,
            antic_factor, self.alt_grid, self.tas_grid, self.tas_slopes,
            float(dt_s), int(substeps), float(vs_max_mps), float(vz_accel_mps2),
            float(capture), bool(residual_vs), float(h_accel_mps2), float(tan_bank),
            MIN_SPEED_MPS, ISA_G0_MPS2,
        )  # fmt: skip
        nav = {}
        if t_e.size:
            nav = {"h": t_h, "leg": t_leg, "ux": t_ux, "uy": t_uy, "aimed": t_aimed}
            nav["switch"] = t_switch
        return step_motion(
            substeps=substeps, dt_s=dt_s, act=act, route=route, s_m=s_m, x_m=x_m, y_m=y_m,
            ux=ux, uy=uy, alt_m=alt_m, tas0_mps=level_tas_mps, s_end_m=o_s, x_end_m=o_x,
            y_end_m=o_y, alt_end_m=o_alt, nav_e=t_e, nav_a=t_a, nav=nav, vs_mps=o_vs,
            gs_mps=o_gs, arrived=arrived, k_last=k_last, row=row, s_prof_m=p_s,
            alt_prof_m=p_alt, x_prof_m=p_x, y_prof_m=p_y,
        )  # fmt: skip

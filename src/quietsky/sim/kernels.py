"""Compiled simulator kernels (numba): the motion step, the clean exposure and the energy of a
step, each one loop over slots.

The numpy :func:`~quietsky.sim.motion.advance` (with :mod:`quietsky.sim.kinematics` and
:func:`quietsky.sim.lateral.fly`) is the reference: this kernel performs the same
floating-point operations in the same order for every slot, so it returns the same
:class:`~quietsky.sim.motion.StepMotion`, bit for bit (tests compare the two over whole
episodes of both timings). The transcendental functions (``atan2``, ``sin``, ``cos``,
``hypot``) are the C library's in both (numpy's float64 loops call it; the tests would catch a
numpy build that does not).

Why a kernel: the numpy step is ~40 array passes over the slots plus ~20 per substep for the
aircraft that climb or turn; a slot loop touches each slot once. numba is optional (the
``fast`` extra): importing this module fails without it. Compiled on first use and cached on
disk for later processes.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from quietsky.noise import NPD_VALID_RANGE_FT
from quietsky.sim.lateral import MIN_SPEED_MPS
from quietsky.sim.motion import StepMotion
from quietsky.units import ISA_G0_MPS2, M_TO_FT, PAPER_M_TO_FT

_PI = np.pi
_TWO_PI = 2.0 * np.pi


@numba.njit(cache=True, inline="always")
def _sign(x):  # np.sign
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    if x == 0.0:
        return 0.0
    return x  # nan


@numba.njit(cache=True, inline="always")
def _min(a, b):  # np.minimum: nan propagates
    if a != a:
        return a
    return a if a <= b else b


@numba.njit(cache=True, inline="always")
def _max(a, b):  # np.maximum: nan propagates
    if a != a:
        return a
    return a if a >= b else b


@numba.njit(cache=True, inline="always")
def _mod(a, b):  # np.remainder / np.mod for floats (numpy's npy_divmod)
    m = np.fmod(a, b)
    if m != 0.0:
        if (b < 0.0) != (m < 0.0):
            m += b
    else:
        m = math.copysign(0.0, b)
    return m


@numba.njit(cache=True, inline="always")
def _interp(x, xp, fp, slopes):  # np.interp on an ascending grid (its branches and formula)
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


@numba.njit(cache=True)
def _advance(
    act, route, leg, s_m, x_m, y_m, hdg_rad, ux, uy, aimed, switch_s_m, hold, alt_m, vs_mps,
    gs_mps, target_m, tas0, limit_m,
    leg_end_xy, leg_next, leg_s1, leg_rest, route_length, antic_factor,
    alt_grid, tas_grid, tas_slopes,
    dt_s, S, vs_max, vz_accel, capture, residual, h_accel, tan_bank, min_speed, g0,
):  # fmt: skip
    E, W = act.shape
    T = dt_s * S
    o_s = np.empty((E, W))
    o_x = np.empty((E, W))
    o_y = np.empty((E, W))
    o_alt = np.empty((E, W))
    o_vs = np.empty((E, W))
    o_gs = np.empty((E, W))
    arrived = np.zeros((E, W), dtype=np.bool_)
    k_last = np.empty((E, W), dtype=np.int64)
    row = np.full((E, W), -1, dtype=np.int64)
    n = 0
    for e in range(E):
        for a in range(W):
            t0 = tas0[e, a]
            cruising = (
                act[e, a]
                and aimed[e, a]
                and s_m[e, a] + t0 * T < switch_s_m[e, a]
                and alt_m[e, a] == target_m[e, a]
                and vs_mps[e, a] == 0
                and gs_mps[e, a] == t0
            )
            run = t0 * T if cruising else 0.0
            o_s[e, a] = s_m[e, a] + run
            o_x[e, a] = x_m[e, a] + ux[e, a] * run
            o_y[e, a] = y_m[e, a] + uy[e, a] * run
            o_alt[e, a] = alt_m[e, a]
            o_vs[e, a] = 0.0 if cruising else vs_mps[e, a]
            o_gs[e, a] = gs_mps[e, a]
            k_last[e, a] = S - 1 if act[e, a] else -1
            if cruising:
                if o_s[e, a] > limit_m[e, a]:
                    arrived[e, a] = True
                    for k in range(S):
                        run = t0 * (dt_s * (k + 1.0))
                        if s_m[e, a] + run > limit_m[e, a]:
                            break
                    k_last[e, a] = k
                    o_s[e, a] = s_m[e, a] + run
                    o_x[e, a] = x_m[e, a] + ux[e, a] * run
                    o_y[e, a] = y_m[e, a] + uy[e, a] * run
            elif act[e, a]:
                row[e, a] = n
                n += 1

    ce = np.empty(n, dtype=np.int64)
    ca = np.empty(n, dtype=np.int64)
    p_s = np.empty((S, n))
    p_alt = np.empty((S, n))
    p_x = np.empty((S, n))
    p_y = np.empty((S, n))
    vs_p = np.empty(S)
    gs_p = np.empty(S)
    t_e = np.empty(n, dtype=np.int64)
    t_a = np.empty(n, dtype=np.int64)
    t_h = np.empty(n)
    t_leg = np.empty(n, dtype=np.int64)
    t_aimed = np.empty(n, dtype=np.bool_)
    t_switch = np.empty(n)
    m = 0
    g_tan = g0 * tan_bank
    g_tan_dt = g_tan * dt_s
    cap = capture * dt_s * vs_max
    acc_vs = vz_accel * dt_s  # the vertical speed's change per substep
    acc_h = h_accel * dt_s
    for e in range(E):
        for a in range(W):
            c = row[e, a]
            if c < 0:
                continue
            ce[c] = e
            ca[c] = a
            # vertical profile (kinematics.vertical_profile / vertical_profile_residual)
            tgt = target_m[e, a]
            if residual:
                alt = alt_m[e, a]
                vs = vs_mps[e, a]
                for k in range(S):
                    delta = tgt - alt
                    level = delta == 0.0
                    snap = (not level) and abs(delta) <= cap
                    want = 0.0 if (level or snap) else _sign(delta) * vs_max
                    vs = vs + _min(_max(want - vs, -acc_vs), acc_vs)
                    if level:
                        pass
                    elif snap:
                        alt = tgt
                    else:
                        alt = alt + vs * dt_s
                    p_alt[k, c] = alt
                    vs_p[k] = vs
            else:
                alt0 = alt_m[e, a]
                delta = tgt - alt0
                direction = _sign(delta)
                absvs = abs(vs_mps[e, a])
                csum = 0.0
                for k in range(S):
                    speed = _min(absvs + acc_vs * (k + 1.0), vs_max)
                    csum = csum + speed
                    travel = dt_s * csum
                    before = abs(delta) - (travel - dt_s * speed)
                    if before <= cap:
                        p_alt[k, c] = tgt
                        vs_p[k] = 0.0
                    else:
                        p_alt[k, c] = alt0 + direction * travel
                        vs_p[k] = direction * speed
            # ground speed profile (kinematics.ground_speed_profile)
            g_0 = gs_mps[e, a]
            for k in range(S):
                tas_k = _interp(p_alt[k, c], alt_grid, tas_grid, tas_slopes)
                if math.isinf(h_accel):
                    gs_p[k] = tas_k
                else:
                    gs_p[k] = _min(g_0 + acc_h * (k + 1.0), tas_k)
            # lateral (motion._lateral, lateral.fly)
            s0 = s_m[e, a]
            x0 = x_m[e, a]
            y0 = y_m[e, a]
            hold_k = hold[e, a]
            csum = 0.0
            for k in range(S):
                csum = csum + gs_p[k]
                run = csum * dt_s
                p_s[k, c] = 0.0 if hold_k else s0 + run
                p_x[k, c] = x0 + ux[e, a] * run
                p_y[k, c] = y0 + uy[e, a] * run
            straight = hold_k or (aimed[e, a] and s0 + run < switch_s_m[e, a])
            if not straight:
                x = x0
                y = y0
                h = hdg_rad[e, a]
                g = leg[e, a]
                sw = switch_s_m[e, a]
                r = route[e, a]
                wx = leg_end_xy[g, 0]
                wy = leg_end_xy[g, 1]
                has_next = leg_next[g] >= 0
                antic = leg_s1[g] - sw if has_next else -1.0
                antic2 = math.copysign(antic * antic, antic)
                onto = False
                switch = False
                for k in range(S):
                    sp = gs_p[k]
                    limit = g_tan_dt / _max(sp, min_speed)
                    radius = (sp * sp) / g_tan
                    step = sp * dt_s
                    passed2 = 4.0 * (radius * radius)
                    b = math.atan2(wx - x, wy - y)
                    delta = _mod(b - h + _PI, _TWO_PI) - _PI
                    onto = abs(delta) <= limit
                    h = b if onto else h + math.copysign(limit, delta)
                    sin_h = math.sin(h)
                    cos_h = math.cos(h)
                    x = x + step * sin_h
                    y = y + step * cos_h
                    dx = wx - x
                    dy = wy - y
                    d2 = dx * dx + dy * dy
                    behind = (dx * sin_h + dy * cos_h < 0.0) and d2 < passed2
                    switch = has_next and (d2 < antic2 or behind)
                    if switch:
                        g = leg_next[g]
                        if leg_next[g] >= 0:
                            sw = leg_s1[g] - radius * antic_factor[g]
                        else:
                            sw = np.inf
                        wx = leg_end_xy[g, 0]
                        wy = leg_end_xy[g, 1]
                        has_next = leg_next[g] >= 0
                        antic = leg_s1[g] - sw if has_next else -1.0
                        antic2 = math.copysign(antic * antic, antic)
                    p_x[k, c] = x
                    p_y[k, c] = y
                    # Network.progress with the leg active after this substep
                    d = math.hypot(leg_end_xy[g, 0] - x, leg_end_xy[g, 1] - y)
                    p_s[k, c] = _max(route_length[r] - leg_rest[g] - d, 0.0)
                t_e[m] = e
                t_a[m] = a
                t_h[m] = _PI - _mod(_PI - h, _TWO_PI)
                t_leg[m] = g
                t_aimed[m] = onto and not switch
                t_switch[m] = sw
                m += 1
            # arrival and the end of the step
            lim = limit_m[e, a]
            k_fin = S - 1
            for k in range(S):
                if p_s[k, c] > lim:
                    arrived[e, a] = True
                    k_fin = k
                    break
            k_last[e, a] = k_fin
            o_s[e, a] = p_s[k_fin, c]
            o_x[e, a] = p_x[k_fin, c]
            o_y[e, a] = p_y[k_fin, c]
            o_alt[e, a] = p_alt[k_fin, c]
            o_vs[e, a] = vs_p[k_fin]
            o_gs[e, a] = gs_p[k_fin]
    t_ux = np.empty(m)
    t_uy = np.empty(m)
    for i in range(m):
        t_ux[i] = math.sin(t_h[i])
        t_uy[i] = math.cos(t_h[i])
    return (
        o_s, o_x, o_y, o_alt, o_vs, o_gs, arrived, k_last, row, ce, ca, p_s, p_alt, p_x, p_y,
        t_e[:m], t_a[:m], t_h[:m], t_leg[:m], t_aimed[:m], t_switch[:m], t_ux, t_uy,
    )  # fmt: skip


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
        self._npd = None
        self._power = None

    def _npd_params(self, curve) -> np.ndarray:
        if self._npd is None:
            lo, hi = NPD_VALID_RANGE_FT
            lg_hi = np.log10(hi)
            slope = curve.b + 2.0 * curve.c * lg_hi
            self._npd = np.array([M_TO_FT, lo, hi, curve.a, curve.b, curve.c, lg_hi, slope])
        return self._npd

    def energy(self, sim, mo: StepMotion, hi: int) -> None:
        """``Simulator._energy``, compiled: the battery energy of the step per aircraft."""
        if self._power is None:
            self._power = power_params(sim.power)
        st, ms = sim.state, sim.metrics
        _energy(
            mo.act, mo.row, mo.k_last, st.gs_mps[:, :hi], mo.gs_mps, mo.alt0_m, mo.alt_m,
            st.layer[:, :hi], st.ac[:, :hi], sim.layer_step_energy_j[0],
            sim.layer_step_energy_j[1], ms.energy_j, ms.energy_change_j,
            sim.step_energy_change_j[:, :hi], float(mo.dt_s), int(mo.substeps), self._power,
        )  # fmt: skip

    def apply_commands(self, sim, a, act, hi: int) -> None:
        """``Simulator._apply_commands``, compiled."""
        st = sim.state
        apply_commands(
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
        return close_pairs(
            fe, fa, x, y, alt_m[fe, fa], float(radius_h_m), float(radius_v_m), rank_key
        )

    @staticmethod
    def drop_pairs(gone, *pairs):
        """The neighbour list's ``CAND_FIELDS`` arrays without the pairs of freed slots."""
        return drop_pairs(gone, *pairs)

    @staticmethod
    def refresh_pairs(ce, ci, cj, A, x, y, alt):
        """The neighbour list's flat indices and separations (``Simulator._update_neighbours``)."""
        return refresh_pairs(ce, ci, cj, int(A), x, y, alt)

    def cruise_inputs(self, sim, hi: int):
        """``level_tas_mps`` and ``limit_m`` of ``Simulator._move`` (the same values)."""
        st, net = sim.state, sim.net
        return cruise_inputs(
            st.layer[:, :hi], sim.layer_tas_mps, st.route[:, :hi], net.route_length_m,
            float(sim.goal_m),
        )  # fmt: skip

    def paper_los_sample(self, sim, hi: int, flag, acted) -> None:
        """:func:`quietsky.metrics.sample_paper_los`, compiled."""
        ms = sim.metrics
        paper_los_sample(
            flag, acted, ms.paper_flag[:, :hi], ms.paper_los_events, ms.paper_los_seconds,
            float(sim.config.decision_interval_s),
        )  # fmt: skip

    def paper_altitude_sample(self, sim, first_step, hi: int) -> None:
        """``Simulator._sample_paper_altitude``, compiled."""
        st = sim.state
        paper_altitude_sample(
            st.used, st.finished, st.t_spawn_s, st.t_s, st.acted, first_step, st.layer,
            sim.metrics.paper_alt_counts, int(hi),
        )  # fmt: skip

    def paper_los_flags(self, sim, hi: int, near, zi, own):
        """The LOS flags of ``Simulator._paper_samples``, compiled."""
        st, net = sim.state, sim.net
        ce, ci, cj, _ = near
        return paper_los_flags(
            ce, ci, cj, st.x_m[:, :hi], st.y_m[:, :hi], st.alt_m[:, :hi], zi, net.zb_link_paper,
            net.link_reverse, st.route[:, :hi], st.leg[:, :hi], own, float(sim.d_los_m**2),
            net.suffix_hits, net.route_segs, net.route_leg_first, net.leg_last,
            self.leg_end_xy, net.route_legs_xy_m,
        )  # fmt: skip

    def clean_los(self, sim, mo: StepMotion, near) -> None:
        """``Simulator._clean_los``, compiled: continuous LOS over the substeps of the pairs
        ``near`` that can reach d_los (into ``sim.metrics`` and the neighbour list's flags)."""
        pe, pi, pj, idx = near
        ms = sim.metrics
        _clean_los(
            pe, pi, pj, idx, mo.act, mo.row, mo.k_last, mo.x0_m, mo.y0_m, mo.alt0_m, mo.ux,
            mo.uy, mo.tas0_mps, mo.x_prof_m, mo.y_prof_m, mo.alt_prof_m, sim.state.cand_los,
            ms.los_events, ms.los_seconds, ms.min_sep_m, float(mo.dt_s), int(mo.substeps),
            float(sim.d_los_m),
        )  # fmt: skip

    def paper_noise(self, sim, hi: int, act, zi) -> None:
        """The zone-noise sample of ``Simulator._paper_samples``, compiled (each aircraft's
        :func:`quietsky.metrics.paper_energy`, then :func:`quietsky.metrics.sample_paper_noise`)."""
        st, ms, net = sim.state, sim.metrics, sim.net
        c = sim.curve
        npd = np.array([PAPER_M_TO_FT, sim.paper_gate_ft, c.a, c.b, c.c])
        _paper_noise(
            act, st.alt_m[:, :hi], st.target_alt_m[:, :hi], st.layer[:, :hi], zi, net.zb_vport,
            net.zb_link_paper, int(net.num_vertiports), sim.layer_paper_energy,
            net.zone_ambient_db, ms.paper_zone_sum, ms.paper_zone_count, npd,
        )  # fmt: skip

    def clean_exposure(self, sim, mo: StepMotion, hi: int) -> np.ndarray:
        """``Simulator._clean_exposure``, compiled: the clean altitude time and noise passages
        of the step (into ``sim.metrics``); returns the final zone intervals [E, W]."""
        st, ms, net = sim.state, sim.metrics, sim.net
        return _clean_exposure(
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
         t_e, t_a, t_h, t_leg, t_aimed, t_switch, t_ux, t_uy) = _advance(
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
        return StepMotion(
            substeps=int(substeps),
            dt_s=dt_s,
            act=act,
            route=route,
            s0_m=s_m,
            x0_m=x_m,
            y0_m=y_m,
            ux=ux,
            uy=uy,
            alt0_m=alt_m,
            tas0_mps=level_tas_mps,
            s_m=o_s,
            x_m=o_x,
            y_m=o_y,
            nav_e=t_e,
            nav_a=t_a,
            nav=nav,
            alt_m=o_alt,
            vs_mps=o_vs,
            gs_mps=o_gs,
            arrived=arrived,
            k_last=k_last,
            row=row,
            s_prof_m=p_s,
            alt_prof_m=p_alt,
            x_prof_m=p_x,
            y_prof_m=p_y,
        )


# -- the clean protocol's exposure (Simulator._clean_exposure) -----------------------------------


@numba.njit(cache=True, inline="always")
def _search_right(v, x):  # np.searchsorted(v, x, side="right")
    lo, hi = 0, v.size
    while lo < hi:
        mid = (lo + hi) // 2
        if v[mid] <= x:
            lo = mid + 1
        else:
            hi = mid
    return lo


@numba.njit(cache=True, inline="always")
def _search_left(v, x):  # np.searchsorted(v, x, side="left")
    lo, hi = 0, v.size
    while lo < hi:
        mid = (lo + hi) // 2
        if v[mid] < x:
            lo = mid + 1
        else:
            hi = mid
    return lo


@numba.njit(cache=True, inline="always")
def _exposure_rate(alt, npd):  # metrics.exposure_rate: 10^(SEL/10), NPD range handling
    m_to_ft, lo, hi, a, b, c, lg_hi, slope = (
        npd[0],
        npd[1],
        npd[2],
        npd[3],
        npd[4],
        npd[5],
        npd[6],
        npd[7],
    )
    d = alt * m_to_ft
    lg = np.log10(_min(_max(d, lo), hi))
    level = a + b * lg + c * lg * lg
    if d > hi:
        level = level + slope * (np.log10(_max(d, hi)) - lg_hi)
    return np.power(10.0, level / 10.0)


@numba.njit(cache=True)
def _clean_exposure(
    act, row, k_last, route, s_fin, s0, tas0, alt_prof, s_prof, layer, zi0,
    visit_zone, visit_energy, visit_dur, alt_seconds, zone_energy, zone_events,
    zb_key, spacing, zb_zone, layer_exposure, mids, layer0_m, npd, dt, S,
):  # fmt: skip
    E, W = act.shape
    n = alt_prof.shape[1]
    nb = alt_seconds.shape[1]
    zi1 = np.empty((E, W), dtype=np.int64)
    # altitude time of the step, summed in the reference's order (cruising slots, then the
    # profiles' flying substeps substep by substep), then added
    add = np.zeros((E, nb))
    rate_p = np.empty((S, n))
    bins_p = np.empty((S, n), dtype=np.int64)
    col_e = np.empty(n, dtype=np.int64)
    kl = np.empty(n, dtype=np.int64)
    for e in range(E):
        for a in range(W):
            c = row[e, a]
            if c >= 0:
                col_e[c] = e
                kl[c] = k_last[e, a]
            elif act[e, a]:
                add[e, 1 + layer[e, a]] += (k_last[e, a] + 1) * dt
    for k in range(S):
        for c in range(n):
            alt = alt_prof[k, c]
            rate_p[k, c] = _exposure_rate(alt, npd)
            if alt < layer0_m - 1.0:
                bins_p[k, c] = 0
            else:
                bins_p[k, c] = 1 + _search_left(mids, alt)
    # (the profile substeps in [S, n] order: substep-major)
    for k in range(S):
        for c in range(n):
            if k <= kl[c]:
                add[col_e[c], bins_p[k, c]] += dt
    for e in range(E):
        for b in range(nb):
            alt_seconds[e, b] += add[e, b]

    zs = np.empty(S + 1, dtype=np.int64)
    en = np.empty(S + 1)
    cnt = np.empty(S + 1, dtype=np.int64)
    for e in range(E):
        for a in range(W):
            key = route[e, a] * spacing + s_fin[e, a]
            z1 = _search_right(zb_key, key) - 1
            zi1[e, a] = z1
            if not act[e, a]:
                continue
            c = row[e, a]
            nf = k_last[e, a] + 1
            if c < 0:
                energy = layer_exposure[layer[e, a]] * (dt * nf)
            else:
                energy = (rate_p[0, c] * dt) * (1.0 if k_last[e, a] >= 0 else 0.0)
                for k in range(1, S):
                    energy = energy + (rate_p[k, c] * dt) * (1.0 if k <= k_last[e, a] else 0.0)
            z0 = zi0[e, a]
            v0 = visit_zone[e, a]
            if z1 == z0 and v0 == zb_zone[z0]:  # no zone change: extend the open passage
                visit_energy[e, a] += energy
                visit_dur[e, a] += nf * dt
                continue
            # substep by substep (metrics.step_passages over StepMotion.track)
            seg = 0
            prev = v0
            zs[0] = v0
            en[0] = 0.0
            cnt[0] = 0
            for k in range(S):
                if c >= 0:
                    s_k = s_prof[k, c]
                    r_k = rate_p[k, c]
                else:
                    s_k = s0[e, a] + tas0[e, a] * (dt * (k + 1.0))
                    r_k = layer_exposure[layer[e, a]]
                zone_k = zb_zone[_search_right(zb_key, route[e, a] * spacing + s_k) - 1]
                if k <= k_last[e, a]:
                    if zone_k != prev:
                        seg += 1
                        zs[seg] = zone_k
                        en[seg] = 0.0
                        cnt[seg] = 0
                    en[seg] += r_k * dt
                    cnt[seg] += 1
                prev = zone_k
            en[0] += visit_energy[e, a]
            for g in range(seg + 1):
                du = cnt[g] * dt
                if g == 0:
                    du += visit_dur[e, a]
                if g < seg and zs[g] >= 0 and du > 0:
                    zone_energy[e, zs[g]] += en[g] / du
                    zone_events[e, zs[g]] += 1
                if g == seg:
                    visit_zone[e, a] = zs[g]
                    visit_energy[e, a] = en[g]
                    visit_dur[e, a] = du
    return zi1


# -- the battery energy of the step (Simulator._energy, quietsky.energy.step_energy_j) ----------


def power_params(p) -> np.ndarray:
    """The constants of :func:`quietsky.energy.step_energy_j` for ``p`` (a
    :class:`~quietsky.energy.RotorcraftPower`), computed as it computes them."""
    from quietsky.units import ISA_G0_MPS2 as G0
    from quietsky.units import ISA_LAPSE_KPM, ISA_P0_PA, ISA_R_JKGK, ISA_T0_K

    return np.array(
        [
            ISA_T0_K,
            ISA_LAPSE_KPM,
            ISA_P0_PA,
            -G0 / (ISA_LAPSE_KPM * ISA_R_JKGK),
            ISA_R_JKGK,
            p.disk_loading_pa,
            p.induced_power_factor * p.weight_n,
            p.tip_speed_mps,
            p.solidity * p.profile_drag_coefficient / 8.0,
            p.disk_area_m2,
            p.tip_speed_mps**3,
            p.parasite_area_m2,
            p.weight_n,
            p.descent_floor,
            p.efficiency,
            1.0 if p.regeneration else 0.0,
            3.0,
        ]
    )


@numba.njit(cache=True, inline="always")
def _step_energy(v, alt0, alt1, flown, pp):  # energy.step_energy_j for one slot
    dh = alt1 - alt0
    alt = 0.5 * (alt0 + alt1)
    t = pp[0] + pp[1] * alt
    pres = pp[2] * np.power(t / pp[0], pp[3])
    rho = pres / (pp[4] * (pp[0] + pp[1] * alt))
    vh = np.sqrt(pp[5] / (2.0 * rho))
    v2 = v * v
    vh2 = vh * vh
    vi = vh2 / np.sqrt(0.5 * v2 + np.sqrt(0.25 * v2 * v2 + vh2 * vh2))
    mu = v / pp[7]
    induced = pp[6] * vi
    profile = pp[8] * rho * pp[9] * pp[10] * (1.0 + 4.65 * mu * mu)
    parasite = 0.5 * rho * pp[11] * np.power(v, pp[16])
    level = induced + profile + parasite
    level_j = level * flown
    shaft_j = level_j + pp[12] * dh
    if pp[15] == 0.0 and dh < 0.0:
        shaft_j = _max(shaft_j, pp[13] * level_j)
    total = shaft_j / pp[14] if shaft_j >= 0.0 else shaft_j * pp[14]
    return total, total - level_j / pp[14]


@numba.njit(cache=True)
def _energy(
    act, row, k_last, gs0, gs1, alt0, alt1, layer, ac, table_total, table_change,
    energy_j, energy_change_j, step_change, dt, S, pp,
):  # fmt: skip
    E, W = act.shape
    for e in range(E):
        for a in range(W):
            step_change[e, a] = 0.0
            if not act[e, a] or k_last[e, a] < 0:
                continue
            if row[e, a] < 0 and k_last[e, a] == S - 1:
                total = table_total[layer[e, a]]
                change = table_change[layer[e, a]]
            else:
                speed = 0.5 * (gs0[e, a] + gs1[e, a])
                flown = (k_last[e, a] + 1) * dt
                total, change = _step_energy(speed, alt0[e, a], alt1[e, a], flown, pp)
            i = ac[e, a]
            energy_j[e, i] += total
            energy_change_j[e, i] += change
            step_change[e, a] = change


# -- continuous LOS over the substeps (Simulator._clean_los, separation.los_in_interval) --------


@numba.njit(cache=True, inline="always")
def _slot_position(k, e, a, act, row, k_last, x0, y0, alt0, ux, uy, tas0, xp, yp, altp, dt):
    """StepMotion.positions of slot (e, a) at substep k: x, y, alt, flying."""
    c = row[e, a]
    if c >= 0:
        x, y, alt = xp[k, c], yp[k, c], altp[k, c]
    else:
        run = tas0[e, a] * (dt * (k + 1.0))
        x = x0[e, a] + ux[e, a] * run
        y = y0[e, a] + uy[e, a] * run
        alt = alt0[e, a]
    return x, y, alt, act[e, a] and k <= k_last[e, a]


@numba.njit(cache=True, inline="always")
def _clip01(x):  # np.clip(x, 0.0, 1.0)
    return _min(_max(x, 0.0), 1.0)


@numba.njit(cache=True)
def _clean_los(
    pe, pi, pj, idx, act, row, k_last, x0, y0, alt0, ux, uy, tas0, xp, yp, altp,
    cand_los, los_events, los_seconds, min_sep, dt, S, d_los,
):  # fmt: skip
    E = los_events.shape[0]
    seconds = np.zeros(E)
    d_los2 = d_los * d_los
    for p in range(pe.size):
        e, i, j = pe[p], pi[p], pj[p]
        rx = x0[e, i] - x0[e, j]
        ry = y0[e, i] - y0[e, j]
        rz = alt0[e, i] - alt0[e, j]
        start_in = cand_los[idx[p]]
        onsets = 0
        los_s = 0.0
        d_lo = np.inf
        end_in = False
        for k in range(S):
            xi, yi, zi, fi = _slot_position(
                k, e, i, act, row, k_last, x0, y0, alt0, ux, uy, tas0, xp, yp, altp, dt
            )
            xj, yj, zj, fj = _slot_position(
                k, e, j, act, row, k_last, x0, y0, alt0, ux, uy, tas0, xp, yp, altp, dt
            )
            sx, sy, sz = xi - xj, yi - yj, zi - zj
            both = fi and fj
            # los_in_interval from (rx, ry, rz) to (sx, sy, sz)
            wx, wy, wz = sx - rx, sy - ry, sz - rz
            ww = wx * wx + wy * wy + wz * wz
            b = rx * wx + ry * wy + rz * wz
            c = rx * rx + ry * ry + rz * rz
            moving = ww > 0
            safe_ww = ww if moving else 1.0
            u = _clip01(-b / safe_ww) if moving else 0.0
            px, py, pz = rx + wx * u, ry + wy * u, rz + wz * u
            d_min = np.sqrt(px * px + py * py + pz * pz)
            c0 = c - d_los2
            disc = b * b - ww * c0
            root = np.sqrt(_max(disc, 0.0))
            span = _clip01((root - b) / safe_ww) - _clip01((-b - root) / safe_ww)
            if moving:
                frac = span if disc > 0 else 0.0
            else:
                frac = 1.0 if c0 < 0 else 0.0
            t_los = frac * dt
            # onsets, time in LOS, minimum separation (Simulator._clean_los)
            if both and d_min < d_los and not start_in:
                onsets += 1
            v = t_los if both else 0.0
            los_s = v if k == 0 else los_s + v
            d_lo = min(d_lo, d_min if both else np.inf)
            end_in = both and (sx * sx + sy * sy + sz * sz < d_los2)
            start_in = end_in
            rx, ry, rz = sx, sy, sz
        los_events[e] += onsets
        seconds[e] += los_s
        if d_lo < min_sep[e]:
            min_sep[e] = d_lo
        cand_los[idx[p]] = end_in
    for e in range(E):
        los_seconds[e] += seconds[e]


# -- the paper protocol's zone noise sample (Simulator._paper_samples, metrics.sample_paper_noise)


@numba.njit(cache=True)
def _paper_noise(
    act, alt, target, layer, zi, zb_vport, zb_link, n_vport, layer_energy, ambient,
    zone_sum, zone_count, npd,
):  # fmt: skip
    E, W = act.shape
    Z = zone_sum.shape[1]
    m_to_ft, gate, a_, b_, c_ = npd[0], npd[1], npd[2], npd[3], npd[4]
    total = np.zeros(Z)
    for e in range(E):
        total[:] = 0.0
        for a in range(W):  # vertiport zones, then link zones (disjoint zone ranges)
            if not act[e, a]:
                continue
            if alt[e, a] == target[e, a]:
                en = layer_energy[layer[e, a]]
            else:  # metrics.paper_energy
                z_ft = alt[e, a] * m_to_ft
                if z_ft >= gate:
                    lg = np.log10(z_ft)
                    en = np.power(10.0, (a_ + b_ * lg + c_ * lg * lg) / 10.0)
                else:
                    en = 1.0
            v = zb_vport[zi[e, a]]
            if v >= 0:
                total[v] += en
            lk = zb_link[zi[e, a]]
            if lk >= 0:
                total[lk + n_vport] += en
        for z in range(Z):
            if total[z] != 0.0:
                inc = _max(10.0 * np.log10(total[z]) - ambient[z], 0.0)
                if inc > 0:
                    zone_sum[e, z] += inc
                    zone_count[e, z] += 1


# -- the altitude commands (Simulator._apply_commands) -----------------------------------------


@numba.njit(cache=True)
def apply_commands(
    a, act, alt, target, layer, last_action, last_effective, began_climb, changes, layers_m
):  # fmt: skip
    """Apply the commands ``a`` [E, W] of the slots in ``act`` that are level (the first W
    slots of the state arrays)."""
    E, W = a.shape
    top = layers_m.size - 1
    for e in range(E):
        n = 0
        for s in range(W):
            lv = act[e, s] and alt[e, s] == target[e, s]
            old = np.int64(layer[e, s])
            new = min(max(old + np.int64(a[e, s]) - 1, 0), top)
            moved = lv and new != old
            n += moved
            began_climb[e, s] = moved and new > old
            if lv:
                layer[e, s] = new
                last_effective[e, s] = a[e, s] if moved else 1
            if moved:
                target[e, s] = layers_m[new]
            if act[e, s]:
                last_action[e, s] = a[e, s]
        changes[e] += n


# -- the neighbour list (separation.close_pairs, Simulator._update_neighbours) ----------------


@numba.njit(cache=True)
def close_pairs(fe, fa, x, y, alt, radius_h, radius_v, rank_key):
    """:func:`quietsky.sim.separation.close_pairs` on the masked points ``(fe, fa)`` with
    positions ``x, y, alt`` [n]: the same pairs in the same order. ``rank_key`` [n] is its
    (env, x) key; ranks break ties by index (a stable sort)."""
    n = fe.size
    xmin = x.min()
    ymin = y.min()
    cx = np.empty(n, dtype=np.int64)
    cy = np.empty(n, dtype=np.int64)
    for p in range(n):
        cx[p] = np.int64(np.floor((x[p] - xmin) / radius_h))
        cy[p] = np.int64(np.floor((y[p] - ymin) / radius_h)) + 1
    rows = cy.max() + 2
    cols = cx.max() + 2
    key = (fe * cols + cx) * rows + cy
    order = np.argsort(key, kind="mergesort")
    ks = key[order]
    r2 = radius_h * radius_h
    check_v = np.isfinite(radius_v)
    cap = 16 * n + 16
    pp = np.empty(cap, dtype=np.int64)
    qq = np.empty(cap, dtype=np.int64)
    m = 0
    for u in range(n):
        for c in range(5):  # own cell (later points), then the half stencil
            if c == 0:
                lo, hi = u + 1, np.searchsorted(ks, ks[u], side="right")
            else:
                dcx = 0 if c == 1 else 1
                dcy = 1 if c == 1 else c - 3
                t = ks[u] + dcx * rows + dcy
                lo = np.searchsorted(ks, t, side="left")
                hi = np.searchsorted(ks, t, side="right")
            for v in range(lo, hi):
                p, q = order[u], order[v]
                dx = x[p] - x[q]
                dy = y[p] - y[q]
                if not dx * dx + dy * dy < r2:
                    continue
                if check_v and not abs(alt[p] - alt[q]) < radius_v:
                    continue
                if m == cap:
                    cap *= 2
                    pp2 = np.empty(cap, dtype=np.int64)
                    qq2 = np.empty(cap, dtype=np.int64)
                    pp2[:m] = pp[:m]
                    qq2[:m] = qq[:m]
                    pp, qq = pp2, qq2
                pp[m] = p
                qq[m] = q
                m += 1
    rank = np.empty(n, dtype=np.int64)
    by_x = np.argsort(rank_key, kind="mergesort")
    for r in range(n):
        rank[by_x[r]] = r
    pair_key = np.empty(m, dtype=np.int64)
    for k in range(m):
        rp, rq = rank[pp[k]], rank[qq[k]]
        pair_key[k] = min(rp, rq) * n + max(rp, rq)
    srt = np.argsort(pair_key)  # unique keys: any sort gives this order
    ce = np.empty(m, dtype=np.int64)
    ci = np.empty(m, dtype=np.int64)
    cj = np.empty(m, dtype=np.int64)
    for k in range(m):
        p, q = pp[srt[k]], qq[srt[k]]
        ce[k] = fe[p]
        ci[k] = min(fa[p], fa[q])
        cj[k] = max(fa[p], fa[q])
    return ce, ci, cj


@numba.njit(cache=True)
def refresh_pairs(ce, ci, cj, A, x, y, alt):
    """Flat slot indices and current separations of the listed pairs (flat state arrays)."""
    m = ce.size
    fi = np.empty(m, dtype=np.int64)
    fj = np.empty(m, dtype=np.int64)
    d2 = np.empty(m)
    dz = np.empty(m)
    for k in range(m):
        a = ce[k] * A + ci[k]
        b = ce[k] * A + cj[k]
        fi[k] = a
        fj[k] = b
        dx = x[a] - x[b]
        dy = y[a] - y[b]
        d2[k] = dx * dx + dy * dy
        dz[k] = alt[a] - alt[b]
    return fi, fj, d2, dz


@numba.njit(cache=True)
def cruise_inputs(layer, layer_tas, route, route_length, goal_m):
    """The cruise TAS at each slot's layer and the progress beyond which it has arrived
    (``Simulator._move``'s two gathers, in one pass)."""
    E, W = layer.shape
    tas0 = np.empty((E, W))
    limit = np.empty((E, W))
    for e in range(E):
        for a in range(W):
            tas0[e, a] = layer_tas[layer[e, a]]
            limit[e, a] = route_length[route[e, a]] - goal_m
    return tas0, limit


# -- the paper protocol's decision-time samples (metrics.sample_paper_los / _altitude) ---------


@numba.njit(cache=True)
def paper_los_sample(flag, acted, paper_flag, events, seconds, interval_s):
    """:func:`quietsky.metrics.sample_paper_los` (the first W slots of ``paper_flag``)."""
    E, W = flag.shape
    for e in range(E):
        onsets = 0
        flagged = 0
        for a in range(W):
            f = flag[e, a]
            onsets += f and not paper_flag[e, a]
            flagged += f
            paper_flag[e, a] = f and acted[e, a]
        events[e] += onsets
        seconds[e] += flagged * interval_s


@numba.njit(cache=True)
def paper_altitude_sample(used, finished, t_spawn, t_s, acted, first_step, layer, counts, hi):
    """:meth:`Simulator._sample_paper_altitude` and :func:`quietsky.metrics.sample_paper_altitude`:
    key 0 on the ground (and in the creation step, ``first_step`` [E, W1]), else 1 + layer."""
    E = used.shape[0]
    w1 = first_step.shape[1]
    for e in range(E):
        if finished[e]:
            continue
        for a in range(hi):
            if not (used[e, a] and t_spawn[e, a] < t_s[e]):
                continue
            ground = not acted[e, a] or (a < w1 and first_step[e, a])
            counts[e, 0 if ground else 1 + np.int64(layer[e, a])] += 1


# -- the paper protocol's LOS flags (Simulator._paper_samples, separation filters) -------------


@numba.njit(cache=True, inline="always")
def _point_segment_distance(px, py, ax, ay, bx, by):  # geometry.point_segment_distance_m
    dx, dy = bx - ax, by - ay
    ll = dx * dx + dy * dy
    t = ((px - ax) * dx + (py - ay) * dy) / ll if ll > 0 else 0.0
    t = _min(_max(t, 0.0), 1.0)
    return math.hypot(px - (ax + t * dx), py - (ay + t * dy))


@numba.njit(cache=True)
def _segments_intersect(p1x, p1y, p2x, p2y, q1x, q1y, q2x, q2y, tol):
    """:func:`quietsky.geometry.segments_intersect` for one pair of segments."""
    rx, ry = p2x - p1x, p2y - p1y
    sx, sy = q2x - q1x, q2y - q1y
    o1 = rx * (q1y - p1y) - ry * (q1x - p1x)
    o2 = rx * (q2y - p1y) - ry * (q2x - p1x)
    o3 = sx * (p1y - q1y) - sy * (p1x - q1x)
    o4 = sx * (p2y - q1y) - sy * (p2x - q1x)
    if o1 * o2 < 0 and o3 * o4 < 0:
        return True
    d = _point_segment_distance(q1x, q1y, p1x, p1y, p2x, p2y)
    d = _min(d, _point_segment_distance(q2x, q2y, p1x, p1y, p2x, p2y))
    d = _min(d, _point_segment_distance(p1x, p1y, q1x, q1y, q2x, q2y))
    d = _min(d, _point_segment_distance(p2x, p2y, q1x, q1y, q2x, q2y))
    return d <= tol


@numba.njit(cache=True)
def _paths_meet(suffix, route_segs, route_first, leg_last, g, rh, h, include_current):
    """:func:`quietsky.segments.paths_meet` for one pair."""
    G = suffix.shape[0] - 1
    if include_current:
        row = g
        k0 = h - route_first[rh]
    else:
        row = g + 1 if g < leg_last[g] else G
        k0 = h - route_first[rh] + 1
    for k in range(route_segs.shape[1]):
        v = route_segs[rh, k]
        if k >= k0 and v >= 0:
            word = suffix[row, v >> 6]
            if (word >> np.uint64(v & 63)) & np.uint64(1):
                return True
    return False


@numba.njit(cache=True)
def _remaining_paths_intersect(
    ri, gi, xi, yi, rj, gj, xj, yj, suffix, route_segs, route_first, leg_last, leg_end_xy,
    route_legs_xy,
):  # fmt: skip
    """:func:`quietsky.sim.separation.remaining_paths_intersect` for one pair."""
    if _paths_meet(suffix, route_segs, route_first, leg_last, gi, rj, gj, False):
        return True
    if not _paths_meet(suffix, route_segs, route_first, leg_last, gi, rj, gj, True):
        return False
    ex_i, ey_i = leg_end_xy[gi, 0], leg_end_xy[gi, 1]
    ex_j, ey_j = leg_end_xy[gj, 0], leg_end_xy[gj, 1]
    if _segments_intersect(xi, yi, ex_i, ey_i, xj, yj, ex_j, ey_j, 1e-3):
        return True
    K = route_legs_xy.shape[1]
    for side in range(2):
        if side == 0:
            px, py, ex, ey, r, g = xi, yi, ex_i, ey_i, rj, gj
        else:
            px, py, ex, ey, r, g = xj, yj, ex_j, ey_j, ri, gi
        first = g - route_first[r]
        for k in range(K):
            if k > first and _segments_intersect(
                px, py, ex, ey, route_legs_xy[r, k, 0, 0], route_legs_xy[r, k, 0, 1],
                route_legs_xy[r, k, 1, 0], route_legs_xy[r, k, 1, 1], 1e-3,
            ):  # fmt: skip
                return True
    return False


@numba.njit(cache=True)
def paper_los_flags(
    ce, ci, cj, x, y, alt, zi, zb_link, link_reverse, route, leg, own, d_los2, suffix,
    route_segs, route_first, leg_last, leg_end_xy, route_legs_xy,
):  # fmt: skip
    """The paper LOS flags [E, W] of ``Simulator._paper_samples``: each end that may count as
    ownship (``own``) of a pair within d_los that the reference filters (f), (g), (e) keep."""
    E, W = own.shape
    flag = np.zeros((E, W), dtype=np.bool_)
    for k in range(ce.size):
        e, i, j = ce[k], ci[k], cj[k]
        dx = x[e, i] - x[e, j]
        dy = y[e, i] - y[e, j]
        dz = alt[e, i] - alt[e, j]
        if not dx * dx + dy * dy + dz * dz < d_los2:
            continue
        li, lj = zb_link[zi[e, i]], zb_link[zi[e, j]]
        if li >= 0 and lj >= 0 and (li == lj or link_reverse[max(li, 0)] == lj):
            continue
        if not _remaining_paths_intersect(
            route[e, i], leg[e, i], x[e, i], y[e, i], route[e, j], leg[e, j], x[e, j], y[e, j],
            suffix, route_segs, route_first, leg_last, leg_end_xy, route_legs_xy,
        ):  # fmt: skip
            continue
        flag[e, i] |= own[e, i]
        flag[e, j] |= own[e, j]
    return flag


@numba.njit(cache=True)
def paper_intruder_keep(
    fo, ft, d, A, route, s_m, leg, x, y, zone_iv, zb_link, link_reverse, route_length, goal_m,
    los_m, suffix, route_segs, route_first, leg_last, leg_end_xy, route_legs_xy,
):  # fmt: skip
    """:func:`quietsky.env.observation.paper_intruder_filter` over directed pairs of flat slot
    indices (flat state arrays)."""
    keep = np.zeros(fo.size, dtype=np.bool_)
    for k in range(fo.size):
        i, j = fo[k], ft[k]
        if route_length[route[j]] - s_m[j] < goal_m and d[k] > los_m:
            continue
        li, lj = zb_link[zone_iv[i]], zb_link[zone_iv[j]]
        if li >= 0 and lj >= 0 and (li == lj or link_reverse[max(li, 0)] == lj):
            continue
        keep[k] = _remaining_paths_intersect(
            route[i], leg[i], x[i], y[i], route[j], leg[j], x[j], y[j], suffix, route_segs,
            route_first, leg_last, leg_end_xy, route_legs_xy,
        )  # fmt: skip
    return keep


@numba.njit(cache=True)
def drop_pairs(gone, ce, ci, cj, fi, fj, d2, dz, los):
    """The neighbour list without the pairs that have an end in ``gone`` (flat [E * A] bool):
    ``Simulator._free_arrived``'s filter of the ``CAND_FIELDS`` arrays, in one pass."""
    m = ce.size
    n = 0
    for k in range(m):
        if not (gone[fi[k]] or gone[fj[k]]):
            n += 1
    o = (
        np.empty(n, dtype=ce.dtype), np.empty(n, dtype=ci.dtype), np.empty(n, dtype=cj.dtype),
        np.empty(n, dtype=fi.dtype), np.empty(n, dtype=fj.dtype), np.empty(n, dtype=d2.dtype),
        np.empty(n, dtype=dz.dtype), np.empty(n, dtype=los.dtype),
    )  # fmt: skip
    r = 0
    for k in range(m):
        if not (gone[fi[k]] or gone[fj[k]]):
            o[0][r], o[1][r], o[2][r], o[3][r] = ce[k], ci[k], cj[k], fi[k]
            o[4][r], o[5][r], o[6][r], o[7][r] = fj[k], d2[k], dz[k], los[k]
            r += 1
    return o

"""Compiled clean exposure (``recorder.record_clean_exposure``: altitude time and zone passages) and
battery energy of the step (``recorder.record_energy``, :func:`quietsky.energy.step_energy_j`)."""

from __future__ import annotations

import numba
import numpy as np

from quietsky.sim.kernels.npmath import np_max, np_min, search_left, search_right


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
    lg = np.log10(np_min(np_max(d, lo), hi))
    level = a + b * lg + c * lg * lg
    if d > hi:
        level = level + slope * (np.log10(np_max(d, hi)) - lg_hi)
    return np.power(10.0, level / 10.0)


@numba.njit(cache=True)
def clean_exposure(
    act, row, k_last, route, s_fin, s0, tas0, alt_prof, s_prof, layer, zi0,
    visit_zone, visit_energy, visit_dur, alt_seconds, zone_energy, zone_events,
    zb_key, spacing, zb_zone, layer_exposure, mids, layer0_m, npd, dt, S,
):  # fmt: skip
    """``recorder.record_clean_exposure`` for the first W slots: adds the step's altitude time (s)
    to ``alt_seconds``, closes the zone passages it leaves (into ``zone_energy`` and
    ``zone_events``) and extends the open ones (``visit_*``); returns each slot's final zone
    interval [E, W]."""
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
                bins_p[k, c] = 1 + search_left(mids, alt)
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
            z1 = search_right(zb_key, key) - 1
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
                zone_k = zb_zone[search_right(zb_key, route[e, a] * spacing + s_k) - 1]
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
        shaft_j = np_max(shaft_j, pp[13] * level_j)
    total = shaft_j / pp[14] if shaft_j >= 0.0 else shaft_j * pp[14]
    return total, total - level_j / pp[14]


@numba.njit(cache=True)
def step_energies(
    act, row, k_last, gs0, gs1, alt0, alt1, layer, ac, table_total, table_change,
    energy_j, energy_change_j, step_change, dt, S, pp,
):  # fmt: skip
    """``recorder.record_energy``: adds each aircraft's battery energy of the step (J) and its part
    above level flight to ``energy_j`` / ``energy_change_j`` (read from the per-layer tables for
    slots that cruised the whole step); ``step_change`` [E, W] gets each slot's part."""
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

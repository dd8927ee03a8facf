"""What a :class:`~quietsky.sim.core.Simulator` step records (spec section 6): the battery energy
of every aircraft, the clean protocol's altitude time, noise passages and continuous LOS over the
substeps, and the paper protocol's decision-time samples (zone noise, filtered LOS, altitude
keys). Functions of the simulator and the step's :class:`~quietsky.sim.motion.StepMotion`; each
runs its compiled kernel when the simulator has one (:mod:`quietsky.sim.kernels`), the numpy
code here being the reference."""

from __future__ import annotations

import numpy as np

from quietsky import metrics as M
from quietsky.energy import step_energy_j
from quietsky.sim.motion import StepMotion
from quietsky.sim.separation import (
    los_in_interval,
    paper_link_filter,
    remaining_paths_intersect,
)


def record_energy(sim, mo: StepMotion, hi: int) -> None:
    """Battery energy of the step per aircraft (:func:`quietsky.energy.step_energy_j`), at
    the mean of the start and end ground speeds (no wind: the airspeed) and the time each
    slot flew (arrivals stop early)."""
    if sim._kernel:
        return sim._kernel.energy(sim, mo, hi)
    sim.step_energy_change_j[:, :hi] = 0.0
    e, a = np.nonzero(mo.act & (mo.k_last >= 0))
    if e.size == 0:
        return
    st, ms = sim.state, sim.metrics
    # cruising slots that flew the whole step read the per-layer table (the same numbers:
    # mean speed and altitude of a step at constant speed and altitude are those constants)
    table = (mo.row[e, a] < 0) & (mo.k_last[e, a] == mo.substeps - 1)
    total = np.empty(e.size)
    change = np.empty(e.size)
    layer = st.layer[e[table], a[table]]
    total[table] = sim.layer_step_energy_j[0][layer]
    change[table] = sim.layer_step_energy_j[1][layer]
    o = np.flatnonzero(~table)
    if o.size:
        eo, ao = e[o], a[o]
        speed = 0.5 * (st.gs_mps[eo, ao] + mo.gs_mps[eo, ao])
        flown = (mo.k_last[eo, ao] + 1) * mo.dt_s
        total[o], change[o] = step_energy_j(
            speed, mo.alt0_m[eo, ao], mo.alt_m[eo, ao], flown, sim.power
        )
    ac = st.ac[e, a]  # one slot per aircraft: (e, ac) pairs are unique
    ms.energy_j[e, ac] += total
    ms.energy_change_j[e, ac] += change
    sim.step_energy_change_j[e, a] = change


def record_clean_exposure(sim, mo: StepMotion, hi: int) -> np.ndarray:
    """Clean altitude time and noise passages of the step; returns the final zone intervals."""
    if sim._kernel:
        return sim._kernel.clean_exposure(sim, mo, hi)
    st, ms, net = sim.state, sim.metrics, sim.net
    dt = sim.config.dt_s
    layers = net.layers_m
    cruise = mo.act & (mo.row < 0)  # level at a layer all step
    cr_e, cr_a = np.nonzero(cruise)
    n_fly = mo.n_flying
    ce, ca = np.nonzero(mo.row >= 0)  # profile column order
    fly_p = mo.k_last[ce, ca] >= np.arange(mo.substeps)[:, None]
    layer = st.layer[:, :hi].astype(np.int64)
    M.add_altitude_time(
        ms,
        np.concatenate([cr_e, np.broadcast_to(ce, fly_p.shape)[fly_p]]),
        np.concatenate([1 + layer[cr_e, cr_a], M.altitude_bins(mo.alt_prof_m, layers)[fly_p]]),
        np.concatenate([n_fly[cr_e, cr_a] * dt, np.full(int(fly_p.sum()), dt)]),
    )
    energy = np.where(cruise, sim.layer_exposure[layer] * (dt * n_fly), 0.0)
    rate_p = M.exposure_rate(mo.alt_prof_m, sim.curve)  # [S, n] of the profile columns
    energy[ce, ca] = (rate_p * dt * fly_p).sum(axis=0)

    zi0 = st.zone_iv[:, :hi]
    zi1 = net.zone_interval(mo.route, mo.s_m)
    slow = mo.act & ((zi1 != zi0) | (ms.visit_zone[:, :hi] != net.zb_zone[zi0]))
    M.add_passage_time(ms, hi, mo.act & ~slow, energy, n_fly * dt)
    se, sa = np.nonzero(slow)
    if se.size:
        s_k, _, fly_k = mo.track(se, sa)
        zone_k = net.zb_zone[net.zone_interval(mo.route[se, sa], s_k)]
        row = mo.row[se, sa]  # cruising slots are level at their layer all step
        rate_k = np.broadcast_to(sim.layer_exposure[layer[se, sa]], s_k.shape).copy()
        prof = row >= 0
        rate_k[:, prof] = rate_p[:, row[prof]]
        M.step_passages(ms, se, sa, fly_k, zone_k, rate_k * dt, dt)
    return zi1


def record_clean_los(sim, mo: StepMotion, near) -> None:
    """Continuous LOS over the substeps for the pairs that can reach d_los."""
    st, net = sim.state, sim.net
    pe, pi, pj, idx = near
    if pe.size == 0:
        return
    if sim._kernel:
        return sim._kernel.clean_los(sim, mo, near)
    n = pe.size
    # substep tracks of both ends of every pair in one pass: columns [:n] are i, [n:] are j
    ee, aa = np.concatenate([pe, pe]), np.concatenate([pi, pj])
    x, y, alt, fly = mo.positions(ee, aa, net)

    def rel(start, path):  # [S + 1, n] relative coordinate i - j, start of step first
        d = np.empty((mo.substeps + 1, n))
        d[0] = start[pe, pi] - start[pe, pj]
        d[1:] = path[:, :n] - path[:, n:]
        return d

    rx, ry, rz = rel(st.x_m, x), rel(st.y_m, y), rel(st.alt_m, alt)
    both = fly[:, :n] & fly[:, n:]
    d_min, t_los = los_in_interval(
        (rx[:-1], ry[:-1], rz[:-1]), (rx[1:], ry[1:], rz[1:]), sim.config.dt_s, sim.d_los_m
    )
    end_in = both & (rx[1:] ** 2 + ry[1:] ** 2 + rz[1:] ** 2 < sim.d_los_m**2)
    start_in = np.concatenate([st.cand_los[idx][None], end_in[:-1]])
    onsets = (both & (d_min < sim.d_los_m) & ~start_in).sum(axis=0)
    M.accumulate_los(
        sim.metrics,
        pe,
        onsets,
        np.where(both, t_los, 0.0).sum(axis=0),
        np.where(both, d_min, np.inf).min(axis=0),
    )
    st.cand_los[idx] = end_in[-1]


def paper_los_pairs(sim, ce, ci, cj, zi: np.ndarray):
    """(env, slot, slot) of the candidate pairs ``(ce, ci, cj)`` in paper-protocol LOS now:
    3-D distance below d_LOS, kept by the reference's link filters (f), (g), and remaining
    routes that cross (``zi``: each slot's zone interval)."""
    st, net = sim.state, sim.net
    dx = st.x_m[ce, ci] - st.x_m[ce, cj]
    dy = st.y_m[ce, ci] - st.y_m[ce, cj]
    dz = st.alt_m[ce, ci] - st.alt_m[ce, cj]
    sel = dx * dx + dy * dy + dz * dz < sim.d_los_m**2
    pe, pi, pj = ce[sel], ci[sel], cj[sel]
    if not pe.size:
        return pe, pi, pj
    ok = paper_link_filter(
        net.zb_link_paper[zi[pe, pi]], net.zb_link_paper[zi[pe, pj]], net.link_reverse
    )
    pe, pi, pj = pe[ok], pi[ok], pj[ok]
    ok = remaining_paths_intersect(
        net,
        st.route[pe, pi],
        st.leg[pe, pi],
        st.x_m[pe, pi],
        st.y_m[pe, pi],
        st.route[pe, pj],
        st.leg[pe, pj],
        st.x_m[pe, pj],
        st.y_m[pe, pj],
    )
    return pe[ok], pi[ok], pj[ok]


def record_paper_samples(sim, hi: int, act: np.ndarray, zi: np.ndarray, near, first_step) -> None:
    """Decision-time samples of the paper protocol; ``near``: the pairs that could reach
    d_los during the step (every pair within it now is among them). A pair in LOS flags
    each end that acted as ownship (spec 6.1: the intruder need only be active): every
    airborne aircraft but one in its creation step (``first_step``), which the reference
    creates inside the step, before its first decision."""
    st, net = sim.state, sim.net
    if sim._kernel:
        sim._kernel.paper_noise(sim, hi, act, zi)
    else:
        alt = st.alt_m[:, :hi]
        layer = st.layer[:, :hi].astype(np.int64)
        level = alt == st.target_alt_m[:, :hi]
        energy = sim.layer_paper_energy[layer]
        ne, na = np.nonzero(act & ~level)
        energy[ne, na] = M.paper_energy(alt[ne, na], sim.curve, sim.paper_gate_ft)
        M.sample_paper_noise(
            sim.metrics, act, energy, net.zb_vport[zi], link_zone(net, zi),
            net.zone_ambient_db,
        )  # fmt: skip
    flag = np.zeros(act.shape, dtype=bool)
    ce, ci, cj, _ = near
    if ce.size and sim._kernel:
        flag = sim._kernel.paper_los_flags(sim, hi, near, zi, act & ~first_step)
    elif ce.size:
        pe, pi, pj = paper_los_pairs(sim, ce, ci, cj, zi)
        own = act & ~first_step
        flag[pe, pi] |= own[pe, pi]
        flag[pe, pj] |= own[pe, pj]
    if sim._kernel:
        sim._kernel.paper_los_sample(sim, hi, flag, act & ~first_step)
    else:
        M.sample_paper_los(sim.metrics, hi, flag, act & ~first_step, sim.config.decision_interval_s)


def record_paper_altitude(sim, first_step: np.ndarray) -> None:
    """Reference altitude keys (spec 6.3): no sample at an aircraft's creation instant; its
    first sample (after its creation step, before its first decision) is a ground key (the
    reference's "80" or "0"), like aircraft held on the ground; then the target layer."""
    st = sim.state
    hi = sim.window()
    if sim._kernel:
        return sim._kernel.paper_altitude_sample(sim, first_step, hi)
    present = st.used[:, :hi] & ~st.finished[:, None]
    present &= st.t_spawn_s[:, :hi] < st.t_s[:, None]
    ground = ~st.acted[:, :hi]
    ground[:, : first_step.shape[1]] |= first_step
    M.sample_paper_altitude(sim.metrics, present, ground, st.layer[:, :hi])


def link_zone(net, zi: np.ndarray) -> np.ndarray:
    """The link-zone index (after the vertiport zones) of zone intervals ``zi``; -1 off links."""
    link = net.zb_link_paper[zi]
    return np.where(link >= 0, link + net.num_vertiports, -1)

"""Compiled paper-protocol samples: zone noise, LOS and altitude keys
(:mod:`quietsky.metrics`' ``sample_paper_*``)."""

from __future__ import annotations

import numba
import numpy as np

from quietsky.sim.kernels.npmath import np_max


@numba.njit(cache=True)
def paper_noise(
    act, alt, target, layer, zi, zb_vport, zb_link, n_vport, layer_energy, ambient,
    zone_sum, zone_count, npd,
):  # fmt: skip
    """The zone-noise sample of ``recorder.record_paper_samples``: each acting aircraft's
    :func:`~quietsky.metrics.paper_energy` (level ones from ``layer_energy``) summed per zone, then
    each zone's increase over ``ambient`` (dB, when > 0) added to ``zone_sum`` and counted in
    ``zone_count``."""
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
                inc = np_max(10.0 * np.log10(total[z]) - ambient[z], 0.0)
                if inc > 0:
                    zone_sum[e, z] += inc
                    zone_count[e, z] += 1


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
    """:func:`~quietsky.sim.recorder.record_paper_altitude` and
    :func:`quietsky.metrics.sample_paper_altitude`:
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

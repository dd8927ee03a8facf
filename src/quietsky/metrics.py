"""Episode metrics, accumulated as running sums and counts in ``[E, ...]`` arrays.

Two protocols are always computed side by side.

``clean`` (the definitions as written, corrected per spec section 9)
    * LOS: every pair of airborne aircraft, checked continuously between substep samples (see
      :mod:`quietsky.sim.separation`); one event per contiguous interval per unordered pair, the
      total seconds in LOS, and the minimum 3-D separation reached.
    * Noise: each passage of an aircraft through a zone (the vertiport circle it is inside, else
      the corridor of the link it flies) is one event. Its single-event level is the energy mean
      of SEL(altitude) over the passage, i.e. the average exposure of receivers under the track
      in that zone, with the NPD range handling of :mod:`quietsky.noise` (climbing aircraft
      count). A zone's cumulative level is the energy sum of its events converted to a one-hour
      equivalent level (``- 10 log10 3600 s``); its increase over ambient is reported as the
      paper's difference ``L - A`` and as the energy-sum increase
      ``10 log10(10^(L/10) + 10^(A/10)) - A``. Headline: the median over zones with at least one
      event of the energy-sum increase.
    * Altitude: airborne aircraft-seconds in bins: below the lowest layer (the take-off climb),
      then the nearest layer. Top-layer fraction = top-layer seconds / all airborne seconds.

``paper`` (the reference implementation, spec section 6, sampled at decision times)
    * LOS: per aircraft, a flag when any intruder passing the reference filters a-g is closer
      than 150 m; the episode count is the sum over aircraft of contiguous flagged runs (so a
      symmetric encounter counts twice), and LOS seconds = flagged samples x decision interval.
    * Noise: per step and zone, L = 10 log10 of the energy sum of SEL(z_ft) (raw regression, z in
      ft via x3.28084) over the aircraft in the zone (their vertiport circle and their "current
      link" zone), aircraft below the lowest layer (South Austin: 1000 ft) adding 0 dB; the
      increase max(L - ambient, 0) is averaged per zone over the steps where it is non-zero;
      headline: median over zones.
      Unlike the reference, the means are per episode (the reference never resets them between
      episodes); summing the per-episode ``sum`` and ``count`` columns reproduces that running
      mean.
    * Altitude: per step, one count per aircraft in the simulation under a key: ground (held or
      just created; the reference's "0" and "80"), else the target layer while changing, else
      the current layer. The first count of each key is dropped (the reference's undercount).
      Top-layer share = top count / all counts, ground included.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from quietsky import noise
from quietsky.energy import J_PER_KWH
from quietsky.units import M_TO_FT, PAPER_M_TO_FT

PAPER_GATE_SLACK_FT = 1e-3  # "z_ft > lowest layer" with the reference's 1000.000032 ft reading


def paper_gate_ft(layers_ft) -> float:
    """The paper protocol's noise gate: aircraft below the scenario's lowest layer add 0 dB
    (the reference's 1,000 ft is South Austin's lowest layer)."""
    return float(layers_ft[0]) - PAPER_GATE_SLACK_FT


@dataclass
class MetricsState:
    # clean
    los_events: np.ndarray  # [E] int, unordered-pair LOS intervals
    los_seconds: np.ndarray  # [E] s
    min_sep_m: np.ndarray  # [E] m, minimum 3-D separation between airborne aircraft
    zone_event_energy: np.ndarray  # [E, Z] sum over closed passages of 10^(SEL/10)
    zone_events: np.ndarray  # [E, Z] int, closed passages
    visit_zone: np.ndarray  # [E, A] int, zone of the open passage, -1 if none
    visit_energy: np.ndarray  # [E, A] integral of 10^(SEL/10) dt over the open passage, s
    visit_dur_s: np.ndarray  # [E, A] s, duration of the open passage
    alt_seconds: np.ndarray  # [E, 1 + NL] s, bin 0 below the lowest layer, then nearest layer
    # paper
    paper_los_events: np.ndarray  # [E] int, per-aircraft flagged runs
    paper_los_seconds: np.ndarray  # [E] s
    paper_flag: np.ndarray  # [E, A] bool, flagged at the last sample
    paper_zone_sum: np.ndarray  # [E, Z] sum of non-zero per-step increases, dB
    paper_zone_count: np.ndarray  # [E, Z] int, steps with a non-zero increase
    paper_alt_counts: np.ndarray  # [E, 1 + NL] int, key 0 ground, then layers
    # traffic, per scheduled aircraft
    flight_time_s: np.ndarray  # [E, N] s take-off to goal, nan until done
    hold_time_s: np.ndarray  # [E, N] s scheduled departure to take-off, nan until airborne
    # energy (quietsky.energy), per scheduled aircraft; the same in both protocols
    energy_j: np.ndarray  # [E, N] J battery energy flown so far
    energy_change_j: np.ndarray  # [E, N] J of it above level flight (climbs +, descents -)
    altitude_changes: np.ndarray  # [E] int, level changes begun


#: Metric fields added after 0.2: a checkpoint without them restores them empty (the energy of a
#: run resumed from such a checkpoint counts from the resume).
LATER_METRICS = ("energy_j", "energy_change_j", "altitude_changes")


_DEFAULTS = {
    "los_events": 0,
    "los_seconds": 0.0,
    "min_sep_m": np.inf,
    "zone_event_energy": 0.0,
    "zone_events": 0,
    "visit_zone": -1,
    "visit_energy": 0.0,
    "visit_dur_s": 0.0,
    "alt_seconds": 0.0,
    "paper_los_events": 0,
    "paper_los_seconds": 0.0,
    "paper_flag": False,
    "paper_zone_sum": 0.0,
    "paper_zone_count": 0,
    "paper_alt_counts": 0,
    "flight_time_s": np.nan,
    "hold_time_s": np.nan,
    "energy_j": 0.0,
    "energy_change_j": 0.0,
    "altitude_changes": 0,
}


def allocate_metrics(E: int, A: int, Z: int, NL: int, N: int) -> MetricsState:
    """Metrics for ``E`` envs, ``A`` slots, ``Z`` zones, ``NL`` layers and ``N`` scheduled aircraft,
    every field at its start-of-episode value."""
    shapes = {
        "los_events": (E,),
        "los_seconds": (E,),
        "min_sep_m": (E,),
        "zone_event_energy": (E, Z),
        "zone_events": (E, Z),
        "visit_zone": (E, A),
        "visit_energy": (E, A),
        "visit_dur_s": (E, A),
        "alt_seconds": (E, 1 + NL),
        "paper_los_events": (E,),
        "paper_los_seconds": (E,),
        "paper_flag": (E, A),
        "paper_zone_sum": (E, Z),
        "paper_zone_count": (E, Z),
        "paper_alt_counts": (E, 1 + NL),
        "flight_time_s": (E, N),
        "hold_time_s": (E, N),
        "energy_j": (E, N),
        "energy_change_j": (E, N),
        "altitude_changes": (E,),
    }
    return MetricsState(**{k: np.full(shapes[k], v) for k, v in _DEFAULTS.items()})


def reset_metrics(ms: MetricsState, envs: np.ndarray) -> None:
    """Set every field of the envs ``envs`` to its start-of-episode value."""
    for k, v in _DEFAULTS.items():
        getattr(ms, k)[envs] = v


def empty_metric_fields(ms: MetricsState, names) -> None:
    """Set the fields ``names`` of every env to their start-of-episode values."""
    for k in names:
        getattr(ms, k)[...] = _DEFAULTS[k]


def clear_slot_metrics(ms: MetricsState, e: np.ndarray, a: np.ndarray) -> None:
    """Per-slot accumulators of newly filled slots start empty."""
    ms.visit_zone[e, a] = -1
    ms.visit_energy[e, a] = 0.0
    ms.visit_dur_s[e, a] = 0.0
    ms.paper_flag[e, a] = False


def copy_metrics(ms: MetricsState) -> MetricsState:
    """A copy of ``ms`` with every field's array copied."""
    return MetricsState(**{f.name: getattr(ms, f.name).copy() for f in fields(ms)})


# -- clean protocol ----------------------------------------------------------------------------


def altitude_bins(alt_m: np.ndarray, layers_m: np.ndarray) -> np.ndarray:
    """0 below the lowest layer (by more than 1 m), else 1 + index of the nearest layer."""
    mids = 0.5 * (layers_m[1:] + layers_m[:-1])
    return np.where(alt_m < layers_m[0] - 1.0, 0, 1 + np.searchsorted(mids, alt_m))


def exposure_rate(alt_m: np.ndarray, curve) -> np.ndarray:
    """10^(SEL/10) under an aircraft at ``alt_m`` (clean protocol, NPD range handling applied)."""
    return noise.energy(noise.sel_db(alt_m * M_TO_FT, curve))


def add_altitude_time(ms: MetricsState, env: np.ndarray, bins: np.ndarray, seconds) -> None:
    """Add ``seconds`` of airborne time to altitude bin ``bins`` of env ``env`` (flat arrays)."""
    E, nb = ms.alt_seconds.shape
    ms.alt_seconds += np.bincount(env * nb + bins, weights=seconds, minlength=E * nb).reshape(E, nb)


def add_passage_time(ms: MetricsState, hi: int, mask, energy_s, dur_s) -> None:
    """Extend the open passages of the slots in ``mask`` [E, W] (no zone change this step)."""
    ms.visit_energy[:, :hi] += np.where(mask, energy_s, 0.0)
    ms.visit_dur_s[:, :hi] += np.where(mask, dur_s, 0.0)


def step_passages(ms: MetricsState, e, a, flying, zone, energy_dt, dt_s: float) -> None:
    """Substep by substep passages of slots ``(e, a)`` whose zone changes: arrays [S, n].

    ``zone`` is the zone at the end of each substep; ``energy_dt`` its 10^(SEL/10) * dt;
    ``flying`` must be a prefix of each column (an aircraft stops flying only once). Segments
    between zone changes are summed at once; every segment but the last closes a passage.
    """
    S, n = flying.shape
    if n == 0:
        return
    v0 = ms.visit_zone[e, a]
    prev = np.concatenate([v0[None], zone[:-1]])
    change = flying & (zone != prev)
    seg = np.cumsum(change, axis=0)  # 0 = still the open passage
    cols = np.broadcast_to(np.arange(n), (S, n))
    flat = (cols * (S + 1) + seg)[flying]
    en = np.bincount(flat, weights=energy_dt[flying], minlength=n * (S + 1)).reshape(n, S + 1)
    du = np.bincount(flat, minlength=n * (S + 1)).reshape(n, S + 1) * dt_s
    en[:, 0] += ms.visit_energy[e, a]
    du[:, 0] += ms.visit_dur_s[e, a]
    zs = np.full((n, S + 1), -1, dtype=np.int64)
    zs[:, 0] = v0
    kk, jj = np.nonzero(change)
    zs[jj, seg[kk, jj]] = zone[kk, jj]
    last = seg.max(axis=0)  # the open segment after the step
    closed = (np.arange(S + 1)[None, :] < last[:, None]) & (zs >= 0) & (du > 0)
    jc, gc = np.nonzero(closed)
    if jc.size:
        np.add.at(ms.zone_event_energy, (e[jc], zs[jc, gc]), en[jc, gc] / du[jc, gc])
        np.add.at(ms.zone_events, (e[jc], zs[jc, gc]), 1)
    j = np.arange(n)
    ms.visit_zone[e, a] = zs[j, last]
    ms.visit_energy[e, a] = en[j, last]
    ms.visit_dur_s[e, a] = du[j, last]


def close_passages(ms: MetricsState, e: np.ndarray, a: np.ndarray) -> None:
    """Turn the open passages of slots (e, a) into zone events and clear them."""
    z = ms.visit_zone[e, a]
    ok = (z >= 0) & (ms.visit_dur_s[e, a] > 0)
    if ok.any():
        ee, aa, zz = e[ok], a[ok], z[ok]
        np.add.at(ms.zone_event_energy, (ee, zz), ms.visit_energy[ee, aa] / ms.visit_dur_s[ee, aa])
        np.add.at(ms.zone_events, (ee, zz), 1)
    ms.visit_zone[e, a] = -1
    ms.visit_energy[e, a] = 0.0
    ms.visit_dur_s[e, a] = 0.0


def accumulate_los(ms: MetricsState, e, onsets, los_s, d_min_m) -> None:
    """Clean LOS over candidate pairs: per pair ``onsets`` count, ``los_s`` seconds, ``d_min_m``."""
    E = ms.los_events.shape[0]
    ms.los_events += np.bincount(e, weights=onsets, minlength=E).astype(np.int64)
    ms.los_seconds += np.bincount(e, weights=los_s, minlength=E)
    np.minimum.at(ms.min_sep_m, e, d_min_m)


# -- paper protocol ------------------------------------------------------------------------------


def paper_energy(alt_m: np.ndarray, curve, gate_ft: float) -> np.ndarray:
    """Reference zone contribution 10^(N/10): N = SEL(z_ft) (raw regression, z_ft = alt x 3.28084)
    at or above ``gate_ft`` (:func:`paper_gate_ft`: the lowest layer), else 0 dB (a linear 1)."""
    z_ft = np.asarray(alt_m, dtype=np.float64) * PAPER_M_TO_FT
    high = z_ft >= gate_ft
    safe = np.where(high, z_ft, max(gate_ft, 1.0))
    return np.where(high, noise.energy(noise.sel_raw_db(safe, curve)), 1.0)


def sample_paper_noise(ms: MetricsState, acted, energy, vport, link_zone, zone_ambient_db) -> None:
    """One decision-time sample of the reference zone noise; arrays [E, W].

    ``energy``: each aircraft's :func:`paper_energy`; ``vport`` and ``link_zone``: the zones it
    adds to (-1 for none).
    """
    E, Z = ms.paper_zone_sum.shape
    env = np.arange(E)[:, None] * Z
    in_v = acted & (vport >= 0)
    in_l = acted & (link_zone >= 0)
    idx = np.concatenate([(env + vport)[in_v], (env + link_zone)[in_l]])
    w = np.concatenate([energy[in_v], energy[in_l]])
    total = np.bincount(idx, weights=w, minlength=E * Z).reshape(E, Z)
    ze, zz = np.nonzero(total)  # zones without aircraft add nothing (their level is -inf)
    inc = np.maximum(10.0 * np.log10(total[ze, zz]) - zone_ambient_db[zz], 0.0)
    hit = inc > 0
    ms.paper_zone_sum[ze[hit], zz[hit]] += inc[hit]
    ms.paper_zone_count[ze[hit], zz[hit]] += 1


def sample_paper_los(ms: MetricsState, hi: int, flag, acted, interval_s: float) -> None:
    """Per-aircraft LOS flags [E, W] at a decision time; onsets of flagged runs are events."""
    prev = ms.paper_flag[:, :hi]
    ms.paper_los_events += (flag & ~prev).sum(axis=1)
    ms.paper_los_seconds += flag.sum(axis=1) * interval_s
    ms.paper_flag[:, :hi] = flag & acted


def sample_paper_altitude(ms: MetricsState, present, on_ground, layer) -> None:
    """Reference altitude keys [E, W]: 0 on the ground, else 1 + target layer."""
    E, nb = ms.paper_alt_counts.shape
    key = np.where(on_ground, 0, 1 + layer.astype(np.int64))
    flat = (np.arange(E)[:, None] * nb + key)[present]
    ms.paper_alt_counts += np.bincount(flat, minlength=E * nb).reshape(E, nb)


# -- episode summary -----------------------------------------------------------------------------


def episode_summary(ms: MetricsState, e: int, net, t_end_s: float, truncated: bool) -> dict:
    """Scalars and per-zone arrays of one finished env ``e`` (open passages must be closed)."""
    amb = net.zone_ambient_db
    nl = net.num_layers
    # clean noise
    with np.errstate(divide="ignore"):
        leq = noise.level_db(ms.zone_event_energy[e]) - noise.TEN_LOG10_HOUR
    diff = leq - amb
    inc = np.where(np.isfinite(leq), noise.energy_sum_increase_db(leq, amb), 0.0)
    has = ms.zone_events[e] > 0
    # paper noise
    cnt = ms.paper_zone_count[e]
    with np.errstate(invalid="ignore", divide="ignore"):
        pmean = np.where(cnt > 0, ms.paper_zone_sum[e] / np.maximum(cnt, 1), np.nan)
    # altitude
    sec = ms.alt_seconds[e]
    airborne_s = float(sec.sum())
    layer_s = sec[1:]
    counts = np.maximum(ms.paper_alt_counts[e] - 1, 0)
    # traffic
    ft = ms.flight_time_s[e]
    done = np.isfinite(ft)
    ft = ft[done]
    energy_j = float(ms.energy_j[e].sum())
    hold = ms.hold_time_s[e]
    hold = hold[np.isfinite(hold)]
    n_done = int(ft.size)
    out = {
        "episode_duration_s": float(t_end_s),
        "truncated": bool(truncated),
        "aircraft_done": n_done,
        "throughput_per_h": n_done / t_end_s * 3600.0 if t_end_s > 0 else 0.0,
        "flight_time_mean_s": float(ft.mean()) if n_done else float("nan"),
        "flight_time_median_s": float(np.median(ft)) if n_done else float("nan"),
        "flight_time_max_s": float(ft.max()) if n_done else float("nan"),
        "ground_hold_total_s": float(hold.sum()),
        "ground_hold_max_s": float(hold.max()) if hold.size else 0.0,
        "ground_holds": int((hold > 0).sum()),
        "airborne_seconds": airborne_s,
        # clean
        "clean_los_events": int(ms.los_events[e]),
        "clean_los_seconds": float(ms.los_seconds[e]),
        "clean_min_separation_m": float(ms.min_sep_m[e]),
        "clean_median_noise_increase_db": float(np.median(inc[has])) if has.any() else 0.0,
        "clean_median_noise_diff_db": float(np.median(diff[has])) if has.any() else float("nan"),
        "clean_zones_with_events": int(has.sum()),
        "clean_top_layer_fraction": float(layer_s[-1] / airborne_s) if airborne_s > 0 else 0.0,
        "clean_climb_fraction": float(sec[0] / airborne_s) if airborne_s > 0 else 0.0,
        # paper
        "paper_los_events": int(ms.paper_los_events[e]),
        "paper_los_seconds": float(ms.paper_los_seconds[e]),
        "paper_median_noise_increase_db": (
            float(np.nanmedian(pmean)) if np.isfinite(pmean).any() else 0.0
        ),
        "paper_zones_with_values": int((cnt > 0).sum()),
        "paper_top_layer_fraction": float(counts[-1] / counts.sum()) if counts.sum() else 0.0,
        # energy (both protocols)
        "energy_kwh": energy_j / J_PER_KWH,
        "energy_per_flight_kwh": (
            float(ms.energy_j[e][done].sum() / n_done / J_PER_KWH) if n_done else float("nan")
        ),
        "energy_altitude_share": float(ms.energy_change_j[e].sum() / energy_j) if energy_j else 0.0,
        "altitude_changes": int(ms.altitude_changes[e]),
    }
    layers_ft = net.scenario.layers_ft
    for i in range(nl):
        out[f"clean_alt_frac_{layers_ft[i]:g}ft"] = (
            float(layer_s[i] / layer_s.sum()) if layer_s.sum() else 0.0
        )
    for i in range(nl):
        c = counts[1:]
        out[f"paper_alt_frac_{layers_ft[i]:g}ft"] = float(c[i] / c.sum()) if c.sum() else 0.0
    zones = {
        "zone": list(net.zone_names),
        "ambient_db": amb.tolist(),
        "clean_events": ms.zone_events[e].tolist(),
        "clean_leq_1h_db": leq.tolist(),
        "clean_increase_diff_db": diff.tolist(),
        "clean_increase_energy_db": inc.tolist(),
        "paper_sum_db": ms.paper_zone_sum[e].tolist(),
        "paper_count": cnt.tolist(),
        "paper_mean_increase_db": pmean.tolist(),
    }
    aircraft = {
        "id": list(net.ac_ids),
        "flight_time_s": ms.flight_time_s[e].tolist(),
        "hold_time_s": ms.hold_time_s[e].tolist(),
    }
    return {"scalars": out, "zones": zones, "aircraft": aircraft}

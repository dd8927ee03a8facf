"""Pure kinematics over a decision step, vectorised over substeps as well as aircraft.

Each function takes the state at the start of a decision step and returns the values at the end
of each of its ``S`` substeps (leading axis ``S``), so one numpy call advances every aircraft of
every env through the whole step.

Vertical model (reference behaviour, spec section 2.2; BlueSky's autopilot with the EC35
envelope): the vertical speed magnitude grows by ``accel * dt`` per substep up to ``vs_max``,
the altitude moves by ``vs * dt`` with the *updated* vertical speed (semi-implicit Euler), and
once the remaining distance at the start of a substep is at most ``capture * dt * vs_max`` the
aircraft snaps onto the target. With dt = 4 s (the paper timing) a 500 ft change from rest
samples 1080, 1180, 1280, 1380, 1480, 1500 ft and takes 6 steps (24 s); a climb from the ground
to 1000 ft takes 11 steps and its first sample reads 80 ft.

Two captures (``SimConfig.capture``). ``residual`` (the default, both timings: the reference,
spec 2.2, and BlueSky 1.1.1, :func:`vertical_profile_residual`): the snap onto the target does
not zero the vertical speed, which decays toward 0 by ``accel * dt`` per substep, so a change
commanded right after a capture starts with the residual (in the paper timing a 500 ft climb
then samples 1100, 1200, 1300, 1400, 1500 ft: 5 steps instead of 6; with 1 s substeps its first
4 s cover 85 ft instead of 50). ``zero`` (:func:`vertical_profile`, quietsky before 0.3): the
snap zeroes the vertical speed.

Speed model: the ground speed (no wind, so = TAS) accelerates from rest at take-off at
``accel_h`` and then tracks the true airspeed of the cruise CAS at the current altitude:
``gs_k = min(gs_0 + accel_h * t_k, TAS(alt_k))``. Headings and positions:
:mod:`quietsky.sim.lateral`.
"""

from __future__ import annotations

import numpy as np


def vertical_profile(
    alt_m: np.ndarray,
    vs_mps: np.ndarray,
    target_m: np.ndarray,
    dt_s: float,
    substeps: int,
    vs_max_mps: float,
    accel_mps2: float,
    capture: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Altitude [S, ...] m and vertical speed [S, ...] m/s at the end of each substep.

    ``vs_mps`` must be zero or directed towards ``target_m`` (a level change is never reversed
    mid-way), which the simulator guarantees.
    """
    k = np.arange(1, substeps + 1, dtype=np.float64).reshape((substeps,) + (1,) * alt_m.ndim)
    delta = target_m - alt_m
    direction = np.sign(delta)
    speed = np.minimum(np.abs(vs_mps) + accel_mps2 * dt_s * k, vs_max_mps)  # [S, ...]
    travel = dt_s * np.cumsum(speed, axis=0)
    remaining_before = np.abs(delta) - (travel - dt_s * speed)  # at the start of each substep
    snapped = remaining_before <= capture * dt_s * vs_max_mps
    alt = np.where(snapped, target_m, alt_m + direction * travel)
    vs = np.where(snapped, 0.0, direction * speed)
    return alt, vs


def ground_speed_profile(
    gs_mps: np.ndarray, tas_mps: np.ndarray, dt_s: float, accel_h_mps2: float
) -> np.ndarray:
    """Ground speed [S, ...] m/s: accelerate from ``gs_mps`` at ``accel_h``, capped by TAS."""
    if not np.isfinite(accel_h_mps2):
        return tas_mps
    s = tas_mps.shape[0]
    k = np.arange(1, s + 1, dtype=np.float64).reshape((s,) + (1,) * gs_mps.ndim)
    return np.minimum(gs_mps + accel_h_mps2 * dt_s * k, tas_mps)


def vertical_profile_residual(
    alt_m: np.ndarray,
    vs_mps: np.ndarray,
    target_m: np.ndarray,
    dt_s: float,
    substeps: int,
    vs_max_mps: float,
    accel_mps2: float,
    capture: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Altitude and vertical speed [S, ...] under the reference's rule (spec 2.2).

    Each substep the vertical speed moves toward its target (``+-vs_max`` toward ``target_m``
    while a change is under way, 0 once captured) by at most ``accel * dt``; an aircraft whose
    remaining distance at the start of the substep is at most ``capture * dt * vs_max`` snaps
    onto the target in that substep (its vertical speed starts decaying in it: 7.62 m/s at the
    capture leaves 1.524 m/s), others move by the new vertical speed for the whole substep, and
    a captured aircraft stays at its target while its vertical speed decays. Any starting
    vertical speed is allowed (a residual may point away from a new target).
    """
    alt = np.asarray(alt_m, dtype=np.float64).copy()
    vs = np.asarray(vs_mps, dtype=np.float64).copy()
    alts, vss = np.empty((substeps,) + alt.shape), np.empty((substeps,) + alt.shape)
    step = accel_mps2 * dt_s
    for k in range(substeps):
        delta = target_m - alt
        level = delta == 0.0
        snap = ~level & (np.abs(delta) <= capture * dt_s * vs_max_mps)
        want = np.where(level | snap, 0.0, np.sign(delta) * vs_max_mps)
        vs = vs + np.clip(want - vs, -step, step)
        alt = np.where(level | snap, np.where(level, alt, target_m), alt + vs * dt_s)
        alts[k], vss[k] = alt, vs
    return alts, vss

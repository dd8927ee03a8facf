"""Motion of every aircraft through one decision step, dense where common, sparse where rare.

Most aircraft in most steps are *cruising*: level at their target layer, at the cruise true
airspeed, flying straight at their active waypoint (``aimed``) with no waypoint switch due in
the step (their progress stays below ``switch_s_m``). Their substep positions are
``p_k = p_0 + TAS * dt * (k + 1) * (sin psi, cos psi)`` and their progress along the route
grows by the same distance, so the end of the step is a few multiply-adds on ``[E, W]``
arrays. The others (climbing, descending, taking off, accelerating, turning, switching
waypoints) get full per-substep profiles on compact ``[S, n]`` arrays: the vertical and speed
profiles of :mod:`quietsky.sim.kinematics`, then either a straight track
(heading kept) or the bank-limited navigation of :mod:`quietsky.sim.lateral`.
:meth:`StepMotion.track` and :meth:`StepMotion.positions` return per-substep progress,
positions, altitude and a flying mask for any set of slots, whichever kind they are.

Progress along the route is the remaining-route definition of
:meth:`quietsky.network.Network.progress` (from the position and the active waypoint; straight
flight toward the waypoint adds the distance flown), and 0 during the reference take-off's
north-bound first step, whose active waypoint is the spawn point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from quietsky.sim.kinematics import (
    ground_speed_profile,
    vertical_profile,
    vertical_profile_residual,
)
from quietsky.sim.lateral import fly


@dataclass
class StepMotion:
    substeps: int
    dt_s: float
    act: np.ndarray  # [E, W] bool, airborne at the start of the step
    route: np.ndarray  # [E, W] int
    s0_m: np.ndarray  # [E, W] progress at the start
    x0_m: np.ndarray  # [E, W] position at the start
    y0_m: np.ndarray  # [E, W]
    ux: np.ndarray  # [E, W] sin(heading) at the start (cruising slots move along it)
    uy: np.ndarray  # [E, W] cos(heading)
    alt0_m: np.ndarray  # [E, W] altitude at the start
    tas0_mps: np.ndarray  # [E, W] cruise TAS at the start altitude (the speed of cruising slots)
    s_m: np.ndarray  # [E, W] progress at the last flying substep
    x_m: np.ndarray  # [E, W] position at the last flying substep
    y_m: np.ndarray  # [E, W]
    # navigation at the end of the slots that turned or switched waypoints (all others keep
    # theirs): their slots, heading, its unit vector, active leg, aim, switch progress, each [m]
    nav_e: np.ndarray
    nav_a: np.ndarray
    nav: dict
    alt_m: np.ndarray  # [E, W]
    vs_mps: np.ndarray  # [E, W]
    gs_mps: np.ndarray  # [E, W]
    arrived: np.ndarray  # [E, W] bool, reached the goal distance during the step
    k_last: np.ndarray  # [E, W] int, last substep flown (S - 1, earlier if arrived, -1 if idle)
    row: np.ndarray  # [E, W] int, column of the slot in the profiles, -1 for cruising slots
    s_prof_m: np.ndarray  # [S, n] progress of the non-cruising slots
    alt_prof_m: np.ndarray  # [S, n] altitude
    x_prof_m: np.ndarray  # [S, n] position
    y_prof_m: np.ndarray  # [S, n]

    @property
    def n_flying(self) -> np.ndarray:
        """[E, W] number of substeps each slot flew."""
        return self.k_last + 1

    def _cruise(self, e, a, S):
        return self.tas0_mps[e, a] * (self.dt_s * (np.arange(S)[:, None] + 1.0))

    def track(self, e: np.ndarray, a: np.ndarray):
        """Per-substep ``(progress_m, alt_m, flying)``, each [S, n], for slots ``(e, a)``."""
        S = self.substeps
        row = self.row[e, a]
        s = self.s0_m[e, a] + self._cruise(e, a, S)
        alt = np.broadcast_to(self.alt0_m[e, a], (S, e.size)).copy()
        cx = row >= 0
        if cx.any():
            s[:, cx] = self.s_prof_m[:, row[cx]]
            alt[:, cx] = self.alt_prof_m[:, row[cx]]
        flying = self.act[e, a] & (np.arange(S)[:, None] <= self.k_last[e, a])
        return s, alt, flying

    def positions(self, e: np.ndarray, a: np.ndarray, net=None):
        """Per-substep ``(x_m, y_m, alt_m, flying)``, each [S, n], for slots ``(e, a)``."""
        S = self.substeps
        _, alt, flying = self.track(e, a)
        run = self._cruise(e, a, S)
        x = self.x0_m[e, a] + self.ux[e, a] * run
        y = self.y0_m[e, a] + self.uy[e, a] * run
        row = self.row[e, a]
        cx = row >= 0
        if cx.any():
            x[:, cx] = self.x_prof_m[:, row[cx]]
            y[:, cx] = self.y_prof_m[:, row[cx]]
        return x, y, alt, flying


def advance(
    *,
    act: np.ndarray,
    route: np.ndarray,
    leg: np.ndarray,
    s_m: np.ndarray,
    x_m: np.ndarray,
    y_m: np.ndarray,
    hdg_rad: np.ndarray,
    ux: np.ndarray,
    uy: np.ndarray,
    aimed: np.ndarray,
    switch_s_m: np.ndarray,
    hold_heading: np.ndarray,
    alt_m: np.ndarray,
    vs_mps: np.ndarray,
    gs_mps: np.ndarray,
    target_m: np.ndarray,
    level_tas_mps: np.ndarray,
    limit_m: np.ndarray,
    net,
    tas,
    dt_s: float,
    substeps: int,
    vs_max_mps: float,
    vz_accel_mps2: float,
    capture: float,
    residual_vs: bool,
    h_accel_mps2: float,
    tan_bank: float,
    antic_factor: np.ndarray,
) -> StepMotion:
    """Move every slot of ``act`` [E, W] through one step of ``substeps`` x ``dt_s``.

    ``level_tas_mps`` [E, W] is the cruise TAS at the target altitude (read where the aircraft is
    level, from a per-layer table); ``tas`` maps altitudes to TAS for the others. ``limit_m``
    [E, W] is the progress beyond which an aircraft has arrived (route length minus the goal
    distance). ``hold_heading`` [E, W] marks aircraft that hold their heading this step (the
    reference take-off's north step). ``antic_factor`` [G] is ``|tan(max(turn, 5 deg) / 2)|``
    of each leg's end waypoint. Inputs are not modified.
    """
    S = substeps
    T = dt_s * S
    tas0 = level_tas_mps
    cruising = (
        act
        & aimed
        & (s_m + tas0 * T < switch_s_m)
        & (alt_m == target_m)
        & (vs_mps == 0)
        & (gs_mps == tas0)
    )
    ce, ca = np.nonzero(act & ~cruising)
    n = ce.size

    # cruising slots: closed form
    run_T = np.where(cruising, tas0 * T, 0.0)
    out = {
        "s": s_m + run_T,
        "x": x_m + ux * run_T,
        "y": y_m + uy * run_T,
        "alt": alt_m.copy(),
        "vs": np.where(cruising, 0.0, vs_mps),
        "gs": gs_mps.copy(),
    }
    nav: dict = {}
    nav_e = nav_a = np.zeros(0, dtype=np.int64)
    k_last = np.where(act, S - 1, -1)
    arrived = cruising & (out["s"] > limit_m)
    if arrived.any():
        e, a = np.nonzero(arrived)
        k = np.arange(S)[:, None]
        run_k = tas0[e, a] * (dt_s * (k + 1.0))
        k_arr = np.argmax(s_m[e, a] + run_k > limit_m[e, a], axis=0)
        k_last[e, a] = k_arr
        run = run_k[k_arr, np.arange(e.size)]
        out["s"][e, a] = s_m[e, a] + run
        out["x"][e, a] = x_m[e, a] + ux[e, a] * run
        out["y"][e, a] = y_m[e, a] + uy[e, a] * run

    # the others: full substep profiles
    row = np.full(act.shape, -1, dtype=np.int64)
    if not n:
        prof = {k: np.zeros((S, 0)) for k in ("s", "alt", "x", "y")}
    else:
        row[ce, ca] = np.arange(n)
        sel = {
            k: v[ce, ca]
            for k, v in (
                ("s", s_m), ("x", x_m), ("y", y_m), ("ux", ux), ("uy", uy),
                ("aimed", aimed), ("switch", switch_s_m), ("hold", hold_heading),
                ("gs", gs_mps),
            )
        }  # fmt: skip
        vertical = vertical_profile_residual if residual_vs else vertical_profile
        alt_p, vs_p = vertical(
            alt_m[ce, ca],
            vs_mps[ce, ca],
            target_m[ce, ca],
            dt_s,
            S,
            vs_max_mps,
            vz_accel_mps2,
            capture,
        )
        gs_p = ground_speed_profile(sel["gs"], tas(alt_p), dt_s, h_accel_mps2)
        full = {"route": route, "leg": leg, "h": hdg_rad, "e": ce, "a": ca}
        lat = _lateral(sel, full, gs_p, dt_s, tan_bank, net, antic_factor)
        s_p = lat["s"]
        reached = s_p > limit_m[ce, ca]
        got = reached.any(axis=0)
        k_fin = np.where(got, np.argmax(reached, axis=0), S - 1)
        cols = np.arange(n)
        arrived[ce, ca] = got
        k_last[ce, ca] = k_fin
        for key in ("s", "x", "y"):
            out[key][ce, ca] = lat[key][k_fin, cols]
        # (an aircraft that arrived mid-step is freed: its final heading and leg do not matter)
        nav, nav_e, nav_a = lat["nav"], lat["nav_e"], lat["nav_a"]
        out["alt"][ce, ca] = alt_p[k_fin, cols]
        out["vs"][ce, ca] = vs_p[k_fin, cols]
        out["gs"][ce, ca] = gs_p[k_fin, cols]
        prof = {"s": s_p, "alt": alt_p, "x": lat["x"], "y": lat["y"]}
    return step_motion(
        substeps=S,
        dt_s=dt_s,
        act=act,
        route=route,
        s_m=s_m,
        x_m=x_m,
        y_m=y_m,
        ux=ux,
        uy=uy,
        alt_m=alt_m,
        tas0_mps=tas0,
        s_end_m=out["s"],
        x_end_m=out["x"],
        y_end_m=out["y"],
        nav_e=nav_e,
        nav_a=nav_a,
        nav=nav,
        alt_end_m=out["alt"],
        vs_mps=out["vs"],
        gs_mps=out["gs"],
        arrived=arrived,
        k_last=k_last,
        row=row,
        s_prof_m=prof["s"],
        alt_prof_m=prof["alt"],
        x_prof_m=prof["x"],
        y_prof_m=prof["y"],
    )


def step_motion(
    *, substeps, dt_s, act, route, s_m, x_m, y_m, ux, uy, alt_m, tas0_mps, s_end_m, x_end_m,
    y_end_m, alt_end_m, **ends,
) -> StepMotion:  # fmt: skip
    """A :class:`StepMotion` from the step's inputs (the start-of-step arrays, as
    :func:`advance` takes them) and its results (``s_end_m``, ``x_end_m``, ``y_end_m``,
    ``alt_end_m`` and the other fields by name): the one place that maps the two, for the
    numpy and the compiled step."""
    return StepMotion(
        substeps=int(substeps), dt_s=dt_s, act=act, route=route, s0_m=s_m, x0_m=x_m, y0_m=y_m,
        ux=ux, uy=uy, alt0_m=alt_m, tas0_mps=tas0_mps, s_m=s_end_m, x_m=x_end_m, y_m=y_end_m,
        alt_m=alt_end_m, **ends,
    )  # fmt: skip


def _lateral(sel: dict, full: dict, gs_p: np.ndarray, dt_s, tan_bank, net, antic_factor):
    """Per-substep progress and position [S, n] of the non-cruising slots: a straight track
    for those aimed at their waypoint with no switch due (or holding their heading), bank-limited
    navigation for the rest, whose final heading, heading vector, active leg, aim and switch
    progress come back as ``nav`` (with their slots ``nav_e``, ``nav_a``)."""
    run = np.cumsum(gs_p, axis=0) * dt_s
    hold = sel["hold"]
    straight = hold | (sel["aimed"] & (sel["s"] + run[-1] < sel["switch"]))
    lat = {
        "s": np.where(hold, 0.0, sel["s"] + run),
        "x": sel["x"] + sel["ux"] * run,
        "y": sel["y"] + sel["uy"] * run,
    }
    turn = np.flatnonzero(~straight)
    lat["nav_e"], lat["nav_a"] = full["e"][turn], full["a"][turn]
    if not turn.size:
        lat["nav"] = {}
        return lat
    e, a = lat["nav_e"], lat["nav_a"]
    xs, ys, hs, legs, switch, aimed = fly(
        sel["x"][turn],
        sel["y"][turn],
        full["h"][e, a],
        full["leg"][e, a],
        sel["switch"][turn],
        hold[turn],
        gs_p[:, turn],
        dt_s,
        tan_bank,
        net,
        antic_factor,
    )
    lat["x"][:, turn], lat["y"][:, turn] = xs, ys
    lat["s"][:, turn] = net.progress(full["route"][e, a], legs, xs, ys)
    lat["nav"] = {
        "h": hs,
        "leg": legs[-1],
        "ux": np.sin(hs),
        "uy": np.cos(hs),
        "aimed": aimed,
        "switch": switch,
    }
    return lat

"""Compiled motion step: :func:`quietsky.sim.motion.advance` (with
:mod:`quietsky.sim.kinematics` and :func:`quietsky.sim.lateral.fly`) as one loop over slots,
and the altitude commands and cruise inputs of ``Simulator._move``."""

from __future__ import annotations

import math

import numba
import numpy as np

from quietsky.sim.kernels.npmath import np_interp, np_max, np_min, np_mod, np_sign

_PI = np.pi
_TWO_PI = 2.0 * np.pi


@numba.njit(cache=True)
def advance(
    act, route, leg, s_m, x_m, y_m, hdg_rad, ux, uy, aimed, switch_s_m, hold, alt_m, vs_mps,
    gs_mps, target_m, tas0, limit_m,
    leg_end_xy, leg_next, leg_s1, leg_rest, route_length, antic_factor,
    alt_grid, tas_grid, tas_slopes,
    dt_s, S, vs_max, vz_accel, capture, residual, h_accel, tan_bank, min_speed, g0,
):  # fmt: skip
    """:func:`quietsky.sim.motion.advance` for the first W slots: level cruisers in closed form, the
    others substep by substep; returns the end state, arrivals, ``k_last``, the profile columns and
    the navigation updates (the tuple :meth:`CompiledKernels.advance` unpacks)."""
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
                    want = 0.0 if (level or snap) else np_sign(delta) * vs_max
                    vs = vs + np_min(np_max(want - vs, -acc_vs), acc_vs)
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
                direction = np_sign(delta)
                absvs = abs(vs_mps[e, a])
                csum = 0.0
                for k in range(S):
                    speed = np_min(absvs + acc_vs * (k + 1.0), vs_max)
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
                tas_k = np_interp(p_alt[k, c], alt_grid, tas_grid, tas_slopes)
                if math.isinf(h_accel):
                    gs_p[k] = tas_k
                else:
                    gs_p[k] = np_min(g_0 + acc_h * (k + 1.0), tas_k)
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
                    limit = g_tan_dt / np_max(sp, min_speed)
                    radius = (sp * sp) / g_tan
                    step = sp * dt_s
                    passed2 = 4.0 * (radius * radius)
                    b = math.atan2(wx - x, wy - y)
                    delta = np_mod(b - h + _PI, _TWO_PI) - _PI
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
                    p_s[k, c] = np_max(route_length[r] - leg_rest[g] - d, 0.0)
                t_e[m] = e
                t_a[m] = a
                t_h[m] = _PI - np_mod(_PI - h, _TWO_PI)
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
            began_climb[e, s] = moved and new > old  # type: ignore[operator]
            if lv:
                layer[e, s] = new
                last_effective[e, s] = a[e, s] if moved else 1
            if moved:
                target[e, s] = layers_m[new]
            if act[e, s]:
                last_action[e, s] = a[e, s]
        changes[e] += n

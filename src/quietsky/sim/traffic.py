"""Traffic management at decision times: create departures, hold them, release them.

* A departure is created on the ground at its route's first waypoint at the first decision time
  at or after its scheduled time (departures are quantised to the decision interval; the
  reference schedule's 120 s spacing is a multiple of 4 s, so nothing moves there).
* It waits while any airborne aircraft is within ``ground_hold_distance_m`` (225 m) horizontally
  (spec 2.3). Holds are re-checked at every decision time.
* Waiting aircraft released at the same instant within that distance of each other go in schedule
  order: one whose earlier-scheduled neighbour is also releasable waits for the next check.
* On release it takes off: it climbs to the lowest layer, which it cannot leave until reached.
"""

from __future__ import annotations

import numpy as np

from quietsky.errors import QuietskyError
from quietsky.sim.separation import cross_pairs
from quietsky.sim.state import WorldState


class CapacityError(QuietskyError, RuntimeError):
    """More simultaneous aircraft than the state has slots for."""


def spawn_departures(
    state: WorldState,
    dep_time_s: np.ndarray,
    net,
    active_envs: np.ndarray,
    order: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Create every departure due in ``active_envs`` [E] bool, lowest free slot first;
    ``dep_time_s`` [N] or [E, N] (ascending along N: one schedule for all envs or one per env)
    are the creation times, the k-th of them aircraft ``order[k]`` (or ``order[e, k]``) of the
    schedule (default: the schedule's own order).

    Returns the slots ``(e, a)`` that were filled.
    """
    t = state.t_s + 1e-9
    if np.ndim(dep_time_s) == 1:
        due = np.searchsorted(dep_time_s, t, side="right")
    else:  # per env: the count at or before t (rows are ascending)
        due = (dep_time_s <= t[:, None]).sum(axis=1)
    n_new = np.where(active_envs, due - state.next_dep, 0)
    if not n_new.any():
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    free = ~state.used
    n_free = free.sum(axis=1)
    short = np.flatnonzero(n_free < n_new)
    if short.size:
        e = int(short[0])
        raise CapacityError(
            f"env {e} needs {int(n_new[e])} new slots at t = {state.t_s[e]:g} s but only "
            f"{int(n_free[e])} of max_aircraft = {state.max_aircraft} are free; raise "
            "max_aircraft (the default, the number of scheduled aircraft, never runs out)"
        )
    fe, fa = np.nonzero(free)
    first = np.cumsum(n_free) - n_free
    rank = np.arange(fe.size) - first[fe]
    take = rank < n_new[fe]
    e, a = fe[take], fa[take]
    ac = state.next_dep[e] + rank[take]
    if order is not None:
        ac = order[ac] if np.ndim(order) == 1 else order[e, ac]
    route = net.ac_route[ac]
    leg = net.route_leg_first[route]
    state.used[e, a] = True
    state.ac[e, a] = ac
    state.route[e, a] = route
    state.leg[e, a] = leg
    state.zone_iv[e, a] = net.zone_interval(route, np.zeros(e.size))
    state.s_m[e, a] = 0.0
    state.x_m[e, a] = net.leg_start_xy_m[leg, 0]
    state.y_m[e, a] = net.leg_start_xy_m[leg, 1]
    state.t_spawn_s[e, a] = state.t_s[e]
    state.next_dep[:] = np.where(active_envs, due, state.next_dep)
    return e, a


def release_holds(
    state: WorldState, hold_distance_m: float, lowest_layer_m: float, hi: int
) -> tuple[np.ndarray, np.ndarray]:
    """Let waiting departures take off where no airborne aircraft is within the hold distance.

    Waiting aircraft sit at their routes' first waypoints, so they are handled per spawn point
    (all waiting aircraft at one point share its neighbours): the work grows with the waiting
    aircraft and the airborne ones near a spawn point, never with their product. Returns the
    released slots ``(e, a)``.
    """
    waiting = state.used[:, :hi] & ~state.airborne[:, :hi] & ~state.done_now[:, :hi]
    we, wa = np.nonzero(waiting)
    if we.size == 0:
        return we, wa
    wx, wy = state.x_m[we, wa], state.y_m[we, wa]
    points = np.stack([we.astype(np.float64), wx, wy], axis=1)
    _, first, group = np.unique(points, axis=0, return_index=True, return_inverse=True)
    group = group.reshape(-1)
    ge, gx, gy = we[first], wx[first], wy[first]
    ae, aa = np.nonzero(state.airborne[:, :hi])
    g, _ = cross_pairs(ge, gx, gy, ae, state.x_m[ae, aa], state.y_m[ae, aa], hold_distance_m)
    g_blocked = np.zeros(ge.size, dtype=bool)
    g_blocked[g] = True
    blocked = g_blocked[group]
    if we.size > 1:
        # one pass of schedule order among the releasable: an earlier-scheduled releasable
        # neighbour (at this spawn point or one within the hold distance) goes first
        ac = state.ac[we, wa]
        none = np.iinfo(np.int64).max
        first_ac = np.full(ge.size, none, dtype=np.int64)
        np.minimum.at(first_ac, group[~blocked], ac[~blocked])
        p, q = cross_pairs(ge, gx, gy, ge, gx, gy, hold_distance_m)  # p == q included
        near_first = np.full(ge.size, none, dtype=np.int64)
        np.minimum.at(near_first, p, first_ac[q])
        blocked |= near_first[group] < ac
    go = ~blocked
    e, a = we[go], wa[go]
    state.airborne[e, a] = True
    state.t_takeoff_s[e, a] = state.t_s[e]
    state.target_alt_m[e, a] = lowest_layer_m
    state.layer[e, a] = 0
    return e, a

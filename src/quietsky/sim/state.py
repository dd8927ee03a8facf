"""Batched world state: fixed-capacity ``[E, A]`` arrays (envs x aircraft slots) plus masks.

Slots are filled by departures (lowest free slot first) and emptied by arrivals, so the occupied
slots stay packed at the low end and the simulator only works on the window ``[:, :hi]`` that
holds aircraft. A slot freed by an arrival is reused from the next decision step on, so the
finished aircraft's final state stays readable for one step (``done_now``).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np


@dataclass
class WorldState:
    # -- per env [E] ---------------------------------------------------------------------------
    t_s: np.ndarray  # [E] s, time since episode start
    next_dep: np.ndarray  # [E] int, schedule index of the next departure to create
    n_done: np.ndarray  # [E] int, aircraft that reached their goal
    finished: np.ndarray  # [E] bool, episode over (every aircraft done, or truncated)
    truncated: np.ndarray  # [E] bool, episode stopped at the time limit
    steps: np.ndarray  # [E] int, decision steps taken this episode
    # -- per slot [E, A] -----------------------------------------------------------------------
    used: np.ndarray  # bool, slot holds an aircraft (waiting on the ground, airborne or done_now)
    airborne: np.ndarray  # bool, flying and will act at the next step (the agents)
    acted: np.ndarray  # bool, was airborne at the start of the last step
    done_now: np.ndarray  # bool, reached its goal during the last step (freed at the next)
    ac: np.ndarray  # int, schedule index of the aircraft in the slot, -1 if free
    route: np.ndarray  # int, route index
    s_m: np.ndarray  # m, progress along the route (Network.progress: from x, y and the leg)
    x_m: np.ndarray  # m, east
    y_m: np.ndarray  # m, north
    hdg_rad: np.ndarray  # rad, heading from north, clockwise
    ux: np.ndarray  # sin(heading): the east component of the heading's unit vector
    uy: np.ndarray  # cos(heading): the north component
    leg: np.ndarray  # int, global index of the active leg: its end is the active waypoint
    aimed: np.ndarray  # bool, flying straight at the active waypoint (no turn under way)
    switch_s_m: np.ndarray  # m, progress at which the next waypoint becomes active (fly-by
    #                         anticipation, fixed at activation; inf at a route's last one)
    north_step: np.ndarray  # bool, flies due north this step (the reference take-off, spec 2.6)
    zone_iv: np.ndarray  # int, index of the zone-table interval at s_m (Network.zb_*)
    alt_m: np.ndarray  # m, altitude above the (flat) ground
    vs_mps: np.ndarray  # m/s, vertical speed (positive up)
    gs_mps: np.ndarray  # m/s, ground speed
    target_alt_m: np.ndarray  # m, selected altitude (a layer once airborne)
    layer: np.ndarray  # int8, index of the target layer
    last_action: np.ndarray  # int8, last command sent (0 descend, 1 hold, 2 climb), 1 if none
    last_effective: np.ndarray  # int8, last command that took effect, 1 if none
    t_spawn_s: np.ndarray  # s, time the aircraft was created on the ground
    t_takeoff_s: np.ndarray  # s, take-off time (nan while waiting)
    # -- neighbour list: every pair that can come within the neighbour radius before the list
    # is rebuilt (sparse, i < j; memory grows with nearby pairs, never with A^2) ----------------
    cand_e: np.ndarray  # [P] int
    cand_i: np.ndarray  # [P] int
    cand_j: np.ndarray  # [P] int
    cand_fi: np.ndarray  # [P] int, flat index e * A + i into the [E, A] arrays
    cand_fj: np.ndarray  # [P] int, flat index e * A + j
    cand_d2_m2: np.ndarray  # [P] squared horizontal distance at the last decision time, m^2
    cand_dz_m: np.ndarray  # [P] altitude of i minus altitude of j at the last decision time, m
    cand_los: np.ndarray  # [P] bool, the pair was in loss of separation at the last sample
    cand_age: int  # decision steps since the list was rebuilt
    # -- the departure schedule per env [E, N] (N scheduled aircraft): the same in every env
    # unless a rolling DCB re-plans it from the env's own traffic ------------------------------
    dep_time_s: np.ndarray  # [E, N] s, creation time of each scheduled aircraft
    dep_order: np.ndarray  # [E, N] int, the aircraft in order of creation
    dep_sorted_s: np.ndarray  # [E, N] s, the creation times in that order (ascending)
    dcb_delay_s: np.ndarray  # [E, N] s, ground delay given by DCB
    next_replan_s: np.ndarray  # [E] s, time of the next rolling DCB re-plan (inf: none)

    @property
    def num_envs(self) -> int:
        return self.t_s.shape[0]

    @property
    def max_aircraft(self) -> int:
        return self.used.shape[1]

    @property
    def changing(self) -> np.ndarray:
        """[E, A] bool: a level change (or the take-off climb) is in progress."""
        return self.airborne & (self.alt_m != self.target_alt_m)

    def copy(self) -> WorldState:
        return WorldState(
            **{  # type: ignore[arg-type]  # one int field among the arrays
                f.name: np.copy(getattr(self, f.name)) if f.name != "cand_age" else self.cand_age
                for f in fields(self)
            }
        )


_SLOT_DEFAULTS = {
    "used": False,
    "airborne": False,
    "acted": False,
    "done_now": False,
    "ac": -1,
    "route": 0,
    "s_m": 0.0,
    "x_m": 0.0,
    "y_m": 0.0,
    "hdg_rad": 0.0,
    "ux": 0.0,
    "uy": 1.0,
    "aimed": False,
    "switch_s_m": np.inf,
    "leg": 0,
    "north_step": False,
    "zone_iv": 0,
    "alt_m": 0.0,
    "vs_mps": 0.0,
    "gs_mps": 0.0,
    "target_alt_m": 0.0,
    "layer": 0,
    "last_action": 1,
    "last_effective": 1,
    "t_spawn_s": np.nan,
    "t_takeoff_s": np.nan,
}
_SLOT_DTYPES = {
    "used": bool,
    "airborne": bool,
    "acted": bool,
    "done_now": bool,
    "north_step": bool,
    "aimed": bool,
    "ac": np.int64,
    "route": np.int64,
    "leg": np.int64,
    "zone_iv": np.int64,
    "layer": np.int8,
    "last_action": np.int8,
    "last_effective": np.int8,
}


#: The per-env schedule's [E, N] arrays (indexed by scheduled aircraft, not by slot).
SCHEDULE_FIELDS = ("dep_time_s", "dep_order", "dep_sorted_s", "dcb_delay_s")
#: Fields that checkpoints written before them lack (a restore keeps the simulator's own).
LATER_STATE_FIELDS = (*SCHEDULE_FIELDS, "next_replan_s")


def allocate(num_envs: int, max_aircraft: int, num_flights: int = 0) -> WorldState:
    """A state with every env at t = 0 and every slot free (no departures created yet); the
    schedule arrays are sized for ``num_flights`` and left for the simulator to fill."""
    E, A, N = num_envs, max_aircraft, num_flights
    slot = {
        k: np.full((E, A), v, dtype=_SLOT_DTYPES.get(k, np.float64))
        for k, v in _SLOT_DEFAULTS.items()
    }
    empty = np.zeros(0, dtype=np.int64)
    return WorldState(
        t_s=np.zeros(E),
        next_dep=np.zeros(E, dtype=np.int64),
        n_done=np.zeros(E, dtype=np.int64),
        finished=np.zeros(E, dtype=bool),
        truncated=np.zeros(E, dtype=bool),
        steps=np.zeros(E, dtype=np.int64),
        cand_e=empty,
        cand_i=empty,
        cand_j=empty,
        cand_fi=empty,
        cand_fj=empty,
        cand_d2_m2=np.zeros(0),
        cand_dz_m=np.zeros(0),
        cand_los=np.zeros(0, dtype=bool),
        cand_age=0,
        dep_time_s=np.zeros((E, N)),
        dep_order=np.zeros((E, N), dtype=np.int64),
        dep_sorted_s=np.zeros((E, N)),
        dcb_delay_s=np.zeros((E, N)),
        next_replan_s=np.full(E, np.inf),
        **slot,
    )


def reset_envs(state: WorldState, envs: np.ndarray) -> None:
    """Return the envs in the boolean mask ``envs`` [E] to t = 0 with every slot free."""
    for k, v in _SLOT_DEFAULTS.items():
        getattr(state, k)[envs] = v
    for k in ("t_s", "next_dep", "n_done", "steps"):
        getattr(state, k)[envs] = 0
    state.finished[envs] = False
    state.truncated[envs] = False
    if state.cand_los.size:  # the reset envs' pairs are gone
        state.cand_los &= ~envs[state.cand_e]


def clear_slots(state: WorldState, e: np.ndarray, a: np.ndarray) -> None:
    """Free the slots ``(e, a)`` (index arrays); their neighbour pairs are dropped by the
    caller."""
    for k, v in _SLOT_DEFAULTS.items():
        getattr(state, k)[e, a] = v

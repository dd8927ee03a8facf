"""The built-in batched simulator: ``E`` independent episodes advanced in lockstep.

One :meth:`Simulator.step` is one decision step (4 s by default) for every env:

1. free the slots of aircraft that finished in the previous step;
2. apply the altitude commands (descend / hold / climb one layer) of airborne aircraft that are
   not changing level; others have no effect (the "finish the change first" rule);
3. advance every aircraft through ``substeps`` physics substeps at once
   (:mod:`quietsky.sim.kinematics`), detect arrivals (less than ``goal_distance_m`` of route
   left), and accumulate the clean metrics at every substep (noise passages, altitude time,
   continuous LOS on the candidate pairs);
4. at the decision time, take the paper-protocol samples (zone noise, filtered LOS, altitude
   keys), retire arrivals, create due departures, release ground holds, and find the candidate
   pairs for the next step.

Episodes end when every scheduled aircraft has arrived (the reference's 1,800 s empty tail is not
simulated) or, as a guard, at ``max_episode_s`` (truncation). The simulator holds no randomness:
given the same actions it produces the same trajectories, bit for bit.

``SimConfig.paper()`` is the reference timing: one 4 s substep per step, so the clean metrics too
are sampled every 4 s.

The numpy code of this module (and of :mod:`~quietsky.sim.motion`, :mod:`quietsky.metrics`,
:mod:`~quietsky.sim.neighbours`) is the reference; with numba installed the hot stages run
compiled (:mod:`quietsky.sim.kernels`, ``SimConfig.kernel``) with the same results, bit for bit.
"""

from __future__ import annotations

import numpy as np

from quietsky import metrics as M
from quietsky.atmosphere import TasTable
from quietsky.energy import POWER_PRESETS, step_energy_j
from quietsky.network import Network
from quietsky.noise import npd_curve
from quietsky.sim import neighbours, recorder
from quietsky.sim.backends import BuiltinMotion, MotionModel
from quietsky.sim.config import SIM_PRESETS, SimConfig, compiled_kernels
from quietsky.sim.lateral import MIN_TURN_RAD, turn_radius_m
from quietsky.sim.motion import StepMotion
from quietsky.sim.state import WorldState, allocate, clear_slots, reset_envs
from quietsky.sim.traffic import release_holds, spawn_departures
from quietsky.units import KT_TO_MPS

#: the configuration lives in quietsky.sim.config; imported from here too
__all__ = ["SIM_PRESETS", "SimConfig", "Simulator", "compiled_kernels"]


class Simulator:
    """Batched flight simulation of one scenario network over ``num_envs`` envs."""

    def __init__(
        self,
        net: Network,
        num_envs: int = 1,
        config: SimConfig | None = None,
        neighbour_radius_m: float | None = None,
        motion: MotionModel | None = None,
    ) -> None:
        """``neighbour_radius_m``: keep every pair within this horizontal distance in the
        neighbour list (the environment asks for the communication distance); default: only
        pairs that can lose separation. ``motion``: how aircraft move (a
        :class:`~quietsky.sim.backends.MotionModel`; default the built-in kinematics,
        :func:`~quietsky.sim.backends.motion_model` makes one by backend name)."""
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        self.net = net
        self.config = config or SimConfig()
        self.motion: MotionModel = motion if motion is not None else BuiltinMotion()
        sc = net.scenario
        self.num_envs = num_envs
        self.max_aircraft = self.config.max_aircraft or net.num_aircraft
        perf, sep = sc.performance, sc.separation
        self.cas_mps = perf.cruise_cas_kt * KT_TO_MPS
        self.tas = TasTable(self.cas_mps, float(net.layers_m.max()) + 100.0)
        self.curve = npd_curve("L-centreline", sc.npd)
        # per-layer tables: level aircraft are exactly at a layer altitude
        self.layer_tas_mps = self.tas(net.layers_m)
        self.layer_exposure = M.exposure_rate(net.layers_m, self.curve)
        self.paper_gate_ft = M.paper_gate_ft(net.scenario.layers_ft)
        self.layer_paper_energy = M.paper_energy(net.layers_m, self.curve, self.paper_gate_ft)
        self.goal_m = sep.goal_distance_m
        self.d_los_m = sep.los_distance_m
        self.tan_bank = float(np.tan(np.radians(perf.bank_deg)))
        self.power = POWER_PRESETS[perf.power_model]
        # a cruising slot (level at its layer, at the layer's TAS, the whole step) spends the
        # same energy every step: (total, change) per layer, from the same function
        full_s = self.config.dt_s * self.config.substeps
        self.layer_step_energy_j = step_energy_j(
            self.layer_tas_mps,
            net.layers_m,
            net.layers_m,
            np.full(net.num_layers, full_s),
            self.power,
        )
        # the last step's battery energy above level flight and climbs begun, per slot (read by
        # the reward right after the step; not part of the saved state)
        self.step_energy_change_j = np.zeros((num_envs, self.max_aircraft))
        self.began_climb = np.zeros((num_envs, self.max_aircraft), dtype=bool)
        self.antic_factor = np.abs(np.tan(0.5 * np.maximum(net.leg_turn_rad, MIN_TURN_RAD)))
        self._kernel = compiled_kernels(self.config.kernel, net, self.tas)
        # the schedule, ground-delayed by DCB when asked; created in order of these times (the
        # static plan; each env's copy lives in the state, where a rolling DCB re-plans it)
        self.dcb_delay_s = np.zeros(net.num_aircraft)
        if self.config.dcb:
            from quietsky.dcb import node_headways, node_passages, ration_by_schedule

            self.dcb_passages = node_passages(net)
            self.dcb_node_h = node_headways(net, self.config.dcb_headway_s, self.config.dcb_nodes)
            self.dcb_delay_s = ration_by_schedule(
                net.ac_dep_time_s,
                *self.dcb_passages,
                self.dcb_node_h,
                self.config.decision_interval_s,
            )
        due = net.ac_dep_time_s + self.dcb_delay_s
        self.dep_time_s = np.maximum(due, self.config.first_departure_s)  # per aircraft
        self.dep_order = np.argsort(self.dep_time_s, kind="stable")  # identity without DCB
        self.dep_sorted_s = self.dep_time_s[self.dep_order]
        T = self.config.decision_interval_s
        # Pairs that can come within d_los during the next step: closer than this at its start.
        self.step_radius_h_m = sep.los_distance_m + 2.0 * self.tas.max_tas_mps * T + 1.0
        self.step_radius_v_m = sep.los_distance_m + 2.0 * perf.max_vertical_speed_mps * T + 1.0
        # The neighbour list holds every pair that can come within the neighbour radius before
        # it is rebuilt (a Verlet list with a skin of neighbour_list_steps decision steps).
        skin = self.config.neighbour_list_steps
        base = max(sep.los_distance_m, neighbour_radius_m or 0.0)
        self.neighbour_radius_m = base
        self.list_radius_h_m = base + 2.0 * self.tas.max_tas_mps * T * skin + 1.0
        self.list_radius_v_m = (
            np.inf
            if neighbour_radius_m
            else sep.los_distance_m + 2.0 * perf.max_vertical_speed_mps * T * skin + 1.0
        )
        self.state: WorldState = allocate(num_envs, self.max_aircraft, net.num_aircraft)
        self._window: int | None = None
        self.metrics: M.MetricsState = M.allocate_metrics(
            num_envs, self.max_aircraft, net.num_zones, net.num_layers, net.num_aircraft
        )
        self.reset()

    # -- episode control ---------------------------------------------------------------------
    def reset(
        self, envs: np.ndarray | None = None, departure_offsets_s: np.ndarray | None = None
    ) -> None:
        """Start new episodes in the envs of the boolean mask ``envs`` (default: all).

        ``departure_offsets_s`` [E, N]: seconds added to each scheduled departure of the reset
        envs' rows (a perturbed schedule; never before ``first_departure_s``); without DCB."""
        envs = np.ones(self.num_envs, dtype=bool) if envs is None else np.asarray(envs, dtype=bool)
        self.motion.on_reset(self, envs)
        reset_envs(self.state, envs)
        st = self.state
        st.dep_time_s[envs], st.dcb_delay_s[envs] = self.dep_time_s, self.dcb_delay_s
        st.dep_order[envs], st.dep_sorted_s[envs] = self.dep_order, self.dep_sorted_s
        if departure_offsets_s is not None:
            self._offset_schedules(envs, np.asarray(departure_offsets_s, dtype=np.float64))
        st.next_replan_s[envs] = self.config.dcb_replan_s or np.inf
        self._window = None
        M.reset_metrics(self.metrics, envs)
        self._traffic(envs)
        self._update_neighbours(None)

    def _offset_schedules(self, envs: np.ndarray, offsets_s: np.ndarray) -> None:
        """Each reset env's schedule moved by its row of ``offsets_s`` [E, N], re-sorted."""
        if self.config.dcb:
            raise ValueError("departure offsets need DCB off (its plan is for the schedule)")
        if offsets_s.shape != (self.num_envs, self.net.num_aircraft):
            raise ValueError(
                f"departure_offsets_s must have shape (num_envs, num_aircraft) = "
                f"{(self.num_envs, self.net.num_aircraft)}, got {offsets_s.shape}"
            )
        st, idx = self.state, np.flatnonzero(envs)
        dep = np.maximum(self.dep_time_s + offsets_s[idx], self.config.first_departure_s)
        order = np.argsort(dep, axis=1, kind="stable")
        st.dep_time_s[idx], st.dep_order[idx] = dep, order
        st.dep_sorted_s[idx] = np.take_along_axis(dep, order, axis=1)

    @property
    def compiled(self) -> bool:
        """Whether the step runs the compiled kernels (``SimConfig.kernel``)."""
        return self._kernel is not None

    def state_replaced(self) -> None:
        """Drop what is cached from the state; call after assigning ``state`` or ``metrics``
        from outside (a restored checkpoint)."""
        self._window = None

    def window(self) -> int:
        """Number of leading slots that hold any aircraft in any env (cached: slots are filled
        only by departures and freed only by arrivals and resets, which drop the cache)."""
        if self._window is None:
            occupied = np.flatnonzero(self.state.used.any(axis=0))
            self._window = int(occupied[-1]) + 1 if occupied.size else 0
        return self._window

    def episode_result(self, e: int) -> dict:
        """Metrics of env ``e``'s finished episode (:func:`quietsky.metrics.episode_summary`)."""
        st = self.state
        if not st.finished[e]:
            raise RuntimeError(f"env {e} has not finished its episode")
        open_ = np.flatnonzero(self.metrics.visit_zone[e] >= 0)
        M.close_passages(self.metrics, np.full(open_.size, e), open_)
        res = M.episode_summary(self.metrics, e, self.net, float(st.t_s[e]), bool(st.truncated[e]))
        if self.config.dcb:
            from quietsky.dcb import delay_metrics

            res["scalars"].update(delay_metrics(st.dcb_delay_s[e]))
        return res

    # -- the step ------------------------------------------------------------------------------
    def step(self, actions: np.ndarray) -> None:
        """Advance every unfinished env by one decision step. ``actions``: int [E, A] in {0,1,2}."""
        st, cfg = self.state, self.config
        actions = np.asarray(actions)
        if actions.shape != (self.num_envs, self.max_aircraft):
            raise ValueError(
                f"actions must have shape (num_envs, max_aircraft) = "
                f"{(self.num_envs, self.max_aircraft)}, got {actions.shape}"
            )
        self._free_arrived()
        hi = self.window()
        live = ~st.finished
        st.acted[:] = False
        act = st.airborne[:, :hi] & live[:, None]
        st.acted[:, :hi] = act
        a = actions[:, :hi]
        if ((a < 0) | (a > 2))[act].any():
            raise ValueError("actions must be 0 (descend), 1 (hold) or 2 (climb)")
        self._apply_commands(a, act, hi)

        mo = self.motion.move(self, act, hi)
        recorder.record_energy(self, mo, hi)
        zone_iv = recorder.record_clean_exposure(self, mo, hi)
        near = self._near_pairs(mo)
        recorder.record_clean_los(self, mo, near)

        st.s_m[:, :hi] = mo.s_m  # the motion leaves slots that did not fly as they were
        st.x_m[:, :hi] = mo.x_m
        st.y_m[:, :hi] = mo.y_m
        st.alt_m[:, :hi] = mo.alt_m
        st.vs_mps[:, :hi] = mo.vs_mps
        st.gs_mps[:, :hi] = mo.gs_mps
        st.zone_iv[:, :hi] = np.where(act, zone_iv, st.zone_iv[:, :hi])
        if mo.nav_e.size:  # headings and waypoints change only off the cruising fast path
            e, a, nav = mo.nav_e, mo.nav_a, mo.nav
            st.hdg_rad[e, a], st.ux[e, a], st.uy[e, a] = nav["h"], nav["ux"], nav["uy"]
            st.leg[e, a], st.aimed[e, a], st.switch_s_m[e, a] = (
                nav["leg"],
                nav["aimed"],
                nav["switch"],
            )
        first_step = act & (st.t_takeoff_s[:, :hi] == st.t_s[:, None])  # their creation step
        if self.config.takeoff == "north":
            self._end_north_steps(act, hi)
        t_start = st.t_s.copy()
        self._advance_clock(live)

        recorder.record_paper_samples(self, hi, act, st.zone_iv[:, :hi], near, first_step)
        self._arrivals(mo.arrived, t_start[:, None] + (mo.k_last + 1) * cfg.dt_s)
        self.motion.on_arrivals(self, *np.nonzero(mo.arrived))
        released = self._traffic(live)
        recorder.record_paper_altitude(self, first_step)
        self._update_neighbours(released)
        self._end_episodes(live)

    def close(self) -> None:
        """Release what the motion model holds (the process's BlueSky, for that backend)."""
        self.motion.close()

    # -- pieces of the step --------------------------------------------------------------------
    def _end_north_steps(self, act: np.ndarray, hi: int) -> None:
        """The reference take-off's north step is over: the first link's end becomes the
        active waypoint, with the anticipation distance of the speed reached."""
        st = self.state
        e, a = np.nonzero(st.north_step[:, :hi] & act)
        if e.size:
            st.north_step[e, a] = False
            st.switch_s_m[e, a] = self._switch_s(st.leg[e, a], st.gs_mps[e, a])

    def _switch_s(self, leg: np.ndarray, speed_mps: np.ndarray) -> np.ndarray:
        """Progress of the fly-by switch at the end of ``leg`` for an aircraft whose active
        waypoint it becomes at ``speed_mps`` (inf on a route's last leg)."""
        net = self.net
        r = turn_radius_m(speed_mps, self.tan_bank)
        return np.where(
            net.leg_next[leg] >= 0, net.leg_s1_m[leg] - r * self.antic_factor[leg], np.inf
        )

    def _accel_h(self) -> float:
        a = self.net.scenario.performance.horizontal_accel_mps2
        return float(a) if a else np.inf

    def _free_arrived(self) -> None:
        st = self.state
        if not st.done_now.any():
            return
        gone = st.done_now
        neighbours.drop_freed(st, gone.reshape(-1), self._kernel)
        e, a = np.nonzero(gone)
        clear_slots(st, e, a)
        self._window = None
        self.metrics.paper_flag[e, a] = False

    def _advance_clock(self, live: np.ndarray) -> None:
        self.state.t_s += self.config.decision_interval_s * live
        self.state.steps += live

    def _apply_commands(self, a: np.ndarray, act: np.ndarray, hi: int) -> None:
        st = self.state
        if self._kernel:
            return self._kernel.apply_commands(self, a, act, hi)
        level = act & (st.alt_m[:, :hi] == st.target_alt_m[:, :hi])
        layer = st.layer[:, :hi].astype(np.int64)
        new = np.minimum(np.maximum(layer + a.astype(np.int64) - 1, 0), self.net.num_layers - 1)
        moved = level & (new != layer)
        self.metrics.altitude_changes += moved.sum(axis=1)
        self.began_climb[:, :hi] = moved & (new > layer)
        st.layer[:, :hi] = np.where(level, new, layer)
        st.target_alt_m[:, :hi] = np.where(moved, self.net.layers_m[new], st.target_alt_m[:, :hi])
        st.last_action[:, :hi] = np.where(act, a, st.last_action[:, :hi])
        st.last_effective[:, :hi] = np.where(
            level, np.where(moved, a, 1), st.last_effective[:, :hi]
        )

    def _near_pairs(self, mo: StepMotion):
        """Neighbour pairs, both airborne, that can come within d_los during this step:
        ``(e, i, j, index into the neighbour list)``."""
        return neighbours.near_pairs(self.state, self.step_radius_h_m, self.step_radius_v_m)

    def _arrivals(self, arrived: np.ndarray, t_arrive: np.ndarray) -> None:
        st, ms = self.state, self.metrics
        e, a = np.nonzero(arrived)
        if e.size == 0:
            return
        ac = st.ac[e, a]
        ms.flight_time_s[e, ac] = t_arrive[e, a] - st.t_takeoff_s[e, a]
        M.close_passages(ms, e, a)
        st.done_now[e, a] = True
        st.airborne[e, a] = False
        st.n_done += np.bincount(e, minlength=self.num_envs)

    def _traffic(self, envs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Create due departures and release holds; returns the slots that took off."""
        st = self.state
        if self.config.dcb_replan_s:
            for e in np.flatnonzero(envs & ~st.finished & (st.t_s >= st.next_replan_s - 1e-9)):
                self._replan_dcb(int(e))
                st.next_replan_s[e] += self.config.dcb_replan_s
        e, a = spawn_departures(st, st.dep_sorted_s, self.net, envs & ~st.finished, st.dep_order)
        if e.size:
            self._window = None
        M.clear_slot_metrics(self.metrics, e, a)
        hi = self.window()
        if hi == 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        e, a = release_holds(
            st, self.net.scenario.separation.ground_hold_distance_m, float(self.net.layers_m[0]), hi
        )
        if e.size:
            ac = st.ac[e, a]
            self.metrics.hold_time_s[e, ac] = st.t_s[e] - st.dep_time_s[e, ac]
            if self.config.takeoff == "north":
                st.hdg_rad[e, a], st.ux[e, a], st.uy[e, a] = 0.0, 0.0, 1.0
                st.north_step[e, a] = True
            else:  # aimed along the first leg; its end became active at rest: no anticipation
                d = self.net.leg_dir[st.leg[e, a]]
                st.hdg_rad[e, a] = np.arctan2(d[:, 0], d[:, 1])
                st.ux[e, a], st.uy[e, a] = d[:, 0], d[:, 1]
                st.aimed[e, a] = True
                st.switch_s_m[e, a] = self._switch_s(st.leg[e, a], np.zeros(e.size))
            self.motion.on_takeoffs(self, e, a)
        return e, a

    def _replan_dcb(self, e: int) -> None:
        """Rolling DCB in env ``e`` (:func:`quietsky.dcb.rolling.replan_env`)."""
        from quietsky.dcb.rolling import replan_env

        cfg = self.config
        replan_env(
            self.state, e, self.net, self.dcb_passages, self.dcb_node_h,
            cfg.decision_interval_s, cfg.first_departure_s,
        )  # fmt: skip

    def _update_neighbours(self, released: tuple[np.ndarray, np.ndarray] | None) -> None:
        """:func:`quietsky.sim.neighbours.update` (``released=None`` forces a rebuild)."""
        neighbours.update(
            self.state, self.window(), released, self.list_radius_h_m, self.list_radius_v_m,
            self.config.neighbour_list_steps, self._kernel,
        )  # fmt: skip

    def _end_episodes(self, live: np.ndarray) -> None:
        st = self.state
        complete = live & (st.n_done >= self.net.num_aircraft)
        timeout = live & ~complete & (st.t_s >= self.config.max_episode_s - 1e-9)
        st.finished |= complete | timeout
        st.truncated |= timeout

"""The BlueSky backend: BlueSky flies the aircraft, quietsky does everything else.

:class:`BlueSkyMotion` is the motion model (:mod:`quietsky.sim.backends`) whose motion comes from a
headless BlueSky: at take-off an aircraft of the scenario's type is created on the ground at
its first waypoint (speed 0) with its remaining waypoints (LNAV on, VNAV off), a selected
altitude of the lowest layer, the scenario's vertical speed (also its envelope) and the cruise
CAS; a scenario whose aircraft BlueSky cannot fly as specified (an unknown type, which BlueSky
would silently replace, a ceiling below the top layer, a speed beyond the type's, accelerations
BlueSky does not honour) is refused with the reasons; altitude commands are written to BlueSky's
selected altitude; BlueSky runs one ``simdt`` per substep and the positions, headings,
altitudes and speeds it reports feed the same metrics, observations and rewards as the
built-in backend. The take-off follows the simulator's configuration: heading along the first
leg (default), or, in the paper timing, the reference's (spec 2.6, 10): heading 0 with LNAV off
for the creation step (the north step), then LNAV on; the t = 0 departures are created at 4 s
by the shared traffic manager. The schedule, ground holds, the goal test and the route progress
(:meth:`quietsky.network.Network.progress` from BlueSky's position and active waypoint) and
every metric stay quietsky's, so differences against the built-in backend come from BlueSky's
flight dynamics alone (its autopilot's turns, speed and altitude control).

One BlueSky per process: ``num_envs`` must be 1 (``run_episodes`` runs several processes).
"""

from __future__ import annotations

import numpy as np

from quietsky.atmosphere import cas_to_tas_mps
from quietsky.bluesky.session import BlueSkyError, representable, session
from quietsky.sim.core import SimConfig, Simulator
from quietsky.sim.lateral import turn_radius_m
from quietsky.sim.motion import StepMotion
from quietsky.units import KT_TO_MPS


class BlueSkyMotion:
    """A :class:`~quietsky.sim.backends.MotionModel` that lets BlueSky fly the aircraft (one
    simulation per process)."""

    def __init__(self, net, num_envs: int = 1, config: SimConfig | None = None) -> None:
        if num_envs != 1:
            raise BlueSkyError(
                f"BlueSky runs one simulation per process; num_envs must be 1, got {num_envs} "
                "(quietsky runs several BlueSky envs as several processes)"
            )
        cfg = config or SimConfig()
        self.bsess = session(cfg.dt_s)
        perf = net.scenario.performance
        tas_top = cas_to_tas_mps(perf.cruise_cas_kt * KT_TO_MPS, float(net.layers_m[-1]))
        why = representable(
            self.bsess.envelope(perf.aircraft_type), perf, float(net.layers_m[-1]), tas_top
        )
        if why:
            raise BlueSkyError(
                f"{net.scenario.source}: BlueSky cannot fly this scenario's aircraft as "
                f"specified: {'; '.join(why)}. Use the built-in simulator, or change [aircraft]"
            )
        self.bsess.in_use = True
        self._pushed = np.full(net.num_aircraft, np.nan)  # selected altitude sent, per slot

    def close(self) -> None:
        self.bsess.reset()
        self.bsess.in_use = False

    # -- hooks ------------------------------------------------------------------------------------
    @staticmethod
    def _ids(sim: Simulator, slots: np.ndarray) -> list[str]:
        return [sim.net.ac_ids[k] for k in sim.state.ac[0, slots]]

    def on_reset(self, sim: Simulator, envs: np.ndarray) -> None:
        self.bsess.reset()
        self._pushed[:] = np.nan

    def on_arrivals(self, sim: Simulator, e: np.ndarray, a: np.ndarray) -> None:
        pass

    def on_takeoffs(self, sim: Simulator, e: np.ndarray, a: np.ndarray) -> None:
        net, st = sim.net, sim.state
        proj = net.projection
        ids = self._ids(sim, a)
        routes = st.route[0, a]
        north = sim.config.takeoff == "north"
        lats, lons, hdgs, rlat, rlon = [], [], [], [], []
        for r in routes:
            g0, n = net.route_leg_first[r], net.route_n_legs[r]
            start = net.leg_start_xy_m[g0]
            pts = net.leg_end_xy_m[g0 : g0 + n]  # every later waypoint
            d = pts[0] - start
            la, lo = proj.to_latlon(start[0], start[1])
            wla, wlo = proj.to_latlon(pts[:, 0], pts[:, 1])
            lats.append(float(la))
            lons.append(float(lo))
            hdgs.append(0.0 if north else float(np.degrees(np.arctan2(d[0], d[1])) % 360.0))
            rlat.append(np.atleast_1d(wla))
            rlon.append(np.atleast_1d(wlo))
        perf = net.scenario.performance
        self.bsess.create(
            ids,
            lats,
            lons,
            hdgs,
            rlat,
            rlon,
            float(net.layers_m[0]),
            perf.cruise_cas_kt * KT_TO_MPS,
            perf.max_vertical_speed_mps,
            actype=perf.aircraft_type,
        )
        self._pushed[a] = net.layers_m[0]
        if north:  # the creation step flies due north: LNAV off until it is over
            self.bsess.bs.traf.swlnav[self.bsess.indices(ids)] = False

    # -- motion -----------------------------------------------------------------------------------
    def move(self, sim: Simulator, act: np.ndarray, hi: int) -> StepMotion:
        st, net, cfg = sim.state, sim.net, sim.config
        S, dt = cfg.substeps, cfg.dt_s
        traf = self.bsess.bs.traf
        slots = np.flatnonzero(act[0])
        ids = self._ids(sim, slots)
        n = slots.size
        tgt = st.target_alt_m[0, slots]
        change = tgt != self._pushed[slots]
        if change.any():
            self.bsess.set_altitude(
                [ids[i] for i in np.flatnonzero(change)],
                tgt[change],
                net.scenario.performance.max_vertical_speed_mps,
            )
            self._pushed[slots[change]] = tgt[change]
        route = st.route[0, slots]
        limit = net.route_length_m[route] - sim.goal_m
        g0 = net.route_leg_first[route]
        n_legs = net.route_n_legs[route]
        north = st.north_step[0, slots]
        prof = {k: np.zeros((S, n)) for k in ("s", "alt", "x", "y", "hdg")}
        prof["leg"] = np.zeros((S, n), dtype=np.int64)
        gs = st.gs_mps[0, slots].copy()
        vs = st.vs_mps[0, slots].copy()
        alive = np.ones(n, dtype=bool)
        k_last = np.full(n, S - 1)
        for k in range(S):
            self.bsess.step()
            self.bsess.check_replies(allow=("deleted",))
            live = np.flatnonzero(alive)
            if live.size:
                idx = self.bsess.indices([ids[i] for i in live])
                x, y = net.projection.to_xy(traf.lat[idx], traf.lon[idx])
                wp = self.bsess.active_waypoint(idx)
                leg = g0[live] + np.clip(wp, 0, n_legs[live] - 1)
                s = np.where(north[live], 0.0, net.progress(route[live], leg, x, y))
                prof["s"][k, live], prof["x"][k, live], prof["y"][k, live] = s, x, y
                prof["alt"][k, live], prof["leg"][k, live] = traf.alt[idx], leg
                prof["hdg"][k, live] = np.radians(traf.hdg[idx])
                gs[live], vs[live] = traf.gs[idx], traf.vs[idx]
                done = s > limit[live]
                if done.any():
                    gone = live[done]
                    k_last[gone] = k
                    alive[gone] = False
                    self.bsess.delete([ids[i] for i in gone])
            dead = ~alive & (k_last < k)
            for key in prof:  # frozen after arrival (masked by the flying flags anyway)
                prof[key][k, dead] = prof[key][k - 1, dead] if k else prof[key][k, dead]
        if north.any():  # the north step is over: LNAV on, toward the first link's end
            keep = np.flatnonzero(north & alive)
            if keep.size:
                idx = self.bsess.indices([ids[i] for i in keep])
                traf.swlnav[idx] = True
                # the reference passes its spawn waypoint now, so the first link's end gets
                # the anticipation distance of the speed reached (BlueSky computed it at rest)
                r = turn_radius_m(traf.tas[idx], sim.tan_bank)
                traf.actwp.turndist[idx] = r * sim.antic_factor[g0[keep]]
        E, W = act.shape
        cols = np.arange(n)

        def full(values, base):
            out = base.copy()
            out[0, slots] = values
            return out

        fin = lambda key: prof[key][k_last, cols]  # noqa: E731
        row = np.full((E, W), -1, dtype=np.int64)
        row[0, slots] = cols
        arrived = np.zeros((E, W), dtype=bool)
        arrived[0, slots] = k_last < S - 1
        arrived[0, slots[~alive]] = True
        k_last_all = np.full((E, W), -1)
        k_last_all[0, slots] = k_last
        hdg = fin("hdg")
        return StepMotion(
            substeps=S,
            dt_s=dt,
            act=act,
            route=st.route[:, :hi],
            s0_m=st.s_m[:, :hi],
            x0_m=st.x_m[:, :hi],
            y0_m=st.y_m[:, :hi],
            ux=np.sin(st.hdg_rad[:, :hi]),
            uy=np.cos(st.hdg_rad[:, :hi]),
            alt0_m=st.alt_m[:, :hi],
            tas0_mps=np.zeros((E, W)),
            s_m=full(fin("s"), st.s_m[:, :hi]),
            x_m=full(fin("x"), st.x_m[:, :hi]),
            y_m=full(fin("y"), st.y_m[:, :hi]),
            nav_e=np.zeros(n, dtype=np.int64),
            nav_a=slots,
            nav={  # BlueSky navigates: quietsky's own aim and switch are not used
                "h": hdg,
                "ux": np.sin(hdg),
                "uy": np.cos(hdg),
                "leg": fin("leg"),
                "aimed": np.zeros(n, dtype=bool),
                "switch": st.switch_s_m[0, slots],
            },
            alt_m=full(fin("alt"), st.alt_m[:, :hi]),
            vs_mps=full(vs, st.vs_mps[:, :hi]),
            gs_mps=full(gs, st.gs_mps[:, :hi]),
            arrived=arrived,
            k_last=k_last_all,
            row=row,
            s_prof_m=prof["s"],
            alt_prof_m=prof["alt"],
            x_prof_m=prof["x"],
            y_prof_m=prof["y"],
        )


def BlueSkySimulator(
    net, num_envs: int = 1, config: SimConfig | None = None, neighbour_radius_m=None
) -> Simulator:
    """A :class:`~quietsky.sim.core.Simulator` whose motion BlueSky computes."""
    return Simulator(
        net, num_envs, config, neighbour_radius_m, motion=BlueSkyMotion(net, num_envs, config)
    )

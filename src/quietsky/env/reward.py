"""Per-aircraft, per-step reward terms (spec section 5, with the corrected sign).

``default``::

    r = - rho * R_noise - (1 - rho) * min(lambda * n_same, 1),   lambda = 0.1

* ``R_noise`` = (N(z) - N(top layer)) / (N(lowest layer) - N(top layer)), clipped to [0, 1]
  (it leaves that range only during the take-off climb), with N the NPD curve
  (:func:`quietsky.noise.sel_db`) at the aircraft's altitude in ft: 0 at the top layer, 1 at the
  lowest. This is the paper's normalisation, with the penalty sign the reference uses.
* ``n_same`` = other airborne aircraft within the communication distance (horizontal) whose
  altitude differs by less than ``vertical_threshold_m`` (default: the scenario's LOS
  distance capped at its smallest layer spacing, :func:`default_vertical_threshold_m`; South
  Austin: 150 m, the same layer or in transition, adjacent layers being 152.4 m apart), counted
  while the ownship is at or above the lowest layer.

``paper`` (the reference implementation exactly):

* ``R_noise`` = (N(z_ft) - N(top)) / (N(0.1 ft) - N(top)) with the raw regression, top = the
  top layer (South Austin's 3000 ft),
  z_ft = altitude x 3.28084, N = 0 at exactly 0 m; no clipping (so R_noise > 1 below 168 ft and
  -4.60 on the ground).
* ``n_same`` counts every other aircraft present (the ones that just arrived included) within
  2.5 km except those with less than the goal distance of route left that are more than 150 m
  away, with |dz| below the vertical threshold, while the ownship reads at least the lowest
  layer (South Austin: 1000 ft).

``separation_term = "risk"`` (default reward only) replaces ``n_same`` by ``n_risk``
(:func:`conflict_counts`): the aircraft within the communication distance and the vertical
threshold whose straight-line predicted closest approach within 60 s is below the LOS distance.
``separation_term = "route-risk"`` predicts along the routes instead
(:func:`route_conflict_counts`): each aircraft flies on along its own remaining route at its
ground speed, so a conflict beyond a turn (a merge, a crossing after a waypoint) counts as
soon as it is within 60 s, where the straight line sees it only after the last turn.

``energy_weight = w_E > 0`` (default reward only) adds an energy term with its own weight, the
three weights on the simplex::

    r = - rho * R_noise - w_E * R_energy - (1 - rho - w_E) * min(lambda * n_same, 1)

* ``energy_term = "power"``: ``R_energy`` = the step's battery energy above level flight
  (:func:`quietsky.energy.step_energy_j`: climbs cost, descents save down to the floor) over the
  energy of a climb step at the maximum vertical speed, ``W vs_max T / eta`` (so a full-rate
  climb step reads 1, a level step 0);
* ``energy_term = "per-climb"``: ``R_energy`` = 1 for each climb begun in the step, with
  ``PER_CLIMB_PENALTY`` = 0.05 as its weight (the fixed penalty per climb of the authors'
  follow-up work): ``r = - rho R_noise - 0.05 x climbs - (1 - rho) R_sep``; ``energy_weight`` is
  then the flag that switches it on and must be 0.05.

With ``w_E = 0`` the reward is the two-weight one above, bit for bit.

Rewards are given to the aircraft that acted in the step, computed after it.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from quietsky import noise
from quietsky.env.pairs import PairTable
from quietsky.errors import ConfigError
from quietsky.metrics import paper_gate_ft
from quietsky.units import M_TO_FT, PAPER_M_TO_FT

REWARD_VARIANTS = ("default", "paper")
SEPARATION_TERMS = ("count", "risk", "route-risk", "risk-los")
ENERGY_TERMS = ("power", "per-climb")
PER_CLIMB_PENALTY = 0.05  # the fixed penalty per climb of energy_term "per-climb"
STEP_S = 4.0  # the decision interval every per-step reward term refers to (spec: 4 s)
RISK_LOOKAHEAD_S = 60.0  # the risk term's horizon: predicted closest approach within it
ROUTE_RISK_STEP_S = 2.0  # route-risk: the predicted positions are compared every this often


@dataclass(frozen=True)
class RewardTerms:
    noise: np.ndarray  # [E, A] R_noise (0 where the aircraft did not act)
    separation: np.ndarray  # [E, A] min(lambda * n_same, 1)
    n_same: np.ndarray  # [E, A] int
    total: np.ndarray  # [E, A] float32 reward
    energy: np.ndarray | None = None  # [E, A] R_energy (0 where the aircraft did not act)


def check_energy_weights(rho: float, energy_weight: float, energy_term: str) -> None:
    """The weights (rho, w_E, 1 - rho - w_E) must lie on the simplex (per-climb: w_E = 0.05,
    its fixed penalty, or 0)."""
    if energy_term not in ENERGY_TERMS:
        raise ConfigError(
            f"energy_term must be one of {', '.join(ENERGY_TERMS)}, got {energy_term!r}"
        )
    w = energy_weight
    if isinstance(w, bool) or not isinstance(w, (int, float)) or not 0.0 <= w <= 1.0:
        raise ConfigError(f"energy_weight must be a number in [0, 1], got {w!r}")
    if energy_term == "per-climb":
        if w not in (0.0, PER_CLIMB_PENALTY):
            raise ConfigError(
                f"energy_term 'per-climb' is a fixed penalty of {PER_CLIMB_PENALTY} per climb: "
                f"energy_weight must be {PER_CLIMB_PENALTY} (on) or 0 (off), got {w!r}"
            )
    elif rho + w > 1.0 + 1e-12:
        raise ConfigError(
            f"rho + energy_weight must be <= 1 (the separation weight is 1 - rho - energy_weight)"
            f", got {rho:g} + {w:g}"
        )


def default_vertical_threshold_m(net) -> float:
    """|dz| below which another aircraft counts in n_same: the LOS distance (spec 5.3, the
    reference's 150 m), but never the layer spacing or more (adjacent layers must not count)."""
    spacing_m = float(np.min(np.diff(net.layers_m)))
    return min(net.scenario.separation.los_distance_m, spacing_m)


def noise_term(alt_m: np.ndarray, layers_ft, curve, variant: str = "default") -> np.ndarray:
    """R_noise for altitudes ``alt_m`` (any shape)."""
    if variant == "paper":  # normalised to the top layer (the reference's 3000 ft)
        z_ft = alt_m * PAPER_M_TO_FT
        n_min = noise.sel_raw_db(float(layers_ft[-1]), curve)
        n_max = noise.sel_raw_db(0.1, curve)
        with np.errstate(divide="ignore", invalid="ignore"):
            n = np.where(z_ft > 0, noise.sel_raw_db(np.where(z_ft > 0, z_ft, 1.0), curve), 0.0)
        return (n - n_min) / (n_max - n_min)
    lo = noise.sel_db(layers_ft[-1], curve)
    hi = noise.sel_db(layers_ft[0], curve)
    return np.clip((noise.sel_db(alt_m * M_TO_FT, curve) - lo) / (hi - lo), 0.0, 1.0)


def same_layer_counts(
    sim, pairs: PairTable, vertical_threshold_m: float, variant: str = "default"
) -> np.ndarray:
    """n_same [E, A] for the aircraft that acted in the last step."""
    st, net = sim.state, sim.net
    sc = net.scenario
    sep = sc.separation
    fi, fj = pairs.f_own, pairs.f_other
    E, A = st.airborne.shape
    if sim.compiled:  # the same counts, compiled (quietsky.env.kernels)
        from quietsky.env import kernels

        n = kernels.same_layer_counts(
            fi, fj, pairs.d_m, pairs.dz_m, st.acted.reshape(-1), st.airborne.reshape(-1),
            st.alt_m.reshape(-1), st.route.reshape(-1), st.s_m.reshape(-1), net.route_length_m,
            float(sep.communication_distance_m), float(vertical_threshold_m), variant == "paper",
            float(sep.goal_distance_m), float(sep.los_distance_m), PAPER_M_TO_FT,
            float(paper_gate_ft(sc.layers_ft)), float(net.layers_m[0] - 1e-6),
        )  # fmt: skip
        return n.reshape(E, A)
    sel = (pairs.d_m < sep.communication_distance_m) & (np.abs(pairs.dz_m) < vertical_threshold_m)
    sel &= st.acted.reshape(-1)[fi]
    alt_own = st.alt_m.reshape(-1)[fi]
    if variant == "paper":
        other = st.route.reshape(-1)[fj]
        remaining = net.route_length_m[other] - st.s_m.reshape(-1)[fj]
        sel &= ~((remaining < sep.goal_distance_m) & (pairs.d_m > sep.los_distance_m))
        sel &= alt_own * PAPER_M_TO_FT >= paper_gate_ft(sc.layers_ft)  # the lowest layer
    else:
        sel &= st.airborne.reshape(-1)[fj]
        sel &= alt_own >= net.layers_m[0] - 1e-6
    return np.bincount(fi[sel], minlength=E * A).reshape(E, A)


def _risk_candidates(sim, pairs: PairTable, vertical_threshold_m: float):
    """(own, other) flat indices of the pairs a risk term examines: the other airborne, within
    the communication distance and the vertical threshold, the ownship acted in the last step
    and is at or above the lowest layer."""
    sep = sim.net.scenario.separation
    sel = (pairs.d_m < sep.communication_distance_m) & (np.abs(pairs.dz_m) < vertical_threshold_m)
    sel &= _examined(sim, pairs)
    return pairs.f_own[sel], pairs.f_other[sel]


def _examined(sim, pairs: PairTable) -> np.ndarray:
    """[P] bool: the ownship acted in the last step and is at or above the lowest layer, the
    other is airborne (the pairs the risk and LOS terms look at)."""
    st = sim.state
    fi, fj = pairs.f_own, pairs.f_other
    sel = st.acted.reshape(-1)[fi] & st.airborne.reshape(-1)[fj]
    return sel & (st.alt_m.reshape(-1)[fi] >= sim.net.layers_m[0] - 1e-6)


def predicted_conflicts(
    sim, pairs: PairTable, vertical_threshold_m: float, along_routes: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """(own, other) flat indices of the predicted conflicts among the pairs a risk term
    examines (:func:`_risk_candidates`): the horizontal closest approach within the next
    ``RISK_LOOKAHEAD_S`` is below the LOS distance, predicted on straight lines at the current
    velocities, or ``along_routes``: each aircraft flying on along its remaining route at its
    ground speed (held at the route's end), compared every ``ROUTE_RISK_STEP_S``."""
    st, net = sim.state, sim.net
    sep = net.scenario.separation
    fi, fj = _risk_candidates(sim, pairs, vertical_threshold_m)
    if along_routes:
        return _route_conflicts(net, st, fi, fj, sep.los_distance_m)
    x, y = st.x_m.reshape(-1), st.y_m.reshape(-1)
    gs = st.gs_mps.reshape(-1)
    vx, vy = st.ux.reshape(-1) * gs, st.uy.reshape(-1) * gs
    rx, ry = x[fj] - x[fi], y[fj] - y[fi]
    wx, wy = vx[fj] - vx[fi], vy[fj] - vy[fi]
    w2 = wx * wx + wy * wy
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(w2 > 1e-12, -(rx * wx + ry * wy) / w2, 0.0)
    t = np.clip(t, 0.0, RISK_LOOKAHEAD_S)
    cx, cy = rx + wx * t, ry + wy * t
    risky = cx * cx + cy * cy < sep.los_distance_m**2
    return fi[risky], fj[risky]


def _route_conflicts(net, st, fi, fj, los_m: float) -> tuple[np.ndarray, np.ndarray]:
    if not fi.size:
        return fi, fj
    route, s, gs = st.route.reshape(-1), st.s_m.reshape(-1), st.gs_mps.reshape(-1)
    t = np.arange(0.0, RISK_LOOKAHEAD_S + 1e-9, ROUTE_RISK_STEP_S)  # [T]

    def ahead(f):  # [n, T] positions along the route
        r = np.broadcast_to(route[f][:, None], (f.size, t.size))
        end = net.route_length_m[route[f]][:, None]
        _, x, y = net.locate(r, np.minimum(s[f][:, None] + gs[f][:, None] * t, end))
        return x, y

    xi, yi = ahead(fi)
    xj, yj = ahead(fj)
    risky = ((xi - xj) ** 2 + (yi - yj) ** 2).min(axis=1) < los_m**2
    return fi[risky], fj[risky]


def conflict_counts(
    sim, pairs: PairTable, vertical_threshold_m: float, along_routes: bool = False
) -> np.ndarray:
    """n_risk [E, A]: other airborne aircraft within the communication distance, less than the
    vertical threshold above or below, whose predicted horizontal closest approach within the
    next ``RISK_LOOKAHEAD_S`` is below the LOS distance (the aircraft that acted in the last
    step; a conflict measured directly instead of by crowding); straight-line prediction, or
    ``along_routes`` (:func:`predicted_conflicts`)."""
    E, A = sim.state.airborne.shape
    fi, _ = predicted_conflicts(sim, pairs, vertical_threshold_m, along_routes)
    return np.bincount(fi, minlength=E * A).reshape(E, A)


def los_counts(sim, pairs: PairTable) -> np.ndarray:
    """n_los [E, A]: other airborne aircraft closer than the LOS distance in 3-D (horizontal
    distance and altitude difference at the decision time), for the aircraft that acted in the
    last step and are at or above the lowest layer (the pairs a risk term examines)."""
    E, A = sim.state.airborne.shape
    d_los = sim.net.scenario.separation.los_distance_m
    sel = pairs.d_m * pairs.d_m + pairs.dz_m * pairs.dz_m < d_los * d_los
    sel &= _examined(sim, pairs)
    return np.bincount(pairs.f_own[sel], minlength=E * A).reshape(E, A)


def route_conflict_counts(sim, pairs: PairTable, vertical_threshold_m: float) -> np.ndarray:
    """n_risk [E, A] predicted along the routes: the pairs :func:`conflict_counts` examines
    whose positions, each aircraft flying on along its remaining route at its ground speed
    (held at the route's end), come within the LOS distance at some time 0, 2, ..., 60 s
    ahead (``ROUTE_RISK_STEP_S``, ``RISK_LOOKAHEAD_S``)."""
    return conflict_counts(sim, pairs, vertical_threshold_m, along_routes=True)


class Reward:
    """The reward of one env configuration; per-layer noise terms are tabulated once."""

    def __init__(
        self,
        net,
        rho: float,
        curve,
        variant: str = "default",
        lam: float = 0.1,
        vertical_threshold_m: float | None = None,
        separation: str = "count",
        energy_weight: float = 0.0,
        energy_term: str = "power",
    ) -> None:
        if variant == "paper" and separation != "count":
            raise ConfigError("the paper reward has the reference's count term only")
        if variant == "paper" and energy_weight:
            raise ConfigError("the paper reward has no energy term")
        check_energy_weights(rho, energy_weight, energy_term)
        self.energy_weight, self.energy_term = float(energy_weight), energy_term
        perf = net.scenario.performance
        from quietsky.energy import POWER_PRESETS

        power = POWER_PRESETS[perf.power_model]
        self.energy_scale_j = (
            power.weight_n * perf.max_vertical_speed_mps * STEP_S / power.efficiency
        )  # a full-rate climb over one 4 s decision step
        self.separation = separation
        self.rho, self.curve, self.variant = rho, curve, variant
        self.lam = lam
        self.vertical_threshold_m = (
            default_vertical_threshold_m(net)
            if vertical_threshold_m is None
            else vertical_threshold_m
        )
        self.layers_ft = net.scenario.layers_ft
        self.layer_noise = noise_term(net.layers_m, self.layers_ft, curve, variant)

    @functools.cached_property
    def _kernel_params(self) -> np.ndarray:
        """The constants of :func:`noise_term`, as it computes them (the compiled kernel's;
        computed once per reward)."""
        c, layers = self.curve, self.layers_ft
        if self.variant == "paper":
            lo = noise.sel_raw_db(float(layers[-1]), c)
            span = noise.sel_raw_db(0.1, c) - lo
            m_to_ft = PAPER_M_TO_FT
        else:
            lo = noise.sel_db(layers[-1], c)
            span = noise.sel_db(layers[0], c) - lo
            m_to_ft = M_TO_FT
        d_lo, d_hi = noise.NPD_VALID_RANGE_FT
        lg_hi = np.log10(d_hi)
        slope = c.b + 2.0 * c.c * lg_hi
        return np.array([m_to_ft, c.a, c.b, c.c, lo, span, d_lo, d_hi, lg_hi, slope])

    def __call__(self, sim, pairs: PairTable, rho: np.ndarray | None = None) -> RewardTerms:
        """The step's terms; ``rho`` [E] gives each env its own noise weight (a
        rho-conditioned training run), default the configuration's."""
        st = sim.state
        E, A = st.airborne.shape
        hi = sim.window()
        acted = st.acted[:, :hi]
        alt = st.alt_m[:, :hi]
        level = alt == st.target_alt_m[:, :hi]
        r_noise = np.zeros((E, A))
        if sim.compiled:  # the same terms, compiled (quietsky.env.kernels)
            from quietsky.env import kernels

            kernels.noise_rewards(
                r_noise[:, :hi], acted, alt, st.target_alt_m[:, :hi], st.layer[:, :hi],
                self.layer_noise, self.variant == "paper", self._kernel_params,
            )  # fmt: skip
        else:
            r_noise[:, :hi] = np.where(acted, self.layer_noise[st.layer[:, :hi]], 0.0)
            e, a = np.nonzero(acted & ~level)
            r_noise[e, a] = noise_term(alt[e, a], self.layers_ft, self.curve, self.variant)
        if self.separation in ("risk", "route-risk", "risk-los"):
            along = self.separation == "route-risk"
            n_same = conflict_counts(sim, pairs, self.vertical_threshold_m, along)
        else:
            n_same = same_layer_counts(sim, pairs, self.vertical_threshold_m, self.variant)
        crowd = self.lam * n_same[:, :hi]
        if self.separation == "risk-los":
            crowd = crowd + los_counts(sim, pairs)[:, :hi]
        r_sep = np.zeros((E, A))
        r_sep[:, :hi] = np.where(acted, np.minimum(crowd, 1.0), 0.0)
        total = np.zeros((E, A), dtype=np.float32)
        w = self.rho if rho is None else np.asarray(rho, dtype=np.float64)[:, None]
        r_energy = np.zeros((E, A))
        if self.energy_term == "per-climb":
            r_energy[:, :hi] = np.where(acted, sim.began_climb[:, :hi], 0.0)
        else:
            r_energy[:, :hi] = np.where(
                acted, sim.step_energy_change_j[:, :hi] / self.energy_scale_j, 0.0
            )
        if self.energy_weight == 0.0:  # the two-weight reward, bit for bit
            total[:, :hi] = np.where(acted, -w * r_noise[:, :hi] - (1.0 - w) * r_sep[:, :hi], 0.0)
        elif self.energy_term == "per-climb":
            total[:, :hi] = np.where(
                acted,
                -w * r_noise[:, :hi] - PER_CLIMB_PENALTY * r_energy[:, :hi]
                - (1.0 - w) * r_sep[:, :hi],
                0.0,
            )  # fmt: skip
        else:
            we = self.energy_weight
            total[:, :hi] = np.where(
                acted,
                -w * r_noise[:, :hi] - we * r_energy[:, :hi] - (1.0 - w - we) * r_sep[:, :hi],
                0.0,
            )
        return RewardTerms(r_noise, r_sep, n_same, total, r_energy)

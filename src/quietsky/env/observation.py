"""Local observations of every airborne aircraft, as batched arrays.

Ownship features ``own[E, A, 5]``, each in [0, 1]:

====  =======================  ===============================================================
 idx  feature                  normalisation
====  =======================  ===============================================================
  0   altitude                 alt_ft / top_layer_ft (clipped to [0, 1])
  1   level change in progress 1 while changing level (the take-off climb included), else 0
  2   target altitude          target_ft / top_layer_ft
  3   previous action          action / 2 (0 descend, 0.5 hold, 1 climb); hold before the first
  4   ambient level            (ambient_dB - lo) / (hi - lo), clipped: the zone the aircraft is
                               over; lo-hi = 40-60 dB widened to the scenario's zones
                               (:func:`ambient_scale_db`)
====  =======================  ===============================================================

Intruder features ``intr[E, A, K, 3]``: up to ``K`` other aircraft within the communication
distance (horizontal), nearest first (to 1 mm), with a mask ``intr_mask[E, A, K]``; padded
rows are all zero *and* masked:

====  ===========================  ===========================================================
 idx  feature                      normalisation
====  ===========================  ===========================================================
  0   horizontal distance          d / communication_distance_m
  1   relative altitude            ((own - intruder) / layer_span + 1) / 2, clipped; layer_span
                                   = top - lowest layer (2000 ft for South Austin)
  2   intruder's previous action   action / 2
====  ===========================  ===========================================================

Feature sets (``features``): ``base`` is the tables above (the reference's information);
``rich`` appends, to the ownship, its heading (sin, cos, each mapped to [0, 1]), the remaining
route fraction and the distance to the active waypoint (the next hub's zone) over 4 x the
communication range; and to each intruder row its bearing relative to the ownship's heading
(sin, cos), the closure rate over twice the fastest cruise TAS (0.5 = constant distance, above
= closing), the time to closest approach over 120 s (1 when diverging or later) and whether its
remaining route crosses, touches or overlaps ours (1) or not (0). So a policy can tell a
converging aircraft from a diverging one and a head-on corridor from a same-direction one.
``rich-priority`` is ``rich`` plus, per intruder, ``right_of_way``: 1 when the intruder took off
before the ownship (the same second: the lower schedule index), so of any pair exactly one sees
a 1 and a shared policy can learn which of two mirror-image aircraft gives way.
``rich-plan`` is ``rich`` plus, to the ownship, the network's static route-layer plan (the
assignment ``layer-by-route`` flies): the planned layer's altitude over the top layer's and the
planned layer's offset from the target layer, ``((planned - target) / (L - 1) + 1) / 2``.

Intruder selection (``intruder_mode``):

``all``
    every other airborne aircraft within range.
``paper``
    the reference filter of spec 3.3 among every aircraft present at the decision time (those
    that just arrived included): skip an intruder with less than ``goal_distance_m`` of route
    left that is more than ``los_distance_m`` away; beyond the communication distance; whose
    remaining path does not cross, touch or overlap the ownship's; or, when both have a current
    link, on the same link or on its reverse.

Which previous action is reported (``previous_action``): ``sent``, the last command given (the
reference's, spec 3.1: commands sent while a change was still in progress count, although they
had no effect), or ``effective``, the last command that took effect.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from quietsky.env.pairs import PairTable, pair_table, paper_intruder_filter
from quietsky.env.rich import (
    PLAN_OWN_FEATURES,
    PRIORITY_INTRUDER_FEATURES,
    RICH_INTRUDER_FEATURES,
    RICH_OWN_FEATURES,
    plan_own_features,
    rich_intruder_features,
    rich_own_features,
    right_of_way,
)
from quietsky.errors import ConfigError
from quietsky.units import M_TO_FT

OWN_FEATURES = ("altitude", "changing", "target_altitude", "previous_action", "ambient")
INTRUDER_FEATURES = ("distance", "relative_altitude", "previous_action")
AMBIENT_LOW_DB, AMBIENT_HIGH_DB = 40.0, 60.0  # the reference's range (spec 3.1)
AMBIENT_STEP_DB = 5.0


def ambient_scale_db(zone_ambient_db) -> tuple[float, float]:
    """The ambient feature's (low, high): the reference's 40-60 dB, widened in 5 dB steps to
    cover the scenario's zones (a network of 61-66 dB zones reads 0.70-0.87, not 1.0 for all).
    South Austin's zones (40-59 dB) keep the reference's range."""
    amb = np.asarray(zone_ambient_db, dtype=np.float64)
    lo = min(AMBIENT_LOW_DB, AMBIENT_STEP_DB * np.floor(amb.min() / AMBIENT_STEP_DB))
    hi = max(AMBIENT_HIGH_DB, AMBIENT_STEP_DB * np.ceil(amb.max() / AMBIENT_STEP_DB))
    return float(lo), float(hi)


PREVIOUS_ACTION_MODES = ("sent", "effective")
INTRUDER_MODES = ("all", "paper")

FEATURE_SETS = {
    "base": (OWN_FEATURES, INTRUDER_FEATURES),
    "rich": (OWN_FEATURES + RICH_OWN_FEATURES, INTRUDER_FEATURES + RICH_INTRUDER_FEATURES),
    "rich-priority": (
        OWN_FEATURES + RICH_OWN_FEATURES,
        INTRUDER_FEATURES + PRIORITY_INTRUDER_FEATURES,
    ),
    "rich-plan": (
        OWN_FEATURES + RICH_OWN_FEATURES + PLAN_OWN_FEATURES,
        INTRUDER_FEATURES + RICH_INTRUDER_FEATURES,
    ),
}


@functools.lru_cache(maxsize=16)
def _network_ambient_scale(net) -> tuple[float, float]:
    """:func:`ambient_scale_db` of a network, once per network (networks hash by identity)."""
    return ambient_scale_db(net.zone_ambient_db)


def feature_counts(features: str, rho_input: bool = False) -> tuple[int, int]:
    """(ownship, intruder) feature counts of a feature set (``rho_input``: plus the env's rho
    as the last ownship feature, for rho-conditioned policies)."""
    own, intr = FEATURE_SETS[features]
    return len(own) + int(rho_input), len(intr)


@dataclass(frozen=True)
class ObservationConfig:
    num_intruders: int = 16  # K, intruder rows per aircraft
    intruder_mode: str = "all"  # "all" or "paper"
    previous_action: str = "sent"  # "sent" (reference) or "effective"
    features: str = "base"  # "base" (the reference's 5 + 3) or "rich" (FEATURE_SETS)
    rho_input: bool = False  # append each env's rho to the ownship features (conditioned)

    def __post_init__(self) -> None:
        if isinstance(self.num_intruders, bool) or not isinstance(self.num_intruders, int):
            raise ConfigError(f"num_intruders must be an integer >= 1, got {self.num_intruders!r}")
        if self.num_intruders < 1:
            raise ConfigError(f"num_intruders must be >= 1, got {self.num_intruders}")
        if self.intruder_mode not in INTRUDER_MODES:
            raise ConfigError(
                f"intruder_mode must be one of {', '.join(INTRUDER_MODES)}, "
                f"got {self.intruder_mode!r}"
            )
        if self.features not in FEATURE_SETS:
            raise ConfigError(
                f"features must be one of {', '.join(FEATURE_SETS)}, got {self.features!r}"
            )
        if self.previous_action not in PREVIOUS_ACTION_MODES:
            raise ConfigError(
                f"previous_action must be one of {', '.join(PREVIOUS_ACTION_MODES)}, "
                f"got {self.previous_action!r}"
            )


@dataclass(frozen=True)
class Observation:
    """What a policy sees at one decision time (arrays over envs x aircraft slots)."""

    own: np.ndarray  # [E, A, 5] float32 in [0, 1]
    intr: np.ndarray  # [E, A, K, 3] float32 in [0, 1]; zero where masked
    intr_mask: np.ndarray  # [E, A, K] bool, row holds a real intruder
    action_mask: np.ndarray  # [E, A, 3] bool, commands that would take effect (hold always)
    active: np.ndarray  # [E, A] bool, airborne aircraft that must act now (slots of aircraft
    #                     that arrived in the last step keep their final observation)
    # side information for rule-based policies (learned policies must not use it)
    route: np.ndarray  # [E, A] int route index (0 where inactive)
    layer: np.ndarray  # [E, A] int current target layer index
    layer_span_ft: float  # normalisation constant of the relative altitude
    layer_spacing_ft: float  # smallest gap between layers
    num_layers: int
    remaining_m: np.ndarray | None = None  # [E, A] route left to the destination, m (0 inactive)
    aircraft: np.ndarray | None = None  # [E, A] schedule index of the slot's aircraft (-1 inactive)


def action_mask(sim) -> np.ndarray:
    """[E, A, 3] bool: descend / climb valid when level and not at the bottom / top layer."""
    st = sim.state
    hi = sim.window()
    mask = np.zeros(st.airborne.shape + (3,), dtype=bool)
    mask[..., 1] = True
    level = st.airborne[:, :hi] & (st.alt_m[:, :hi] == st.target_alt_m[:, :hi])
    layer = st.layer[:, :hi]
    mask[:, :hi, 0] = level & (layer > 0)
    mask[:, :hi, 2] = level & (layer < sim.net.num_layers - 1)
    return mask


def build_observation(
    sim,
    config: ObservationConfig | None = None,
    intruders: bool = True,
    pairs: PairTable | None = None,
    rho: np.ndarray | None = None,
) -> Observation:
    """Observations of every airborne aircraft of ``sim``.

    With ``intruders=False`` the intruder arrays have zero rows (``K = 0``), for policies that
    do not read them. ``pairs`` may pass a :func:`pair_table` already computed this step.
    ``rho`` [E]: each env's noise weight, the last ownship feature when ``rho_input``.
    """
    cfg = config or ObservationConfig()
    st, net = sim.state, sim.net
    sc = net.scenario
    E, A = st.num_envs, st.max_aircraft
    K = cfg.num_intruders if intruders else 0
    top_ft = float(sc.layers_ft[-1])
    span_ft = float(sc.layers_ft[-1] - sc.layers_ft[0]) or 1.0
    prev = st.last_action if cfg.previous_action == "sent" else st.last_effective
    active = st.airborne
    # aircraft that arrived in the last step keep their final observation; every other
    # inactive slot is zero
    present = active | st.done_now
    hi = sim.window()  # slots beyond hold no aircraft in any env

    own_names, intr_names = FEATURE_SETS[cfg.features]
    rich = len(own_names) > len(OWN_FEATURES)  # the set holds the rich features
    priority = "right_of_way" in intr_names
    planned = PLAN_OWN_FEATURES[0] in own_names
    own = np.zeros((E, A, len(own_names) + int(cfg.rho_input)), dtype=np.float32)
    w = present[:, :hi]
    a_lo, a_hi = _network_ambient_scale(net)
    if sim.compiled:  # the same features, compiled (quietsky.env.kernels)
        from quietsky.env import kernels

        slots = kernels.own_rows(
            own, active, st.done_now, st.alt_m, st.target_alt_m, prev, st.zone_iv, net.zb_zone,
            net.zone_ambient_db, st.route, st.layer, st.s_m, st.ac, net.route_length_m, hi,
            M_TO_FT / top_ft, a_lo, a_hi - a_lo, net.num_layers,
        )  # fmt: skip
    else:
        alt, tgt = st.alt_m[:, :hi], st.target_alt_m[:, :hi]
        amb = net.zone_ambient_db[net.zb_zone[st.zone_iv[:, :hi]]]
        own[:, :hi, 0] = np.clip(alt * (M_TO_FT / top_ft), 0.0, 1.0) * w
        own[:, :hi, 1] = (alt != tgt) & w
        own[:, :hi, 2] = np.clip(tgt * (M_TO_FT / top_ft), 0.0, 1.0) * w
        own[:, :hi, 3] = prev[:, :hi] * w / 2.0
        own[:, :hi, 4] = w * np.clip((amb - a_lo) / (a_hi - a_lo), 0.0, 1.0)
        slots = (
            action_mask(sim),
            np.where(active, st.route, 0),
            np.where(active, st.layer, 0).astype(np.int64),
            np.where(active, net.route_length_m[st.route] - st.s_m, 0.0),
            np.where(active, st.ac, -1),
        )
    if rich:
        rich_own_features(sim, own, w, hi)
    if planned:
        plan_own_features(sim, own, w, hi, own_names.index(PLAN_OWN_FEATURES[0]))
    if cfg.rho_input:
        if rho is None:
            raise ValueError("rho_input needs each env's rho (rho=[E])")
        own[:, :hi, -1] = w * np.asarray(rho, dtype=np.float64)[:, None]

    G = len(intr_names)
    intr = np.zeros((E, A, K, G), dtype=np.float32)
    mask = np.zeros((E, A, K), dtype=bool)
    if K:
        d_comm = sc.separation.communication_distance_m
        p = pairs if pairs is not None else pair_table(sim, d_comm)
        sel = present.reshape(-1)[p.f_own] & (p.d_m < d_comm)
        if cfg.intruder_mode == "all":
            sel &= active.reshape(-1)[p.f_other]
        else:
            idx = np.flatnonzero(sel)
            sel[idx] = paper_intruder_filter(sim, p.subset(idx))
        fo, ft, d, dz = p.f_own[sel], p.f_other[sel], p.d_m[sel], p.dz_m[sel]
        flat = intr.reshape(-1, G)
        if sim.compiled:  # the same rows, compiled (quietsky.env.kernels)
            from quietsky.env import kernels

            k = kernels.rank_nearest(fo, d, E * A, K)
            keep = kernels.fill_intruders(
                flat, mask.reshape(-1), fo, ft, d, dz, k, K, prev.reshape(-1), d_comm,
                M_TO_FT, span_ft,
            )  # fmt: skip
            fo, ft, d, row = fo[keep], ft[keep], d[keep], fo[keep] * K + k[keep]
        else:
            k = _rank_nearest(fo, d)
            keep = k < K
            fo, ft, d, dz, k = fo[keep], ft[keep], d[keep], dz[keep], k[keep]
            row = fo * K + k
            flat[row, :3] = np.stack(
                [
                    d / d_comm,
                    np.clip((dz * M_TO_FT / span_ft + 1.0) / 2.0, 0.0, 1.0),
                    prev.reshape(-1)[ft] / 2.0,
                ],
                axis=-1,
            )
            mask.reshape(-1)[row] = True
        if rich:
            n0 = len(INTRUDER_FEATURES)
            flat[row, n0 : n0 + len(RICH_INTRUDER_FEATURES)] = rich_intruder_features(
                sim, fo, ft, d
            )
        if priority:
            flat[row, intr_names.index("right_of_way")] = right_of_way(sim, fo, ft)

    layers = sc.layers_ft
    spacing = min(b - a for a, b in zip(layers, layers[1:])) if len(layers) > 1 else 1.0
    return Observation(
        own=own,
        intr=intr,
        intr_mask=mask,
        action_mask=slots[0],
        active=active.copy(),
        route=slots[1],
        layer=slots[2],
        layer_span_ft=span_ft,
        layer_spacing_ft=float(spacing),
        num_layers=net.num_layers,
        remaining_m=slots[3],
        aircraft=slots[4],
    )


def _rank_nearest(group: np.ndarray, d_m: np.ndarray) -> np.ndarray:
    """Rank of each pair among the pairs of its ``group`` (ownship) by distance, 0 = nearest.

    One integer sort of packed keys (group, distance to 1/1024 m, position); pairs closer than
    that in distance keep their input order, so the result is deterministic.
    """
    n = group.size
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    dq = np.minimum(d_m * 1024.0, 2.0**22 - 1).astype(np.int64)
    if n < 2**20 and group.max() < 2**21:  # group: flat ownship index e * A + slot
        key = np.sort((group << 42) | (dq << 20) | np.arange(n))
        order = key & (2**20 - 1)
        g = key >> 42
    else:  # too large to pack: a lexicographic sort
        order = np.lexsort((np.arange(n), dq, group))
        g = group[order]
    start = np.flatnonzero(np.r_[True, g[1:] != g[:-1]])
    rank = np.empty(n, dtype=np.int64)
    rank[order] = np.arange(n) - np.repeat(start, np.diff(np.r_[start, n]))
    return rank

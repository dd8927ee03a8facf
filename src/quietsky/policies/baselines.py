"""Rule-based baseline policies, behind the same interface as learned ones.

``hold-lowest``
    Never changes level: every aircraft cruises at the lowest layer (South Austin: 1000 ft).
``always-climb``
    Climbs whenever it can, so every aircraft goes to the top layer and stays there. No policy
    can spend more time at the top (climbs take time).
``random``
    Uniform over the commands that would take effect (the action mask), from a generator seeded
    per episode.
``layer-by-route``
    Each route has a fixed layer; aircraft climb to it and stay. The assignment is the
    network's route-layer plan (:mod:`quietsky.network.layers`): the route-conflict graph
    (polylines within ``2 x los_distance_m`` of each other anywhere: crossings, merges, shared
    links, the parallel reverse corridors) coloured greedily into the layers, higher (quieter)
    layers first.
``climb-avoid``
    A local-information heuristic: climb for quiet while the layer above is free of nearby
    aircraft, but when an aircraft within ``radius_m`` (default: the communication distance)
    shares the current layer, step to the adjacent layer with fewer nearby aircraft (up on ties),
    or hold if neither has fewer.
``climb-if-worth-it[:rho=R,energy=W]``
    The noise-energy trade of the energy reward (``quietsky.env.reward``) as a rule: a level
    aircraft climbs one layer when the noise term it would save over the rest of its route,
    ``rho x (R_noise(l) - R_noise(l + 1)) x remaining time / 4 s``, exceeds the energy term the
    climb costs, ``W x dh / (vs_max x 4 s)`` (the climb's battery energy above level flight over
    a full-rate climb step's); it never descends. Separation is ignored. Defaults rho 0.3,
    energy 0.1.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from quietsky.env.observation import Observation
from quietsky.network.layers import route_layer_plan
from quietsky.policies.base import CLIMB, DESCEND, HOLD, EpisodeRNGs


class _Constant:
    needs_intruders = False

    def __init__(self, action: int, name: str) -> None:
        self.name = name
        self._action = action

    def reset(self, envs: np.ndarray, seeds: Sequence[int]) -> None:
        pass

    def act(self, obs: Observation) -> np.ndarray:
        return np.full(obs.active.shape, self._action, dtype=np.int64)


def hold_lowest() -> _Constant:
    """The ``hold-lowest`` policy: ``HOLD`` for every aircraft, always."""
    return _Constant(HOLD, "hold-lowest")


def always_climb() -> _Constant:
    """The ``always-climb`` policy: ``CLIMB`` for every aircraft, always."""
    return _Constant(CLIMB, "always-climb")


class RandomPolicy:
    """Uniform over valid commands; one generator per env, re-seeded at each episode start."""

    name = "random"
    needs_intruders = False

    def __init__(self) -> None:
        self._rngs = EpisodeRNGs()

    def reset(self, envs: np.ndarray, seeds: Sequence[int]) -> None:
        self._rngs.reset(envs, seeds)

    def act(self, obs: Observation) -> np.ndarray:
        u = self._rngs.uniforms(*obs.active.shape)
        valid = obs.action_mask
        n = valid.sum(axis=-1)
        pick = np.minimum((u * n).astype(np.int64), n - 1)  # index among the valid commands
        rank = np.cumsum(valid, axis=-1) - 1
        hit = valid & (rank == pick[..., None])
        return np.argmax(hit, axis=-1)


class LayerByRoute:
    name = "layer-by-route"
    needs_intruders = False

    def __init__(self, net) -> None:
        self.route_layer = route_layer_plan(net)

    def reset(self, envs: np.ndarray, seeds: Sequence[int]) -> None:
        pass

    def act(self, obs: Observation) -> np.ndarray:
        want = self.route_layer[obs.route]
        return np.where(want > obs.layer, CLIMB, np.where(want < obs.layer, DESCEND, HOLD))


class ClimbAvoid:
    name = "climb-avoid"
    needs_intruders = True

    def __init__(self, radius_m: float | None = None, comm_distance_m: float = 2500.0) -> None:
        self.radius_m = comm_distance_m if radius_m is None else radius_m
        self.comm_distance_m = comm_distance_m

    def reset(self, envs: np.ndarray, seeds: Sequence[int]) -> None:
        pass

    def act(self, obs: Observation) -> np.ndarray:
        near = obs.intr_mask & (obs.intr[..., 0] * self.comm_distance_m < self.radius_m)
        # intruder altitude minus own, in layer spacings
        up_ft = -(obs.intr[..., 1] * 2.0 - 1.0) * obs.layer_span_ft
        offset = up_ft / obs.layer_spacing_ft

        def count(k: int) -> np.ndarray:
            return (near & (np.abs(offset - k) < 0.5)).sum(axis=-1)

        same, above, below = count(0), count(1), count(-1)
        can_up, can_down = obs.action_mask[..., CLIMB], obs.action_mask[..., DESCEND]
        big = np.iinfo(np.int64).max
        above_c = np.where(can_up, above, big)
        below_c = np.where(can_down, below, big)
        side = np.where(above_c <= below_c, CLIMB, DESCEND)
        best = np.minimum(above_c, below_c)
        crowded = same > 0
        act = np.where(crowded & (best < same), side, HOLD)
        act = np.where(~crowded & can_up & (above == 0), CLIMB, act)
        return act


class ClimbIfWorthIt:
    """Climb while the remaining route makes the climb's noise saving worth its energy."""

    needs_intruders = False

    def __init__(self, net, rho: float = 0.3, energy_weight: float = 0.1) -> None:
        from quietsky.atmosphere import cas_to_tas_mps
        from quietsky.env.reward import STEP_S, check_energy_weights, noise_term
        from quietsky.noise import npd_curve
        from quietsky.units import KT_TO_MPS

        check_energy_weights(rho, energy_weight, "power")
        self.rho, self.energy_weight = rho, energy_weight
        self.name = f"climb-if-worth-it:rho={rho:g},energy={energy_weight:g}"
        sc = net.scenario
        perf = sc.performance
        r = noise_term(net.layers_m, sc.layers_ft, npd_curve("L-centreline", sc.npd))
        self.saving_per_s = np.append(r[:-1] - r[1:], 0.0) / STEP_S  # [NL], 0 at the top
        dh = np.diff(net.layers_m)
        self.cost = np.append(  # [NL]; nothing is worth a climb from the top layer
            energy_weight * dh / (perf.max_vertical_speed_mps * STEP_S), np.inf
        )
        self.tas_above_mps = np.append(
            cas_to_tas_mps(perf.cruise_cas_kt * KT_TO_MPS, net.layers_m[1:]), 1.0
        )

    def reset(self, envs: np.ndarray, seeds: Sequence[int]) -> None:
        pass

    def act(self, obs: Observation) -> np.ndarray:
        layer = obs.layer
        remaining_s = obs.remaining_m / self.tas_above_mps[layer]
        worth = self.rho * self.saving_per_s[layer] * remaining_s > self.cost[layer]
        return np.where(worth & obs.action_mask[..., CLIMB], CLIMB, HOLD)


def parse_climb_if_worth_it(name: str, net) -> ClimbIfWorthIt:
    """``climb-if-worth-it`` or ``climb-if-worth-it:rho=0.3,energy=0.1``."""
    from quietsky.errors import ConfigError

    _, _, args = name.partition(":")
    kw = {}
    for part in filter(None, (a.strip() for a in args.split(","))):
        key, eq, value = part.partition("=")
        names = {"rho": "rho", "energy": "energy_weight"}
        try:
            if not eq or key not in names:
                raise ValueError
            kw[names[key]] = float(value)
        except ValueError:
            raise ConfigError(
                f"policy {name!r}: expected climb-if-worth-it[:rho=R,energy=W], e.g. "
                "climb-if-worth-it:rho=0.3,energy=0.1"
            ) from None
    return ClimbIfWorthIt(net, **kw)

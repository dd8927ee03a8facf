"""Policies: the interface and the rule-based baselines (learned and planned policies live in
:mod:`quietsky.agent` and :mod:`quietsky.planning`; :func:`quietsky.compose.resolve_policy`
resolves any policy name)."""

from __future__ import annotations

from quietsky.errors import ConfigError
from quietsky.policies.base import CLIMB, DESCEND, HOLD, Policy
from quietsky.policies.baselines import (
    ClimbAvoid,
    LayerByRoute,
    RandomPolicy,
    always_climb,
    hold_lowest,
    parse_climb_if_worth_it,
)

BASELINES = ("hold-lowest", "always-climb", "random", "layer-by-route", "climb-avoid")

__all__ = ["BASELINES", "CLIMB", "DESCEND", "HOLD", "Policy", "make_baseline"]


def make_baseline(name: str, net) -> Policy:
    """A rule-based policy of this package by name (:data:`BASELINES`, or
    ``climb-if-worth-it[:rho=R,energy=W]``); :func:`quietsky.compose.resolve_policy` resolves
    every policy name (checkpoints, shipped and planned policies too)."""
    if name == "hold-lowest":
        return hold_lowest()
    if name == "always-climb":
        return always_climb()
    if name == "random":
        return RandomPolicy()
    if name == "layer-by-route":
        return LayerByRoute(net)
    if name == "climb-avoid":
        return ClimbAvoid(comm_distance_m=net.scenario.separation.communication_distance_m)
    if name.split(":")[0] == "climb-if-worth-it":
        return parse_climb_if_worth_it(name, net)
    raise ConfigError(
        f"unknown rule {name!r}; expected one of {', '.join(BASELINES)} or "
        "climb-if-worth-it[:rho=R,energy=W]"
    )
